//! `--set key=value` overrides: applied to the TOML tree before validation, so they meet the same checks and land in the run directory's resolved config.

/// Keys that are alternatives: a config holds one of each group, and setting one replaces the
/// others (`--set dataset.inject=0.5` on a config with `noise = 0.3` makes injection data).
const ALTERNATIVES: &[&[&str]] = &[&["noise", "inject", "expert_prefix"]];

/// Applies every `dotted.key=value` to the TOML `text` and returns the resolved text. A value
/// that parses as TOML (number, bool, array, quoted string) is taken as such, anything else as a
/// bare string. `ablation=a,b` is short for `sisl.ablations=["a","b"]` (the paper's ablations).
pub fn apply(text: &str, overrides: &[String]) -> Result<String, String> {
    let mut root: toml::Table = toml::from_str(text).map_err(|e| e.message().trim().replace('\n', " "))?;
    for o in overrides {
        let (key, raw) = o.split_once('=').ok_or_else(|| format!("--set {o}: expected key=value"))?;
        if key.trim() == "ablation" {
            let list: Vec<toml::Value> =
                raw.split(',').map(str::trim).filter(|a| !a.is_empty()).map(|a| toml::Value::String(a.into())).collect();
            let sisl = root.entry("sisl").or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let sisl = sisl.as_table_mut().ok_or_else(|| format!("--set {o}: `sisl` is not a section"))?;
            sisl.insert("ablations".into(), toml::Value::Array(list));
            continue;
        }
        let path: Vec<&str> = key.trim().split('.').collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(format!("--set {o}: empty key segment"));
        }
        let value = parse_value(raw.trim());
        let mut table = &mut root;
        for seg in &path[..path.len() - 1] {
            let entry = table.entry(seg.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry.as_table_mut().ok_or_else(|| format!("--set {o}: `{seg}` is not a section"))?;
        }
        let last = path[path.len() - 1];
        if path.len() == 2
            && path[0] == "dataset"
            && let Some(group) = ALTERNATIVES.iter().find(|g| g.contains(&last))
        {
            for other in group.iter().filter(|k| **k != last) {
                table.remove(*other);
            }
        }
        table.insert(last.to_string(), value);
    }
    toml::to_string(&root).map_err(|e| format!("cannot write the resolved config: {e}"))
}

fn parse_value(raw: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_typed_and_sections_created() {
        let out = apply("world = \"maze2d\"\n[dataset]\nnoise = 0.5\n", &["dataset.noise=1.5".into(), "run.algo=simpl".into()]).unwrap();
        let t: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(t["dataset"]["noise"].as_float(), Some(1.5));
        assert_eq!(t["run"]["algo"].as_str(), Some("simpl"));
        assert!(apply("a = 1\n", &["a.b=2".into()]).unwrap_err().contains("not a section"));
        assert!(apply("a = 1\n", &["nonsense".into()]).unwrap_err().contains("key=value"));
    }

    #[test]
    fn a_noise_model_replaces_the_configs_other_one() {
        let base = "world = \"kitchen\"\n[dataset]\nnoise = 0.3\ntransitions = 10\n";
        let out = apply(base, &["dataset.inject=0.5".into()]).unwrap();
        let t: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(t["dataset"].get("noise"), None);
        assert_eq!(t["dataset"]["inject"].as_float(), Some(0.5));
        assert_eq!(t["dataset"]["transitions"].as_integer(), Some(10));
        let out = apply(&out, &["dataset.expert_prefix=0.05".into()]).unwrap();
        let t: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!((t["dataset"].get("inject"), t["dataset"]["expert_prefix"].as_float()), (None, Some(0.05)));
    }

    #[test]
    fn ablation_is_short_for_the_sisl_list() {
        let out = apply("world = \"maze2d\"\n", &["ablation=no_rnd, no_reinit".into()]).unwrap();
        let t: toml::Table = toml::from_str(&out).unwrap();
        let list: Vec<&str> = t["sisl"]["ablations"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        assert_eq!(list, vec!["no_rnd", "no_reinit"]);
    }
}
