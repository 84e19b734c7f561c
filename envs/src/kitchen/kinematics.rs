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
    /// The end-effector site in the last link's frame.
    end_effector: Pose,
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
        ArmKinematics { base, links, ranges, end_effector: Pose::from_parts(vec3(site.pos), quat(site.quat)) }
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

    /// The end-effector site's world pose at `q`.
    pub fn end_effector(&self, q: &[f64; ARM]) -> Pose {
        self.link_poses(q)[ARM - 1] * self.end_effector
    }

    /// Damped least squares from `q0` toward the site at `position` (and, when given, `rotation`,
    /// weighted `rotation_weight` m per rad), each step clamped to the joint limits; stops within
    /// `tolerance` m (and rad) or after `max_iters`.
    pub fn solve(
        &self,
        q0: &[f64; ARM],
        position: Vector,
        rotation: Option<Rotation>,
        rotation_weight: f64,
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
            // Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e.
            let mut a = [[0.0f64; 6]; 6];
            for (r, row) in a.iter_mut().enumerate() {
                for (c, cell) in row.iter_mut().enumerate() {
                    *cell = (0..ARM).map(|k| jac[r][k] * jac[c][k]).sum::<f64>() + if r == c { damping2 } else { 0.0 };
                }
            }
            let y = solve6(a, err);
            for (k, qk) in q.iter_mut().enumerate() {
                let step: f64 = (0..6).map(|r| jac[r][k] * y[r]).sum();
                *qk = (*qk + step.clamp(-0.2, 0.2)).clamp(self.ranges[k][0], self.ranges[k][1]);
            }
        }
        unreachable!("the loop returns at max_iters")
    }
}

/// `x` with `a · x = b` by Gaussian elimination with partial pivoting (`a` is symmetric positive definite here).
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> [f64; 6] {
    for col in 0..6 {
        let pivot = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        let (prow, pb) = (a[col], b[col]);
        for row in col + 1..6 {
            let f = a[row][col] / prow[col];
            for (cell, p) in a[row].iter_mut().zip(&prow).skip(col) {
                *cell -= f * p;
            }
            b[row] -= f * pb;
        }
    }
    let mut x = [0.0; 6];
    for row in (0..6).rev() {
        x[row] = (b[row] - (row + 1..6).map(|c| a[row][c] * x[c]).sum::<f64>()) / a[row][row];
    }
    x
}
