//! The point mass on rapier3d: MuJoCo's implicit-damping Euler velocity update, rapier's integration and wall contacts.

use rapier3d_f64::prelude::*;

use super::config::Maze2dConfig;
use crate::grid::WallBlock;

/// Half-height of the wall boxes (D4RL's `size=[0.5, 0.5, 0.2]`).
const WALL_HALF_HEIGHT: f64 = 0.2;

/// MuJoCo's Euler step of one slide joint pair with implicit damping, in free space:
/// `v ← clip(v, ±vclip)`, `v' = (m·v + dt·gear·a) / (m + dt·damping)`, `p' = p + dt·v'`.
/// `a` must already be clipped to [-1, 1]. This is the reference the rapier world is tested against.
pub fn free_space_step(cfg: &Maze2dConfig, p: [f64; 2], v: [f64; 2], a: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let v_next = damped_velocity(cfg, cfg.mass(), v, a);
    ([p[0] + cfg.dt * v_next[0], p[1] + cfg.dt * v_next[1]], v_next)
}

/// The largest speed a step can produce: the clipped speed plus a full push, damped.
pub fn max_speed(cfg: &Maze2dConfig) -> f64 {
    let m = cfg.mass();
    (m * cfg.velocity_clip + cfg.dt * cfg.gear) / (m + cfg.dt * cfg.joint_damping) * std::f64::consts::SQRT_2
}

fn damped_velocity(cfg: &Maze2dConfig, mass: f64, v: [f64; 2], a: [f64; 2]) -> [f64; 2] {
    let denom = mass + cfg.dt * cfg.joint_damping;
    let axis = |v: f64, a: f64| (mass * v.clamp(-cfg.velocity_clip, cfg.velocity_clip) + cfg.dt * cfg.gear * a) / denom;
    [axis(v[0], a[0]), axis(v[1], a[1])]
}

/// One rapier world holding the maze walls and the ball.
///
/// Each step hands rapier the damped velocity v' (no force, no rapier damping, one solver
/// iteration); rapier moves the ball by dt·v' and resolves the frictionless, inelastic wall contacts.
pub struct PointMass {
    world: PhysicsWorld,
    ball: RigidBodyHandle,
    mass: f64,
}

impl PointMass {
    /// Builds a fresh world (so no contact cache survives from an earlier episode) with the ball at `pos`.
    pub fn new(cfg: &Maze2dConfig, walls: &[WallBlock], pos: [f64; 2], vel: [f64; 2]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        let ip = &mut world.integration_parameters;
        ip.dt = cfg.dt;
        ip.num_solver_iterations = 1;
        // Speculative contacts must see a wall one full step ahead: at the top speed the ball moves
        // ~0.052 per step, beyond rapier's default 0.02, and would otherwise sink ~0.02 into walls.
        ip.normalized_prediction_distance = 2.0 * max_speed(cfg) * cfg.dt / ip.length_unit;
        let off = cfg.coordinate_offset;
        for b in walls {
            let centre =
                Vector::new(b.row as f64 + (b.rows as f64 - 1.0) / 2.0 - off, b.col as f64 + (b.cols as f64 - 1.0) / 2.0 - off, 0.0);
            let collider = ColliderBuilder::cuboid(b.rows as f64 / 2.0, b.cols as f64 / 2.0, WALL_HALF_HEIGHT)
                .translation(centre)
                .friction(0.0)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .restitution(0.0)
                .restitution_combine_rule(CoefficientCombineRule::Min);
            world.insert_collider(collider, None);
        }
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(pos[0], pos[1], 0.0))
            .linvel(Vector::new(vel[0], vel[1], 0.0))
            .locked_axes(LockedAxes::TRANSLATION_LOCKED_Z | LockedAxes::ROTATION_LOCKED)
            .can_sleep(false);
        let ball = ColliderBuilder::ball(cfg.ball_radius).density(cfg.density).friction(0.0).restitution(0.0);
        let (ball, _) = world.insert(body, ball);
        let mass = world.bodies[ball].mass();
        PointMass { world, ball, mass }
    }

    /// Mass of the ball as rapier computed it from the collider (equals `Maze2dConfig::mass`).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// One env step with an action already clipped to [-1, 1].
    ///
    /// After integrating, rapier also trims the velocity toward a wall that its speculative
    /// contact sees ahead, although nothing touched yet. MuJoCo has no such look-ahead, so along
    /// each axis the ball moved freely on, the velocity is put back to v'; where a contact did act
    /// (the position differs from p + dt·v'), rapier's post-contact velocity stands.
    pub fn step(&mut self, cfg: &Maze2dConfig, a: [f64; 2]) {
        let (p, v) = (self.position(), self.velocity());
        let v_next = damped_velocity(cfg, self.mass, v, a);
        self.world.bodies[self.ball].set_linvel(Vector::new(v_next[0], v_next[1], 0.0), true);
        self.world.step();
        let q = self.position();
        let mut out = self.velocity();
        for k in 0..2 {
            if (q[k] - (p[k] + cfg.dt * v_next[k])).abs() <= 1e-12 * (1.0 + p[k].abs()) {
                out[k] = v_next[k];
            }
        }
        self.world.bodies[self.ball].set_linvel(Vector::new(out[0], out[1], 0.0), false);
    }

    /// Position (x, y) in state coordinates.
    pub fn position(&self) -> [f64; 2] {
        let t = self.world.bodies[self.ball].translation();
        [t.x, t.y]
    }

    /// Velocity (vx, vy).
    pub fn velocity(&self) -> [f64; 2] {
        let v = self.world.bodies[self.ball].linvel();
        [v.x, v.y]
    }
}
