//! The ant on rapier3d: one multibody in MuJoCo's generalised coordinates (free root, 8 hinges with limits, armature and damping), torque motors, floor and maze walls.

use rapier3d_f64::prelude::*;

use super::config::PhysicsConfig;
use super::model::{AntModel, NQ, NU, NV};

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

/// MuJoCo (w, x, y, z) to a rotation.
pub fn quat(q: [f64; 4]) -> Rotation {
    Rotation::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

fn pose(pos: [f64; 3], q: [f64; 4]) -> Pose {
    Pose::from_parts(vec3(pos), quat(q))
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

/// MuJoCo's soft joint limit (`solref`, `solimp`), as its constraint solver treats one limit alone:
/// with violation r ≥ 0 and rate v into the limit, the reference acceleration is
/// `a_ref = b·(−v) + k·d·r` (k = 1/(d_max²·τ²·ζ²), b = 2/(d_max·τ), τ clamped to ≥ 2 timesteps),
/// and the limit adds the force that moves the joint's acceleration a fraction `d` of the way from
/// its unconstrained value to `a_ref`, never pulling.
#[derive(Debug, Clone, Copy)]
pub struct SoftLimit {
    pub range: [f64; 2],
    pub k: f64,
    pub b: f64,
    pub d: f64,
}

impl SoftLimit {
    /// From a joint's compiled range, `solref` and `solimp` and the model's timestep.
    pub fn mujoco(range: [f64; 2], solref: [f64; 2], solimp: [f64; 5], timestep: f64) -> Self {
        let tau = solref[0].max(2.0 * timestep);
        let (dmax, zeta) = (solimp[1], solref[1]);
        // solimp's width (1e-3 rad on the ant) is reached within a hair of the limit: d = d_max beyond it.
        SoftLimit { range, k: 1.0 / (dmax * dmax * tau * tau * zeta * zeta), b: 2.0 / (dmax * tau), d: dmax }
    }

    /// The limit's response at angle `q`, rate `qd`, for a joint of effective inertia `m` whose
    /// other generalised forces sum to `tau`: `None` inside the range or where the limit would
    /// pull; else the force split so that rapier can integrate its stiff part implicitly,
    /// `−K·(q − rest) − C·q̇ + f`, with `K = d²·m·k`, `C = d·m·b` and the explicit `f = −d·tau`.
    pub fn response(&self, q: f64, qd: f64, m: f64, tau: f64) -> Option<LimitResponse> {
        // Lower limit: distance q − lo, Jacobian +1; upper: hi − q, Jacobian −1.
        for (pos, j, rest) in [(q - self.range[0], 1.0, self.range[0]), (self.range[1] - q, -1.0, self.range[1])] {
            if pos < 0.0 {
                let a_ref = -self.b * j * qd - self.k * self.d * pos;
                let pushes = self.d * m * (a_ref - j * tau / m) > 0.0;
                return pushes.then_some(LimitResponse {
                    stiffness: self.d * self.d * m * self.k,
                    rest,
                    damping: self.d * m * self.b,
                    force: -self.d * tau,
                });
            }
        }
        None
    }
}

/// A limit's force on its joint: implicit spring and damper plus an explicit part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitResponse {
    pub stiffness: f64,
    pub rest: f64,
    pub damping: f64,
    pub force: f64,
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
            // MuJoCo planes collide as infinite half-spaces; a thick slab whose top is the plane.
            let top = pose(g.pos, g.quat);
            let slab = ColliderBuilder::cuboid(floor_size, floor_size, 1.0)
                .position(top * Pose::from_translation(Vector::new(0.0, 0.0, -1.0)))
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

        // Bodies without a joint are welded into their parent: one rapier body per group.
        let nb = model.bodies.len();
        let mut group = vec![0usize; nb];
        let mut offset = vec![Pose::IDENTITY; nb]; // body frame in its group's frame
        let mut group_world = vec![Pose::IDENTITY; nb]; // a group's pose at qpos0
        for (i, b) in model.bodies.iter().enumerate() {
            if i == 0 {
                continue;
            }
            let p = b.parent as usize;
            let local = pose(b.pos, b.quat);
            if model.hinge_of(i).is_some() {
                group[i] = i;
                group_world[i] = group_world[group[p]] * offset[p] * local;
            } else {
                group[i] = group[p];
                offset[i] = offset[p] * local;
            }
        }
        let root_pose = Pose::from_parts(Vector::new(qpos[0], qpos[1], qpos[2]), quat([qpos[3], qpos[4], qpos[5], qpos[6]]));
        group_world[0] = root_pose;
        let mut handles = vec![None::<RigidBodyHandle>; nb];
        let body_groups = InteractionGroups::new(BODY, SCENE, InteractionTestMode::And);
        for g in (0..nb).filter(|&i| group[i] == i) {
            let mut mprops = MassProperties::default();
            for (i, b) in model.bodies.iter().enumerate().filter(|(i, _)| group[*i] == g) {
                let own = MassProperties::with_principal_inertia_frame(vec3(b.ipos), b.mass, vec3(b.inertia), quat(b.iquat));
                mprops += own.transform_by(&offset[i]);
            }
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
                self.world.bodies[h.link].add_torque(axis * tau, false);
                self.world.bodies[h.parent].add_torque(-axis * tau, false);
            }
            if let Some(link) = self.world.multibody_joints.rigid_body_link(self.hinges[0].link).copied()
                && let Some(mb) = self.world.multibody_joints.get_multibody_mut(link.multibody)
            {
                for (h, r) in self.hinges.iter().zip(responses) {
                    let Some(l) = mb.link_mut(h.link_id) else { continue };
                    let dof = l.assembly_id();
                    let (k, rest, c) = r.map_or((0.0, 0.0, 0.0), |r| (r.stiffness, r.rest, r.damping));
                    l.joint.set_spring(3, k, rest);
                    mb.damping_mut()[dof] = h.damping + c;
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
