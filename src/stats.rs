//! Statistics of a comparison grid: mean and sample standard deviation over runs, and the exact one-sided permutation test with the smallest p it can give.

/// Mean and sample standard deviation (n − 1; 0 for a single value).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    (m, s)
}

/// The most runs (both methods together) the exact test enumerates: C(20, 10) = 184,756 splits.
const MAX_RUNS: usize = 20;

/// Exact one-sided permutation test of "`a`'s mean is above `b`'s": the share of all ways to split
/// the pooled values into groups of `a.len()` and `b.len()` whose mean difference is at least the
/// observed one (the observed split counts). `None` past `MAX_RUNS` or with an empty group.
pub fn permutation_p(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() + b.len();
    if a.is_empty() || b.is_empty() || n > MAX_RUNS {
        return None;
    }
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let total: f64 = pooled.iter().sum();
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let diff = |sum_a: f64| sum_a / na - (total - sum_a) / nb;
    let observed = diff(a.iter().sum());
    // Sums differ from the observed one by rounding only when the splits hold the same values.
    let tolerance = 1e-9 * (1.0 + pooled.iter().map(|v| v.abs()).sum::<f64>());
    let (mut at_least, mut splits) = (0u64, 0u64);
    for mask in 0u32..(1 << n) {
        if mask.count_ones() as usize != a.len() {
            continue;
        }
        splits += 1;
        let sum_a: f64 = (0..n).filter(|i| mask & (1 << i) != 0).map(|i| pooled[i]).sum();
        if diff(sum_a) >= observed - tolerance {
            at_least += 1;
        }
    }
    Some(at_least as f64 / splits as f64)
}

/// The smallest p the test can give with groups of `na` and `nb` runs: 1 / C(na + nb, na).
pub fn smallest_p(na: usize, nb: usize) -> f64 {
    let splits = (0..na).fold(1.0, |c, i| c * (na + nb - i) as f64 / (i + 1) as f64);
    1.0 / splits
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
        assert_eq!(mean_std(&[0.5]), (0.5, 0.0));
    }

    #[test]
    fn the_exact_test_against_hand_counts() {
        // Every value of a above every value of b: only the observed split of C(6, 3) = 20 is as extreme.
        assert!((permutation_p(&[3.0, 4.0, 5.0], &[0.0, 1.0, 2.0]).unwrap() - 0.05).abs() < 1e-12);
        // ... and the other direction: every split's difference is at least the most negative one.
        assert!((permutation_p(&[0.0, 1.0, 2.0], &[3.0, 4.0, 5.0]).unwrap() - 1.0).abs() < 1e-12);
        // All equal: every split ties the observed difference.
        assert_eq!(permutation_p(&[1.0, 1.0], &[1.0, 1.0]), Some(1.0));
        // SISL's two σ = 1.5 evaluations against SiMPL's three: of the C(5, 2) = 10 pairs, those summing to at
        // least 0.20 are {0.19, 0.01}, {0.19, 0.04} twice and {0.19, 0.12}.
        assert!((permutation_p(&[0.19, 0.01], &[0.04, 0.12, 0.04]).unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(permutation_p(&[], &[1.0]), None);
        assert_eq!(permutation_p(&[0.0; 11], &[0.0; 10]), None);
    }

    #[test]
    fn smallest_p_is_one_over_the_splits() {
        assert!((smallest_p(3, 3) - 0.05).abs() < 1e-12);
        assert!((smallest_p(2, 3) - 0.1).abs() < 1e-12);
        assert!((smallest_p(1, 1) - 0.5).abs() < 1e-12);
    }
}
