//! The office on rapier3d: the desk, tray, open box and drawer frame fixed; the drawer on a prismatic joint; seven dynamic objects; the arm kinematic, its joints closing a fixed share of their error per 1/240 s step, its two fingers kinematic colliders; the grasp as an attachment while the gripper is closed on an object.

use rapier3d_f64::prelude::*;

use super::arm::{FINGER_CLOSED, FINGER_OPEN, JOINTS, RESET_Q, WidowX};
use super::scene::*;

/// Seconds per physics step (roboverse: PyBullet at 240 Hz).
pub const PHYSICS_DT: f64 = 1.0 / 240.0;

/// Physics steps the objects settle for at reset (1 s; roboverse steps `num_sim_steps_reset` 50 after
/// loading each of the seven, 350 for the first).
const SETTLE_STEPS: usize = 240;
/// rapier's length unit (m): the scale its contact tolerances are sized by — the slop, the speculative
/// contact distance and the window within which a pair's contacts are reused rather than recomputed
/// (0.5 mm, 2 mm and 5 mm here). rapier's default of 1 suits metre-sized bodies; with it, the
/// office's centimetre-sized objects and fingers kept contacts up to 5 cm stale and met each other
/// speculatively 2 cm apart (the expert completed 68 % of the offline tasks instead of 80 %).
const LENGTH_UNIT: f64 = 0.1;

/// The sliding drawer's mass and principal inertia as the URDF gives them (`base`, `handle_r` and the two
/// plates, 0.1 kg and 1 kg·m² each, the inertia scaled by `globalScaling` 0.1 squared): a drawer as
/// light as its walls' volume (0.17 kg at 300 kg/m³) wobbled on its slide under what it carried.
const DRAWER_MASS: f64 = 0.4;
const DRAWER_INERTIA: f64 = 0.04;

/// The force (N) that holds the drawer where it is.
const DRAWER_HOLD: f64 = 5.0;

/// A finger's collider in its link's frame (`WXSA-250-M-10-Finger.stl` at the URDF's placement): along
/// the finger x from −0.012 to 0.043, the inner face 0.011 inside the slide, 2.9 cm wide.
const FINGER_X: [f64; 2] = [-0.012, 0.043];
const FINGER_INNER: f64 = 0.011;
const FINGER_THICKNESS: f64 = 0.016;
const FINGER_HALF_WIDTH: f64 = 0.0145;
/// The furthest the fingers' tips move in one rapier step (m): under the drawer walls' 5 mm.
const MAX_HAND_TRAVEL: f64 = 0.004;
/// How far around the line through the fingers' frame and tips their pads reach (m), for that test.
const FINGER_REACH: f64 = 0.05;
/// How near its faces the closing pads must come for an object to be held (m).
const GRIP_CONTACT: f64 = 0.002;

/// An object on the desk touches everything; a held one nothing (moved by the hand with unbounded force,
/// it shoved the drawer shut and dragged its neighbours across the desk, where PyBullet's friction grasp
/// slips).
const OBJECTS: Group = Group::GROUP_2;
const SCENE: InteractionGroups = InteractionGroups::new(Group::GROUP_1, Group::ALL, InteractionTestMode::And);
const HAND: InteractionGroups = InteractionGroups::new(Group::GROUP_3, Group::ALL, InteractionTestMode::And);
const LOOSE: InteractionGroups = InteractionGroups::new(OBJECTS, Group::ALL, InteractionTestMode::And);
const HELD: InteractionGroups = InteractionGroups::new(OBJECTS, Group::NONE, InteractionTestMode::And);

/// The whole office.
pub struct OfficeSim {
    world: PhysicsWorld,
    arm: WidowX,
    q: [f64; JOINTS],
    /// The joints' velocities (rad/s), where their acceleration is limited.
    qd: [f64; JOINTS],
    finger: f64,
    open: bool,
    objects: [RigidBodyHandle; 7],
    object_colliders: [ColliderHandle; 7],
    fingers: [RigidBodyHandle; 2],
    drawer: RigidBodyHandle,
    /// The object held and its pose in the fingers' frame.
    held: Option<(usize, Pose)>,
    /// The organisers' thin walls, where a fast hand is stepped finely: the fixed ones' bounds (tray,
    /// box, the drawer's frame) and the sliding drawer's colliders.
    fixed_walls: Vec<Aabb>,
    drawer_walls: Vec<ColliderHandle>,
}

fn cuboid_at(half: [f64; 3], at: [f64; 3]) -> ColliderBuilder {
    ColliderBuilder::cuboid(half[0], half[1], half[2]).translation(Vector::new(at[0], at[1], at[2])).friction(0.8).collision_groups(SCENE)
}

/// An open-topped square box: floor of `thickness` at `floor_z` (its top), walls up to `top`.
fn open_box(centre: [f64; 2], half: f64, floor_z: f64, top: f64, thickness: f64) -> Vec<ColliderBuilder> {
    let [x, y] = centre;
    let wall_half = (top - floor_z) / 2.0;
    let wz = floor_z + wall_half;
    vec![
        cuboid_at([half, half, thickness / 2.0], [x, y, floor_z - thickness / 2.0]),
        cuboid_at([thickness / 2.0, half, wall_half], [x - half, y, wz]),
        cuboid_at([thickness / 2.0, half, wall_half], [x + half, y, wz]),
        cuboid_at([half, thickness / 2.0, wall_half], [x, y - half, wz]),
        cuboid_at([half, thickness / 2.0, wall_half], [x, y + half, wz]),
    ]
}

impl OfficeSim {
    /// A fresh office: the arm at its reset pose with the gripper open, the drawer closed, the objects
    /// on the desk at `object_xy` in their spawn orientation (turned π about z), settled.
    pub fn new(object_xy: &[[f64; 2]; 7]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -10.0);
        world.integration_parameters.dt = PHYSICS_DT;
        world.integration_parameters.length_unit = LENGTH_UNIT;
        world.insert_collider(cuboid_at([1.0, 1.0, 0.06], [0.65, 0.05, DESK_TOP - 0.06]), None);
        let (mut fixed_walls, mut drawer_walls) = (Vec::new(), Vec::new());
        let (tray, tray_half, tray_wall) = TRAY;
        for c in open_box([tray[0], tray[1]], tray_half, tray[2] + 0.003, tray[2] + tray_wall, 0.006) {
            fixed_walls.push(world.insert_collider(c, None));
        }
        let (bx, box_half) = CONTAINER;
        for c in open_box([bx[0], bx[1]], box_half, bx[2] - 0.014, bx[2] + 0.035, 0.007) {
            fixed_walls.push(world.insert_collider(c, None));
        }
        // The drawer's frame: top slab, back wall (−x) and side walls, fixed.
        let frame = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(DRAWER_CLOSED[0], 0.0, -0.35)));
        let [fx, fy] = DRAWER_FRAME_HALF;
        for (half, at) in [
            ([fx, fy, 0.005], [0.0, 0.0, DRAWER_FRAME_TOP]),
            ([0.0025, fy, DRAWER_FRAME_WALL_HALF], [-fx, 0.0, 0.0]),
            ([fx, 0.0025, DRAWER_FRAME_WALL_HALF], [0.0, -fy, 0.0]),
            ([fx, 0.0025, DRAWER_FRAME_WALL_HALF], [0.0, fy, 0.0]),
        ] {
            fixed_walls.push(world.insert_collider(cuboid_at(half, at), Some(frame)));
        }
        // The sliding box: floor, four walls, the handle bar and its two plates.
        let drawer = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(DRAWER_CLOSED[0], DRAWER_CLOSED[1], DRAWER_CLOSED[2]))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, DRAWER_MASS, Vector::splat(DRAWER_INERTIA)))
                .can_sleep(true),
        );
        let [dx, dy] = DRAWER_HALF;
        let [floor_x, floor_y] = DRAWER_FLOOR_HALF;
        let wall_half = (DRAWER_WALL_TOP - DRAWER_FLOOR + 0.01) / 2.0;
        let wz = DRAWER_WALL_TOP - wall_half;
        for (half, at) in [
            ([floor_x, floor_y, 0.005], [0.0, 0.0, DRAWER_FLOOR - 0.005]),
            ([0.0025, dy, wall_half], [-dx, 0.0, wz]),
            ([0.0025, dy, wall_half], [dx, 0.0, wz]),
            ([dx, 0.0025, wall_half], [0.0, -dy, wz]),
            ([dx, 0.0025, wall_half], [0.0, dy, wz]),
            ([0.03, 0.0025, 0.009], [HANDLE_PLATE_X, -0.065, HANDLE_OFFSET[2]]),
            ([0.03, 0.0025, 0.009], [HANDLE_PLATE_X, 0.065, HANDLE_OFFSET[2]]),
        ] {
            drawer_walls.push(world.insert_collider(cuboid_at(half, at).density(0.0), Some(drawer)));
        }
        let handle = ColliderBuilder::capsule_y(HANDLE_HALF_LENGTH, HANDLE_RADIUS)
            .translation(Vector::new(HANDLE_OFFSET[0], HANDLE_OFFSET[1], HANDLE_OFFSET[2]))
            .friction(0.8)
            .density(0.0)
            .collision_groups(SCENE);
        drawer_walls.push(world.insert_collider(handle, Some(drawer)));
        let fixed_walls = fixed_walls.into_iter().map(|c| world.colliders[c].compute_aabb()).collect();
        let slide = PrismaticJointBuilder::new(Vector::X)
            .local_anchor1(Vector::new(0.0, 0.0, DRAWER_CLOSED[2] + 0.35))
            .local_anchor2(Vector::ZERO)
            .limits([0.0, DRAWER_TRAVEL])
            // roboverse's `slide_drawer` leaves a velocity motor on the slide holding it at rest with
            // force 5: the drawer's friction.
            .motor_velocity(0.0, 1.0e4)
            .motor_max_force(DRAWER_HOLD)
            .motor_model(MotorModel::ForceBased)
            .contacts_enabled(false);
        world.insert_impulse_joint(frame, drawer, slide);
        let objects = std::array::from_fn(|i| {
            let hull = object_hull(i);
            let at = Vector::new(object_xy[i][0], object_xy[i][1], DESK_TOP - object_bounds(i).0[2]);
            let body = RigidBodyBuilder::dynamic()
                .translation(at)
                .rotation(Vector::new(0.0, 0.0, std::f64::consts::PI))
                .can_sleep(true)
                .ccd_enabled(true);
            let points: Vec<Vector> = hull.vertices.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
            let collider = ColliderBuilder::convex_hull(&points).expect("the exported hulls are convex hulls of 3-D meshes");
            world.insert(body, collider.mass(hull.mass).friction(0.8).collision_groups(LOOSE))
        });
        let (objects, object_colliders) = (objects.map(|(b, _)| b), objects.map(|(_, c)| c));
        let fingers = [1.0, -1.0].map(|side: f64| {
            let centre = side * (FINGER_OPEN - FINGER_INNER + FINGER_THICKNESS / 2.0);
            let collider = ColliderBuilder::cuboid((FINGER_X[1] - FINGER_X[0]) / 2.0, FINGER_THICKNESS / 2.0, FINGER_HALF_WIDTH)
                .translation(Vector::new((FINGER_X[0] + FINGER_X[1]) / 2.0, centre - side * FINGER_OPEN, 0.0))
                .friction(0.8)
                .collision_groups(HAND);
            world.insert(RigidBodyBuilder::kinematic_position_based(), collider).0
        });
        let mut sim = OfficeSim {
            world,
            arm: WidowX::new(),
            q: RESET_Q,
            qd: [0.0; JOINTS],
            finger: FINGER_OPEN,
            open: true,
            objects,
            object_colliders,
            fingers,
            drawer,
            held: None,
            fixed_walls,
            drawer_walls,
        };
        sim.place_fingers(&RESET_Q, FINGER_OPEN, true);
        // roboverse lets the objects settle on the desk as it loads them (the shed tips off its hull's nub).
        for _ in 0..SETTLE_STEPS {
            sim.world.step();
        }
        sim
    }

    /// The arm's kinematics.
    pub fn arm(&self) -> &WidowX {
        &self.arm
    }

    /// The arm's joint angles.
    pub fn q(&self) -> &[f64; JOINTS] {
        &self.q
    }

    /// The left finger's slide (the right one is its negative).
    pub fn finger(&self) -> f64 {
        self.finger
    }

    /// Whether the gripper was last told to open.
    pub fn gripper_open(&self) -> bool {
        self.open
    }

    /// The object held, if any.
    pub fn held(&self) -> Option<usize> {
        self.held.map(|(i, _)| i)
    }

    /// The end effector's world pose.
    pub fn end_effector(&self) -> Pose {
        self.arm.end_effector(&self.q)
    }

    /// Object `i`'s world pose.
    pub fn object(&self, i: usize) -> Pose {
        *self.world.bodies[self.objects[i]].position()
    }

    /// The sliding box's origin.
    pub fn drawer_position(&self) -> Vector {
        self.world.bodies[self.drawer].translation()
    }

    /// The handle bar's centre.
    pub fn handle_position(&self) -> Vector {
        self.drawer_position() + Vector::new(HANDLE_OFFSET[0], HANDLE_OFFSET[1], HANDLE_OFFSET[2])
    }

    /// How far the drawer is open, 0 (closed) to 1 (its full travel).
    pub fn drawer_opening(&self) -> f64 {
        (self.drawer_position().x - DRAWER_CLOSED[0]) / DRAWER_TRAVEL
    }

    /// Moves the finger bodies (and a held object) to the arm at `q` with the fingers at `finger`: at once
    /// (`teleport`, at reset) or as the kinematic target of the next physics step.
    fn place_fingers(&mut self, q: &[f64; JOINTS], finger: f64, teleport: bool) {
        let frame = self.arm.fingers(q);
        for (k, side) in [1.0, -1.0].into_iter().enumerate() {
            let pose = frame * Pose::from_translation(Vector::new(0.0, side * finger, 0.0));
            let body = &mut self.world.bodies[self.fingers[k]];
            if teleport { body.set_position(pose, true) } else { body.set_next_kinematic_position(pose) }
        }
        if let Some((i, rel)) = self.held {
            self.world.bodies[self.objects[i]].set_next_kinematic_position(frame * rel);
        }
    }

    /// How far the fingers' tips move from the arm at `from` to the arm at `to` (m), where they pass near
    /// a thin wall; 0 elsewhere.
    fn hand_travel_near_walls(&self, from: &[f64; JOINTS], to: &[f64; JOINTS]) -> f64 {
        let (a, b) = (self.arm.fingers(from), self.arm.fingers(to));
        let ends = [Vector::ZERO, Vector::new(FINGER_X[1], 0.0, 0.0)];
        let swept = Aabb::from_points(ends.iter().flat_map(|p| [a * *p, b * *p])).loosened(FINGER_REACH);
        let near = self.fixed_walls.iter().any(|w| w.intersects(&swept))
            || self.drawer_walls.iter().any(|&c| self.world.colliders[c].compute_aabb().intersects(&swept));
        if !near {
            return 0.0;
        }
        ends.iter().map(|p| (b * *p - a * *p).length()).fold(0.0, f64::max)
    }

    /// Object `i`'s bounds in the fingers' frame when it sits at `rel` there.
    fn bounds_in_fingers(&self, i: usize, rel: &Pose) -> Aabb {
        self.world.colliders[self.object_colliders[i]].shape().compute_aabb(rel)
    }

    /// The object between the open fingers, if any: its centre between their inner faces and its body
    /// overlapping their length and width; of several, the one whose centre is nearest the pads' middle.
    fn between_fingers(&self) -> Option<(usize, Pose)> {
        let frame = self.arm.fingers(&self.q);
        let gap = self.finger - FINGER_INNER;
        (0..7)
            .filter_map(|i| {
                let rel = frame.inverse() * self.object(i);
                let b = self.bounds_in_fingers(i, &rel);
                let p = rel.translation;
                let inside = p.y.abs() < gap
                    && b.mins.x < FINGER_X[1]
                    && b.maxs.x > FINGER_X[0]
                    && b.mins.z < FINGER_HALF_WIDTH
                    && b.maxs.z > -FINGER_HALF_WIDTH;
                let off_middle = Vector::new(p.x - (FINGER_X[0] + FINGER_X[1]) / 2.0, p.y, p.z).length();
                inside.then_some((off_middle, i, rel))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i, rel)| (i, rel))
    }

    /// How far each finger closes on object `i` held at `rel`: its half extent along the fingers' slide.
    fn grip_width(&self, i: usize, rel: &Pose) -> f64 {
        let b = self.bounds_in_fingers(i, &Pose::from_rotation(rel.rotation));
        (b.half_extents().y + FINGER_INNER).clamp(FINGER_CLOSED, FINGER_OPEN)
    }

    /// One env step: `substeps` physics steps in which each joint heads for `q_target` at `gain` of
    /// its error per step — at once, or (with `acceleration`, rad/s²) changing its velocity by at most
    /// that much per second, as PyBullet's force-limited position motors do — and the fingers move
    /// toward open or closed at `gain`; while they close, the object both pads reach is held (the
    /// fingers stop on it); opening lets it go.
    pub fn step(&mut self, q_target: &[f64; JOINTS], open: bool, substeps: usize, gain: f64, acceleration: Option<[f64; JOINTS]>) {
        let opening = open && !self.open;
        self.open = open;
        if opening && let Some((i, _)) = self.held.take() {
            let body = &mut self.world.bodies[self.objects[i]];
            body.set_body_type(RigidBodyType::Dynamic, true);
            body.set_linvel(Vector::ZERO, true);
            body.set_angvel(Vector::ZERO, true);
            self.world.colliders[self.object_colliders[i]].set_collision_groups(LOOSE);
        }
        for _ in 0..substeps {
            if !self.open && self.held.is_none() {
                self.hold_what_the_pads_reach();
            }
            let finger_target = match (self.open, self.held) {
                (true, _) => FINGER_OPEN,
                (false, None) => FINGER_CLOSED,
                (false, Some((i, rel))) => self.grip_width(i, &rel),
            };
            let (q0, finger0) = (self.q, self.finger);
            for k in 0..JOINTS {
                let wanted = gain * (q_target[k] - self.q[k]) / PHYSICS_DT;
                self.qd[k] = match acceleration {
                    Some(a) => self.qd[k] + (wanted - self.qd[k]).clamp(-a[k] * PHYSICS_DT, a[k] * PHYSICS_DT),
                    None => wanted,
                };
                self.q[k] += self.qd[k] * PHYSICS_DT;
            }
            self.finger += gain * (finger_target - self.finger);
            // A fast hand near a thin wall is moved in shorter physics steps, so that no step carries
            // it further than `MAX_HAND_TRAVEL`: one 1/240 s step of a 10 cm/step hand otherwise
            // passes its fingers through the drawer's 5 mm walls.
            let pieces = (self.hand_travel_near_walls(&q0, &self.q) / MAX_HAND_TRAVEL).ceil().max(1.0) as usize;
            self.world.integration_parameters.dt = PHYSICS_DT / pieces as f64;
            for piece in 1..=pieces {
                let s = piece as f64 / pieces as f64;
                let q: [f64; JOINTS] = std::array::from_fn(|k| q0[k] + s * (self.q[k] - q0[k]));
                self.place_fingers(&q, finger0 + s * (self.finger - finger0), false);
                self.world.step();
            }
            self.world.integration_parameters.dt = PHYSICS_DT;
        }
    }

    /// While the fingers close on nothing: the object between them that both pads have reached (the
    /// slide within `GRIP_CONTACT` of its half width) becomes held, where it is.
    fn hold_what_the_pads_reach(&mut self) {
        if let Some((i, rel)) = self.between_fingers()
            && self.finger <= self.grip_width(i, &rel) + GRIP_CONTACT
        {
            self.world.bodies[self.objects[i]].set_body_type(RigidBodyType::KinematicPositionBased, true);
            self.world.colliders[self.object_colliders[i]].set_collision_groups(HELD);
            self.held = Some((i, rel));
        }
    }
}
