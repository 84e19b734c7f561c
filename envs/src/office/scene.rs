//! The office's fixed geometry in roboverse's world frame: the desk top, the seven objects' hulls and spawn areas, the tray, the open box, the drawer and its handle, the static desk objects, the pick and place thresholds.

use super::object_hulls::{OBJECT_HULLS, ObjectHull};
use super::tasks::Organiser;

/// The desk's top surface (`officedesk` at z −0.46, its 0.12 m collision slab).
pub const DESK_TOP: f64 = -0.40;

/// Which of `OBJECT_HULLS` each of the seven objects is, in the observation's order (eraser, shed,
/// pepsi bottle, gatorade, eraser 2, shed 2, pepsi bottle 2).
pub const OBJECT_KINDS: [usize; 7] = [0, 1, 2, 3, 0, 1, 2];

/// Object `i`'s collision hull: the fork's mesh as roboverse scales it (`object_hulls.rs`).
pub fn object_hull(i: usize) -> &'static ObjectHull {
    &OBJECT_HULLS[OBJECT_KINDS[i]]
}

/// Object `i`'s bounds about its origin as the env spawns it, turned π about z (lying along y): lowest
/// and highest corner (m). Its origin rests `−low z` above the desk.
pub fn object_bounds(i: usize) -> ([f64; 3], [f64; 3]) {
    let v = object_hull(i).vertices;
    let (mut low, mut high) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in v {
        for (k, x) in [-p[0], -p[1], p[2]].into_iter().enumerate() {
            low[k] = low[k].min(x);
            high[k] = high[k].max(x);
        }
    }
    (low, high)
}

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
