//! Driving one multibody DoF from outside, as MuJoCo's actuators, springs and limits do: a generalised force as a pair of body forces, and the implicit spring and damper of the step.

use rapier3d_f64::prelude::*;

use crate::soft_limit::LimitResponse;

/// Applies the generalised force `f` to the DoF joining `link` to `parent` along the world-frame
/// `axis`: a torque pair about a hinge, or a force pair along a slide at the link's centre of mass
/// (the reaction at the same point, so that nothing leaks into the DoFs above).
pub fn apply_generalised_force(
    bodies: &mut RigidBodySet,
    link: RigidBodyHandle,
    parent: RigidBodyHandle,
    axis: Vector,
    slide: bool,
    f: f64,
) {
    if slide {
        let at = bodies[link].center_of_mass();
        bodies[link].add_force(axis * f, false);
        bodies[parent].add_force_at_point(-axis * f, at, false);
    } else {
        bodies[link].add_torque(axis * f, false);
        bodies[parent].add_torque(-axis * f, false);
    }
}

/// Sets joint coordinate `axis_index` of link `link_id` to this step's implicit spring — a passive
/// spring (`stiffness`, reference) and a violated limit's as one, `Σ k_i (q − r_i)` — and its DoF's
/// damping to `damping` plus the limit's.
pub fn set_implicit(
    mb: &mut Multibody,
    link_id: usize,
    axis_index: usize,
    damping: f64,
    passive: (f64, f64),
    limit: Option<LimitResponse>,
) {
    let (kl, rl, c) = limit.map_or((0.0, 0.0, 0.0), |r| (r.stiffness, r.rest, r.damping));
    let (k, rest) = match passive {
        (0.0, _) => (kl, rl),
        (ks, rs) => (ks + kl, (ks * rs + kl * rl) / (ks + kl)),
    };
    let Some(l) = mb.link_mut(link_id) else { return };
    let id = l.assembly_id();
    l.joint.set_spring(axis_index, k, rest);
    mb.damping_mut()[id] = damping + c;
}
