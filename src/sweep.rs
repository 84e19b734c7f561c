//! `sisl experiment --sweep KEY=V1,V2,…`: the grid of config values (one cell per combination), each cell's name and overrides, and the order a report lists them in.

use std::cmp::Ordering;

/// One combination of swept values: its name (`key=value` joined by `,`, what the experiment's
/// `ALGO@CELL` directories and the report's columns carry) and the `--set` overrides it applies.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub name: String,
    pub overrides: Vec<String>,
}

/// The cells of `--sweep` flags, the first key varying slowest; one cell without overrides when no
/// key is swept. `ablation` takes `none` or `+`-joined lists (`--sweep ablation=none,no_imp,no_rnd+no_reinit`).
pub fn cells(sweeps: &[String]) -> Result<Vec<Cell>, String> {
    let mut axes: Vec<(String, Vec<String>)> = vec![];
    for s in sweeps {
        let (_, values) = s.split_once('=').ok_or_else(|| format!("--sweep {s}: expected KEY=V1,V2,…"))?;
        let key = key_of(s);
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("--sweep {s}: an empty key"));
        }
        if axes.iter().any(|(k, _)| k == key) {
            return Err(format!("--sweep {key} is given twice"));
        }
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
        if values.iter().any(String::is_empty) {
            return Err(format!("--sweep {s}: an empty value"));
        }
        if let Some(v) = values.iter().enumerate().find_map(|(i, v)| values[..i].contains(v).then_some(v)) {
            return Err(format!("--sweep {key}: the value {v} is given twice"));
        }
        if values.iter().any(|v| v.contains(['/', '@'])) {
            return Err(format!("--sweep {s}: a value names a directory and cannot hold '/' or '@'"));
        }
        axes.push((key.to_string(), values));
    }
    let mut out = vec![Cell { name: String::new(), overrides: vec![] }];
    for (key, values) in &axes {
        out = out
            .iter()
            .flat_map(|c| {
                values.iter().map(move |v| {
                    let name = if c.name.is_empty() { format!("{key}={v}") } else { format!("{},{key}={v}", c.name) };
                    let mut overrides = c.overrides.clone();
                    overrides.push(override_of(key, v));
                    Cell { name, overrides }
                })
            })
            .collect();
    }
    Ok(out)
}

/// The key a `KEY=V1,V2,…` sweeps (all of it when there is no `=`).
pub fn key_of(sweep: &str) -> &str {
    sweep.split_once('=').map_or(sweep, |(k, _)| k).trim()
}

fn override_of(key: &str, value: &str) -> String {
    if key == "ablation" {
        let list = if value == "none" { String::new() } else { value.replace('+', ",") };
        return format!("ablation={list}");
    }
    format!("{key}={value}")
}

/// The experiment's column (and directory) for `algo` in `cell`: `sisl` or `sisl@sisl.temperature=0.5`.
pub fn column(algo: &str, cell: &Cell) -> String {
    if cell.name.is_empty() { algo.to_string() } else { format!("{algo}@{}", cell.name) }
}

/// A column's algorithm and its cell's name (empty when nothing is swept).
pub fn split_column(column: &str) -> (&str, &str) {
    column.split_once('@').unwrap_or((column, ""))
}

/// Cell names in the order of their values, numbers by value (`T=0.5` before `T=2`, before `T=10`).
pub fn compare_cells(a: &str, b: &str) -> Ordering {
    let values = |c: &str| c.split(',').map(|kv| kv.split_once('=').map_or(kv, |(_, v)| v).to_string()).collect::<Vec<_>>();
    for (x, y) in values(a).iter().zip(values(b).iter()) {
        let o = match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(p), Ok(q)) => p.total_cmp(&q),
            _ => x.cmp(y),
        };
        if o != Ordering::Equal {
            return o;
        }
    }
    a.cmp(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_over_two_keys_names_every_cell() {
        let c = cells(&["sisl.temperature=0.5,1.0".into(), "sisl.k_iter=10,20".into()]).unwrap();
        let names: Vec<&str> = c.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            vec![
                "sisl.temperature=0.5,sisl.k_iter=10",
                "sisl.temperature=0.5,sisl.k_iter=20",
                "sisl.temperature=1.0,sisl.k_iter=10",
                "sisl.temperature=1.0,sisl.k_iter=20"
            ]
        );
        assert_eq!(c[1].overrides, vec!["sisl.temperature=0.5", "sisl.k_iter=20"]);
        assert_eq!(column("sisl", &c[0]), "sisl@sisl.temperature=0.5,sisl.k_iter=10");
        assert_eq!(split_column("sisl@sisl.k_iter=10"), ("sisl", "sisl.k_iter=10"));
        assert_eq!(split_column("simpl"), ("simpl", ""));
        assert_eq!(cells(&[]).unwrap(), vec![Cell { name: String::new(), overrides: vec![] }]);
        assert_eq!(column("simpl", &cells(&[]).unwrap()[0]), "simpl");
    }

    #[test]
    fn ablations_are_named_lists() {
        let c = cells(&["ablation=none,no_imp,no_rnd+no_reinit".into()]).unwrap();
        let o: Vec<&str> = c.iter().map(|c| c.overrides[0].as_str()).collect();
        assert_eq!(o, vec!["ablation=", "ablation=no_imp", "ablation=no_rnd,no_reinit"]);
    }

    #[test]
    fn bad_sweeps_are_named() {
        let err = |s: &[&str]| cells(&s.iter().map(|x| x.to_string()).collect::<Vec<_>>()).unwrap_err();
        assert!(err(&["sisl.temperature"]).contains("expected KEY=V1,V2"));
        assert!(err(&["=1,2"]).contains("an empty key"));
        assert!(err(&["a.b=1,,2"]).contains("an empty value"));
        assert!(err(&["a.b=1,1"]).contains("the value 1 is given twice"));
        assert!(err(&["a.b=1", "a.b=2"]).contains("given twice"));
        assert!(err(&["a.b=x/y"]).contains("cannot hold '/'"));
    }

    #[test]
    fn cells_sort_by_value() {
        let mut v = vec!["t=10", "t=2", "t=0.5", "t=none"];
        v.sort_by(|a, b| compare_cells(a, b));
        assert_eq!(v, vec!["t=0.5", "t=2", "t=10", "t=none"]);
    }
}
