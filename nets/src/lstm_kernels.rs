//! The LSTM cell's pointwise math on plain `f32` slices, one pass forward and one backward, written so LLVM vectorises it.
//!
//! Layouts, per row of a batch with `n` hidden units: gates (pre-activations) `[i f g o]` (4n),
//! the cell's output and state `[h c]` (2n), the activations kept for the backward pass
//! `[σ(i) σ(f) tanh(g) σ(o) tanh(c)]` (5n). `exp` is our own (Cephes' `expf` polynomial after a
//! 2ⁿ range reduction, ≤ 2 ulp): libm's is a scalar call, which is what burn-flex's unary ops
//! run element by element. On x86-64 the loops are compiled twice, for SSE2 and for AVX2 (picked
//! at run time); neither uses FMA, so both give the same bits.

/// 1.5 · 2²³: adding it rounds an f32 in ±2²² to an integer held in the mantissa bits.
const ROUND_MAGIC: f32 = 12_582_912.0;
/// ln 2 split in two (Cephes), so n · ln 2 is subtracted without rounding error.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;

/// eˣ; inputs are clamped to [−87, 88] (results stay normal floats), NaN stays NaN.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let t = x * std::f32::consts::LOG2_E + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = 1.987_569_2e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let y = p * r * r + r + 1.0;
    let exponent = (t.to_bits() as i32 - ROUND_MAGIC.to_bits() as i32 + 127) << 23;
    y * f32::from_bits(exponent as u32)
}

/// σ(x) = 1 / (1 + e^{−x}).
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh(x) = 2σ(2x) − 1.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    2.0 * sigmoid(2.0 * x) - 1.0
}

/// Calls the AVX2 build of a kernel where the CPU has AVX2, the baseline build elsewhere.
macro_rules! dispatch {
    ($kernel:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, the only feature the wide build enables.
                unsafe { wide::$kernel($($arg),*) }
            } else {
                rows::$kernel($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            rows::$kernel($($arg),*)
        }
    }};
}

/// One step forward: `out = [h c]` from `gates` and the previous `[h c]`; with `act`, also the activations.
pub fn forward(n: usize, gates: &[f32], prev: &[f32], out: &mut [f32], act: Option<&mut [f32]>) {
    let rows = gates.len() / (4 * n);
    assert!(gates.len() == rows * 4 * n && prev.len() == rows * 2 * n && out.len() == rows * 2 * n, "LSTM cell: slice lengths");
    if let Some(a) = act.as_deref() {
        assert_eq!(a.len(), rows * 5 * n, "LSTM cell: activation slice length");
    }
    dispatch!(forward(n, gates, prev, out, act))
}

/// One step backward: from the gradient of `[h c]`, the kept activations and the previous `[h c]`,
/// the gradient of the gates and, where wanted, of the previous `[h c]` (its h half is zero:
/// h reaches the next step only through the recurrent matmul, whose gradient burn adds).
pub fn backward(n: usize, grad: &[f32], act: &[f32], prev: &[f32], d_gates: &mut [f32], d_prev: Option<&mut [f32]>) {
    let rows = grad.len() / (2 * n);
    assert!(
        grad.len() == rows * 2 * n && act.len() == rows * 5 * n && prev.len() == rows * 2 * n && d_gates.len() == rows * 4 * n,
        "LSTM cell backward: slice lengths"
    );
    if let Some(d) = d_prev.as_deref() {
        assert_eq!(d.len(), rows * 2 * n, "LSTM cell backward: state gradient length");
    }
    dispatch!(backward(n, grad, act, prev, d_gates, d_prev))
}

#[cfg(target_arch = "x86_64")]
mod wide {
    #[target_feature(enable = "avx2")]
    pub fn forward(n: usize, gates: &[f32], prev: &[f32], out: &mut [f32], act: Option<&mut [f32]>) {
        super::rows::forward(n, gates, prev, out, act)
    }

    #[target_feature(enable = "avx2")]
    pub fn backward(n: usize, grad: &[f32], act: &[f32], prev: &[f32], d_gates: &mut [f32], d_prev: Option<&mut [f32]>) {
        super::rows::backward(n, grad, act, prev, d_gates, d_prev)
    }
}

/// The kernels, inlined into each build; lengths are checked by the callers above.
mod rows {
    use super::{sigmoid, tanh};

    #[inline(always)]
    pub fn forward(n: usize, gates: &[f32], prev: &[f32], out: &mut [f32], mut act: Option<&mut [f32]>) {
        let rows = gates.len() / (4 * n);
        for row in 0..rows {
            let g = &gates[row * 4 * n..(row + 1) * 4 * n];
            let c_prev = &prev[row * 2 * n + n..(row + 1) * 2 * n];
            let o = &mut out[row * 2 * n..(row + 1) * 2 * n];
            let a = act.as_deref_mut().map(|a| &mut a[row * 5 * n..(row + 1) * 5 * n]);
            forward_row(n, g, c_prev, o, a);
        }
    }

    #[inline(always)]
    pub fn backward(n: usize, grad: &[f32], act: &[f32], prev: &[f32], d_gates: &mut [f32], mut d_prev: Option<&mut [f32]>) {
        let rows = grad.len() / (2 * n);
        for row in 0..rows {
            let gr = &grad[row * 2 * n..(row + 1) * 2 * n];
            let a = &act[row * 5 * n..(row + 1) * 5 * n];
            let c_prev = &prev[row * 2 * n + n..(row + 1) * 2 * n];
            let dg = &mut d_gates[row * 4 * n..(row + 1) * 4 * n];
            let dp = d_prev.as_deref_mut().map(|d| &mut d[row * 2 * n..(row + 1) * 2 * n]);
            backward_row(n, gr, a, c_prev, dg, dp);
        }
    }

    #[inline(always)]
    fn forward_row(n: usize, gates: &[f32], c_prev: &[f32], out: &mut [f32], act: Option<&mut [f32]>) {
        let (gi, rest) = gates.split_at(n);
        let (gf, rest) = rest.split_at(n);
        let (gg, go) = rest.split_at(n);
        let (h, c) = out.split_at_mut(n);
        let (c_prev, go) = (&c_prev[..n], &go[..n]);
        match act {
            None => {
                for j in 0..n {
                    let cj = sigmoid(gf[j]) * c_prev[j] + sigmoid(gi[j]) * tanh(gg[j]);
                    c[j] = cj;
                    h[j] = sigmoid(go[j]) * tanh(cj);
                }
            }
            Some(act) => {
                let (ai, rest) = act.split_at_mut(n);
                let (af, rest) = rest.split_at_mut(n);
                let (ag, rest) = rest.split_at_mut(n);
                let (ao, atc) = rest.split_at_mut(n);
                let atc = &mut atc[..n];
                for j in 0..n {
                    let (i, f, g, o) = (sigmoid(gi[j]), sigmoid(gf[j]), tanh(gg[j]), sigmoid(go[j]));
                    let cj = f * c_prev[j] + i * g;
                    let tc = tanh(cj);
                    (ai[j], af[j], ag[j], ao[j], atc[j]) = (i, f, g, o, tc);
                    c[j] = cj;
                    h[j] = o * tc;
                }
            }
        }
    }

    #[inline(always)]
    fn backward_row(n: usize, grad: &[f32], act: &[f32], c_prev: &[f32], d_gates: &mut [f32], d_prev: Option<&mut [f32]>) {
        let (dh, dc_out) = grad.split_at(n);
        let (ai, rest) = act.split_at(n);
        let (af, rest) = rest.split_at(n);
        let (ag, rest) = rest.split_at(n);
        let (ao, atc) = rest.split_at(n);
        let (di, rest) = d_gates.split_at_mut(n);
        let (df, rest) = rest.split_at_mut(n);
        let (dg, d_o) = rest.split_at_mut(n);
        let (dc_out, atc, c_prev, d_o) = (&dc_out[..n], &atc[..n], &c_prev[..n], &mut d_o[..n]);
        let mut dc_prev = d_prev.map(|d| {
            let (dh_prev, dc_prev) = d.split_at_mut(n);
            dh_prev.fill(0.0);
            dc_prev
        });
        for j in 0..n {
            let (i, f, g, o, tc) = (ai[j], af[j], ag[j], ao[j], atc[j]);
            let dc = dc_out[j] + dh[j] * o * (1.0 - tc * tc);
            di[j] = dc * g * i * (1.0 - i);
            df[j] = dc * c_prev[j] * f * (1.0 - f);
            dg[j] = dc * i * (1.0 - g * g);
            d_o[j] = dh[j] * tc * o * (1.0 - o);
            if let Some(d) = dc_prev.as_deref_mut() {
                d[j] = dc * f;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_within_two_ulp_of_f64_over_its_range() {
        let mut worst = 0.0f64;
        let mut x = -87.0f32;
        while x < 88.0 {
            let want = (x as f64).exp();
            let rel = ((exp(x) as f64) - want).abs() / want;
            worst = worst.max(rel);
            x += 0.0137;
        }
        assert!(worst < 2.5e-7, "worst relative error {worst:e}");
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(f32::NAN).is_nan());
        assert!(exp(-1000.0) > 0.0 && exp(-1000.0) < 1e-37);
        assert!(exp(1000.0).is_finite() && exp(1000.0) > 1e38);
    }

    #[test]
    fn sigmoid_and_tanh_saturate_without_nan() {
        assert_eq!(sigmoid(-200.0), sigmoid(-200.0).max(0.0));
        assert!(sigmoid(-200.0) < 1e-30 && sigmoid(200.0) == 1.0);
        assert!((tanh(-50.0) + 1.0).abs() < 1e-7 && tanh(50.0) == 1.0);
        for k in -40..=40 {
            let x = k as f32 / 8.0;
            assert!((tanh(x) as f64 - (x as f64).tanh()).abs() < 3e-7, "tanh({x})");
            assert!((sigmoid(x) as f64 - 1.0 / (1.0 + (-(x as f64)).exp())).abs() < 2e-7, "σ({x})");
        }
    }

    /// The backward pass against central differences of the forward pass, in f64 on the same rows.
    #[test]
    fn backward_matches_finite_differences() {
        let (n, rows) = (3, 2);
        let gates: Vec<f32> = (0..rows * 4 * n).map(|k| ((k * 37 % 17) as f32 - 8.0) / 4.0).collect();
        let prev: Vec<f32> = (0..rows * 2 * n).map(|k| ((k * 11 % 7) as f32 - 3.0) / 3.0).collect();
        let weights: Vec<f32> = (0..rows * 2 * n).map(|k| ((k * 5 % 9) as f32 - 4.0) / 2.0).collect();
        let loss = |gates: &[f32], prev: &[f32]| -> f64 {
            let mut out = vec![0.0; rows * 2 * n];
            forward(n, gates, prev, &mut out, None);
            out.iter().zip(&weights).map(|(o, w)| (o * w) as f64).sum()
        };
        let mut out = vec![0.0; rows * 2 * n];
        let mut act = vec![0.0; rows * 5 * n];
        forward(n, &gates, &prev, &mut out, Some(&mut act));
        let mut plain = vec![0.0; rows * 2 * n];
        forward(n, &gates, &prev, &mut plain, None);
        assert_eq!(out, plain, "keeping activations changes nothing");
        let mut d_gates = vec![0.0; rows * 4 * n];
        let mut d_prev = vec![1.0; rows * 2 * n];
        backward(n, &weights, &act, &prev, &mut d_gates, Some(&mut d_prev));
        let eps = 1e-2f32;
        let numeric = |v: &[f32], k: usize, f: &dyn Fn(&[f32]) -> f64| {
            let (mut up, mut down) = (v.to_vec(), v.to_vec());
            up[k] += eps;
            down[k] -= eps;
            (f(&up) - f(&down)) / (2.0 * eps as f64)
        };
        for (k, &got) in d_gates.iter().enumerate() {
            let want = numeric(&gates, k, &|g| loss(g, &prev));
            assert!((got as f64 - want).abs() < 2e-3, "gate {k}: {got} vs {want}");
        }
        for (k, &got) in d_prev.iter().enumerate() {
            let want = numeric(&prev, k, &|p| loss(&gates, p));
            assert!((got as f64 - want).abs() < 2e-3, "prev {k}: {got} vs {want}");
        }
        assert!(d_prev[..n].iter().all(|&d| d == 0.0), "h's half gets no gradient from the cell");
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_and_baseline_builds_give_the_same_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let (n, rows) = (37, 3);
        let gates: Vec<f32> = (0..rows * 4 * n).map(|k| ((k * 7919 % 2003) as f32 - 1001.0) / 97.0).collect();
        let prev: Vec<f32> = (0..rows * 2 * n).map(|k| ((k * 104_729 % 1009) as f32 - 504.0) / 211.0).collect();
        let run = |wide_build: bool| {
            let (mut out, mut act) = (vec![0.0; rows * 2 * n], vec![0.0; rows * 5 * n]);
            let (mut d_gates, mut d_prev) = (vec![0.0; rows * 4 * n], vec![0.0; rows * 2 * n]);
            if wide_build {
                // SAFETY: AVX2 was detected above.
                unsafe {
                    wide::forward(n, &gates, &prev, &mut out, Some(&mut act));
                    wide::backward(n, &prev, &act, &prev, &mut d_gates, Some(&mut d_prev));
                }
            } else {
                rows::forward(n, &gates, &prev, &mut out, Some(&mut act));
                rows::backward(n, &prev, &act, &prev, &mut d_gates, Some(&mut d_prev));
            }
            [out, act, d_gates, d_prev].map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>())
        };
        assert_eq!(run(true), run(false));
    }
}
