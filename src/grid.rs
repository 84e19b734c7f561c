//! The layout of an experiment directory: one run per `DATASET/ALGO/seedS/` (`ALGO@CELL` for a swept cell), the methods without offline data under `no-data/`.

use std::path::{Path, PathBuf};

use sisl_config::Algo;

/// The dataset label of runs that use no offline data (SAC, SAC+RND): one run per seed serves
/// every dataset row of the table, as in the paper's Table 1.
pub const NO_DATA: &str = "no-data";

/// Where one run of the grid lives (`column`: the algorithm, or `ALGO@CELL` in a sweep); methods
/// without offline data share one directory for all datasets.
pub fn run_dir(out: &Path, dataset: &str, column: &str, seed: u64) -> PathBuf {
    let uses_data = Algo::parse(crate::sweep::split_column(column).0).map_or(true, Algo::uses_skills);
    out.join(if uses_data { dataset } else { NO_DATA }).join(column).join(format!("seed{seed}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_without_offline_data_share_one_directory() {
        assert_eq!(run_dir(Path::new("x"), "1.5", "sisl", 2), PathBuf::from("x/1.5/sisl/seed2"));
        assert_eq!(run_dir(Path::new("x"), "1.5", "sac-rnd", 2), PathBuf::from("x/no-data/sac-rnd/seed2"));
        assert_eq!(run_dir(Path::new("x"), "1.5", "sac@run.iterations=3", 0), PathBuf::from("x/no-data/sac@run.iterations=3/seed0"));
    }
}
