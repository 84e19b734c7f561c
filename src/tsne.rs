//! Exact t-SNE (van der Maaten & Hinton 2008) with the usual optimiser (early exaggeration, momentum, per-coordinate gains), for the paper's latent-space pictures of up to a few thousand points.

use rand_distr::{Distribution, Normal};

/// The settings of an embedding; the defaults are scikit-learn's (perplexity 30, exaggeration 12
/// for 250 of 1000 iterations, learning rate max(n / 48, 50)).
#[derive(Debug, Clone, Copy)]
pub struct TsneSettings {
    pub perplexity: f64,
    pub iterations: usize,
    pub exaggeration: f64,
    pub exaggeration_iterations: usize,
    pub seed: u64,
}

impl Default for TsneSettings {
    fn default() -> Self {
        TsneSettings { perplexity: 30.0, iterations: 1000, exaggeration: 12.0, exaggeration_iterations: 250, seed: 0 }
    }
}

/// A 2-D embedding and the KL divergence KL(P‖Q) it reached.
#[derive(Debug, Clone)]
pub struct Embedding {
    pub points: Vec<[f64; 2]>,
    pub kl: f64,
}

/// Squared Euclidean distances between the rows of `x` (`n` rows of `dim`).
fn squared_distances(x: &[f32], n: usize, dim: usize) -> Vec<f64> {
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let s: f64 = (0..dim).map(|k| (x[i * dim + k] as f64 - x[j * dim + k] as f64).powi(2)).sum();
            d[i * n + j] = s;
            d[j * n + i] = s;
        }
    }
    d
}

/// The conditional P_{j|i} of row `i` at precision `beta`, and its entropy (nats).
fn conditional(d: &[f64], n: usize, i: usize, beta: f64, out: &mut [f64]) -> f64 {
    // Shifted by the nearest neighbour's distance so that the exponentials cannot all underflow.
    let nearest = (0..n).filter(|&j| j != i).map(|j| d[i * n + j]).fold(f64::INFINITY, f64::min);
    let mut sum = 0.0;
    for (j, p) in out.iter_mut().enumerate() {
        *p = if j == i { 0.0 } else { (-(d[i * n + j] - nearest) * beta).exp() };
        sum += *p;
    }
    let mut h = 0.0;
    for p in out.iter_mut() {
        *p /= sum;
        if *p > 1e-300 {
            h -= *p * p.ln();
        }
    }
    h
}

/// Finds row `i`'s precision by bisection so that the entropy of P_{·|i} is `target` (nats);
/// leaves P_{·|i} in `row` and returns its entropy.
fn calibrate_row(d: &[f64], n: usize, i: usize, target: f64, row: &mut [f64]) -> f64 {
    let (mut lo, mut hi, mut beta) = (0.0, f64::INFINITY, 1.0);
    let mut h = 0.0;
    for _ in 0..200 {
        h = conditional(d, n, i, beta, row);
        if (h - target).abs() < 1e-10 {
            break;
        }
        // Too flat (entropy high): sharpen.
        if h > target {
            lo = beta;
            beta = if hi.is_finite() { (beta + hi) / 2.0 } else { beta * 2.0 };
        } else {
            hi = beta;
            beta = (beta + lo) / 2.0;
        }
    }
    h
}

/// The joint P: each row calibrated to ln(perplexity), then symmetrised ((P_{j|i} + P_{i|j}) / 2n).
pub fn joint_probabilities(x: &[f32], n: usize, dim: usize, perplexity: f64) -> Vec<f64> {
    let d = squared_distances(x, n, dim);
    let mut cond = vec![0.0; n * n];
    for (i, row) in cond.chunks_mut(n).enumerate() {
        calibrate_row(&d, n, i, perplexity.ln(), row);
    }
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            p[i * n + j] = ((cond[i * n + j] + cond[j * n + i]) / (2.0 * n as f64)).max(1e-12);
        }
    }
    p
}

/// The Student-t affinities of `y` (unnormalised, diagonal 0) and their sum.
fn affinities(y: &[[f64; 2]], num: &mut [f64]) -> f64 {
    let n = y.len();
    let mut sum = 0.0;
    for i in 0..n {
        num[i * n + i] = 0.0;
        for j in i + 1..n {
            let (dx, dy) = (y[i][0] - y[j][0], y[i][1] - y[j][1]);
            let v = 1.0 / (1.0 + dx * dx + dy * dy);
            num[i * n + j] = v;
            num[j * n + i] = v;
            sum += 2.0 * v;
        }
    }
    sum
}

/// KL(P‖Q) of embedding `y`.
pub fn kl_divergence(p: &[f64], y: &[[f64; 2]]) -> f64 {
    let n = y.len();
    let mut num = vec![0.0; n * n];
    let sum = affinities(y, &mut num);
    let mut kl = 0.0;
    for i in 0..n {
        for j in 0..n {
            if i != j {
                let q = (num[i * n + j] / sum).max(1e-12);
                kl += p[i * n + j] * (p[i * n + j] / q).ln();
            }
        }
    }
    kl
}

/// Embeds the `n` rows of `x` (`dim` each) in two dimensions.
pub fn embed(x: &[f32], n: usize, dim: usize, s: &TsneSettings) -> Result<Embedding, String> {
    if x.len() != n * dim {
        return Err(format!("t-SNE: {} numbers are not {n} points of {dim}", x.len()));
    }
    if (n as f64) <= 3.0 * s.perplexity {
        return Err(format!("t-SNE: {n} points are too few for perplexity {} (need more than {})", s.perplexity, 3.0 * s.perplexity));
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err("t-SNE: the points hold a non-finite number".into());
    }
    let p = joint_probabilities(x, n, dim, s.perplexity);
    let mut rng = sisl_core::rng::seeded(s.seed, 0x75e);
    let normal = Normal::new(0.0, 1e-4).expect("a valid normal");
    let mut y: Vec<[f64; 2]> = (0..n).map(|_| [normal.sample(&mut rng), normal.sample(&mut rng)]).collect();
    let mut velocity = vec![[0.0; 2]; n];
    let mut gains = vec![[1.0; 2]; n];
    let rate = (n as f64 / s.exaggeration / 4.0).max(50.0);
    let mut num = vec![0.0; n * n];
    for it in 0..s.iterations {
        let exaggerate = if it < s.exaggeration_iterations { s.exaggeration } else { 1.0 };
        let momentum = if it < s.exaggeration_iterations { 0.5 } else { 0.8 };
        let sum = affinities(&y, &mut num);
        for i in 0..n {
            let mut g = [0.0; 2];
            for j in 0..n {
                if i == j {
                    continue;
                }
                let w = num[i * n + j];
                let f = 4.0 * (exaggerate * p[i * n + j] - w / sum) * w;
                g[0] += f * (y[i][0] - y[j][0]);
                g[1] += f * (y[i][1] - y[j][1]);
            }
            for k in 0..2 {
                // Gains grow where the step keeps changing direction and shrink where it does not.
                gains[i][k] = if (g[k] > 0.0) != (velocity[i][k] > 0.0) { gains[i][k] + 0.2 } else { gains[i][k] * 0.8 };
                gains[i][k] = f64::max(gains[i][k], 0.01);
                velocity[i][k] = momentum * velocity[i][k] - rate * gains[i][k] * g[k];
            }
        }
        for i in 0..n {
            y[i][0] += velocity[i][0];
            y[i][1] += velocity[i][1];
        }
        // Centred, as the gradient is invariant to translation.
        let mean = y.iter().fold([0.0; 2], |m, p| [m[0] + p[0] / n as f64, m[1] + p[1] / n as f64]);
        for p in &mut y {
            p[0] -= mean[0];
            p[1] -= mean[1];
        }
    }
    let kl = kl_divergence(&p, &y);
    Ok(Embedding { points: y, kl })
}

/// How well labels are told apart in the original space: the fraction of points whose nearest
/// other point (Euclidean, in all `dim` coordinates) has their label.
pub fn nearest_neighbour_agreement(x: &[f32], dim: usize, labels: &[usize]) -> f64 {
    let n = labels.len();
    let d = squared_distances(x, n, dim);
    let agree = (0..n)
        .filter(|&i| {
            let nearest = (0..n).filter(|&j| j != i).min_by(|&a, &b| d[i * n + a].total_cmp(&d[i * n + b]));
            nearest.is_some_and(|j| labels[j] == labels[i])
        })
        .count();
    agree as f64 / n.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `clusters` Gaussian blobs of `per` points in `dim` dimensions, centres 10 apart on the axes.
    fn blobs(clusters: usize, per: usize, dim: usize, seed: u64) -> (Vec<f32>, Vec<usize>) {
        let mut rng = sisl_core::rng::seeded(seed, 0);
        let normal = Normal::new(0.0, 1.0).unwrap();
        let (mut x, mut label) = (Vec::new(), Vec::new());
        for c in 0..clusters {
            for _ in 0..per {
                for k in 0..dim {
                    let centre = if k == c { 10.0 } else { 0.0 };
                    x.push((centre + normal.sample(&mut rng)) as f32);
                }
                label.push(c);
            }
        }
        (x, label)
    }

    #[test]
    fn each_row_is_calibrated_to_the_perplexity() {
        let (x, _) = blobs(3, 30, 5, 1);
        for perplexity in [5.0_f64, 20.0] {
            for i in [0, 17, 89] {
                let h = calibrate_row(&squared_distances(&x, 90, 5), 90, i, perplexity.ln(), &mut [0.0; 90]);
                assert!((h - perplexity.ln()).abs() < 1e-6, "row {i}: entropy {h} vs ln {perplexity}");
            }
        }
        let p = joint_probabilities(&x, 90, 5, 20.0);
        let total: f64 = p.iter().sum();
        assert!((total - 1.0).abs() < 1e-6, "P sums to {total}");
        assert!((p[3 * 90 + 50] - p[50 * 90 + 3]).abs() < 1e-15, "P is symmetric");
    }

    #[test]
    fn separated_clusters_stay_apart_and_the_fit_improves() {
        let (x, label) = blobs(4, 40, 10, 7);
        let n = label.len();
        let s = TsneSettings { perplexity: 15.0, iterations: 500, seed: 3, ..Default::default() };
        let e = embed(&x, n, 10, &s).unwrap();
        // Every point's nearest neighbour in the picture is of its own cluster.
        let d = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        let same = (0..n)
            .filter(|&i| {
                let nn =
                    (0..n).filter(|&j| j != i).min_by(|&a, &b| d(&e.points[i], &e.points[a]).total_cmp(&d(&e.points[i], &e.points[b])));
                nn.map(|j| label[j]) == Some(label[i])
            })
            .count();
        assert_eq!(same, n, "nearest neighbours of another cluster");
        // Each cluster's spread is far below the distance between cluster centres.
        let centre = |c: usize| {
            let pts: Vec<_> = (0..n).filter(|&i| label[i] == c).map(|i| e.points[i]).collect();
            let m = pts.iter().fold([0.0; 2], |m, p| [m[0] + p[0] / pts.len() as f64, m[1] + p[1] / pts.len() as f64]);
            let spread = (pts.iter().map(|p| d(p, &m)).sum::<f64>() / pts.len() as f64).sqrt();
            (m, spread)
        };
        let cs: Vec<_> = (0..4).map(centre).collect();
        let min_gap =
            (0..4).flat_map(|a| (a + 1..4).map(move |b| (a, b))).map(|(a, b)| d(&cs[a].0, &cs[b].0).sqrt()).fold(f64::INFINITY, f64::min);
        let max_spread = cs.iter().map(|c| c.1).fold(0.0, f64::max);
        assert!(min_gap > 3.0 * max_spread, "clusters {min_gap} apart, spread {max_spread}");
        // The optimiser lowered KL(P‖Q) far below that of the random start.
        let p = joint_probabilities(&x, n, 10, 15.0);
        let mut rng = sisl_core::rng::seeded(3, 0x75e);
        let normal = Normal::new(0.0, 1e-4).unwrap();
        let start: Vec<[f64; 2]> = (0..n).map(|_| [normal.sample(&mut rng), normal.sample(&mut rng)]).collect();
        let kl0 = kl_divergence(&p, &start);
        assert!(e.kl < 0.5 * kl0, "KL {} from {kl0}", e.kl);
    }

    #[test]
    fn neighbour_agreement_is_one_for_separated_labels_and_near_chance_for_shuffled_ones() {
        let (x, label) = blobs(3, 30, 4, 5);
        assert_eq!(nearest_neighbour_agreement(&x, 4, &label), 1.0);
        let shuffled: Vec<usize> = (0..label.len()).map(|i| (i * 7) % 3).collect();
        let chance = nearest_neighbour_agreement(&x, 4, &shuffled);
        assert!(chance < 0.6, "shuffled labels agree {chance}");
    }

    #[test]
    fn the_same_seed_gives_the_same_picture_and_bad_input_is_refused() {
        let (x, label) = blobs(2, 20, 3, 2);
        let s = TsneSettings { perplexity: 5.0, iterations: 100, seed: 9, ..Default::default() };
        let a = embed(&x, label.len(), 3, &s).unwrap();
        let b = embed(&x, label.len(), 3, &s).unwrap();
        assert_eq!(a.points, b.points);
        let c = embed(&x, label.len(), 3, &TsneSettings { seed: 10, ..s }).unwrap();
        assert_ne!(a.points, c.points);
        assert!(embed(&x, 40, 3, &TsneSettings { perplexity: 20.0, ..s }).unwrap_err().contains("too few"));
        assert!(embed(&x[1..], 40, 3, &s).unwrap_err().contains("are not 40 points"));
        let mut bad = x.clone();
        bad[4] = f32::NAN;
        assert!(embed(&bad, 40, 3, &s).unwrap_err().contains("non-finite"));
    }
}
