//! The kitchen's collidable geoms as rapier colliders: MuJoCo's primitives and convex hulls on their bodies, its contype/conaffinity rule, the floor as a half-space.

use std::collections::BTreeMap;

use rapier3d_f64::prelude::*;

use super::model::{KitchenModel, ModelGeom};
use crate::mujoco_bodies::{STATIC, Welded, half_space, pose, vec3};

/// MuJoCo's `contype`/`conaffinity` rule (a pair collides where either's type meets the other's
/// affinity) is rapier's `Or` test of memberships against filters.
fn collision_groups(g: &ModelGeom) -> InteractionGroups {
    InteractionGroups::new(Group::from_bits_truncate(g.contype), Group::from_bits_truncate(g.conaffinity), InteractionTestMode::Or)
}

/// A geom's collider in its body's frame, or `None` for a plane (the floor is built apart).
fn collider(model: &KitchenModel, g: &ModelGeom, at: Pose) -> Option<ColliderBuilder> {
    let s = g.size;
    let shape = match g.kind.as_str() {
        "sphere" => ColliderBuilder::ball(s[0]),
        "capsule" => ColliderBuilder::capsule_z(s[1], s[0]),
        // Cylinders along the local z, as MuJoCo's (rapier's along y).
        "cylinder" => ColliderBuilder::cylinder(s[1], s[0]).rotation(Vector::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0)),
        "box" => ColliderBuilder::cuboid(s[0], s[1], s[2]),
        "ellipsoid" => ColliderBuilder::ball(s[0].max(s[1]).max(s[2])),
        "mesh" => {
            let hull = g.mesh.as_ref().and_then(|m| model.meshes.get(m))?;
            let points: Vec<Vector> = hull.iter().map(|p| vec3(*p)).collect();
            ColliderBuilder::convex_hull(&points)?
        }
        _ => return None,
    };
    // A shape's own rotation (the cylinder's) comes after the geom's frame.
    let own = shape.position;
    Some(
        shape
            .position(at * own)
            .density(0.0)
            .friction(g.friction[0])
            .friction_combine_rule(CoefficientCombineRule::Max)
            .collision_groups(collision_groups(g)),
    )
}

/// Every collidable geom (its index in the model as the collider's user data) on its group's body (`heads`) in the group head's frame, the static ones and
/// the floor on `scene` in the world's.
pub fn insert_colliders(
    world: &mut PhysicsWorld,
    model: &KitchenModel,
    welded: &Welded,
    heads: &BTreeMap<usize, RigidBodyHandle>,
    scene: RigidBodyHandle,
) {
    for (k, g) in model.geoms.iter().enumerate() {
        if g.kind == "plane" {
            let slab = half_space(g.pos, g.quat, 100.0).friction(g.friction[0]).collision_groups(collision_groups(g));
            world.insert_collider(slab, Some(scene));
            continue;
        }
        let (parent, frame) = match usize::try_from(g.body).ok().map(|b| (b, welded.group[b])) {
            Some((b, STATIC)) => (scene, welded.offset[b]),
            Some((b, grp)) => (heads[&grp], welded.offset[b]),
            None => (scene, Pose::IDENTITY),
        };
        if let Some(c) = collider(model, g, frame * pose(g.pos, g.quat)) {
            world.insert_collider(c.user_data(k as u128), Some(parent));
        }
    }
}
