//! The equations of motion: paper Eqs 1-9 with the corrections of `shared/paper/NOTES.md`
//! (items 1-6), on 14 degrees of freedom (see [`crate::dof`]).
//!
//! Each bearing has an inner race (with its shaft end), an outer race and a pedestal. The
//! reflector rotor is a rigid body: its centre (x_r, y_r) translates and it tilts by yaw and
//! pitch about that centre, with the rotational inertia J of the reflector. Each shaft half is
//! one spring and one damper between its inner race and the rotor's end point at
//! (x_r -/+ (L/2) yaw, y_r -/+ (L/2) pitch) (NOTES item 2): so a rigid tilt of the two ends costs
//! no force, and the static load sharing follows moment balance - with the centre of mass at
//! mid-span each bearing carries half the rotor's weight whatever the wear of one of them.
//!
//! The gyroscopic coupling of the spinning reflector (polar inertia times shaft speed times tilt
//! rate) is left out, as the paper's Jeffcott rotor leaves it out: an elevation axis in service
//! turns at a few r/min, where it is negligible.

use crate::contact::{Lanes, Profile, Raceway, WearTrack, Window, LANES};
use crate::dof::{
    axial_sign, bearing, bearing_dofs, INNER_X, INNER_Y, NDOF, NSTATE, OUTER_X, OUTER_Y,
    PEDESTAL_Y, ROTOR_PITCH, ROTOR_X, ROTOR_Y, ROTOR_YAW,
};
use crate::params::{defect_drop, defect_extent, Case, Race};
use std::f64::consts::TAU;

pub type State = [f64; NSTATE];

/// The equations of motion of one case, ready to evaluate. Everything the step needs is
/// precomputed here, so that the step allocates nothing.
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) n_balls: usize,
    /// cos and sin of 2 pi j / Z.
    pub(crate) ball_cos: Vec<f64>,
    pub(crate) ball_sin: Vec<f64>,
    /// The same in lane groups of four balls (see `contact::sum_balls`), zero past the last
    /// ball, and the extra clearance of each lane: 0 for a ball, infinite past the last one.
    pub(crate) ball_cos4: Vec<Lanes>,
    pub(crate) ball_sin4: Vec<Lanes>,
    pub(crate) pad4: Vec<Lanes>,
    /// Each ball's angle from ball 0, 2 pi j / Z, in lane groups (NaN past the last ball).
    pub(crate) ball_angle4: Vec<Lanes>,
    /// Whether the processor has AVX2: the ball sums then run in its vectors (same results).
    #[cfg(target_arch = "x86_64")]
    pub(crate) avx2: bool,
    pub(crate) ball_spacing: f64,
    pub(crate) clearance: f64,
    pub(crate) k_b: f64,
    pub(crate) exponent: f64,
    pub(crate) three_halves: bool,
    cage_speed: f64,
    cage_phase: [f64; 2],
    pub(crate) shaft_speed: f64,
    unbalance_phase: f64,
    unbalance_force: f64,
    // Structure.
    m_in: f64,
    m_out: f64,
    m_ped: f64,
    m_rot: f64,
    half_span: f64,
    k_s: f64,
    c_s: f64,
    k_o: f64,
    c_o: f64,
    k_p: f64,
    c_p: f64,
    c_r: f64,
    c_tilt: f64,
    g: f64,
    inv_mass: [f64; NDOF],
    pub(crate) raceways: [Raceway; 2],
}

/// cos and sin of the cage angle and the unbalance phase at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    pub cage_cos: [f64; 2],
    pub cage_sin: [f64; 2],
    pub unb_cos: f64,
    pub unb_sin: f64,
}

impl Phase {
    /// This phase rotated by `by` (complex multiplication of both unit phasors).
    #[inline]
    pub fn rotate(&self, by: &Phase) -> Phase {
        Phase {
            cage_cos: [0, 1]
                .map(|k| self.cage_cos[k] * by.cage_cos[k] - self.cage_sin[k] * by.cage_sin[k]),
            cage_sin: [0, 1]
                .map(|k| self.cage_sin[k] * by.cage_cos[k] + self.cage_cos[k] * by.cage_sin[k]),
            unb_cos: self.unb_cos * by.unb_cos - self.unb_sin * by.unb_sin,
            unb_sin: self.unb_sin * by.unb_cos + self.unb_cos * by.unb_sin,
        }
    }
}

/// The wear of no bearing: what the healthy paths pass for the tracks.
pub const UNWORN: [WearTrack; 2] = [WearTrack::EMPTY, WearTrack::EMPTY];

impl Model {
    pub fn new(case: &Case) -> Model {
        let b = &case.bearing;
        let s = &case.structure;
        let o = &case.operation;
        let z = b.n_balls;
        let spacing = TAU / z as f64;
        let ball_cos: Vec<f64> = (0..z).map(|j| (spacing * j as f64).cos()).collect();
        let ball_sin: Vec<f64> = (0..z).map(|j| (spacing * j as f64).sin()).collect();
        let groups = z.div_ceil(LANES);
        let (mut ball_cos4, mut ball_sin4) =
            (vec![[0.0; LANES]; groups], vec![[0.0; LANES]; groups]);
        let mut pad4 = vec![[f64::INFINITY; LANES]; groups];
        let mut ball_angle4 = vec![[f64::NAN; LANES]; groups];
        for j in 0..z {
            ball_angle4[j / LANES][j % LANES] = spacing * j as f64;
            ball_cos4[j / LANES][j % LANES] = ball_cos[j];
            ball_sin4[j / LANES][j % LANES] = ball_sin[j];
            pad4[j / LANES][j % LANES] = 0.0;
        }
        // Eq (7) with the contact angle (NOTES item 4): outer race fixed, the cage turns at
        // (1 - gamma) omega_s / 2, slowed by the slip fraction.
        let cage_speed = 0.5 * (1.0 - b.gamma()) * o.shaft_speed * (1.0 - o.slip);
        let mut raceways = [Raceway::default(), Raceway::default()];
        for f in &case.faults {
            let radius = match f.race {
                Race::Inner => b.inner_race_radius(),
                Race::Outer => b.outer_race_radius(),
            };
            let extent = defect_extent(f.width, radius);
            let speed = match f.race {
                Race::Inner => o.shaft_speed,
                Race::Outer => 0.0,
            };
            raceways[f.side as usize].windows.push(Window {
                start: f.angle - 0.5 * extent,
                speed,
                extent,
                drop: defect_drop(b, f),
            });
        }
        for (side, w) in case.wear.iter().enumerate() {
            let r = &mut raceways[side];
            r.inner_uniform = w.inner_depth;
            // A profile that is zero everywhere (the unworn side of a one-sided wear case) is
            // no profile: that bearing runs the unworn loop, with the same result bit for bit.
            for (profile, depths) in [
                (&mut r.inner_profile, &w.inner_profile),
                (&mut r.outer_profile, &w.outer_depth),
            ] {
                let p = Profile::new(depths);
                if !p.is_zero() {
                    *profile = p;
                }
            }
        }
        let half_span = 0.5 * s.support_distance;
        let mut inv_mass = [0.0; NDOF];
        for side in 0..2 {
            let i = bearing(side);
            inv_mass[i + INNER_X] = 1.0 / s.inner_mass;
            inv_mass[i + INNER_Y] = 1.0 / s.inner_mass;
            inv_mass[i + OUTER_X] = 1.0 / s.outer_mass;
            inv_mass[i + OUTER_Y] = 1.0 / s.outer_mass;
            inv_mass[i + PEDESTAL_Y] = 1.0 / s.pedestal_mass;
        }
        inv_mass[ROTOR_X] = 1.0 / s.rotor_mass;
        inv_mass[ROTOR_Y] = 1.0 / s.rotor_mass;
        inv_mass[ROTOR_YAW] = 1.0 / s.rotor_tilt_inertia;
        inv_mass[ROTOR_PITCH] = 1.0 / s.rotor_tilt_inertia;
        Model {
            n_balls: z,
            ball_cos,
            ball_sin,
            ball_cos4,
            ball_sin4,
            pad4,
            ball_angle4,
            #[cfg(target_arch = "x86_64")]
            avx2: std::is_x86_feature_detected!("avx2"),
            ball_spacing: spacing,
            clearance: b.clearance,
            k_b: b.contact_stiffness,
            exponent: b.contact_exponent,
            three_halves: (b.contact_exponent - 1.5).abs() < 1e-12,
            cage_speed,
            cage_phase: [o.cage_phase, o.cage_phase_right],
            shaft_speed: o.shaft_speed,
            unbalance_phase: o.unbalance_phase,
            unbalance_force: s.rotor_mass * s.unbalance_eccentricity * o.shaft_speed.powi(2),
            m_in: s.inner_mass,
            m_out: s.outer_mass,
            m_ped: s.pedestal_mass,
            m_rot: s.rotor_mass,
            half_span,
            k_s: s.shaft_stiffness,
            c_s: s.shaft_damping,
            k_o: s.outer_stiffness,
            c_o: s.outer_damping,
            k_p: s.pedestal_stiffness,
            c_p: s.pedestal_damping,
            c_r: s.rotor_damping,
            c_tilt: s.rotor_damping * half_span * half_span,
            g: s.gravity,
            inv_mass,
            raceways,
        }
    }

    pub fn n_balls(&self) -> usize {
        self.n_balls
    }

    pub fn cage_speed(&self) -> f64 {
        self.cage_speed
    }

    /// Whether any raceway carries a wear profile (the integrator then keeps wear tracks).
    pub fn profiled(&self) -> bool {
        self.raceways.iter().any(|r| r.profiled())
    }

    /// Angle of ball 0 of bearing `side` at time t (rad).
    #[inline]
    pub fn cage_angle(&self, side: usize, t: f64) -> f64 {
        self.cage_phase[side] + self.cage_speed * t
    }

    /// cos and sin of the cage angle and of the unbalance phase at time t.
    #[inline]
    pub fn phase(&self, t: f64) -> Phase {
        let (sl, cl) = self.cage_angle(0, t).sin_cos();
        let (sr, cr) = self.cage_angle(1, t).sin_cos();
        let (unb_sin, unb_cos) = (self.shaft_speed * t + self.unbalance_phase).sin_cos();
        Phase {
            cage_cos: [cl, cr],
            cage_sin: [sl, sr],
            unb_cos,
            unb_sin,
        }
    }

    /// The rotation that advances a phase by dt (for the integrator's stage times).
    pub fn phase_advance(&self, dt: f64) -> Phase {
        let (s, c) = (self.cage_speed * dt).sin_cos();
        let (unb_sin, unb_cos) = (self.shaft_speed * dt).sin_cos();
        Phase {
            cage_cos: [c, c],
            cage_sin: [s, s],
            unb_cos,
            unb_sin,
        }
    }

    /// Where the shaft half of bearing `side` meets the rotor: position (x, y) and velocity.
    #[inline(always)]
    fn rotor_end(&self, side: usize, q: &[f64], v: &[f64]) -> ([f64; 2], [f64; 2]) {
        let arm = axial_sign(side) * self.half_span;
        (
            [
                q[ROTOR_X] + arm * q[ROTOR_YAW],
                q[ROTOR_Y] + arm * q[ROTOR_PITCH],
            ],
            [
                v[ROTOR_X] + arm * v[ROTOR_YAW],
                v[ROTOR_Y] + arm * v[ROTOR_PITCH],
            ],
        )
    }

    /// Right-hand side dy/dt of the first-order system at time t, with the exact wear of that
    /// instant. Returns the largest ball force. `unbalance` switches the rotating unbalance force
    /// (off for the static equilibrium). Not the integrator's path: it builds wear tracks.
    pub fn rhs(&self, t: f64, y: &State, dy: &mut State, unbalance: bool) -> f64 {
        let mut ph = self.phase(t);
        if !unbalance {
            ph.unb_cos = 0.0;
            ph.unb_sin = 0.0;
        }
        if self.profiled() {
            let tracks = [self.wear_track_at(0, t), self.wear_track_at(1, t)];
            self.rhs_phased(t, &ph, y, dy, &tracks, 0.0)
        } else {
            self.rhs_phased(t, &ph, y, dy, &UNWORN, 0.0)
        }
    }

    /// The right-hand side with the trigonometry of time t given (see [`Model::phase`]) and the
    /// profile wear from `tracks` at `tau` after their period's start; the integrator advances
    /// the phases by rotation instead of calling sin and cos every stage.
    #[inline(always)]
    pub fn rhs_phased(
        &self,
        t: f64,
        ph: &Phase,
        y: &State,
        dy: &mut State,
        tracks: &[WearTrack; 2],
        tau: f64,
    ) -> f64 {
        let (q, v) = y.split_at(NDOF);
        let mut force = [0.0; NDOF];
        let mut peak: f64 = 0.0;
        for (side, track) in tracks.iter().enumerate() {
            let (xi, yi, xo, yo, yp) = bearing_dofs(side);
            let c = self.contact_phased(side, t, ph, q[xi] - q[xo], q[yi] - q[yo], track, tau);
            peak = peak.max(c.peak);
            // Shaft half: one spring and one damper between this inner race and its rotor end.
            let (end, end_v) = self.rotor_end(side, q, v);
            let sx = self.k_s * (q[xi] - end[0]) + self.c_s * (v[xi] - end_v[0]);
            let sy = self.k_s * (q[yi] - end[1]) + self.c_s * (v[yi] - end_v[1]);
            // Outer race on the pedestal (x: pedestal fixed), pedestal on the ground.
            let ox = self.k_o * q[xo] + self.c_o * v[xo];
            let oy = self.k_o * (q[yo] - q[yp]) + self.c_o * (v[yo] - v[yp]);
            let py = self.k_p * q[yp] + self.c_p * v[yp];
            // Compression pushes the inner race back (-F) and the outer race out (+F).
            force[xi] = -c.fx - sx;
            force[yi] = -c.fy - sy - self.m_in * self.g;
            force[xo] = c.fx - ox;
            force[yo] = c.fy - oy - self.m_out * self.g;
            force[yp] = oy - py - self.m_ped * self.g;
            // The shaft half pulls the rotor at its end: a force, and a moment about the centre.
            let arm = axial_sign(side) * self.half_span;
            force[ROTOR_X] += sx;
            force[ROTOR_Y] += sy;
            force[ROTOR_YAW] += arm * sx;
            force[ROTOR_PITCH] += arm * sy;
        }
        force[ROTOR_X] += self.unbalance_force * ph.unb_cos - self.c_r * v[ROTOR_X];
        force[ROTOR_Y] +=
            self.unbalance_force * ph.unb_sin - self.c_r * v[ROTOR_Y] - self.m_rot * self.g;
        force[ROTOR_YAW] -= self.c_tilt * v[ROTOR_YAW];
        force[ROTOR_PITCH] -= self.c_tilt * v[ROTOR_PITCH];
        let inv = &self.inv_mass;
        dy[..NDOF].copy_from_slice(v);
        for k in 0..NDOF {
            dy[NDOF + k] = force[k] * inv[k];
        }
        peak
    }

    /// Static generalised forces (N, and N m for the tilts) at positions q with zero velocity:
    /// the residual of the static equilibrium. The unbalance force is frozen at its value at t.
    pub fn static_residual(&self, t: f64, q: &[f64; NDOF]) -> [f64; NDOF] {
        let mut y = [0.0; NSTATE];
        y[..NDOF].copy_from_slice(q);
        let mut dy = [0.0; NSTATE];
        self.rhs(t, &y, &mut dy, true);
        let masses = self.masses();
        let mut r = [0.0; NDOF];
        for k in 0..NDOF {
            r[k] = dy[NDOF + k] * masses[k];
        }
        r
    }

    /// Diagonal of the mass matrix in DOF order (kg; kg m^2 for the tilts).
    pub fn masses(&self) -> [f64; NDOF] {
        self.inv_mass.map(|inv| 1.0 / inv)
    }

    /// Kinetic plus elastic energy of the linear springs and the ball contacts (J), for the
    /// conservation tests; ignores gravity, so use it with g = 0.
    pub fn energy(&self, t: f64, y: &State) -> f64 {
        let (q, v) = y.split_at(NDOF);
        let m = self.masses();
        let mut e: f64 = (0..NDOF).map(|k| 0.5 * m[k] * v[k] * v[k]).sum();
        let n = self.exponent;
        for side in 0..2 {
            let (xi, yi, xo, yo, yp) = bearing_dofs(side);
            let (end, _) = self.rotor_end(side, q, v);
            e += 0.5 * self.k_s * ((q[xi] - end[0]).powi(2) + (q[yi] - end[1]).powi(2));
            e += 0.5 * self.k_o * (q[xo].powi(2) + (q[yo] - q[yp]).powi(2));
            e += 0.5 * self.k_p * q[yp].powi(2);
            let mut forces = vec![0.0; self.n_balls];
            self.contact(side, t, q[xi] - q[xo], q[yi] - q[yo], Some(&mut forces));
            for f in forces {
                // Potential of f = k delta^n is k delta^(n+1) / (n+1) = f delta / (n+1).
                if f > 0.0 {
                    let delta = (f / self.k_b).powf(1.0 / n);
                    e += f * delta / (n + 1.0);
                }
            }
        }
        e
    }
}
