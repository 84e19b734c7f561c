//! The office's fixed geometry in roboverse's world frame: the desk top, the seven objects' primitive stand-ins and spawn areas, the tray, the open box, the drawer and its handle, the static desk objects, the pick and place thresholds.

use super::tasks::Organiser;

/// The desk's top surface (`officedesk` at z −0.46, its 0.12 m collision slab).
pub const DESK_TOP: f64 = -0.40;

/// An object's primitive stand-in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Half extents (x, y, z).
    Cuboid([f64; 3]),
    /// A cylinder lying along y: radius, half length.
    Cylinder(f64, f64),
}

impl Shape {
    /// Half its height: where its centre rests above the desk.
    pub fn half_height(self) -> f64 {
        match self {
            Shape::Cuboid(h) => h[2],
            Shape::Cylinder(r, _) => r,
        }
    }

    /// Half its width in x and y (for the picture and the grasp test).
    pub fn half_width(self) -> [f64; 2] {
        match self {
            Shape::Cuboid(h) => [h[0], h[1]],
            Shape::Cylinder(r, h) => [r, h],
        }
    }
}

/// The seven objects, in the observation's order: shape and mass (kg), all lying along y as the env
/// spawns them (turned π about z). The eraser is measured from `eraser.obj` at its URDF's mesh scale and
/// the env's 0.8 (2.25 × 6.49 × 1.89 cm, 0.2 kg). The others are ShapeNet meshes (0.05 kg): their
/// sizes are the fork's bounding boxes (`model_normalized.json`) brought to a unit diagonal, times
/// `SHAPENET_SCALE` 0.5, the env's 0.8 and the fork's per-model `path_scaling_map` — the shed 2.6 ×
/// 5.4 × 4.7 cm (a box), the pepsi bottle 3.3 cm thick and 8.9 cm long, the gatorade 2.8 and 8.4 (cylinders).
pub const OBJECT_SHAPES: [(Shape, f64); 7] = [
    (Shape::Cuboid([0.01125, 0.03245, 0.00945]), 0.2),
    (Shape::Cuboid([0.013, 0.027, 0.0235]), 0.05),
    (Shape::Cylinder(0.0163, 0.0443), 0.05),
    (Shape::Cylinder(0.0142, 0.0422), 0.05),
    (Shape::Cuboid([0.01125, 0.03245, 0.00945]), 0.2),
    (Shape::Cuboid([0.013, 0.027, 0.0235]), 0.05),
    (Shape::Cylinder(0.0163, 0.0443), 0.05),
];

/// The spawn areas (x, y low and high) and how many objects each takes (roboverse's upper left, upper
/// middle and lower right), the objects at least `SPAWN_SPACING` apart within an area.
pub const SPAWN_AREAS: [([f64; 2], [f64; 2], usize); 3] =
    [([0.75, -0.15], [0.85, -0.10], 2), ([0.40, -0.27], [0.56, -0.13], 3), ([0.32, 0.12], [0.40, 0.19], 2)];
pub const SPAWN_SPACING: f64 = 0.09;

/// The tray (`tray.urdf` × 0.3): centre of its floor, half width, wall height.
pub const TRAY: ([f64; 3], f64, f64) = ([0.26, -0.2, -0.39], 0.089, 0.04);
/// The open box (`box_open_colored.urdf` × 0.14 at (0.7, −0.3, −0.35)): its origin, half width, floor
/// centre below the origin and wall half height.
pub const CONTAINER: ([f64; 3], f64) = ([0.7, -0.3, -0.35], 0.07);

/// The drawer (`drawer_tableclean.urdf` × 0.1 at (0.1, 0, −0.35), turned 90°): it slides along +x by up
/// to `DRAWER_TRAVEL`; the sliding box's origin when closed, its walls' half extents, its floor's top
/// and half extents, its walls' top (the URDF's walls reach 0.07 below the origin too, into the desk:
/// ours stop at the floor), the handle's offset from the box's origin and the handle bar's radius and
/// half length (along y), the handle plates' x.
pub const DRAWER_CLOSED: [f64; 3] = [0.1, 0.0, -0.36];
pub const DRAWER_TRAVEL: f64 = 0.125;
pub const DRAWER_HALF: [f64; 2] = [0.06, 0.07];
pub const DRAWER_FLOOR: f64 = -0.015;
pub const DRAWER_FLOOR_HALF: [f64; 2] = [0.07, 0.075];
pub const DRAWER_WALL_TOP: f64 = 0.07;
pub const HANDLE_OFFSET: [f64; 3] = [0.12, 0.0, 0.003];
pub const HANDLE_RADIUS: f64 = 0.006;
pub const HANDLE_HALF_LENGTH: f64 = 0.07;
pub const HANDLE_PLATE_X: f64 = 0.083;
/// The drawer's fixed frame: its top slab's centre above the frame origin (0.1, 0, −0.35), half extents,
/// its side and back walls' half height about the origin.
pub const DRAWER_FRAME_TOP: f64 = 0.07;
pub const DRAWER_FRAME_HALF: [f64; 2] = [0.065, 0.075];
pub const DRAWER_FRAME_WALL_HALF: f64 = 0.03;

/// The drawer's opened fraction above which it counts as open, and below which as closed.
pub const DRAWER_OPENED: f64 = 0.75;
pub const DRAWER_CLOSED_BELOW: f64 = 0.4;

/// Pick: the object's centre above this height within `PICK_RADIUS` of the end effector.
pub const PICK_HEIGHT: f64 = -0.3;
pub const PICK_RADIUS: f64 = 0.25;
/// Place: the object's centre below this height within `PLACE_RADIUS` (in x, y) of the target point.
pub const PLACE_HEIGHT: f64 = -0.3;
pub const PLACE_RADIUS: f64 = 0.1;

/// The end effector's workspace box (roboverse's `ee_pos_low`, `ee_pos_high`).
pub const EE_LOW: [f64; 3] = [0.2, -0.3, -0.34];
pub const EE_HIGH: [f64; 3] = [1.2, 0.5, -0.1];

/// The monitor's and the lamp's poses (position, quaternion x, y, z, w), constant in the observation.
pub const DESK_OBJECTS: [[f64; 7]; 2] =
    [[0.42, -0.4, -0.42, 0.0, 0.0, 1.0, 0.0], [0.07, -0.37, -0.4, 0.0, 0.0, 0.965_925_826_289_068_3, 0.258_819_045_102_520_8]];

/// Where an object put in `organiser` must come down (x, y; roboverse's target positions: the tray's
/// and the box's origins, the open drawer's inside at (0.22, 0)).
pub fn target_point(organiser: Organiser) -> [f64; 2] {
    match organiser {
        Organiser::Tray => [TRAY.0[0], TRAY.0[1]],
        Organiser::Container => [CONTAINER.0[0], CONTAINER.0[1]],
        Organiser::Drawer => [DRAWER_CLOSED[0] + 0.12, 0.0],
    }
}
