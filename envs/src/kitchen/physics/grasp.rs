//! The grasp assist: while the gripper is commanded closed with the fingertips at a graspable handle, a joint holds the handle's body to the hand (a ball joint for a hinged door, a fixed one for the free kettle); opening the gripper lets go.

use rapier3d_f64::prelude::*;

use super::KitchenSim;

/// A handle the assist may hold: its site and how the body is held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Graspable {
    pub site: &'static str,
    /// A fixed joint (the kettle, carried upright) rather than a ball joint (a door turning on its hinge).
    pub fixed: bool,
}

/// The handles of the microwave, the two hinge doors and the kettle. The knobs, the light switch and the
/// slide door are pushed: the assist never holds them.
pub const GRASPABLE: [Graspable; 4] = [
    Graspable { site: "microhandle_site", fixed: false },
    Graspable { site: "hinge_site1", fixed: false },
    Graspable { site: "hinge_site2", fixed: false },
    Graspable { site: "kettle_site", fixed: true },
];

/// How far beyond the end-effector site the fingertips reach along the hand's approach (the last
/// link's z): the fingers' capsules span −1 to +5 cm of it. Their pads open to 2.8 cm at most, less
/// than the handles' bars (4–6.4 cm): a hand holds a bar by pressing its closed fingertips on it.
pub const GRIP_DEPTH: f64 = 0.05;

/// The assist's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspRule {
    /// Attach when both finger targets are below this (m) …
    pub close_below: f64,
    /// … and release when both are above this (m).
    pub open_above: f64,
    /// The farthest the fingertips may be from a handle's site (its bar's axis) to hold it (m).
    pub radius: f64,
}

/// The joint holding a handle, and which handle.
#[derive(Debug, Clone, Copy)]
pub(super) struct Held {
    pub joint: ImpulseJointHandle,
    pub site: &'static str,
}

impl KitchenSim {
    /// Applies the assist's rule to the servo targets just set: attaches to the nearest graspable
    /// handle within reach when the gripper closes, releases when it opens.
    pub fn update_grasp(&mut self, rule: &GraspRule) {
        let [f1, f2] = [self.ctrl[7], self.ctrl[8]];
        if let Some(held) = self.held {
            if f1 > rule.open_above && f2 > rule.open_above {
                self.world.remove_impulse_joint(held.joint);
                self.held = None;
            }
            return;
        }
        if f1 >= rule.close_below || f2 >= rule.close_below {
            return;
        }
        let Some(ee) = self.grip_point() else { return };
        let nearest = GRASPABLE
            .iter()
            .filter_map(|g| self.site_point(g.site).map(|p| (g, (p - ee).length())))
            .filter(|(_, d)| *d <= rule.radius)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((g, _)) = nearest else { return };
        let (Some(body), Some(hand)) = (self.site_body(g.site), self.site_body("end_effector")) else { return };
        // Held where they are now: both frames at the end effector, in world axes.
        let at = Pose::from_translation(ee);
        let (frame1, frame2) = (self.world.bodies[hand].position().inverse() * at, self.world.bodies[body].position().inverse() * at);
        let joint: GenericJoint = if g.fixed {
            FixedJointBuilder::new().local_frame1(frame1).local_frame2(frame2).build().into()
        } else {
            SphericalJointBuilder::new().local_anchor1(frame1.translation).local_anchor2(frame2.translation).build().into()
        };
        self.world.bodies[body].wake_up(true);
        let handle = self.world.insert_impulse_joint(hand, body, joint);
        self.held = Some(Held { joint: handle, site: g.site });
    }

    /// The handle the assist holds, if any.
    pub fn held(&self) -> Option<&'static str> {
        self.held.map(|h| h.site)
    }

    /// The rapier body a site moves with (None for a site on a static body).
    fn site_body(&self, name: &str) -> Option<RigidBodyHandle> {
        let (body, _) = self.sites.get(name)?;
        self.frames[*body].0
    }

    /// At the fingertips: `GRIP_DEPTH` beyond the end-effector site along the hand's approach.
    pub fn grip_point(&self) -> Option<Vector> {
        let (body, _) = self.sites.get("end_effector")?;
        let (hand, frame) = self.frames[*body];
        let approach = *self.world.bodies[hand?].rotation() * frame.rotation * Vector::Z;
        Some(self.site_point("end_effector")? + approach * GRIP_DEPTH)
    }

    fn site_point(&self, name: &str) -> Option<Vector> {
        self.site_position(name).map(|p| Vector::new(p[0], p[1], p[2]))
    }
}
