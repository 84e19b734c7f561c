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
            eprintln!("{}", e.render().to_string().lines().next().unwrap_or("error: bad command line"));
            Err(ExitCode::from(2))
        }
    }
}
