//! MuJoCo's soft joint limit (`solref`, `solimp`) as a rapier multibody integrates it: an implicit spring and damper on the violating DoF plus an explicit force, per step.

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
