//! MuJoCo's body tree as rapier bodies: MuJoCo's frames as rapier poses, and the bodies without a joint welded into their parent (or, at the top, into the static world), each group with its merged mass.

use rapier3d_f64::prelude::*;

use crate::mujoco_model::ModelBody;

/// MuJoCo (w, x, y, z) to a rotation.
pub fn quat(q: [f64; 4]) -> Rotation {
    Rotation::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

pub fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

/// A MuJoCo frame (position, quaternion) as a pose.
pub fn pose(pos: [f64; 3], q: [f64; 4]) -> Pose {
    Pose::from_parts(vec3(pos), quat(q))
}

/// A MuJoCo plane geom (at `pos`, `quat`) as rapier meets it: MuJoCo's planes collide as half-spaces,
/// so a slab `half_extent` wide and 2 m thick whose top face is the plane.
pub fn half_space(pos: [f64; 3], q: [f64; 4], half_extent: f64) -> ColliderBuilder {
    ColliderBuilder::cuboid(half_extent, half_extent, 1.0).position(pose(pos, q) * Pose::from_translation(Vector::new(0.0, 0.0, -1.0)))
}

/// The group of a static body: welded into the world.
pub const STATIC: usize = usize::MAX;

/// How MuJoCo's bodies become rapier bodies: one per body that carries a joint (the group's head),
/// the joint-less bodies welded into their parent's group, or into [`STATIC`] at the top of the tree.
#[derive(Debug, Clone)]
pub struct Welded {
    /// For each body: the head of its group, or [`STATIC`].
    pub group: Vec<usize>,
    /// Each body's frame in its group head's frame (in the world frame for a static body).
    pub offset: Vec<Pose>,
    /// Each group head's world pose with every joint at its reference (MuJoCo's `qpos0` frames).
    pub head_pose: Vec<Pose>,
}

impl Welded {
    /// Groups `bodies` (parents before children, `parent` −1 the world); `has_joint(i)` says whether
    /// body i carries a joint.
    pub fn new(bodies: &[ModelBody], has_joint: impl Fn(usize) -> bool) -> Self {
        let nb = bodies.len();
        let (mut group, mut offset, mut head_pose) = (vec![STATIC; nb], vec![Pose::IDENTITY; nb], vec![Pose::IDENTITY; nb]);
        for (i, b) in bodies.iter().enumerate() {
            let local = pose(b.pos, b.quat);
            let parent = usize::try_from(b.parent).ok();
            // The parent's frame in the world at the reference configuration.
            let parent_world = parent.map_or(Pose::IDENTITY, |p| match group[p] {
                STATIC => offset[p],
                g => head_pose[g] * offset[p],
            });
            if has_joint(i) {
                group[i] = i;
                head_pose[i] = parent_world * local;
            } else if let Some(p) = parent.filter(|&p| group[p] != STATIC) {
                group[i] = group[p];
                offset[i] = offset[p] * local;
            } else {
                offset[i] = parent_world * local;
            }
        }
        Welded { group, offset, head_pose }
    }

    /// The bodies that head a group, in body order.
    pub fn heads(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.group.len()).filter(|&i| self.group[i] == i)
    }

    /// The merged mass properties of the group `g` (a head, or [`STATIC`]) in its head's frame.
    pub fn mass(&self, bodies: &[ModelBody], g: usize) -> MassProperties {
        let mut mprops = MassProperties::default();
        for (i, b) in bodies.iter().enumerate().filter(|(i, b)| self.group[*i] == g && b.mass > 0.0) {
            let own = MassProperties::with_principal_inertia_frame(vec3(b.ipos), b.mass, vec3(b.inertia), quat(b.iquat));
            mprops += own.transform_by(&self.offset[i]);
        }
        mprops
    }
}
