//! The kitchen's state in MuJoCo's terms: setting and reading `qpos` and `qvel` (the DoFs, the kettle's free joint), the whole kitchen's or the robot's alone.

use rapier3d_f64::prelude::*;

use super::{DOFS, KitchenSim, NQ, NV};
use crate::kitchen::model::ROBOT_DOFS;
use crate::mujoco_bodies::quat;

impl KitchenSim {
    /// Places the kitchen at MuJoCo's state (`qpos`, `qvel`): the DoFs, and the kettle's position,
    /// quaternion (normalised), world linear velocity of its frame and body-frame angular velocity.
    pub fn set_state(&mut self, qpos: &[f64; NQ], qvel: &[f64; NV]) {
        let mut roots: Vec<MultibodyIndex> = vec![];
        for k in 0..DOFS {
            let Some(link) = self.world.multibody_joints.rigid_body_link(self.dofs[k].link).copied() else { continue };
            if !roots.contains(&link.multibody) {
                roots.push(link.multibody);
            }
        }
        let w = &mut self.world;
        for &r in &roots {
            if let Some(mb) = w.multibody_joints.get_multibody_mut(r) {
                mb.forward_kinematics(&w.bodies, true);
            }
        }
        for (k, d) in self.dofs.iter().enumerate() {
            let Some(link) = w.multibody_joints.rigid_body_link(d.link).copied() else { continue };
            let Some(mb) = w.multibody_joints.get_multibody_mut(link.multibody) else { continue };
            let Some((id, now)) = mb.link(link.id).map(|l| (l.assembly_id(), l.joint().coords()[d.axis_index()])) else { continue };
            let mut disp = vec![0.0; mb.ndofs()];
            disp[id] = qpos[k] - now;
            mb.apply_displacements(&disp);
            mb.generalized_velocity_mut()[id] = qvel[k];
        }
        for &r in &roots {
            if let Some(mb) = w.multibody_joints.get_multibody_mut(r) {
                mb.forward_kinematics(&w.bodies, false);
                mb.update_rigid_bodies(&mut w.bodies, true);
            }
        }
        // A state set from outside moves bodies that may be asleep: wake them all.
        for d in &self.dofs {
            self.world.bodies[d.link].wake_up(true);
        }
        // Each DoF's effective inertia, one mass-matrix assembly per multibody.
        for &r in &roots {
            let w = &mut self.world;
            let Some(mb) = w.multibody_joints.get_multibody_mut(r) else { continue };
            let inv = mb.dof_inverse_inertia(&w.bodies);
            for (k, d) in self.dofs.iter().enumerate() {
                if let Some(link) = w.multibody_joints.rigid_body_link(d.link).filter(|l| l.multibody == r)
                    && let Some(l) = w.multibody_joints.get_multibody(r).and_then(|mb| mb.link(link.id))
                {
                    self.inertia[k] = 1.0 / inv[l.assembly_id()];
                }
            }
        }
        let rot = quat([qpos[DOFS + 3], qpos[DOFS + 4], qpos[DOFS + 5], qpos[DOFS + 6]]);
        let origin = Vector::new(qpos[DOFS], qpos[DOFS + 1], qpos[DOFS + 2]);
        let kettle = &mut self.world.bodies[self.kettle];
        kettle.set_position(Pose::from_parts(origin, rot), true);
        let omega = rot * Vector::new(qvel[DOFS + 3], qvel[DOFS + 4], qvel[DOFS + 5]);
        // rapier's linear velocity is the centre of mass's.
        let v_com = Vector::new(qvel[DOFS], qvel[DOFS + 1], qvel[DOFS + 2]) + omega.cross(kettle.center_of_mass() - origin);
        kettle.set_linvel(v_com, true);
        kettle.set_angvel(omega, true);
    }

    /// MuJoCo's `qpos`: the 23 DoFs, then the kettle's position and quaternion (w, x, y, z).
    pub fn qpos(&self) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        for (k, x) in q.iter_mut().take(DOFS).enumerate() {
            *x = self.dof_state(k).0;
        }
        let kettle = &self.world.bodies[self.kettle];
        let (t, r) = (kettle.translation(), *kettle.rotation());
        q[DOFS..].copy_from_slice(&[t.x, t.y, t.z, r.w, r.x, r.y, r.z]);
        q
    }

    /// MuJoCo's `qvel`: the DoFs' rates, then the kettle's frame velocity (world) and angular velocity (body frame).
    pub fn qvel(&self) -> [f64; NV] {
        let mut v = [0.0; NV];
        for (k, x) in v.iter_mut().take(DOFS).enumerate() {
            *x = self.dof_state(k).1;
        }
        let kettle = &self.world.bodies[self.kettle];
        let omega = kettle.angvel();
        let lin = kettle.linvel() + omega.cross(kettle.translation() - kettle.center_of_mass());
        let ang = kettle.rotation().inverse() * omega;
        v[DOFS..].copy_from_slice(&[lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]);
        v
    }

    /// Joint positions `qpos[..9]` of the robot.
    pub fn robot_qpos(&self) -> [f64; ROBOT_DOFS] {
        std::array::from_fn(|k| self.dof_state(k).0)
    }

    /// Joint velocities `qvel[..9]` of the robot.
    pub fn robot_qvel(&self) -> [f64; ROBOT_DOFS] {
        std::array::from_fn(|k| self.dof_state(k).1)
    }

    /// Places the robot at `q`, `v` (the objects and the kettle where they are).
    pub fn set_robot_state(&mut self, q: &[f64; ROBOT_DOFS], v: &[f64; ROBOT_DOFS]) {
        let (mut qpos, mut qvel) = (self.qpos(), self.qvel());
        qpos[..ROBOT_DOFS].copy_from_slice(q);
        qvel[..ROBOT_DOFS].copy_from_slice(v);
        self.set_state(&qpos, &qvel);
    }
}
