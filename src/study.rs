//! `sisl experiment --study NAME`: the paper's studies as named grids (algorithms, datasets, swept values, overrides) read from the world's studies file.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

/// One named grid of a studies file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Which of the paper's figures or tables it is.
    pub about: String,
    pub algos: Vec<String>,
    pub datasets: Vec<String>,
    /// `KEY=V1,V2,…`, as `--sweep` takes them.
    #[serde(default)]
    pub sweep: Vec<String>,
    /// `KEY=VALUE`, as `--set` takes them.
    #[serde(default)]
    pub set: Vec<String>,
}

/// The study `name` of the studies file at `path` (the config's `studies_file`).
pub fn load(path: Option<&Path>, name: &str, config: &Path) -> Result<Study, String> {
    let path = path.ok_or_else(|| format!("--study {name}: {} names no studies_file", config.display()))?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("--study {name}: cannot read {}: {e}", path.display()))?;
    let mut all: BTreeMap<String, Study> =
        toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message().trim().replace('\n', " ")))?;
    let known = all.keys().cloned().collect::<Vec<_>>().join(", ");
    all.remove(name).ok_or_else(|| format!("--study {name}: no such study in {} (known: {known})", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_study_names_known_algorithms_and_a_valid_sweep() {
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        for world in ["maze2d", "kitchen"] {
            let path = configs.join(world).join("studies.toml");
            let all: BTreeMap<String, Study> = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            assert!(all.contains_key("temperature") && all.contains_key("components"), "{world}: {:?}", all.keys());
            for (name, s) in &all {
                for a in &s.algos {
                    sisl_config::Algo::parse(a).unwrap_or_else(|e| panic!("{world}/{name}: {e}"));
                }
                crate::sweep::cells(&s.sweep).unwrap_or_else(|e| panic!("{world}/{name}: {e}"));
                assert!(!s.datasets.is_empty(), "{world}/{name}");
            }
        }
        let err = load(Some(&configs.join("kitchen/studies.toml")), "nope", Path::new("c.toml")).unwrap_err();
        assert!(err.contains("no such study") && err.contains("temperature"), "{err}");
        assert!(load(None, "t", Path::new("c.toml")).unwrap_err().contains("c.toml names no studies_file"));
    }
}
