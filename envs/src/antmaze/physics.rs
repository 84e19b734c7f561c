//! The ant on rapier3d: one multibody in MuJoCo's generalised coordinates (free root, 8 hinges with limits, armature and damping), torque motors, floor and maze walls.

use rapier3d_f64::prelude::*;

use super::config::PhysicsConfig;
use super::model::{AntModel, NQ, NU, NV};
use crate::joint_drive::{apply_generalised_force, set_implicit};
use crate::mujoco_bodies::{Welded, half_space, pose, quat, vec3};
use crate::soft_limit::SoftLimit;

/// Collision group of the floor and walls (MuJoCo `conaffinity 1`): the ant's geoms touch only these.
const SCENE: Group = Group::GROUP_1;
/// Collision group of the ant's geoms (`conaffinity 0`: no self-contacts).
const BODY: Group = Group::GROUP_2;

/// An axis-aligned wall box: centre and half-extents, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallBox {
    pub centre: [f64; 3],
    pub half: [f64; 3],
}

/// One hinge of the multibody: its link's body, its parent's body, its axis in the link frame,
/// and its limit.
#[derive(Debug, Clone, Copy)]
struct Hinge {
    link: RigidBodyHandle,
    parent: RigidBodyHandle,
    axis: Vector,
    link_id: usize,
    limit: SoftLimit,
    damping: f64,
}

/// One rapier world holding the floor, the walls and the ant.
pub struct AntSim {
    world: PhysicsWorld,
    root: RigidBodyHandle,
    hinges: Vec<Hinge>,
    /// For each actuator: the hinge it drives (0-based over the hinges) and its gear.
    motors: Vec<(usize, f64)>,
    /// Motor torques of the current action, N·m, in hinge order.
    torques: [f64; NU],
    /// Effective inertia of each hinge (armature included), from the state the episode started in.
    inertia: [f64; NU],
    substeps: usize,
}

impl AntSim {
    /// Builds a fresh world (no contact cache survives from an earlier episode) with the ant at
    /// generalised state (`qpos`, `qvel`) in MuJoCo's conventions.
    pub fn new(model: &AntModel, cfg: &PhysicsConfig, walls: &[WallBox], qpos: &[f64; NQ], qvel: &[f64; NV]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = vec3(model.gravity);
        let ip = &mut world.integration_parameters;
        ip.dt = model.timestep * model.frame_skip as f64 / cfg.substeps as f64;
        ip.num_solver_iterations = cfg.solver_iterations;
        ip.contact_softness = SpringCoefficients::new(cfg.contact_frequency, cfg.contact_damping_ratio);
        ip.static_contact_softness = ip.contact_softness;
        ip.friction_model = if cfg.coulomb_friction { FrictionModel::Coulomb } else { FrictionModel::Simplified };
        let scene = InteractionGroups::new(SCENE, Group::ALL, InteractionTestMode::And);
        let floor_size = 200.0;
        for g in model.geoms.iter().filter(|g| g.kind == "plane") {
            let slab = half_space(g.pos, g.quat, floor_size)
                .friction(g.friction[0])
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(scene);
            world.insert_collider(slab, None);
        }
        let wall_friction = model.geoms.iter().find(|g| g.kind == "plane").map_or(1.0, |g| g.friction[0]);
        for w in walls {
            let c = ColliderBuilder::cuboid(w.half[0], w.half[1], w.half[2])
                .translation(vec3(w.centre))
                .friction(wall_friction)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(scene);
            world.insert_collider(c, None);
        }

        let nb = model.bodies.len();
        // Bodies without a joint are welded into their parent: one rapier body per group.
        let welded = Welded::new(&model.bodies, |i| i == 0 || model.hinge_of(i).is_some());
        let (group, offset) = (&welded.group, &welded.offset);
        let mut group_world = welded.head_pose.clone();
        group_world[0] = Pose::from_parts(Vector::new(qpos[0], qpos[1], qpos[2]), quat([qpos[3], qpos[4], qpos[5], qpos[6]]));
        let mut handles = vec![None::<RigidBodyHandle>; nb];
        let body_groups = InteractionGroups::new(BODY, SCENE, InteractionTestMode::And);
        for g in welded.heads() {
            let mprops = welded.mass(&model.bodies, g);
            let rb = RigidBodyBuilder::dynamic().pose(group_world[g]).additional_mass_properties(mprops).can_sleep(false);
            let handle = world.insert_body(rb);
            for geom in model.geoms.iter().filter(|geom| geom.body >= 0 && group[geom.body as usize] == g) {
                let at = offset[geom.body as usize] * pose(geom.pos, geom.quat);
                let shape = match geom.kind.as_str() {
                    "sphere" => ColliderBuilder::ball(geom.size[0]),
                    _ => ColliderBuilder::capsule_z(geom.size[1], geom.size[0]),
                };
                let c = shape
                    .position(at)
                    .density(0.0)
                    .friction(geom.friction[0])
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .contact_skin(geom.margin * cfg.margin_scale)
                    .collision_groups(body_groups);
                world.insert_collider(c, Some(handle));
            }
            handles[g] = Some(handle);
        }
        let handle = |i: usize| handles[group[i]].expect("every group has a body");
        let root = handle(0);
        let mut hinges = Vec::with_capacity(NU);
        for j in &model.joints[1..] {
            let b = j.body as usize;
            let p = model.bodies[b].parent as usize;
            let axis = vec3(j.axis).normalize();
            let frame = Pose::from_parts(vec3(j.pos), GenericJoint::complete_ang_frame(axis));
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(offset[p] * pose(model.bodies[b].pos, model.bodies[b].quat) * frame)
                .local_frame2(frame)
                .contacts_enabled(false)
                .build();
            let mj = world.insert_multibody_joint(handle(p), handle(b), joint).expect("the ant is a tree");
            let link_id = world.multibody_joints.get(mj).map_or(0, |(_, id)| id);
            let limit = SoftLimit::mujoco(j.range, j.solref, j.solimp, model.timestep);
            hinges.push(Hinge { link: handle(b), parent: handle(p), axis, link_id, limit, damping: j.damping });
        }
        let motors = model.actuators.iter().map(|a| (a.joint - 1, a.gear)).collect();
        let mut sim = AntSim { world, root, hinges, motors, torques: [0.0; NU], inertia: [1.0; NU], substeps: cfg.substeps };
        sim.set_state(model, qpos, qvel);
        sim
    }

    /// Places the ant at generalised state (`qpos`, `qvel`); the root quaternion is normalised.
    fn set_state(&mut self, model: &AntModel, qpos: &[f64; NQ], qvel: &[f64; NV]) {
        let rot = quat([qpos[3], qpos[4], qpos[5], qpos[6]]);
        let root_pose = Pose::from_parts(Vector::new(qpos[0], qpos[1], qpos[2]), rot);
        self.world.bodies[self.root].set_position(root_pose, true);
        let link = *self.world.multibody_joints.rigid_body_link(self.hinges[0].link).expect("the ant is a multibody");
        let w = &mut self.world;
        let mb = w.multibody_joints.get_multibody_mut(link.multibody).expect("the ant's multibody");
        mb.forward_kinematics(&w.bodies, true);
        let mut disp = vec![0.0; mb.ndofs()];
        for (k, h) in self.hinges.iter().enumerate() {
            let l = mb.link(h.link_id).expect("hinge link");
            disp[l.assembly_id()] = qpos[7 + k] - l.joint().coords()[3];
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&w.bodies, false);
        mb.update_rigid_bodies(&mut w.bodies, true);
        // Root: MuJoCo's qvel is the frame origin's world velocity and the body-frame angular
        // velocity; rapier's generalised root velocity is the centre of mass's and world-frame.
        let omega = rot * Vector::new(qvel[3], qvel[4], qvel[5]);
        let com = w.bodies[self.root].center_of_mass();
        let v_com = Vector::new(qvel[0], qvel[1], qvel[2]) + omega.cross(com - root_pose.translation);
        let assembly: Vec<usize> = self.hinges.iter().map(|h| mb.link(h.link_id).map_or(0, |l| l.assembly_id())).collect();
        for (j, id) in model.joints[1..].iter().zip(&assembly) {
            mb.armature_mut()[*id] = j.armature;
            mb.damping_mut()[*id] = j.damping;
        }
        let mut v = mb.generalized_velocity_mut();
        for a in 0..3 {
            v[a] = v_com[a];
            v[3 + a] = omega[a];
        }
        for (k, id) in assembly.iter().enumerate() {
            v[*id] = qvel[6 + k];
        }
        let inv = mb.dof_inverse_inertia(&w.bodies);
        for (m, id) in self.inertia.iter_mut().zip(&assembly) {
            *m = 1.0 / inv[*id];
        }
    }

    /// Motor torques for an action already clipped to its bounds: `gear · ctrl` per actuator.
    pub fn set_controls(&mut self, ctrl: &[f64; NU]) {
        self.torques = [0.0; NU];
        for (c, (hinge, gear)) in ctrl.iter().zip(&self.motors) {
            self.torques[*hinge] += gear * c;
        }
    }

    /// One env step: `substeps` rapier steps; before each, the motor torques are applied along
    /// each hinge's current axis and every limit that is violated gets its spring, damper and force.
    pub fn step(&mut self) {
        for _ in 0..self.substeps {
            let (q, v) = (self.qpos(), self.qvel());
            for b in std::iter::once(self.root).chain(self.hinges.iter().map(|h| h.link)) {
                self.world.bodies[b].reset_torques(false);
            }
            let mut responses = [None; NU];
            for (k, h) in self.hinges.iter().enumerate() {
                let (angle, rate) = (q[7 + k], v[6 + k]);
                responses[k] = h.limit.response(angle, rate, self.inertia[k], self.torques[k] - h.damping * rate);
                let tau = self.torques[k] + responses[k].map_or(0.0, |r| r.force);
                let axis = *self.world.bodies[h.link].rotation() * h.axis;
                apply_generalised_force(&mut self.world.bodies, h.link, h.parent, axis, false, tau);
            }
            if let Some(link) = self.world.multibody_joints.rigid_body_link(self.hinges[0].link).copied()
                && let Some(mb) = self.world.multibody_joints.get_multibody_mut(link.multibody)
            {
                for (h, r) in self.hinges.iter().zip(responses) {
                    set_implicit(mb, h.link_id, 3, h.damping, (0.0, 0.0), r);
                }
            }
            self.world.step();
        }
    }

    /// MuJoCo's `qpos`: torso position, torso quaternion (w, x, y, z), hinge angles.
    pub fn qpos(&self) -> [f64; NQ] {
        let rb = &self.world.bodies[self.root];
        let (t, r) = (rb.translation(), *rb.rotation());
        let mut q = [0.0; NQ];
        q[..3].copy_from_slice(&[t.x, t.y, t.z]);
        q[3..7].copy_from_slice(&[r.w, r.x, r.y, r.z]);
        if let Some(mb) = self.multibody() {
            for (k, h) in self.hinges.iter().enumerate() {
                q[7 + k] = mb.link(h.link_id).map_or(0.0, |l| l.joint().coords()[3]);
            }
        }
        q
    }

    /// MuJoCo's `qvel`: the torso origin's world velocity, the torso's body-frame angular velocity, hinge rates.
    pub fn qvel(&self) -> [f64; NV] {
        let rb = &self.world.bodies[self.root];
        let mut v = [0.0; NV];
        if let Some(mb) = self.multibody() {
            // The generalised velocities, not the bodies' (those are refreshed only inside a step).
            let gv = mb.generalized_velocity();
            let v_com = Vector::new(gv[0], gv[1], gv[2]);
            let omega = Vector::new(gv[3], gv[4], gv[5]);
            let lin = v_com + omega.cross(rb.translation() - rb.center_of_mass());
            let ang = rb.rotation().inverse() * omega;
            v[..3].copy_from_slice(&[lin.x, lin.y, lin.z]);
            v[3..6].copy_from_slice(&[ang.x, ang.y, ang.z]);
            for (k, h) in self.hinges.iter().enumerate() {
                v[6 + k] = mb.link(h.link_id).map_or(0.0, |l| gv[l.assembly_id()]);
            }
        }
        v
    }

    fn multibody(&self) -> Option<&Multibody> {
        let link = self.world.multibody_joints.rigid_body_link(self.hinges[0].link)?;
        self.world.multibody_joints.get_multibody(link.multibody)
    }

    /// The ant's collision shapes in world coordinates, for pictures: each as a segment (a, b)
    /// and a radius (a sphere's segment is its centre twice).
    pub fn shapes(&self) -> Vec<([f64; 3], [f64; 3], f64)> {
        let mut out = Vec::new();
        for b in std::iter::once(self.root).chain(self.hinges.iter().map(|h| h.link)) {
            let body = self.world.bodies[b].position();
            for c in self.world.bodies[b].colliders() {
                let col = &self.world.colliders[*c];
                // From the body's pose, not the collider's: that one is synced only inside a step,
                // so a state just set (`set_state`, a replayed observation) would draw stale.
                let at = col.position_wrt_parent().map_or(*col.position(), |local| *body * *local);
                let p = |v: Vector| {
                    let w = at.transform_point(v);
                    [w.x, w.y, w.z]
                };
                if let Some(cap) = col.shape().as_capsule() {
                    out.push((p(cap.segment.a), p(cap.segment.b), cap.radius));
                } else if let Some(ball) = col.shape().as_ball() {
                    out.push((p(Vector::ZERO), p(Vector::ZERO), ball.radius));
                }
            }
        }
        out
    }
}
