//! A serial chain of hinges from a fixed base to an end-effector frame: each link's world pose for given joint angles and damped least-squares IK inside the joint limits (the Franka's and the WidowX's arms).

use rapier3d_f64::prelude::*;

/// One link: its frame in its parent's at zero angle, and its hinge (anchor, axis) in its own frame.
#[derive(Debug, Clone, Copy)]
pub struct Link {
    pub in_parent: Pose,
    pub anchor: Vector,
    pub axis: Vector,
}

/// How close [`HingeChain::solve`] got and in how many iterations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkResult<const N: usize> {
    pub q: [f64; N],
    /// Position error, m, and orientation error, rad, at `q`.
    pub position_error: f64,
    pub rotation_error: f64,
    pub iterations: usize,
}

/// `N` hinges from a fixed base to an end-effector frame on the last link.
#[derive(Debug, Clone)]
pub struct HingeChain<const N: usize> {
    pub base: Pose,
    pub links: [Link; N],
    pub ranges: [[f64; 2]; N],
    /// The end effector in the last link's frame.
    pub end_effector: Pose,
}

impl<const N: usize> HingeChain<N> {
    /// Each link's world pose at joint angles `q`.
    pub fn link_poses(&self, q: &[f64; N]) -> [Pose; N] {
        let mut at = self.base;
        std::array::from_fn(|k| {
            let l = &self.links[k];
            let turn = Pose::from_translation(l.anchor)
                * Pose::from_rotation(Rotation::from_axis_angle(l.axis, q[k]))
                * Pose::from_translation(-l.anchor);
            at = at * l.in_parent * turn;
            at
        })
    }

    /// The end effector's world pose at `q`.
    pub fn end_effector(&self, q: &[f64; N]) -> Pose {
        self.link_poses(q)[N - 1] * self.end_effector
    }

    /// Damped least squares (damping² `damping2`) from `q0` toward the end effector at `position`
    /// (and, when given, `rotation`, weighted `rotation_weight` m per rad), each step clamped to the
    /// joint limits; with a positive `posture` (m-equivalent per rad) also pulled toward `rest` while
    /// far from the target — what keeps a sequence of short reaches off the limits; stops within
    /// `tolerance` m (and rad) or after `max_iters`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &self,
        q0: &[f64; N],
        position: Vector,
        rotation: Option<Rotation>,
        rotation_weight: f64,
        posture: (f64, &[f64; N]),
        damping2: f64,
        tolerance: f64,
        max_iters: usize,
    ) -> IkResult<N> {
        let (posture, rest) = posture;
        let mut q = *q0;
        for it in 0..=max_iters {
            let links = self.link_poses(&q);
            let ee = links[N - 1] * self.end_effector;
            let dp = position - ee.translation;
            // The error rotation the short way round (q and −q are the same rotation).
            let dr = rotation.map_or(Vector::ZERO, |r| {
                let d = r * ee.rotation.inverse();
                if d.w < 0.0 { (-d).to_scaled_axis() } else { d.to_scaled_axis() }
            });
            let (pe, re) = (dp.length(), if rotation.is_some() { dr.length() } else { 0.0 });
            if (pe < tolerance && re < tolerance) || it == max_iters {
                return IkResult { q, position_error: pe, rotation_error: re, iterations: it };
            }
            // Jacobian rows: 3 of position, 3 of orientation (scaled), one column per hinge.
            let mut jac = [[0.0f64; N]; 6];
            for (k, l) in self.links.iter().enumerate() {
                let z = links[k].rotation * l.axis;
                let p = links[k] * l.anchor;
                let v = z.cross(ee.translation - p);
                for r in 0..3 {
                    jac[r][k] = v[r];
                    jac[3 + r][k] = if rotation.is_some() { rotation_weight * z[r] } else { 0.0 };
                }
            }
            let err = [dp.x, dp.y, dp.z, rotation_weight * dr.x, rotation_weight * dr.y, rotation_weight * dr.z];
            // Δq minimises |J Δq − e|² + λ²|Δq|² + μ²|q + Δq − rest|²:
            // (JᵀJ + (λ² + μ²) I) Δq = Jᵀ e + μ² (rest − q); μ fades within 5 cm of the target, so
            // that the posture steers the way there without biasing where it ends.
            let mu2 = (posture * ((pe + rotation_weight * re) / 0.05).min(1.0)).powi(2);
            let mut a = [[0.0f64; N]; N];
            let mut rhs = [0.0f64; N];
            for k in 0..N {
                for c in 0..N {
                    a[k][c] = (0..6).map(|r| jac[r][k] * jac[r][c]).sum::<f64>() + if k == c { damping2 + mu2 } else { 0.0 };
                }
                rhs[k] = (0..6).map(|r| jac[r][k] * err[r]).sum::<f64>() + mu2 * (rest[k] - q[k]);
            }
            let step = solve_linear(a, rhs);
            for (k, qk) in q.iter_mut().enumerate() {
                *qk = (*qk + step[k].clamp(-0.2, 0.2)).clamp(self.ranges[k][0], self.ranges[k][1]);
            }
        }
        unreachable!("the loop returns at max_iters")
    }
}

/// `x` with `a · x = b` by Gaussian elimination with partial pivoting (`a` is symmetric positive definite here).
fn solve_linear<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        let (prow, pb) = (a[col], b[col]);
        for row in col + 1..N {
            let f = a[row][col] / prow[col];
            for (cell, p) in a[row].iter_mut().zip(&prow).skip(col) {
                *cell -= f * p;
            }
            b[row] -= f * pb;
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        x[row] = (b[row] - (row + 1..N).map(|c| a[row][c] * x[c]).sum::<f64>()) / a[row][row];
    }
    x
}
