//! The paper's Table 1 (all four worlds), its appendix's Kitchen dataset studies and reward-model errors for `sisl report`: final test returns per world, dataset and method, and how it names the worlds.

/// The paper's final test returns (Table 1, then the appendix's Kitchen tables E.2–E.4 under the
/// names of `configs/kitchen.toml`'s presets): (world, dataset, SPiRL, SiMPL, SISL).
const PAPER: &[(&str, &str, f64, f64, f64)] = &[
    ("maze2d", "expert", 0.77, 0.80, 0.87),
    ("maze2d", "0.5", 0.89, 0.87, 0.89),
    ("maze2d", "1.0", 0.80, 0.87, 0.93),
    ("maze2d", "1.5", 0.81, 0.68, 0.99),
    ("antmaze", "expert", 0.64, 0.67, 0.81),
    ("antmaze", "0.5", 0.76, 0.77, 0.82),
    ("antmaze", "1.0", 0.50, 0.33, 0.60),
    ("antmaze", "1.5", 0.30, 0.27, 0.41),
    ("kitchen", "expert", 3.11, 3.40, 3.97),
    ("kitchen", "0.1", 3.37, 3.76, 3.91),
    ("kitchen", "0.2", 2.06, 2.18, 3.73),
    ("kitchen", "0.3", 0.83, 0.81, 3.48),
    ("office", "expert", 0.65, 2.50, 2.86),
    ("office", "0.1", 0.91, 3.33, 3.40),
    ("office", "0.2", 0.49, 1.20, 2.01),
    ("office", "0.3", 0.42, 0.11, 1.68),
    // App. E.2: smaller expert datasets.
    ("kitchen", "expert-50", 3.11, 3.29, 3.65),
    ("kitchen", "expert-25", 2.91, 2.99, 3.60),
    ("kitchen", "expert-10", 2.37, 2.56, 3.28),
    // App. E.3: random-action injection; E.4: diverse quality (its Random row is Injection 100 %).
    ("kitchen", "inject-0.25", 0.80, 0.77, 3.42),
    ("kitchen", "inject-0.5", 0.14, 0.04, 3.26),
    ("kitchen", "inject-1.0", 0.07, 0.02, 1.68),
    ("kitchen", "medium", 2.62, 3.17, 3.77),
    ("kitchen", "random", 0.07, 0.02, 1.68),
];
/// Table 1's numbers of the methods without offline data, one for every dataset of a world (and
/// SAC+HER's of App. H, Table H.1).
const PAPER_NO_DATA: &[(&str, &str, f64)] = &[
    ("maze2d", "sac", 0.20),
    ("maze2d", "sac-rnd", 0.35),
    ("maze2d", "pearl", 0.10),
    ("maze2d", "pearl-rnd", 0.11),
    ("antmaze", "sac", 0.00),
    ("antmaze", "sac-rnd", 0.00),
    ("antmaze", "pearl", 0.00),
    ("antmaze", "pearl-rnd", 0.00),
    ("maze2d", "sac-her", 0.37),
    ("antmaze", "sac-her", 0.00),
    ("kitchen", "sac", 0.01),
    ("kitchen", "sac-rnd", 0.02),
    ("kitchen", "pearl", 0.23),
    ("kitchen", "pearl-rnd", 0.42),
    ("office", "sac", 0.00),
    ("office", "sac-rnd", 0.00),
    ("office", "pearl", 0.01),
    ("office", "pearl-rnd", 0.01),
];

/// The paper's reward-model MSE per Kitchen dataset (App. F.5, each ± 0.001).
pub fn paper_reward_mse(world: &str, dataset: &str) -> Option<f64> {
    match (world, dataset) {
        ("kitchen", "expert" | "0.1" | "0.3") => Some(0.005),
        ("kitchen", "0.2") => Some(0.004),
        _ => None,
    }
}

/// How Table 1 names a world.
pub fn world_label(world: &str) -> &str {
    match world {
        "maze2d" => "Maze2D",
        "antmaze" => "AntMaze",
        "kitchen" => "Kitchen",
        "office" => "Office",
        other => other,
    }
}

/// The paper's final test return of `algo` on `dataset` of `world`, if it has one.
pub fn paper(world: &str, algo: &str, dataset: &str) -> Option<f64> {
    if let Some((_, _, v)) = PAPER_NO_DATA.iter().find(|(w, a, _)| *w == world && *a == algo) {
        return Some(*v);
    }
    let (_, _, spirl, simpl, sisl) = PAPER.iter().find(|p| p.0 == world && p.1 == dataset)?;
    match algo {
        "spirl" => Some(*spirl),
        "simpl" => Some(*simpl),
        "sisl" => Some(*sisl),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_kitchen_numbers_are_table_1s() {
        assert_eq!(paper("kitchen", "sisl", "0.3"), Some(3.48));
        assert_eq!(paper("kitchen", "simpl", "0.3"), Some(0.81));
        assert_eq!(paper("kitchen", "spirl", "expert"), Some(3.11));
        assert_eq!(paper("kitchen", "pearl-rnd", "0.2"), Some(0.42), "one number for every dataset of the world");
        assert_eq!(paper("kitchen", "sisl", "1.5"), None);
        assert_eq!(paper("kitchen", "simpl", "medium"), Some(3.17), "App. E.4");
        assert_eq!(paper("kitchen", "spirl", "expert-10"), Some(2.37), "App. E.2");
        assert_eq!(paper("kitchen", "sisl", "inject-0.5"), Some(3.26), "App. E.3");
        assert_eq!(world_label("kitchen"), "Kitchen");
        assert_eq!(
            (paper("office", "sisl", "0.3"), paper("office", "simpl", "expert"), paper("office", "pearl", "0.2")),
            (Some(1.68), Some(2.50), Some(0.01))
        );
        assert_eq!((paper_reward_mse("kitchen", "0.2"), paper_reward_mse("maze2d", "1.5")), (Some(0.004), None));
    }
}
