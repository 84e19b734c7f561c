//! The one way every binary turns its command line into arguments: help and version print and exit 0, a bad flag is one line on stderr and exit 2.

use std::process::ExitCode;

/// Parses the process's arguments into `T`, or says why not and gives the exit code to return.
pub fn parse_or_exit<T: clap::Parser>() -> Result<T, ExitCode> {
    match T::try_parse() {
        Ok(a) => Ok(a),
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            Err(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("{}", one_line(&e.render().to_string()));
            Err(ExitCode::from(2))
        }
    }
}

/// clap's message as one line: its first, plus the names it lists below when that ends with ':'
/// ("the following required arguments were not provided:" / "  <CONFIG>").
pub fn one_line(message: &str) -> String {
    let mut lines = message.lines();
    let first = lines.next().unwrap_or("error: bad command line").trim_end().to_string();
    if !first.ends_with(':') {
        return first;
    }
    let listed: Vec<&str> = lines.map(str::trim).take_while(|l| !l.is_empty()).collect();
    format!("{first} {}", listed.join(", "))
}

#[cfg(test)]
mod tests {
    use super::one_line;

    #[test]
    fn a_listing_message_keeps_what_it_lists() {
        let m = "error: the following required arguments were not provided:\n  <CONFIG>\n\nUsage: sisl run [OPTIONS] [CONFIG]\n";
        assert_eq!(one_line(m), "error: the following required arguments were not provided: <CONFIG>");
        assert_eq!(one_line("error: unexpected argument '--x' found\n\nUsage: …"), "error: unexpected argument '--x' found");
    }
}
