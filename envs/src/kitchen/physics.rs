//! The Franka arm on rapier3d: one multibody on its fixed base in MuJoCo's joint coordinates (7 hinges, 2 finger slides, limits, damping, armature), MuJoCo's position servos as explicit forces each substep.

use rapier3d_f64::prelude::*;

use super::model::{KitchenModel, ROBOT_DOFS};
use crate::mujoco_bodies::{STATIC, Welded, pose, vec3};
use crate::soft_limit::{LimitResponse, SoftLimit};

/// One robot DoF: its link and parent bodies, its axis in the link frame, and its servo.
#[derive(Debug, Clone, Copy)]
struct RobotDof {
    link: RigidBodyHandle,
    parent: RigidBodyHandle,
    axis: Vector,
    /// The joint's anchor in the link frame.
    anchor: Vector,
    slide: bool,
    link_id: usize,
    limit: SoftLimit,
    damping: f64,
    kp: f64,
    force_range: [f64; 2],
    ctrl_range: [f64; 2],
}

/// The arm in one rapier world (the scene and the objects join it as the world is built).
pub struct KitchenSim {
    world: PhysicsWorld,
    dofs: Vec<RobotDof>,
    /// For each DoF, the bodies it carries (its link and every link below it).
    carried: Vec<Vec<RigidBodyHandle>>,
    /// Servo targets of the current step, clipped to each servo's control range.
    ctrl: [f64; ROBOT_DOFS],
    /// Effective inertia of each DoF (armature included) at the state last set.
    inertia: [f64; ROBOT_DOFS],
    substeps: usize,
}

impl KitchenSim {
    /// The arm at the model's reset pose (`init_qpos`, at rest), stepped `substeps` times per env step
    /// over the model's `frame_skip · timestep` (40 × 2 ms is MuJoCo's own).
    pub fn new(model: &KitchenModel, substeps: usize) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = vec3(model.gravity);
        world.integration_parameters.dt = model.timestep * model.frame_skip as f64 / substeps.max(1) as f64;
        let robot = &model.joints[..ROBOT_DOFS];
        let welded = Welded::new(&model.bodies, |i| robot.iter().any(|j| j.body == i as i64));
        // The arm's base is the static group the first link hangs from: one fixed body at the origin.
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut handles = std::collections::BTreeMap::new();
        for g in welded.heads() {
            let rb = RigidBodyBuilder::dynamic()
                .pose(welded.head_pose[g])
                .additional_mass_properties(welded.mass(&model.bodies, g))
                .can_sleep(false);
            handles.insert(g, world.insert_body(rb));
        }
        let handle = |body: usize| match welded.group[body] {
            STATIC => base,
            g => handles[&g],
        };
        let mut dofs = Vec::with_capacity(ROBOT_DOFS);
        for (j, servo) in robot.iter().zip(&model.actuators) {
            let b = j.body as usize;
            let p = model.bodies[b].parent as usize;
            let axis = vec3(j.axis).normalize();
            let slide = j.kind == "slide";
            let frame = Pose::from_parts(vec3(j.pos), GenericJoint::complete_ang_frame(axis));
            let mask = if slide { JointAxesMask::LOCKED_PRISMATIC_AXES } else { JointAxesMask::LOCKED_REVOLUTE_AXES };
            // The parent's frame in its group head's (the world's for the base).
            let parent_frame = welded.offset[p];
            let joint = GenericJointBuilder::new(mask)
                .local_frame1(parent_frame * pose(model.bodies[b].pos, model.bodies[b].quat) * frame)
                .local_frame2(frame)
                .contacts_enabled(false)
                .build();
            let mj = world.insert_multibody_joint(handle(p), handle(b), joint).expect("the arm is a tree");
            let link_id = world.multibody_joints.get(mj).map_or(0, |(_, id)| id);
            dofs.push(RobotDof {
                link: handle(b),
                parent: handle(p),
                axis,
                anchor: vec3(j.pos),
                slide,
                link_id,
                limit: SoftLimit::mujoco(j.range, j.solref, j.solimp, model.timestep),
                damping: j.damping,
                kp: servo.kp,
                force_range: servo.forcerange,
                ctrl_range: servo.ctrlrange,
            });
        }
        // Robot DoF k carries DoF i's link when k's body is an ancestor of (or is) i's body.
        let ancestor = |a: i64, mut b: i64| {
            while b >= 0 && b != a {
                b = model.bodies[b as usize].parent;
            }
            b == a
        };
        let carried = robot
            .iter()
            .map(|k| robot.iter().zip(&dofs).filter(|(i, _)| ancestor(k.body, i.body)).map(|(_, d)| d.link).collect())
            .collect();
        let mut sim = KitchenSim { world, dofs, carried, ctrl: [0.0; ROBOT_DOFS], inertia: [1.0; ROBOT_DOFS], substeps: substeps.max(1) };
        let mut q = [0.0; ROBOT_DOFS];
        q.copy_from_slice(&model.init_qpos[..ROBOT_DOFS]);
        for (d, j) in robot.iter().enumerate() {
            sim.with_dof(d, |mb, id| {
                mb.armature_mut()[id] = j.armature;
                mb.damping_mut()[id] = j.damping;
            });
        }
        sim.set_robot_state(&q, &[0.0; ROBOT_DOFS]);
        sim.ctrl = q;
        sim
    }

    fn multibody_mut(&mut self) -> Option<&mut Multibody> {
        let link = *self.world.multibody_joints.rigid_body_link(self.dofs[0].link)?;
        self.world.multibody_joints.get_multibody_mut(link.multibody)
    }

    fn multibody(&self) -> Option<&Multibody> {
        let link = self.world.multibody_joints.rigid_body_link(self.dofs[0].link)?;
        self.world.multibody_joints.get_multibody(link.multibody)
    }

    /// Runs `f` on the multibody and the assembly index of robot DoF `d`.
    fn with_dof(&mut self, d: usize, f: impl FnOnce(&mut Multibody, usize)) {
        let link_id = self.dofs[d].link_id;
        if let Some(mb) = self.multibody_mut()
            && let Some(id) = mb.link(link_id).map(|l| l.assembly_id())
        {
            f(mb, id);
        }
    }

    fn coordinate(dof: &RobotDof, link: &MultibodyLink) -> f64 {
        link.joint().coords()[if dof.slide { 0 } else { 3 }]
    }

    /// Places the arm at joint positions `q` and velocities `v` (MuJoCo's `qpos[..9]`, `qvel[..9]`).
    pub fn set_robot_state(&mut self, q: &[f64; ROBOT_DOFS], v: &[f64; ROBOT_DOFS]) {
        let dofs = self.dofs.clone();
        let w = &mut self.world;
        let link = *w.multibody_joints.rigid_body_link(dofs[0].link).expect("the arm is a multibody");
        let mb = w.multibody_joints.get_multibody_mut(link.multibody).expect("the arm's multibody");
        mb.forward_kinematics(&w.bodies, true);
        let mut disp = vec![0.0; mb.ndofs()];
        let mut assembly = [0usize; ROBOT_DOFS];
        for (k, d) in dofs.iter().enumerate() {
            let l = mb.link(d.link_id).expect("a robot link");
            assembly[k] = l.assembly_id();
            disp[assembly[k]] = q[k] - Self::coordinate(d, l);
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&w.bodies, false);
        mb.update_rigid_bodies(&mut w.bodies, true);
        let mut gv = mb.generalized_velocity_mut();
        for (k, id) in assembly.iter().enumerate() {
            gv[*id] = v[k];
        }
        let inv = mb.dof_inverse_inertia(&w.bodies);
        for (m, id) in self.inertia.iter_mut().zip(&assembly) {
            *m = 1.0 / inv[*id];
        }
    }

    /// The servo targets for the next step, each clipped to its actuator's control range.
    pub fn set_servo_targets(&mut self, ctrl: &[f64; ROBOT_DOFS]) {
        for ((c, target), d) in self.ctrl.iter_mut().zip(ctrl).zip(&self.dofs) {
            *c = target.clamp(d.ctrl_range[0], d.ctrl_range[1]);
        }
    }

    /// Joint positions `qpos[..9]`.
    pub fn robot_qpos(&self) -> [f64; ROBOT_DOFS] {
        let mut q = [0.0; ROBOT_DOFS];
        if let Some(mb) = self.multibody() {
            for (x, d) in q.iter_mut().zip(&self.dofs) {
                *x = mb.link(d.link_id).map_or(0.0, |l| Self::coordinate(d, l));
            }
        }
        q
    }

    /// Joint velocities `qvel[..9]`.
    pub fn robot_qvel(&self) -> [f64; ROBOT_DOFS] {
        let mut v = [0.0; ROBOT_DOFS];
        if let Some(mb) = self.multibody() {
            let gv = mb.generalized_velocity();
            for (x, d) in v.iter_mut().zip(&self.dofs) {
                *x = mb.link(d.link_id).map_or(0.0, |l| gv[l.assembly_id()]);
            }
        }
        v
    }

    /// Gravity's generalised force on each DoF: the torque about its axis (the force along it, for a
    /// slide) of the weight of everything it carries. A limit cancels its share of it as MuJoCo's
    /// constraint does of every force in the unconstrained acceleration.
    fn gravity_forces(&self) -> [f64; ROBOT_DOFS] {
        let g = self.world.gravity;
        std::array::from_fn(|k| {
            let d = &self.dofs[k];
            let link = &self.world.bodies[d.link];
            let axis = *link.rotation() * d.axis;
            let anchor = link.position() * d.anchor;
            let (mut force, mut torque) = (Vector::ZERO, Vector::ZERO);
            for b in &self.carried[k] {
                let rb = &self.world.bodies[*b];
                let w = g * rb.mass();
                force += w;
                torque += (rb.center_of_mass() - anchor).cross(w);
            }
            if d.slide { axis.dot(force) } else { axis.dot(torque) }
        })
    }

    /// One env step: `substeps` rapier steps; before each, every servo's force
    /// `clip(kp·(ctrl − q), forcerange)` acts on its DoF (a torque pair about a hinge, a force pair
    /// at the finger's centre of mass along a slide) and every violated limit gets its spring,
    /// damper and force.
    pub fn step(&mut self) {
        for _ in 0..self.substeps {
            let (q, v, weight) = (self.robot_qpos(), self.robot_qvel(), self.gravity_forces());
            for d in &self.dofs {
                for b in [d.link, d.parent] {
                    self.world.bodies[b].reset_torques(false);
                    self.world.bodies[b].reset_forces(false);
                }
            }
            let mut responses: [Option<LimitResponse>; ROBOT_DOFS] = [None; ROBOT_DOFS];
            for (k, d) in self.dofs.iter().enumerate() {
                let servo = (d.kp * (self.ctrl[k] - q[k])).clamp(d.force_range[0], d.force_range[1]);
                responses[k] = d.limit.response(q[k], v[k], self.inertia[k], servo - d.damping * v[k] + weight[k]);
                let f = servo + responses[k].map_or(0.0, |r| r.force);
                let axis = *self.world.bodies[d.link].rotation() * d.axis;
                if d.slide {
                    let at = self.world.bodies[d.link].center_of_mass();
                    self.world.bodies[d.link].add_force(axis * f, false);
                    self.world.bodies[d.parent].add_force_at_point(-axis * f, at, false);
                } else {
                    self.world.bodies[d.link].add_torque(axis * f, false);
                    self.world.bodies[d.parent].add_torque(-axis * f, false);
                }
            }
            let dofs = self.dofs.clone();
            if let Some(mb) = self.multibody_mut() {
                for (d, r) in dofs.iter().zip(responses) {
                    let Some(l) = mb.link_mut(d.link_id) else { continue };
                    let id = l.assembly_id();
                    let (k, rest, c) = r.map_or((0.0, 0.0, 0.0), |r| (r.stiffness, r.rest, r.damping));
                    l.joint.set_spring(if d.slide { 0 } else { 3 }, k, rest);
                    mb.damping_mut()[id] = d.damping + c;
                }
            }
            self.world.step();
        }
    }
}
