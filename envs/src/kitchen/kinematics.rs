//! The arm's kinematics from the exported model alone (no physics): each link's world pose for given joint angles, the end-effector site's pose, and damped least-squares IK inside the joint limits — what a scripted controller plans with.

use rapier3d_f64::prelude::*;

use super::model::KitchenModel;
use crate::hinge_chain::{HingeChain, Link};
use crate::mujoco_bodies::{STATIC, Welded, pose, quat, vec3};

/// Arm hinges.
pub const ARM: usize = 7;

/// How close [`ArmKinematics::solve`] got and in how many iterations.
pub type IkResult = crate::hinge_chain::IkResult<ARM>;

/// The Franka's seven hinges from its fixed base to the end-effector site.
#[derive(Debug, Clone)]
pub struct ArmKinematics {
    chain: HingeChain<ARM>,
    /// The posture the solver is pulled toward (the reset pose, off the limits), keeping it off them.
    rest: [f64; ARM],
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
        let chain = HingeChain { base, links, ranges, end_effector };
        ArmKinematics { chain, rest, masses, gravity: vec3(model.gravity), kp }
    }

    /// The generalised force gravity puts on each hinge at `q` (N·m): what a servo holding `q`
    /// has to cancel.
    pub fn gravity_torques(&self, q: &[f64; ARM]) -> [f64; ARM] {
        let links = self.link_poses(q);
        let weights: [(f64, Vector); ARM] = std::array::from_fn(|k| (self.masses[k].0, links[k] * self.masses[k].1));
        std::array::from_fn(|k| {
            let axis = links[k].rotation * self.chain.links[k].axis;
            let anchor = links[k] * self.chain.links[k].anchor;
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
        self.chain.link_poses(q)
    }

    /// The joints' limits.
    pub fn ranges(&self) -> &[[f64; 2]; ARM] {
        &self.chain.ranges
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
                    self.chain.ranges[i][0] + u * (self.chain.ranges[i][1] - self.chain.ranges[i][0])
                })
            };
            let r = self.solve(&start, position, Some(rotation), 1.0, 0.0, 1e-6, 300);
            let reached = r.position_error < 2e-3 && r.rotation_error < 0.02;
            let margin =
                (0..ARM).map(|i| (r.q[i] - self.chain.ranges[i][0]).min(self.chain.ranges[i][1] - r.q[i])).fold(f64::INFINITY, f64::min);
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
        self.chain.end_effector(q)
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
        self.chain.solve(q0, position, rotation, rotation_weight, (posture, &self.rest), 1e-4, tolerance, max_iters)
    }
}
