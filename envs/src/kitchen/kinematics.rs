//! The arm's kinematics from the exported model alone (no physics): each link's world pose for given joint angles, the end-effector site's pose, and damped least-squares IK inside the joint limits — what a scripted controller plans with.

use rapier3d_f64::prelude::*;

use super::model::KitchenModel;
use crate::mujoco_bodies::{STATIC, Welded, pose, quat, vec3};

/// Arm hinges.
pub const ARM: usize = 7;

/// One arm link: its frame in its parent's at zero angle, and its hinge (anchor, axis) in its own frame.
#[derive(Debug, Clone, Copy)]
struct Link {
    in_parent: Pose,
    anchor: Vector,
    axis: Vector,
}

/// How close [`ArmKinematics::solve`] got and in how many iterations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkResult {
    pub q: [f64; ARM],
    /// Position error, m, and orientation error, rad, at `q`.
    pub position_error: f64,
    pub rotation_error: f64,
    pub iterations: usize,
}

/// The Franka's seven hinges from its fixed base to the end-effector site.
#[derive(Debug, Clone)]
pub struct ArmKinematics {
    base: Pose,
    links: [Link; ARM],
    ranges: [[f64; 2]; ARM],
    /// The posture the solver is pulled toward (the reset pose, off the limits), keeping it off them.
    rest: [f64; ARM],
    /// The end-effector site in the last link's frame.
    end_effector: Pose,
    /// Each link's mass with everything it carries that has no arm hinge of its own (the hand, the
    /// fingers at their reference), and that mass's centre in the link's frame.
    masses: [(f64, Vector); ARM],
    gravity: Vector,
    /// Each hinge's position-servo gain (N·m per rad).
    kp: [f64; ARM],
}

impl ArmKinematics {
    /// From the model: the arm's joints are its first seven, each on the previous one's body.
    pub fn new(model: &KitchenModel) -> Self {
        let welded = Welded::new(&model.bodies, |i| model.joints.iter().any(|j| j.body == i as i64));
        let first = model.joints[0].body as usize;
        let base_body = model.bodies[first].parent as usize;
        debug_assert_eq!(welded.group[base_body], STATIC, "the arm's base is static");
        let base = welded.offset[base_body];
        let links = std::array::from_fn(|k| {
            let j = &model.joints[k];
            let b = &model.bodies[j.body as usize];
            Link { in_parent: pose(b.pos, b.quat), anchor: vec3(j.pos), axis: vec3(j.axis).normalize() }
        });
        let ranges = std::array::from_fn(|k| model.joints[k].range);
        let last = model.joints[ARM - 1].body;
        let site = model.site("end_effector").filter(|s| s.body == last).expect("the end effector sits on the last arm link");
        // The reset pose, each joint kept a tenth of its range off its limits (joint 2 starts on one).
        let rest = std::array::from_fn(|k| {
            let [lo, hi] = ranges[k];
            model.init_qpos[k].clamp(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
        });
        // Each link's share of the weight: every body whose nearest arm link up the tree is it (the
        // hand welded to the last, and the fingers at their reference opening).
        let mut masses = [(0.0, Vector::ZERO); ARM];
        for (i, b) in model.bodies.iter().enumerate().filter(|(_, b)| b.mass > 0.0) {
            let (mut at, mut frame) = (i, Pose::IDENTITY);
            let link = loop {
                if let Some(k) = (0..ARM).find(|&k| model.joints[k].body as usize == at) {
                    break Some(k);
                }
                let body = &model.bodies[at];
                frame = pose(body.pos, body.quat) * frame;
                match usize::try_from(body.parent) {
                    Ok(p) => at = p,
                    Err(_) => break None,
                }
            };
            if let Some(k) = link {
                let (m, c) = masses[k];
                let total = m + b.mass;
                masses[k] = (total, (c * m + frame * vec3(b.ipos) * b.mass) / total);
            }
        }
        let end_effector = Pose::from_parts(vec3(site.pos), quat(site.quat));
        let kp = std::array::from_fn(|k| model.actuators.iter().find(|a| a.joint == k).map_or(f64::INFINITY, |a| a.kp));
        ArmKinematics { base, links, ranges, rest, end_effector, masses, gravity: vec3(model.gravity), kp }
    }

    /// The generalised force gravity puts on each hinge at `q` (N·m): what a servo holding `q`
    /// has to cancel.
    pub fn gravity_torques(&self, q: &[f64; ARM]) -> [f64; ARM] {
        let links = self.link_poses(q);
        let weights: [(f64, Vector); ARM] = std::array::from_fn(|k| (self.masses[k].0, links[k] * self.masses[k].1));
        std::array::from_fn(|k| {
            let axis = links[k].rotation * self.links[k].axis;
            let anchor = links[k] * self.links[k].anchor;
            weights[k..].iter().map(|&(m, c)| axis.dot((c - anchor).cross(self.gravity * m))).sum()
        })
    }

    /// How far gravity deflects each hinge from its servo's target when the arm rests at `q` (rad):
    /// the target that holds `q` is `q` minus this.
    pub fn servo_sag(&self, q: &[f64; ARM]) -> [f64; ARM] {
        let torques = self.gravity_torques(q);
        std::array::from_fn(|k| torques[k] / self.kp[k])
    }

    /// Each link's world pose at joint angles `q`.
    pub fn link_poses(&self, q: &[f64; ARM]) -> [Pose; ARM] {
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

    /// The joints' limits.
    pub fn ranges(&self) -> &[[f64; 2]; ARM] {
        &self.ranges
    }

    /// The reset posture the solver is pulled toward.
    pub fn rest(&self) -> &[f64; ARM] {
        &self.rest
    }

    /// A configuration with the end-effector site at `position` with `rotation`, from `restarts`
    /// starts (the reset posture, then deterministic spreads over the limits): of those within 2 mm
    /// and 0.02 rad, the one nearest the reset posture with every joint a quarter radian off its
    /// limits (4 per rad of margin up to that against 1 per rad away); otherwise the closest. What plans
    /// a start where IK from the current pose stalls on a limit.
    pub fn plan(&self, position: Vector, rotation: Rotation, restarts: usize) -> IkResult {
        let mut best: Option<(f64, IkResult)> = None;
        for k in 0..restarts.max(1) {
            let start: [f64; ARM] = if k == 0 {
                self.rest
            } else {
                // A low-discrepancy spread over each joint's range (golden-ratio steps).
                std::array::from_fn(|i| {
                    let u = ((k * (i + 3)) as f64 * 0.618_033_988_75).fract();
                    self.ranges[i][0] + u * (self.ranges[i][1] - self.ranges[i][0])
                })
            };
            let r = self.solve(&start, position, Some(rotation), 1.0, 0.0, 1e-6, 300);
            let reached = r.position_error < 2e-3 && r.rotation_error < 0.02;
            let margin = (0..ARM).map(|i| (r.q[i] - self.ranges[i][0]).min(self.ranges[i][1] - r.q[i])).fold(f64::INFINITY, f64::min);
            let away = (0..ARM).map(|i| (r.q[i] - self.rest[i]).powi(2)).sum::<f64>().sqrt();
            // Near the reset posture, but a quarter radian off every limit where that is possible.
            let score = if reached { 10.0 + 4.0 * margin.min(0.25) - away } else { -(r.position_error + 0.1 * r.rotation_error) };
            if best.as_ref().is_none_or(|(s, _)| score > *s) {
                best = Some((score, r));
            }
        }
        best.expect("at least one start").1
    }

    /// The end-effector site's world pose at `q`.
    pub fn end_effector(&self, q: &[f64; ARM]) -> Pose {
        self.link_poses(q)[ARM - 1] * self.end_effector
    }

    /// Damped least squares from `q0` toward the site at `position` (and, when given, `rotation`,
    /// weighted `rotation_weight` m per rad), each step clamped to the joint limits; with a positive
    /// `posture` (m-equivalent per rad) also pulled toward the reset posture while far from the
    /// target — what keeps a sequence of short reaches off the limits; stops within `tolerance` m (and
    /// rad) or after `max_iters`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &self,
        q0: &[f64; ARM],
        position: Vector,
        rotation: Option<Rotation>,
        rotation_weight: f64,
        posture: f64,
        tolerance: f64,
        max_iters: usize,
    ) -> IkResult {
        let mut q = *q0;
        let damping2 = 1e-4;
        for it in 0..=max_iters {
            let links = self.link_poses(&q);
            let ee = links[ARM - 1] * self.end_effector;
            let dp = position - ee.translation;
            let dr = rotation.map_or(Vector::ZERO, |r| (r * ee.rotation.inverse()).to_scaled_axis());
            let (pe, re) = (dp.length(), if rotation.is_some() { dr.length() } else { 0.0 });
            if (pe < tolerance && re < tolerance) || it == max_iters {
                return IkResult { q, position_error: pe, rotation_error: re, iterations: it };
            }
            // Jacobian rows: 3 of position, 3 of orientation (scaled), one column per hinge.
            let mut jac = [[0.0f64; ARM]; 6];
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
            let mut a = [[0.0f64; ARM]; ARM];
            let mut rhs = [0.0f64; ARM];
            for k in 0..ARM {
                for c in 0..ARM {
                    a[k][c] = (0..6).map(|r| jac[r][k] * jac[r][c]).sum::<f64>() + if k == c { damping2 + mu2 } else { 0.0 };
                }
                rhs[k] = (0..6).map(|r| jac[r][k] * err[r]).sum::<f64>() + mu2 * (self.rest[k] - q[k]);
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
