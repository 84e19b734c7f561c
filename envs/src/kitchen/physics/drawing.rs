//! The kitchen as simple shapes for pictures: the arm as a chain of thick segments through its joints to the end effector, the handles as dots, the kettle as a ball.

use super::KitchenSim;

/// A segment (a, b) in world coordinates and its radius; a dot has a = b.
pub type Shape = ([f64; 3], [f64; 3], f64);

/// The handles drawn, one per subtask's object.
const HANDLES: [&str; 7] = ["knob2_site", "knob4_site", "light_site", "slide_site", "hinge_site2", "microhandle_site", "kettle_site"];

impl KitchenSim {
    /// The arm (its base, each of its seven links' joints, the end effector), the seven handles and
    /// the kettle, at the current state.
    pub fn skeleton(&self) -> Vec<Shape> {
        let p = |v: rapier3d_f64::prelude::Vector| [v.x, v.y, v.z];
        let base = p(self.world.bodies[self.dofs[0].parent].translation());
        let joints: Vec<[f64; 3]> =
            std::iter::once(base).chain(self.dofs[..7].iter().map(|d| p(self.world.bodies[d.link].position() * d.anchor))).collect();
        let mut out: Vec<Shape> = joints.windows(2).map(|w| (w[0], w[1], 0.05)).collect();
        if let (Some(&wrist), Some(ee)) = (joints.last(), self.site_position("end_effector")) {
            out.push((wrist, ee, 0.025));
        }
        out.extend(HANDLES.iter().filter_map(|h| self.site_position(h)).map(|at| (at, at, 0.02)));
        let kettle = p(self.world.bodies[self.kettle].translation());
        out.push(([kettle[0], kettle[1], kettle[2] + 0.07], [kettle[0], kettle[1], kettle[2] + 0.07], 0.1));
        out
    }
}
