//! The Franka Kitchen on rapier3d in MuJoCo's coordinates: the arm and each articulated object as multibodies on fixed bases (hinges, slides, limits, damping, armature, friction loss, springs, the knob→burner and switch→light couplings), the kettle as a free body, every collidable geom, and MuJoCo's position servos as explicit forces each substep.

use std::collections::BTreeMap;

use rapier3d_f64::prelude::*;

mod drawing;
mod grasp;
mod state;

pub use drawing::Shape;
pub use grasp::{GRASPABLE, GRIP_DEPTH, GraspRule, Graspable};

use super::colliders::insert_colliders;
use super::model::{KitchenModel, ROBOT_DOFS};
use crate::joint_drive::{apply_generalised_force, set_implicit};
use crate::mujoco_bodies::{STATIC, Welded, pose, vec3};
use crate::soft_limit::{LimitResponse, SoftLimit};

/// Hinge and slide DoFs: the robot's 9, then the objects' 14, in qpos order.
pub const DOFS: usize = 23;
/// MuJoCo's qpos and qvel: the DoFs, then the kettle's free joint.
pub const NQ: usize = DOFS + 7;
pub const NV: usize = DOFS + 6;
/// rapier's length unit (m), the scale of its contact tolerances: 0.5 mm of slop, speculative contacts
/// from 2 mm apart, a pair's contacts reused while the two move less than 5 mm against each other. The
/// fingers and the handles they push are centimetres; at rapier's default of 1 m those contacts were
/// reused over up to 5 cm of motion (the oracle completed 178 of 200 offline episodes, 185 with 0.1).
const LENGTH_UNIT: f64 = 0.1;

/// rapier solver iterations per rapier step, unless set: one. Each iteration is a substep of its own
/// with every awake multibody's mass matrix rebuilt, so one keeps MuJoCo's 2 ms step and runs 3× faster
/// than rapier's default 4, with the same one-step error against MuJoCo and the same oracle.
pub const SOLVER_ITERATIONS: usize = 1;

/// Gauss–Seidel sweeps over the constraints in each solver iteration (rapier's default 1). With one
/// iteration a step, one sweep let the light switch, coupled to the light, driven at 3 rad/s end 0.2
/// mrad past its hard stop; two hold it (the mass matrices are not rebuilt per sweep: 800 → 660 env
/// steps/s).
const PGS_ITERATIONS: usize = 2;

/// MuJoCo's position servo on a robot DoF.
#[derive(Debug, Clone, Copy)]
struct Servo {
    kp: f64,
    force_range: [f64; 2],
    ctrl_range: [f64; 2],
}

/// One hinge or slide: its link and parent bodies, axis and anchor in the link frame, limit, passive
/// damping and spring, and its servo if it is the robot's.
#[derive(Debug, Clone, Copy)]
struct Dof {
    link: RigidBodyHandle,
    parent: RigidBodyHandle,
    axis: Vector,
    anchor: Vector,
    slide: bool,
    limit: SoftLimit,
    damping: f64,
    stiffness: f64,
    springref: f64,
    servo: Option<Servo>,
}

/// The free coordinate of a slide's or a hinge's joint (its frame's x axis).
fn free_axis(slide: bool) -> JointAxis {
    if slide { JointAxis::LinX } else { JointAxis::AngX }
}

impl Dof {
    /// The joint coordinate's index among rapier's six.
    fn axis_index(&self) -> usize {
        free_axis(self.slide) as usize
    }
}

/// The kitchen in one rapier world.
pub struct KitchenSim {
    world: PhysicsWorld,
    dofs: Vec<Dof>,
    /// For each DoF, the bodies it carries (its link and every link below it), for gravity's share.
    carried: Vec<Vec<RigidBodyHandle>>,
    kettle: RigidBodyHandle,
    /// Each model body as a rapier body and its frame there (the world's, for a static body).
    frames: Vec<(Option<RigidBodyHandle>, Pose)>,
    /// Site name → (model body, position in that body's frame).
    sites: BTreeMap<String, (usize, Vector)>,
    /// Servo targets of the current step, clipped to each servo's control range.
    ctrl: [f64; ROBOT_DOFS],
    /// Effective inertia of each DoF (armature included) at the state last set.
    inertia: [f64; DOFS],
    substeps: usize,
    /// The grasp assist's joint, while it holds a handle.
    held: Option<grasp::Held>,
}

impl KitchenSim {
    /// The kitchen at the model's reset state (`init_qpos`, at rest), stepped `substeps` times per
    /// env step over the model's `frame_skip · timestep` (40 × 2 ms is MuJoCo's own).
    pub fn new(model: &KitchenModel, substeps: usize) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = vec3(model.gravity);
        world.integration_parameters.dt = model.timestep * model.frame_skip as f64 / substeps.max(1) as f64;
        world.integration_parameters.length_unit = LENGTH_UNIT;
        world.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
        world.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
        let hinge_slides = &model.joints[..DOFS];
        let kettle_joint = &model.joints[DOFS];
        let welded = Welded::new(&model.bodies, |i| model.joints.iter().any(|j| j.body == i as i64));

        // Each DoF's multibody hangs from a fixed body at its static parent's pose; coupled DoFs
        // (burner_i to knob_i, the light to its switch) must share one, so the follower takes the
        // root of the joint it follows.
        let mut root_of: Vec<usize> = hinge_slides
            .iter()
            .map(|j| {
                // The nearest static body above the joint's (a link's own parent for the arm's first joint).
                let mut b = model.bodies[j.body as usize].parent as usize;
                while welded.group[b] != STATIC {
                    b = model.bodies[b].parent as usize;
                }
                b
            })
            .collect();
        for c in &model.couplings {
            root_of[c.follows] = root_of[c.joint];
        }
        let mut fixed: BTreeMap<usize, RigidBodyHandle> = BTreeMap::new();
        for &r in &root_of {
            fixed.entry(r).or_insert_with(|| world.insert_body(RigidBodyBuilder::fixed().pose(welded.offset[r])));
        }
        // Everything else static (counters, walls, carcasses, the floor) on one fixed body at the origin.
        let scene = world.insert_body(RigidBodyBuilder::fixed());
        let mut heads = BTreeMap::new();
        let robot_bodies: Vec<i64> = hinge_slides[..ROBOT_DOFS].iter().map(|j| j.body).collect();
        for g in welded.heads() {
            // The objects and the kettle may sleep while nothing touches them (rapier then skips
            // their multibodies' dynamics); the arm never does.
            let rb = RigidBodyBuilder::dynamic()
                .pose(welded.head_pose[g])
                .additional_mass_properties(welded.mass(&model.bodies, g))
                .can_sleep(!robot_bodies.contains(&(g as i64)));
            heads.insert(g, world.insert_body(rb));
        }
        let head = |body: usize| heads[&welded.group[body]];

        insert_colliders(&mut world, model, &welded, &heads, scene);

        let mut dofs = Vec::with_capacity(DOFS);
        for (k, j) in hinge_slides.iter().enumerate() {
            let b = j.body as usize;
            let p = model.bodies[b].parent as usize;
            let axis = vec3(j.axis).normalize();
            let slide = j.kind == "slide";
            let frame = Pose::from_parts(vec3(j.pos), GenericJoint::complete_ang_frame(axis));
            let mask = if slide { JointAxesMask::LOCKED_PRISMATIC_AXES } else { JointAxesMask::LOCKED_REVOLUTE_AXES };
            // The parent's frame in the body the joint hangs from: its group head, or the fixed root.
            let (parent_body, parent_frame) = match welded.group[p] {
                STATIC => (fixed[&root_of[k]], welded.offset[root_of[k]].inverse() * welded.offset[p]),
                grp => (heads[&grp], welded.offset[p]),
            };
            // A hard stop just past the soft limit (MuJoCo's, applied each substep): rapier solves the
            // soft limit apart from the contacts, so a contact would otherwise drive a light DoF far
            // past it (the closed fingers gave way 1.6 cm under a push MuJoCo's hold to 1 mm). A
            // hundredth of the range beyond, or twice as far as the reset state already is.
            let [lo, hi] = j.range;
            let q0 = model.init_qpos[j.qpos_adr];
            let margin = (0.01 * (hi - lo)).max(2.0 * (lo - q0)).max(2.0 * (q0 - hi));
            let joint = GenericJointBuilder::new(mask)
                .local_frame1(parent_frame * pose(model.bodies[b].pos, model.bodies[b].quat) * frame)
                .local_frame2(frame)
                .limits(free_axis(slide), [lo - margin, hi + margin])
                .contacts_enabled(false)
                .build();
            world.insert_multibody_joint(parent_body, head(b), joint).expect("the kitchen's joints form trees");
            let servo = model.actuators.get(k).filter(|_| k < ROBOT_DOFS).map(|a| Servo {
                kp: a.kp,
                force_range: a.forcerange,
                ctrl_range: a.ctrlrange,
            });
            dofs.push(Dof {
                link: head(b),
                parent: parent_body,
                axis,
                anchor: vec3(j.pos),
                slide,
                limit: SoftLimit::mujoco(j.range, j.solref, j.solimp, model.timestep),
                damping: j.damping,
                stiffness: j.stiffness,
                springref: j.springref,
                servo,
            });
        }
        // Robot DoF k carries DoF i's link when k's body is an ancestor of (or is) i's body.
        let ancestor = |a: i64, mut b: i64| {
            while b >= 0 && b != a {
                b = model.bodies[b as usize].parent;
            }
            b == a
        };
        let carried = hinge_slides
            .iter()
            .map(|k| hinge_slides.iter().zip(&dofs).filter(|(i, _)| ancestor(k.body, i.body)).map(|(_, d)| d.link).collect())
            .collect();
        let kettle = head(kettle_joint.body as usize);
        let frames = (0..model.bodies.len())
            .map(|b| match welded.group[b] {
                STATIC => (None, welded.offset[b]),
                g => (Some(heads[&g]), welded.offset[b]),
            })
            .collect();
        let sites = model.sites.iter().filter(|s| s.body >= 0).map(|s| (s.name.clone(), (s.body as usize, vec3(s.pos)))).collect();
        let mut sim = KitchenSim {
            world,
            dofs,
            carried,
            kettle,
            frames,
            sites,
            ctrl: [0.0; ROBOT_DOFS],
            inertia: [1.0; DOFS],
            substeps: substeps.max(1),
            held: None,
        };
        for (k, j) in hinge_slides.iter().enumerate() {
            sim.with_dof(k, |mb, id| {
                mb.armature_mut()[id] = j.armature;
                mb.damping_mut()[id] = j.damping;
                mb.frictions_mut()[id] = j.frictionloss;
            });
        }
        for c in &model.couplings {
            sim.couple(c.follows, c.joint, c.polycoef[1]);
        }
        let q: [f64; NQ] = std::array::from_fn(|i| model.init_qpos[i]);
        sim.set_state(&q, &[0.0; NV]);
        sim.ctrl = std::array::from_fn(|i| q[i]);
        sim
    }

    /// rapier's solver iterations per rapier step ([`SOLVER_ITERATIONS`] unless set): each is a substep
    /// with the multibodies' mass matrices rebuilt, so the cost of a step grows with them.
    pub fn with_solver_iterations(mut self, iterations: usize) -> Self {
        self.world.integration_parameters.num_solver_iterations = iterations.max(1);
        self
    }

    /// `q[joint] = coeff · q[follows]` (MuJoCo's joint equality) as rapier's DoF coupling.
    fn couple(&mut self, follows: usize, joint: usize, coeff: f64) {
        let (a, b) = (self.dofs[follows], self.dofs[joint]);
        let ids = |h: RigidBodyHandle, w: &PhysicsWorld| w.multibody_joints.rigid_body_link(h).copied();
        let (Some(la), Some(lb)) = (ids(a.link, &self.world), ids(b.link, &self.world)) else { return };
        if let Some(mb) = self.world.multibody_joints.get_multibody_mut(la.multibody) {
            mb.add_dof_coupling(MultibodyDofCoupling {
                link1: la.id,
                dof1: 0,
                axis1: a.axis_index(),
                link2: lb.id,
                dof2: 0,
                axis2: b.axis_index(),
                coeff,
                offset: 0.0,
            });
        }
    }

    /// Runs `f` on DoF `k`'s multibody and its assembly index there.
    fn with_dof(&mut self, k: usize, f: impl FnOnce(&mut Multibody, usize)) {
        let Some(link) = self.world.multibody_joints.rigid_body_link(self.dofs[k].link).copied() else { return };
        if let Some(mb) = self.world.multibody_joints.get_multibody_mut(link.multibody)
            && let Some(id) = mb.link(link.id).map(|l| l.assembly_id())
        {
            f(mb, id);
        }
    }

    /// DoF `k`'s coordinate and rate.
    fn dof_state(&self, k: usize) -> (f64, f64) {
        let d = &self.dofs[k];
        let Some(link) = self.world.multibody_joints.rigid_body_link(d.link) else { return (0.0, 0.0) };
        let Some(mb) = self.world.multibody_joints.get_multibody(link.multibody) else { return (0.0, 0.0) };
        mb.link(link.id).map_or((0.0, 0.0), |l| (l.joint().coords()[d.axis_index()], mb.generalized_velocity()[l.assembly_id()]))
    }

    /// A named site's world position (`end_effector`, a handle), if the model has it.
    pub fn site_position(&self, name: &str) -> Option<[f64; 3]> {
        let (body, local) = self.sites.get(name)?;
        let (handle, frame) = self.frames[*body];
        let at = match handle {
            Some(h) => *self.world.bodies[h].position() * frame * *local,
            None => frame * *local,
        };
        Some([at.x, at.y, at.z])
    }

    /// The servo targets the last step ran with (MuJoCo's `ctrl`).
    pub fn servo_targets(&self) -> [f64; ROBOT_DOFS] {
        self.ctrl
    }

    /// The servo targets for the next step, each clipped to its actuator's control range.
    pub fn set_servo_targets(&mut self, ctrl: &[f64; ROBOT_DOFS]) {
        for ((c, target), d) in self.ctrl.iter_mut().zip(ctrl).zip(&self.dofs) {
            let range = d.servo.map_or([f64::NEG_INFINITY, f64::INFINITY], |s| s.ctrl_range);
            *c = target.clamp(range[0], range[1]);
        }
    }

    /// Gravity's generalised force on DoF `k`: the torque about its axis (the force along it, for a
    /// slide) of the weight of everything it carries. A limit cancels its share of it, as MuJoCo's
    /// constraint does of every force in the unconstrained acceleration.
    fn gravity_force(&self, k: usize) -> f64 {
        let g = self.world.gravity;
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
    }

    /// One env step: `substeps` rapier steps; before each, every servo's force
    /// `clip(kp·(ctrl − q), forcerange)` acts on its DoF (a torque pair about a hinge, a force pair
    /// at the link's centre of mass along a slide: a pure generalised force), every violated limit
    /// gets its spring, damper and force, and every passive spring its stiffness.
    pub fn step(&mut self) {
        for _ in 0..self.substeps {
            let state: [(f64, f64); DOFS] = std::array::from_fn(|k| self.dof_state(k));
            for d in &self.dofs {
                for b in [d.link, d.parent] {
                    self.world.bodies[b].reset_torques(false);
                    self.world.bodies[b].reset_forces(false);
                }
            }
            let mut responses: [Option<LimitResponse>; DOFS] = [None; DOFS];
            for (k, d) in self.dofs.iter().enumerate() {
                let (q, v) = state[k];
                let servo = d.servo.map_or(0.0, |s| (s.kp * (self.ctrl[k] - q)).clamp(s.force_range[0], s.force_range[1]));
                let passive = -d.damping * v - d.stiffness * (q - d.springref);
                // Gravity's share matters only to a violated limit: computed only then.
                let [lo, hi] = d.limit.range;
                let weight = if q < lo || q > hi { self.gravity_force(k) } else { 0.0 };
                responses[k] = d.limit.response(q, v, self.inertia[k], servo + passive + weight);
                let f = servo + responses[k].map_or(0.0, |r| r.force);
                if f != 0.0 {
                    let axis = *self.world.bodies[d.link].rotation() * d.axis;
                    apply_generalised_force(&mut self.world.bodies, d.link, d.parent, axis, d.slide, f);
                }
            }
            for (d, r) in self.dofs.iter().zip(responses) {
                let Some(link) = self.world.multibody_joints.rigid_body_link(d.link).copied() else { continue };
                if let Some(mb) = self.world.multibody_joints.get_multibody_mut(link.multibody) {
                    set_implicit(mb, link.id, d.axis_index(), d.damping, (d.stiffness, d.springref), r);
                }
            }
            self.world.step();
        }
    }

    /// The pairs of geoms (indices into the model's) in contact now.
    pub fn contacts(&self) -> Vec<(usize, usize)> {
        let geom = |h: ColliderHandle| self.world.colliders.get(h).map(|c| c.user_data as usize);
        self.world
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .filter_map(|p| Some((geom(p.collider1)?, geom(p.collider2)?)))
            .collect()
    }
}
