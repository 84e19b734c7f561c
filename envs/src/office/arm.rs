//! The WidowX-250s arm of roboverse's office (`wx250s.urdf`, base at (0.6, 0, −0.4) turned 180°): its six hinges, the end effector PyBullet reports (the gripper bar's centre of mass), the fingers' frame, Euler angles as PyBullet's, and the IK the env moves it by.

use rapier3d_f64::glamx::EulerRot;
use rapier3d_f64::prelude::*;

use crate::hinge_chain::{HingeChain, Link};

/// Arm hinges: waist, shoulder, elbow, forearm roll, wrist angle, wrist rotate.
pub const JOINTS: usize = 6;

/// roboverse's `RESET_JOINT_VALUES` of the six hinges.
pub const RESET_Q: [f64; JOINTS] = [1.57, -0.6, -0.6, 0.0, -1.57, 0.0];

/// roboverse's `JOINT_LIMIT_LOWER` / `JOINT_LIMIT_UPPER` of the six hinges (tighter than the URDF's at
/// the shoulder; its 3.14 is the literal value, not π).
#[allow(clippy::approx_constant)]
pub const LIMITS: [[f64; 2]; JOINTS] = [[-3.14, 3.14], [-1.6, 1.6], [-1.6, 2.14], [-3.14, 3.14], [-2.14, 1.74], [-3.14, 3.14]];

/// Each finger's slide when the gripper is open and closed (the left finger; the right mirrors it).
pub const FINGER_OPEN: f64 = 0.036;
pub const FINGER_CLOSED: f64 = 0.015;

/// The URDF's joints (origin xyz, rpy, axis) from `base_link` to `gripper_link`.
const URDF: [([f64; 3], [f64; 3], [f64; 3]); JOINTS] = [
    ([0.0, 0.0, 0.0716], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ([0.0, 0.0, 0.03865], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([0.04975, 0.0, 0.25], [std::f64::consts::PI, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([0.175, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ([0.075, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ([0.065, 0.0, 0.0], [-std::f64::consts::PI, 0.0, 0.0], [1.0, 0.0, 0.0]),
];

/// `gripper_bar_link`'s centre of mass and inertial frame in `gripper_link`'s (`ee_arm` 0.043 along x,
/// then the inertial origin (0.009687, 0, 0.004962) turned π/2 about z): roboverse's end effector.
const END_EFFECTOR_XYZ: [f64; 3] = [0.043 + 0.009687, 8.177e-7, 0.004962];
/// `fingers_link` in `gripper_link`'s frame (`ee_arm` 0.043 + `ee_bar` 0.023 along x).
const FINGERS_X: f64 = 0.066;

/// A URDF origin as a pose (rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll)).
pub fn urdf_pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(Vector::new(xyz[0], xyz[1], xyz[2]), Rotation::from_euler(EulerRot::ZYX, rpy[2], rpy[1], rpy[0]))
}

/// PyBullet's Euler angles of a rotation (roll, pitch, yaw), degrees.
pub fn euler_deg(r: Rotation) -> [f64; 3] {
    let (yaw, pitch, roll) = r.to_euler(EulerRot::ZYX);
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}

/// The rotation of PyBullet's Euler angles (roll, pitch, yaw), degrees.
pub fn from_euler_deg(e: [f64; 3]) -> Rotation {
    Rotation::from_euler(EulerRot::ZYX, e[2].to_radians(), e[1].to_radians(), e[0].to_radians())
}

/// The arm's kinematics.
#[derive(Debug, Clone)]
pub struct WidowX {
    chain: HingeChain<JOINTS>,
    fingers: Pose,
}

impl Default for WidowX {
    fn default() -> Self {
        Self::new()
    }
}

impl WidowX {
    pub fn new() -> Self {
        let base = urdf_pose([0.6, 0.0, -0.4], [0.0, 0.0, std::f64::consts::PI]);
        let links = URDF.map(|(xyz, rpy, axis)| Link {
            in_parent: urdf_pose(xyz, rpy),
            anchor: Vector::ZERO,
            axis: Vector::new(axis[0], axis[1], axis[2]),
        });
        let end_effector = urdf_pose(END_EFFECTOR_XYZ, [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let chain = HingeChain { base, links, ranges: LIMITS, end_effector };
        WidowX { chain, fingers: Pose::from_translation(Vector::new(FINGERS_X, 0.0, 0.0)) }
    }

    /// The end effector's world pose at `q` (what the observation reports).
    pub fn end_effector(&self, q: &[f64; JOINTS]) -> Pose {
        self.chain.end_effector(q)
    }

    /// `fingers_link`'s world pose at `q`: the fingers slide along its y, its x points out of the gripper.
    pub fn fingers(&self, q: &[f64; JOINTS]) -> Pose {
        self.chain.link_poses(q)[JOINTS - 1] * self.fingers
    }

    /// The joint angles that put the end effector at `position` with `rotation`, by damped least squares
    /// from `q0` inside the limits (PyBullet's `calculateInverseKinematics` with 100 iterations stands
    /// behind the original).
    pub fn solve(&self, q0: &[f64; JOINTS], position: Vector, rotation: Rotation) -> [f64; JOINTS] {
        self.chain.solve(q0, position, Some(rotation), 1.0, (0.0, &RESET_Q), 1e-6, 1e-4, 100).q
    }
}
