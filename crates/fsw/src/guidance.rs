//! Attitude guidance: Earth-target tracking with the align-constrain
//! attitude, rate-limited slews between moving references (optionally
//! Sun-aware), Sun-pointing safe mode, B-dot detumble, and slew / settle
//! reporting.
//!
//! # References
//! Every pointing objective is a [`Source`] that gives a reference attitude
//! with its exact rate and acceleration at any time (jets through the
//! align-constrain construction). A [`Transition`] blends two sources,
//! `q(t) = exp(sigma(t) phi(t)) (x) q_from(t)` with `phi(t)` the rotation
//! from the `from` to the `to` reference at the same instant and `sigma` a
//! C^2 profile (cosine-ramped trapezoid in rate: zero rate and acceleration of
//! `sigma` at both ends), so the reference attitude, rate and acceleration
//! are continuous across the start and the end of every slew. Its rate and
//! acceleration are central differences of that smooth construction.
//!
//! # Slew planning
//! At the start of a transition the profile is sized from the angle between
//! the two references, the rate limit (default 1.5 deg/s, times a margin)
//! and the acceleration limit; then the planned reference is sampled over
//! the whole slew (with the orbit predicted ahead) and the rate,
//! acceleration, wheel torque `|I w' + w x (I w + h)|` and wheel momentum
//! are checked against their limits. Violations scale the profile down and
//! the check repeats.
//!
//! With `sun_aware_slew` a target-to-target slew may instead move the line
//! of sight along the great circle between the two targets' with the roll
//! kept Sun-constrained (the arrays stay on the Sun), blended onto the two
//! end references exactly. It is flown when its path stays clear of the Sun
//! and anti-Sun (where that roll spins), it meets every limit, and it costs
//! no payload time: at most 10 % slower than the plain slew, or settled
//! before the target rises; otherwise the plain slew is.
//!
//! # Line of sight near the Sun
//! With the Sun close to the line of sight the Sun-constrained roll about the
//! payload axis turns fast (about `LOS rate / tan(angle)`) and is undefined at
//! the parallel case. The guidance watches the Sun-constrained reference now
//! and `lookahead_s` ahead; when the angle falls below `degenerate_angle_deg`
//! or its rate would exceed `roll_rate_fraction` of the rate limit, it
//! blends to the same target with the roll *frozen* inertially (the body +Y
//! direction at the switch, which the two references share at that instant),
//! and blends back with a planned roll about the line of sight once the
//! Sun-constrained reference is flyable again. The payload axis stays on the
//! target through both blends.

use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::{Matrix3, Vector3, Vector4};

use std::cell::OnceCell;

use crate::align::{AlignConstrain, AlignVector, AttitudeReference};
use crate::earth;
use crate::jet::{Dual3, Jet3};
use crate::models::OnboardEphemeris;
use crate::nav::{OrbitLookAhead, OrbitPredictor};
use heliotrope_model::attitude as quat;

/// An Earth-fixed target.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub name: String,
    pub r_ecef_m: Vector3<f64>,
    /// Geodetic up, Earth-fixed.
    pub up_ecef: Vector3<f64>,
}

impl Target {
    pub fn from_geodetic(name: impl Into<String>, lat_rad: f64, lon_rad: f64, alt_m: f64) -> Self {
        Target { name: name.into(), r_ecef_m: earth::geodetic_to_ecef_m(lat_rad, lon_rad, alt_m), up_ecef: earth::geodetic_up_ecef(lat_rad, lon_rad) }
    }
}

/// Guidance settings (SI; the TOML keys use degrees, see `config`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceSettings {
    pub payload_axis_b: Vector3<f64>,
    pub sun_axis_b: Vector3<f64>,
    pub elevation_mask_rad: f64,
    pub slew_rate_max_rad_s: f64,
    pub slew_accel_max_rad_s2: f64,
    /// Fraction of the rate/acceleration/torque/momentum limits the planner aims at
    /// (it starts at the limit and scales the profile down from the sampled peaks).
    pub slew_margin: f64,
    pub sun_aware_slew: bool,
    pub degenerate_angle_rad: f64,
    pub roll_rate_fraction: f64,
    pub lookahead_s: f64,
    pub settle_error_rad: f64,
    pub settle_rate_rad_s: f64,
    pub settle_hold_s: f64,
    /// Safe mode: this body axis to the Sun, `safe_secondary_b` toward the orbit normal.
    pub safe_sun_axis_b: Vector3<f64>,
    pub safe_secondary_b: Vector3<f64>,
    /// Leave detumble when |omega| stays below this for `detumble_exit_hold_s`.
    pub detumble_exit_rate_rad_s: f64,
    pub detumble_exit_hold_s: f64,
    /// Enter detumble when |omega| exceeds this (0 disables) for `detumble_entry_hold_s`:
    /// a tumble the wheels cannot stop, not a transient they are flying out.
    pub detumble_entry_rate_rad_s: f64,
    pub detumble_entry_hold_s: f64,
    /// Give up on a target not yet seen after this long pointing at it (0: never).
    pub target_wait_max_s: f64,
    /// Wheel limits for slew planning (3-axis envelopes) [N m], [N m s].
    pub torque_limit_nm: f64,
    pub momentum_limit_nms: f64,
}

impl Default for GuidanceSettings {
    fn default() -> Self {
        GuidanceSettings {
            payload_axis_b: Vector3::z(),
            sun_axis_b: Vector3::y(),
            elevation_mask_rad: 0.0,
            slew_rate_max_rad_s: 1.5_f64.to_radians(),
            slew_accel_max_rad_s2: 0.1_f64.to_radians(),
            slew_margin: 0.9,
            sun_aware_slew: true,
            degenerate_angle_rad: 5.0_f64.to_radians(),
            roll_rate_fraction: 0.6,
            lookahead_s: 30.0,
            settle_error_rad: 0.05_f64.to_radians(),
            settle_rate_rad_s: 0.05_f64.to_radians(),
            settle_hold_s: 10.0,
            safe_sun_axis_b: Vector3::y(),
            safe_secondary_b: Vector3::x(),
            detumble_exit_rate_rad_s: 0.3_f64.to_radians(),
            detumble_exit_hold_s: 30.0,
            detumble_entry_rate_rad_s: 5.0_f64.to_radians(),
            detumble_entry_hold_s: 10.0,
            target_wait_max_s: 0.0,
            torque_limit_nm: f64::INFINITY,
            momentum_limit_nms: f64::INFINITY,
        }
    }
}

/// How the roll about the payload axis is set while tracking a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Roll {
    /// Body `sun_axis_b` as close as possible to the Sun (align-constrain).
    Sun,
    /// Frozen: the body axis `sun_axis_b x payload_axis_b` (body +X for the
    /// paper's axes) as close as possible to a fixed inertial direction, the
    /// normal of the plane the line of sight sweeps (so the construction
    /// stays regular for the rest of the pass).
    Frozen(Vector3<f64>),
}

/// A pointing objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source {
    Target { index: usize, roll: Roll },
    SunSafe,
    /// Constant body rate from an attitude at `t0_ns` (the start of a transition from an unguided state).
    Inertial { q_bi: Vector4<f64>, omega_b: Vector3<f64>, t0_ns: i64 },
}

/// Onboard geometry for one cycle: Earth orientation and the Sun from one
/// ephemeris call each, extended to nearby times by uniform rotation.
#[derive(Debug, Clone, Copy)]
pub struct Sky {
    pub t0_ns: i64,
    c_ei0: Matrix3<f64>,
    w_e_ecef: Vector3<f64>,
    /// The same Earth rate in ECI [rad/s].
    w_e_eci: Vector3<f64>,
    sun0: Vector3<f64>,
}

/// Mean motion of the Sun about the ecliptic pole [rad/s].
const SUN_RATE_RAD_S: f64 = std::f64::consts::TAU / (365.256_363 * 86400.0);
/// The ecliptic pole in ECI (obliquity 23.44 deg).
const SUN_POLE_ECI: Vector3<f64> = Vector3::new(0.0, -0.397_776_995, 0.917_482_062);

impl Sky {
    pub fn new(t_ns: i64, eph: &dyn OnboardEphemeris) -> Self {
        let (c_ei0, w_e_ecef) = (eph.c_ecef_eci(t_ns), eph.earth_rate_ecef_rad_s(t_ns));
        Sky { t0_ns: t_ns, c_ei0, w_e_ecef, w_e_eci: c_ei0.transpose() * w_e_ecef, sun0: eph.sun_dir_eci(t_ns) }
    }

    fn dt(&self, t_ns: i64) -> f64 {
        (t_ns - self.t0_ns) as f64 * 1e-9
    }

    /// ECI -> ECEF at `t_ns`: at the sky's own instant the ephemeris's
    /// matrix as it is (the rotation by a zero angle is the identity, whose
    /// product gives the same values).
    pub fn c_ecef_eci(&self, t_ns: i64) -> Matrix3<f64> {
        let w = self.w_e_ecef.norm();
        if w == 0.0 || t_ns == self.t0_ns {
            return self.c_ei0;
        }
        heliotrope_model::attitude::frame_rotation(&nalgebra::Unit::new_unchecked(self.w_e_ecef / w), w * self.dt(t_ns)) * self.c_ei0
    }

    /// Earth rate in ECI [rad/s].
    pub fn w_e_eci(&self) -> Vector3<f64> {
        self.w_e_eci
    }

    /// Sun direction jet (rotation about the ecliptic pole, obliquity 23.44 deg).
    pub fn sun_jet(&self, t_ns: i64) -> Jet3 {
        let w = SUN_POLE_ECI * SUN_RATE_RAD_S;
        let s = self.sun_at(t_ns);
        let d1 = w.cross(&s);
        Jet3::new(s, d1, w.cross(&d1))
    }

    /// The Sun direction at `t_ns` (ECI, unit): [`Self::sun_jet`]'s value.
    pub fn sun_at(&self, t_ns: i64) -> Vector3<f64> {
        let w = SUN_POLE_ECI * SUN_RATE_RAD_S;
        (self.sun0 + w.cross(&self.sun0) * self.dt(t_ns)).normalize()
    }

    pub fn sun_eci(&self) -> Vector3<f64> {
        self.sun0
    }
}

/// One instant's geometry for the references: each part computed on first
/// use and shared by every reference evaluated at that instant.
struct At<'a> {
    t_ns: i64,
    sky: &'a Sky,
    o: &'a Rva,
    /// ECI -> ECEF at `t_ns`.
    c_ei: OnceCell<Matrix3<f64>>,
    /// Sun direction (ECI, unit) and orbit normal `r x v` (ECI) jets at `t_ns`.
    sun: OnceCell<Jet3>,
    normal: OnceCell<Jet3>,
    /// The same two's values alone (for value-only evaluations: the jets' `v`).
    sun_v: OnceCell<Vector3<f64>>,
    normal_v: OnceCell<Vector3<f64>>,
}

impl<'a> At<'a> {
    fn new(t_ns: i64, sky: &'a Sky, o: &'a Rva) -> Self {
        At { t_ns, sky, o, c_ei: OnceCell::new(), sun: OnceCell::new(), normal: OnceCell::new(), sun_v: OnceCell::new(), normal_v: OnceCell::new() }
    }

    fn c_ei(&self) -> &Matrix3<f64> {
        self.c_ei.get_or_init(|| self.sky.c_ecef_eci(self.t_ns))
    }

    fn sun(&self) -> Jet3 {
        *self.sun.get_or_init(|| self.sky.sun_jet(self.t_ns))
    }

    fn normal(&self) -> Jet3 {
        *self.normal.get_or_init(|| self.o.orbit_normal_jet())
    }

    fn sun_value(&self) -> Vector3<f64> {
        *self.sun_v.get_or_init(|| self.sky.sun_at(self.t_ns))
    }

    fn normal_value(&self) -> Vector3<f64> {
        *self.normal_v.get_or_init(|| self.o.r.cross(&self.o.v))
    }
}

/// The kinds of inertial direction the references are evaluated with, and
/// how each takes one instant's directions: jets ([`Jet3`]) with their
/// derivatives, plain vectors their values alone (the jets' values, formed
/// by the same operations, without the derivatives' work).
trait Directions: AlignVector {
    /// Line of sight to target `k` (ECI).
    fn los(refs: &References, k: usize, at: &At) -> Self;
    /// Sun direction (ECI, unit).
    fn sun(at: &At) -> Self;
    /// Orbit normal `r x v` (ECI).
    fn normal(at: &At) -> Self;
}

impl Directions for Jet3 {
    fn los(refs: &References, k: usize, at: &At) -> Self {
        refs.los_jet(k, at)
    }
    fn sun(at: &At) -> Self {
        at.sun()
    }
    fn normal(at: &At) -> Self {
        at.normal()
    }
}

impl Directions for Vector3<f64> {
    fn los(refs: &References, k: usize, at: &At) -> Self {
        refs.los(k, at)
    }
    fn sun(at: &At) -> Self {
        at.sun_value()
    }
    fn normal(at: &At) -> Self {
        at.normal_value()
    }
}

/// Orbit position, velocity and acceleration at one instant (ECI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rva {
    pub r: Vector3<f64>,
    pub v: Vector3<f64>,
    pub a: Vector3<f64>,
}

impl Rva {
    /// Second-order Taylor shift by `dt_s` (for central differences).
    pub fn shifted(&self, dt_s: f64) -> Rva {
        Rva { r: self.r + self.v * dt_s + self.a * (0.5 * dt_s * dt_s), v: self.v + self.a * dt_s, a: self.a }
    }

    fn orbit_normal_jet(&self) -> Jet3 {
        let n2 = earth::MU_EARTH_M3_S2 / self.r.norm().powi(3);
        // h = r x v, h' = r x a, h'' = v x a + r x a' with a' ~ -n^2 v.
        Jet3::new(self.r.cross(&self.v), self.r.cross(&self.a), self.v.cross(&self.a) - self.r.cross(&self.v) * n2)
    }
}

/// Smooth slew profile of `sigma` from 0 to 1: cosine-ramped trapezoid in rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewProfile {
    pub duration_s: f64,
    pub ramp_s: f64,
}

impl SlewProfile {
    /// For an angle `phi` at cruise rate `w` with peak acceleration `a` (all positive).
    pub fn design(phi_rad: f64, rate_rad_s: f64, accel_rad_s2: f64) -> Self {
        let phi = phi_rad.max(1e-6);
        let tr = std::f64::consts::PI * rate_rad_s / (2.0 * accel_rad_s2);
        if phi >= rate_rad_s * tr {
            SlewProfile { duration_s: phi / rate_rad_s + tr, ramp_s: tr }
        } else {
            let tr = (std::f64::consts::PI * phi / (2.0 * accel_rad_s2)).sqrt();
            SlewProfile { duration_s: 2.0 * tr, ramp_s: tr }
        }
    }

    /// `(sigma, sigma', sigma'')` at `tau` seconds into the slew (clamped outside).
    pub fn sigma(&self, tau: f64) -> (f64, f64, f64) {
        let (t, tr) = (self.duration_s, self.ramp_s);
        if tau <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if tau >= t {
            return (1.0, 0.0, 0.0);
        }
        let v = 1.0 / (t - tr);
        let pi = std::f64::consts::PI;
        let up = |x: f64| {
            let (s, c) = (pi * x / tr).sin_cos();
            (0.5 * v * (x - tr / pi * s), 0.5 * v * (1.0 - c), 0.5 * v * pi / tr * s)
        };
        if tau < tr {
            up(tau)
        } else if tau <= t - tr {
            (0.5 * v * tr + v * (tau - tr), v, 0.0)
        } else {
            let (s, d, a) = up(t - tau);
            (1.0 - s, d, -a)
        }
    }
}

/// Kind of transition (telemetry and reporting).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransitionKind {
    /// Target-to-target or to/from safe mode.
    Slew,
    /// The same target, switching the roll source (Sun <-> frozen).
    RollSwitch,
}

/// A planned blend between two references.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub from: Source,
    pub to: Source,
    pub t0_ns: i64,
    pub profile: SlewProfile,
    pub sun_aware: bool,
    pub kind: TransitionKind,
    /// Rotation vector from the `from` to the `to` reference at the start:
    /// later evaluations take the branch of the logarithm nearest to it, so
    /// the path stays continuous when the relative angle passes 180 deg.
    pub phi_ref: Vector3<f64>,
    /// Planned peaks [rad/s], [rad/s^2], [N m], [N m s] and whether they meet the limits.
    pub peak_rate_rad_s: f64,
    pub peak_accel_rad_s2: f64,
    pub peak_torque_nm: f64,
    pub peak_momentum_nms: f64,
    pub limits_met: bool,
}

impl Transition {
    pub fn end_ns(&self) -> i64 {
        self.t0_ns + (self.profile.duration_s * 1e9).round() as i64
    }
}

/// The references' evaluator: targets, align-constrain constructions, settings.
#[derive(Debug, Clone)]
pub struct References {
    pub targets: Vec<Target>,
    pub settings: GuidanceSettings,
    track: AlignConstrain,
    track_frozen: AlignConstrain,
    safe: AlignConstrain,
}

/// Half-step of the central differences through a transition [s].
const FD_H_S: f64 = 0.05;
/// A Sun-aware slew is flown only when its line of sight stays this many
/// `degenerate_angle_rad` away from the Sun and the anti-Sun.
const SUN_AWARE_CLEARANCE_FACTOR: f64 = 2.0;
/// ... and when it takes at most this factor of the plain slew's time, or
/// ends and settles before its target rises (so no payload time is lost).
const SUN_AWARE_SLOWDOWN_MAX: f64 = 1.1;
/// Settling allowed for after a slew on top of `settle_hold_s` [s].
const SETTLE_ALLOWANCE_S: f64 = 30.0;

impl References {
    pub fn new(targets: Vec<Target>, settings: GuidanceSettings) -> Result<Self, crate::align::AlignError> {
        Ok(References {
            track: AlignConstrain::new(&settings.payload_axis_b, &settings.sun_axis_b, 1e-4)?,
            track_frozen: AlignConstrain::new(&settings.payload_axis_b, &settings.sun_axis_b.cross(&settings.payload_axis_b), 1e-4)?,
            safe: AlignConstrain::new(&settings.safe_sun_axis_b, &settings.safe_secondary_b, 1e-4)?,
            targets,
            settings,
        })
    }

    /// Points safe mode's Sun axis along `sun_axis_b` (e.g. a failed array's
    /// power face); kept as it was if that is parallel to the secondary axis.
    pub fn set_safe_sun_axis(&mut self, sun_axis_b: &Vector3<f64>) {
        if let Ok(safe) = AlignConstrain::new(sun_axis_b, &self.settings.safe_secondary_b, 1e-4) {
            self.safe = safe;
            self.settings.safe_sun_axis_b = sun_axis_b.normalize();
        }
    }

    /// Line of sight from the spacecraft to target `k`, ECI [m], with derivatives.
    fn los_jet(&self, k: usize, at: &At) -> Jet3 {
        let w = at.sky.w_e_eci();
        let rt = self.target_eci(k, at);
        let vt = w.cross(&rt);
        Jet3::new(rt - at.o.r, vt - at.o.v, w.cross(&vt) - at.o.a)
    }

    /// [`Self::los_jet`]'s value alone.
    fn los(&self, k: usize, at: &At) -> Vector3<f64> {
        self.target_eci(k, at) - at.o.r
    }

    /// Target `k`'s position at `at`, ECI [m].
    fn target_eci(&self, k: usize, at: &At) -> Vector3<f64> {
        at.c_ei().transpose() * self.targets[k].r_ecef_m
    }

    /// Elevation of the spacecraft above target `k`'s horizon [rad].
    pub fn elevation_rad(&self, k: usize, t_ns: i64, sky: &Sky, r_eci_m: &Vector3<f64>) -> f64 {
        let c = sky.c_ecef_eci(t_ns);
        let d = c * r_eci_m - self.targets[k].r_ecef_m;
        (d.dot(&self.targets[k].up_ecef) / d.norm()).clamp(-1.0, 1.0).asin()
    }

    /// A source's reference at `t_ns` (orbit state `o` at that time).
    pub fn eval(&self, s: &Source, t_ns: i64, sky: &Sky, o: &Rva) -> AttitudeReference {
        self.eval_at::<Jet3>(s, &At::new(t_ns, sky, o))
    }

    /// A source's reference at one instant: with jets ([`Jet3`]) the
    /// reference with its rate and acceleration, with plain vectors
    /// ([`Vector3`]) its attitude `q_ri` alone (bit for bit the same).
    fn eval_at<V: Directions>(&self, s: &Source, at: &At) -> V::Attitude {
        match *s {
            Source::Target { index, roll: Roll::Sun } => self.track.solve(&V::los(self, index, at), &V::sun(at), &V::normal(at)),
            Source::Target { index, roll: Roll::Frozen(d) } => self.track_frozen.solve(&V::los(self, index, at), &V::constant(d), &V::normal(at)),
            Source::SunSafe => self.safe.solve(&V::sun(at), &V::normal(at), &V::constant(-at.o.r)),
            Source::Inertial { q_bi, omega_b, t0_ns } => V::from_reference(AttitudeReference {
                q_ri: quat::propagate(&q_bi, &omega_b, (at.t_ns - t0_ns) as f64 * 1e-9),
                omega_r_rad_s: omega_b,
                omega_dot_r_rad_s2: Vector3::zeros(),
            }),
        }
    }

    /// Target `k`'s Sun-roll reference at `t_ns` ([`Roll::Sun`]): with jets
    /// ([`Jet3`]) the reference, with duals ([`Dual3`]) its attitude and rate
    /// alone (bit for bit the same); with the line-of-sight and Sun jets (ECI)
    /// it was built from.
    fn sun_roll<V: AlignVector>(&self, k: usize, t_ns: i64, sky: &Sky, o: &Rva) -> (V::Attitude, Jet3, Jet3) {
        let at = At::new(t_ns, sky, o);
        let (los, sun) = (self.los_jet(k, &at), at.sun());
        (self.track.solve(&V::from_jet(los), &V::from_jet(sun), &V::from_jet(at.normal())), los, sun)
    }

    /// The blended attitude of a transition at `t_ns` (value only: the
    /// references' attitudes without their jets).
    fn blend_q(&self, tr: &Transition, t_ns: i64, sky: &Sky, o: &Rva) -> Vector4<f64> {
        let (sigma, _, _) = tr.profile.sigma((t_ns - tr.t0_ns) as f64 * 1e-9);
        let at = At::new(t_ns, sky, o);
        if tr.sun_aware {
            if let (Source::Target { index: a, .. }, Source::Target { index: b, .. }) = (tr.from, tr.to) {
                // Along the great circle of lines of sight with the Sun-constrained
                // roll; the rotations from that path's ends to the two references
                // (a frozen roll at either end) blended out and in, so the
                // blend starts and ends exactly on them.
                let path = GreatCircle::new(self.los(a, &at).normalize(), self.los(b, &at).normalize());
                let (sun, normal) = (at.sun_value(), at.normal_value());
                let along = |s: f64| self.track.attitude(&path.at(s), &sun, &normal);
                let qa = self.eval_at::<Vector3<f64>>(&tr.from, &at);
                let qb = self.eval_at::<Vector3<f64>>(&tr.to, &at);
                let ra = quat::error_rotation_vector(&qa, &along(0.0));
                let rb = quat::error_rotation_vector(&qb, &along(1.0));
                return quat::mul(&quat::from_rotation_vector(&(ra * (1.0 - sigma) + rb * sigma)), &along(sigma));
            }
        }
        let qa = self.eval_at::<Vector3<f64>>(&tr.from, &at);
        let qb = self.eval_at::<Vector3<f64>>(&tr.to, &at);
        let phi = branch_near(quat::error_rotation_vector(&qb, &qa), &tr.phi_ref);
        quat::mul(&quat::from_rotation_vector(&(phi * sigma)), &qa)
    }

    /// Smallest angle between the Sun-aware path's line of sight and the Sun
    /// or the anti-Sun over a transition (at its middle instant, 33 points
    /// along the path) [rad]: near either the Sun-constrained roll spins.
    fn sun_aware_clearance_rad(&self, tr: &Transition, sky: &Sky, orbit: &OrbitPredictor) -> f64 {
        let (Source::Target { index: a, .. }, Source::Target { index: b, .. }) = (tr.from, tr.to) else { return 0.0 };
        let t_mid = tr.t0_ns + (tr.end_ns() - tr.t0_ns) / 2;
        let mut pred = *orbit;
        let o = rva_at(&mut pred, t_mid);
        let at = At::new(t_mid, sky, &o);
        let (path, sun) = (GreatCircle::new(self.los(a, &at).normalize(), self.los(b, &at).normalize()), at.sun_value());
        (0..=32)
            .map(|k| {
                let los = path.at(k as f64 / 32.0);
                los.cross(&sun).norm().atan2(los.dot(&sun).abs())
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A transition's reference at `t_ns`: rate and acceleration by central
    /// differences of the blended attitude (the relative rotation vector of
    /// two nearby attitudes has the same components in both frames).
    pub fn eval_transition(&self, tr: &Transition, t_ns: i64, sky: &Sky, o: &Rva) -> AttitudeReference {
        let h_ns = (FD_H_S * 1e9) as i64;
        let q0 = self.blend_q(tr, t_ns, sky, o);
        let qp = quat::same_hemisphere(&self.blend_q(tr, t_ns + h_ns, sky, &o.shifted(FD_H_S)), &q0);
        let qm = quat::same_hemisphere(&self.blend_q(tr, t_ns - h_ns, sky, &o.shifted(-FD_H_S)), &q0);
        let fp = quat::error_rotation_vector(&qp, &q0);
        let fm = quat::error_rotation_vector(&q0, &qm);
        AttitudeReference { q_ri: q0, omega_r_rad_s: (fp + fm) / (2.0 * FD_H_S), omega_dot_r_rad_s2: (fp - fm) / (FD_H_S * FD_H_S) }
    }

    /// Plans a transition from `from` to `to` starting at `t0_ns`.
    /// `i_sys`: lumped inertia; `h_wheels_b`: current wheel momentum; `omega_b`: current rate.
    #[allow(clippy::too_many_arguments)]
    pub fn plan(
        &self,
        from: Source,
        to: Source,
        kind: TransitionKind,
        t0_ns: i64,
        sky: &Sky,
        orbit: &OrbitPredictor,
        i_sys: &Matrix3<f64>,
        h_wheels_b: &Vector3<f64>,
        omega_b: &Vector3<f64>,
    ) -> Transition {
        let st = &self.settings;
        let mut pred = *orbit;
        let o0 = rva_at(&mut pred, t0_ns);
        let ra = self.eval(&from, t0_ns, sky, &o0);
        let rb = self.eval(&to, t0_ns, sky, &o0);
        let phi_ref = quat::error_rotation_vector(&rb.q_ri, &ra.q_ri);
        let h_total = i_sys * omega_b + h_wheels_b;
        let draft = Transition {
            from,
            to,
            t0_ns,
            profile: SlewProfile::design(phi_ref.norm().max(1e-3), st.slew_rate_max_rad_s * st.slew_margin, st.slew_accel_max_rad_s2 * st.slew_margin),
            sun_aware: false,
            kind,
            phi_ref,
            peak_rate_rad_s: 0.0,
            peak_accel_rad_s2: 0.0,
            peak_torque_nm: 0.0,
            peak_momentum_nms: 0.0,
            limits_met: false,
        };
        let plain = self.fit(draft, sky, orbit, i_sys, &h_total);
        let sun_aware = st.sun_aware_slew && kind == TransitionKind::Slew && matches!((from, to), (Source::Target { .. }, Source::Target { .. }));
        if !sun_aware {
            return plain;
        }
        // The Sun-aware path when it is flyable within every limit and costs
        // no payload time: clear of the Sun and anti-Sun, and no slower than
        // the plain slew by more than `SUN_AWARE_SLOWDOWN_MAX`.
        let sa = Transition { sun_aware: true, ..draft };
        if self.sun_aware_clearance_rad(&plain, sky, orbit) < SUN_AWARE_CLEARANCE_FACTOR * st.degenerate_angle_rad {
            return plain;
        }
        let sa = self.fit(sa, sky, orbit, i_sys, &h_total);
        let in_time = sa.profile.duration_s <= plain.profile.duration_s * SUN_AWARE_SLOWDOWN_MAX || !self.visible_after_settling(&sa, sky, orbit);
        if sa.limits_met && in_time {
            sa
        } else {
            plain
        }
    }

    /// Whether a transition's target is above the elevation mask by the time
    /// the transition has ended and settled (then a slower slew costs payload time).
    fn visible_after_settling(&self, tr: &Transition, sky: &Sky, orbit: &OrbitPredictor) -> bool {
        let Source::Target { index, .. } = tr.to else { return false };
        let t = tr.end_ns() + ((self.settings.settle_hold_s + SETTLE_ALLOWANCE_S) * 1e9) as i64;
        let mut pred = *orbit;
        self.elevation_rad(index, t, sky, &rva_at(&mut pred, t).r) >= self.settings.elevation_mask_rad
    }

    /// Sizes a transition's profile: starts at the rate and acceleration
    /// limits and scales down from the sampled peaks until the rate,
    /// acceleration, torque and momentum limits are met (or ten attempts).
    fn fit(&self, mut tr: Transition, sky: &Sky, orbit: &OrbitPredictor, i_sys: &Matrix3<f64>, h_total: &Vector3<f64>) -> Transition {
        let st = &self.settings;
        let phi0 = tr.phi_ref.norm();
        let rate_lim = st.slew_rate_max_rad_s * st.slew_margin;
        // Start at the limit: the sampled peaks below scale the profile down
        // to what the moving end references leave (their rates add to the
        // blend's vectorially, so subtracting their magnitude is too cautious).
        let mut rate = rate_lim;
        let mut accel = st.slew_accel_max_rad_s2 * st.slew_margin;
        for _ in 0..10 {
            tr.profile = SlewProfile::design(phi0.max(1e-3), rate, accel);
            let (pw, pa, pt, ph, pref) = self.peaks(&tr, sky, orbit, i_sys, h_total);
            tr.peak_rate_rad_s = pw;
            tr.peak_accel_rad_s2 = pa;
            tr.peak_torque_nm = pt;
            tr.peak_momentum_nms = ph;
            let kw = pw / rate_lim;
            let ka = (pa / (st.slew_accel_max_rad_s2 * st.slew_margin)).max(pt / (st.torque_limit_nm * st.slew_margin));
            let kh = ph / (st.momentum_limit_nms * st.slew_margin);
            if kw <= 1.0 && ka <= 1.0 && kh <= 1.0 {
                tr.limits_met = true;
                break;
            }
            if pref > rate_lim && kw > 1.0 {
                // The end references themselves are faster than the limit: a
                // slower blend cannot help; keep the profile and report it.
                break;
            }
            let kr = kw.max(kh).max(1.0);
            rate = (rate / (kr * 1.02)).max(0.05 * rate_lim);
            accel = (accel / (ka.max(1.0) * 1.02)).max(0.05 * st.slew_accel_max_rad_s2);
        }
        tr
    }

    /// Sampled peaks of the planned transition.
    /// Also the peak rate of the two end references themselves.
    fn peaks(&self, tr: &Transition, sky: &Sky, orbit: &OrbitPredictor, i_sys: &Matrix3<f64>, h_total_b: &Vector3<f64>) -> (f64, f64, f64, f64, f64) {
        let mut pred = *orbit;
        let n = 48;
        let (mut pw, mut pa, mut pt, mut ph, mut pref): (f64, f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let dur_ns = tr.end_ns() - tr.t0_ns;
        for i in 0..=n {
            let t = tr.t0_ns + dur_ns * i / n;
            let o = rva_at(&mut pred, t);
            let r = self.eval_transition(tr, t, sky, &o);
            let (w, wd) = (r.omega_r_rad_s, r.omega_dot_r_rad_s2);
            pref = pref.max(self.eval(&tr.from, t, sky, &o).omega_r_rad_s.norm()).max(self.eval(&tr.to, t, sky, &o).omega_r_rad_s.norm());
            let h_body = i_sys * w;
            // Wheel momentum needed: total (conserved, rotated slowly) less the body's.
            let h_w = h_total_b - h_body;
            pw = pw.max(w.norm());
            pa = pa.max(wd.norm());
            pt = pt.max((i_sys * wd + w.cross(&(h_body + h_w))).norm());
            ph = ph.max(h_w.norm());
        }
        (pw, pa, pt, ph, pref)
    }
}

/// Of the two rotation vectors of one rotation (the short and the long way
/// round the same axis), the one nearer `reference`.
fn branch_near(phi: Vector3<f64>, reference: &Vector3<f64>) -> Vector3<f64> {
    let n = phi.norm();
    if n < 1e-9 {
        return phi;
    }
    let alt = phi * (1.0 - std::f64::consts::TAU / n);
    if (alt - reference).norm() < (phi - reference).norm() {
        alt
    } else {
        phi
    }
}

/// The great circle from unit vector `from` to unit vector `to` (the lines
/// of sight of a Sun-aware slew's two targets at one instant, ECI).
struct GreatCircle {
    from: Vector3<f64>,
    to: Vector3<f64>,
    angle_rad: f64,
}

impl GreatCircle {
    fn new(from: Vector3<f64>, to: Vector3<f64>) -> Self {
        GreatCircle { angle_rad: from.cross(&to).norm().atan2(from.dot(&to)), from, to }
    }

    /// The unit vector a fraction `sigma` along it (`from` when the two coincide).
    fn at(&self, sigma: f64) -> Vector3<f64> {
        let ang = self.angle_rad;
        if ang < 1e-9 {
            self.from
        } else {
            (self.from * ((1.0 - sigma) * ang).sin() + self.to * (sigma * ang).sin()).normalize()
        }
    }
}

fn rva_at(p: &mut OrbitPredictor, t_ns: i64) -> Rva {
    let (r, v, a) = p.at(t_ns);
    Rva { r, v, a }
}

/// Guidance mode (telemetry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Detumble,
    SunSafe,
    /// Pointing at the current target (tracking if visible, waiting otherwise).
    Target,
    Slew,
}

/// Slew bookkeeping for reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlewReport {
    pub count: u64,
    pub last_start_s: f64,
    pub last_duration_s: f64,
    /// Settle time after the last slew ended [s]; NaN until settled.
    pub last_settle_s: f64,
    pub last_peak_rate_rad_s: f64,
    pub last_limits_met: bool,
}

/// The guidance state machine.
#[derive(Debug, Clone)]
pub struct Guidance {
    pub refs: References,
    phase: Phase,
    detumble: bool,
    low_rate_since_ns: Option<i64>,
    high_rate_since_ns: Option<i64>,
    current: usize,
    seen: bool,
    pointing_since_ns: i64,
    settle: Option<(i64, Option<i64>)>,
    pub report: SlewReport,
    pub roll_switches: u64,
    /// The latest planned transition (slew or roll switch).
    pub last_transition: Option<Transition>,
    /// Power-safe mode (FDIR): hold Sun-pointing safe mode, payload off.
    power_safe: bool,
    /// The orbit `lookahead_s` ahead, for the roll check.
    ahead: OrbitLookAhead,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Point(Source),
    Blend(Transition),
}

/// What the guidance hands to control and telemetry this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceOutput {
    pub mode: Mode,
    pub reference: AttitudeReference,
    /// Index of the current (or next) target, if any.
    pub target: Option<usize>,
    pub target_visible: bool,
    /// Tracking a visible target with the post-slew settle over.
    pub payload_operation: bool,
    pub roll_frozen: bool,
    /// A transition (slew or roll switch) is in progress.
    pub blending: bool,
}

/// Inputs of one guidance cycle.
pub struct GuidanceInput<'a> {
    pub t_ns: i64,
    pub sky: &'a Sky,
    pub orbit_now: Rva,
    pub orbit: &'a OrbitPredictor,
    pub q_bi_est: Vector4<f64>,
    pub omega_b_est: Vector3<f64>,
    pub i_sys: Matrix3<f64>,
    pub h_wheels_b: Vector3<f64>,
}

impl Guidance {
    pub fn new(refs: References, start_in_detumble: bool) -> Self {
        let has_targets = !refs.targets.is_empty();
        Guidance {
            refs,
            phase: Phase::Point(if has_targets { Source::Target { index: 0, roll: Roll::Sun } } else { Source::SunSafe }),
            detumble: start_in_detumble,
            low_rate_since_ns: None,
            high_rate_since_ns: None,
            current: 0,
            seen: false,
            pointing_since_ns: 0,
            settle: None,
            report: SlewReport { last_settle_s: f64::NAN, ..Default::default() },
            roll_switches: 0,
            last_transition: None,
            power_safe: false,
            ahead: OrbitLookAhead::default(),
        }
        .with_initial_blend_pending()
    }

    fn with_initial_blend_pending(mut self) -> Self {
        // The first cycle blends from the estimated state (see `update`).
        self.pointing_since_ns = i64::MIN;
        self
    }

    pub fn is_detumbling(&self) -> bool {
        self.detumble
    }

    /// Enters or leaves power-safe mode: Sun-pointing safe mode held while
    /// on (the targets' passes go by uncounted), the schedule resumed after.
    pub fn set_power_safe(&mut self, on: bool) {
        self.power_safe = on;
    }

    pub fn is_power_safe(&self) -> bool {
        self.power_safe
    }

    pub fn force_detumble(&mut self) {
        self.detumble = true;
        self.low_rate_since_ns = None;
        self.high_rate_since_ns = None;
    }

    fn start(&mut self, inp: &GuidanceInput, from: Source, to: Source, kind: TransitionKind) {
        let tr = self.refs.plan(from, to, kind, inp.t_ns, inp.sky, inp.orbit, &inp.i_sys, &inp.h_wheels_b, &inp.omega_b_est);
        if kind == TransitionKind::Slew {
            self.report.count += 1;
            self.report.last_start_s = inp.t_ns as f64 * 1e-9;
            self.report.last_duration_s = tr.profile.duration_s;
            self.report.last_settle_s = f64::NAN;
            self.report.last_peak_rate_rad_s = tr.peak_rate_rad_s;
            self.report.last_limits_met = tr.limits_met;
        } else {
            self.roll_switches += 1;
        }
        self.phase = Phase::Blend(tr);
        self.last_transition = Some(tr);
    }

    fn from_estimate(inp: &GuidanceInput) -> Source {
        Source::Inertial { q_bi: inp.q_bi_est, omega_b: inp.omega_b_est, t0_ns: inp.t_ns }
    }

    fn next_source(&self) -> Source {
        if self.current < self.refs.targets.len() && !self.power_safe {
            Source::Target { index: self.current, roll: Roll::Sun }
        } else {
            Source::SunSafe
        }
    }

    /// Feeds back the control errors for settle detection.
    pub fn report_errors(&mut self, t_ns: i64, pointing_error_rad: f64, rate_error_rad_s: f64) {
        let st = &self.refs.settings;
        if let Some((end_ns, since)) = self.settle {
            if t_ns < end_ns {
                return;
            }
            if pointing_error_rad <= st.settle_error_rad && rate_error_rad_s <= st.settle_rate_rad_s {
                let since = since.unwrap_or(t_ns);
                if (t_ns - since) as f64 * 1e-9 >= st.settle_hold_s {
                    self.report.last_settle_s = (since - end_ns) as f64 * 1e-9;
                    self.settle = None;
                } else {
                    self.settle = Some((end_ns, Some(since)));
                }
            } else {
                self.settle = Some((end_ns, None));
            }
        }
    }

    /// One guidance cycle.
    pub fn update(&mut self, inp: &GuidanceInput) -> GuidanceOutput {
        let st = self.refs.settings;
        let t = inp.t_ns;
        // Detumble entry/exit.
        let w = inp.omega_b_est.norm();
        if !self.detumble && st.detumble_entry_rate_rad_s > 0.0 && w > st.detumble_entry_rate_rad_s {
            let since = *self.high_rate_since_ns.get_or_insert(t);
            if (t - since) as f64 * 1e-9 >= st.detumble_entry_hold_s {
                self.force_detumble();
            }
        } else {
            self.high_rate_since_ns = None;
        }
        if self.detumble {
            if w < st.detumble_exit_rate_rad_s {
                let since = *self.low_rate_since_ns.get_or_insert(t);
                if (t - since) as f64 * 1e-9 >= st.detumble_exit_hold_s {
                    self.detumble = false;
                    self.low_rate_since_ns = None;
                    let to = self.next_source();
                    self.start(inp, Self::from_estimate(inp), to, TransitionKind::Slew);
                }
            } else {
                self.low_rate_since_ns = None;
            }
            if self.detumble {
                return GuidanceOutput {
                    mode: Mode::Detumble,
                    reference: AttitudeReference { q_ri: inp.q_bi_est, omega_r_rad_s: Vector3::zeros(), omega_dot_r_rad_s2: Vector3::zeros() },
                    target: None,
                    target_visible: false,
                    payload_operation: false,
                    roll_frozen: false,
                    blending: false,
                };
            }
        }
        if self.pointing_since_ns == i64::MIN {
            // First guided cycle: blend from the estimated state.
            self.pointing_since_ns = t;
            let to = self.next_source();
            self.start(inp, Self::from_estimate(inp), to, TransitionKind::Slew);
        }
        // Transition end.
        if let Phase::Blend(tr) = self.phase {
            if t >= tr.end_ns() {
                self.phase = Phase::Point(tr.to);
                if tr.kind == TransitionKind::Slew {
                    self.settle = Some((tr.end_ns(), None));
                    self.pointing_since_ns = t;
                }
            }
        }
        // Target logic while pointing.
        let mut visible = false;
        let mut sun_roll_now = None;
        if let Phase::Point(src) = self.phase {
            match src {
                Source::Target { .. } if self.power_safe => self.start(inp, src, Source::SunSafe, TransitionKind::Slew),
                Source::Target { index, roll } => {
                    visible = self.refs.elevation_rad(index, t, inp.sky, &inp.orbit_now.r) >= st.elevation_mask_rad;
                    if visible {
                        self.seen = true;
                    }
                    let waited_out = st.target_wait_max_s > 0.0 && !self.seen && (t - self.pointing_since_ns) as f64 * 1e-9 > st.target_wait_max_s;
                    if (self.seen && !visible) || waited_out {
                        self.current = index + 1;
                        self.seen = false;
                        let to = self.next_source();
                        self.start(inp, src, to, TransitionKind::Slew);
                    } else {
                        sun_roll_now = self.manage_roll(inp, index, roll);
                    }
                }
                Source::SunSafe if self.power_safe => {
                    // Passes flown by in safe mode are skipped: the one under way when it rises, and those before.
                    if self.current < self.refs.targets.len() {
                        let up = self.refs.elevation_rad(self.current, t, inp.sky, &inp.orbit_now.r) >= st.elevation_mask_rad;
                        if self.seen && !up {
                            self.current += 1;
                        }
                        self.seen = up;
                    }
                }
                Source::SunSafe => {
                    if self.current < self.refs.targets.len() {
                        let to = self.next_source();
                        self.start(inp, src, to, TransitionKind::Slew);
                    }
                }
                Source::Inertial { .. } => {
                    let to = self.next_source();
                    self.start(inp, src, to, TransitionKind::Slew);
                }
            }
        }
        let (reference, mode, target, roll_frozen) = match self.phase {
            Phase::Point(src) => {
                // The Sun-roll reference manage_roll has just evaluated for this same source and instant.
                let r = sun_roll_now.unwrap_or_else(|| self.refs.eval(&src, t, inp.sky, &inp.orbit_now));
                match src {
                    Source::Target { index, roll } => (r, Mode::Target, Some(index), matches!(roll, Roll::Frozen(_))),
                    _ => (r, Mode::SunSafe, None, false),
                }
            }
            Phase::Blend(tr) => {
                let r = self.refs.eval_transition(&tr, t, inp.sky, &inp.orbit_now);
                match (tr.kind, tr.to) {
                    (TransitionKind::RollSwitch, Source::Target { index, roll }) => {
                        visible = self.refs.elevation_rad(index, t, inp.sky, &inp.orbit_now.r) >= st.elevation_mask_rad;
                        (r, Mode::Target, Some(index), matches!(roll, Roll::Frozen(_)))
                    }
                    (_, Source::Target { index, .. }) => (r, Mode::Slew, Some(index), false),
                    _ => (r, Mode::Slew, None, false),
                }
            }
        };
        let settled = self.settle.is_none();
        let blending = matches!(self.phase, Phase::Blend(_));
        GuidanceOutput { mode, reference, target, target_visible: visible, payload_operation: mode == Mode::Target && visible && settled, roll_frozen, blending }
    }

    /// Freezes the roll when the Sun-constrained reference is (about to be)
    /// unflyable, and returns to it when it is flyable again. Returns the
    /// Sun-roll reference now while the roll stays on the Sun (what this
    /// cycle then flies), None otherwise.
    fn manage_roll(&mut self, inp: &GuidanceInput, index: usize, roll: Roll) -> Option<AttitudeReference> {
        let st = self.refs.settings;
        let t = inp.t_ns;
        let sun_src = Source::Target { index, roll: Roll::Sun };
        let ahead_ns = t + (st.lookahead_s * 1e9) as i64;
        let (r, v, a) = self.ahead.at(inp.orbit, ahead_ns);
        let o_ahead = Rva { r, v, a };
        // Angle of the line of sight to the Sun or the anti-Sun, whichever is nearer: both are degenerate.
        let sun_angle = |los_jet: &Jet3, sun: &Jet3| {
            let (los, s) = (los_jet.v.normalize(), sun.v);
            los.cross(&s).norm().atan2(los.dot(&s).abs())
        };
        // Now the reference with its acceleration (flown from here), ahead its rate alone.
        let (r_now, los_now, sun_now) = self.refs.sun_roll::<Jet3>(index, t, inp.sky, &inp.orbit_now);
        let (r_ahead, los_ahead, sun_ahead) = self.refs.sun_roll::<Dual3>(index, ahead_ns, inp.sky, &o_ahead);
        let (a_now, a_ahead) = (sun_angle(&los_now, &sun_now), sun_angle(&los_ahead, &sun_ahead));
        let (w_now, w_ahead) = (r_now.omega_r_rad_s.norm(), r_ahead.omega_r_rad_s.norm());
        let limit = st.slew_rate_max_rad_s * st.roll_rate_fraction;
        match roll {
            Roll::Sun => {
                if w_now.max(w_ahead) > limit || a_now.min(a_ahead) < st.degenerate_angle_rad {
                    // Freeze with the frozen axis on the normal of the plane the
                    // line of sight sweeps, signed nearest the present attitude.
                    let x_now = dcm_from_quat(&r_now.q_ri).transpose() * st.sun_axis_b.cross(&st.payload_axis_b).normalize();
                    let los = los_now;
                    let n = los.v.cross(&los.d1);
                    let d = match n.try_normalize(1e-12 * los.v.norm_squared()) {
                        Some(n) if n.dot(&x_now) < 0.0 => -n,
                        Some(n) => n,
                        None => x_now,
                    };
                    self.start(inp, sun_src, Source::Target { index, roll: Roll::Frozen(d) }, TransitionKind::RollSwitch);
                    None
                } else {
                    Some(r_now)
                }
            }
            Roll::Frozen(_) => {
                if w_now.max(w_ahead) < 0.5 * limit && a_now.min(a_ahead) > 2.0 * st.degenerate_angle_rad {
                    self.start(inp, Source::Target { index, roll }, sun_src, TransitionKind::RollSwitch);
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::AnalyticEphemeris;

    /// The value-only evaluation of every kind of source is bit for bit the
    /// `q_ri` of the evaluation with jets, at instants spread over an orbit.
    #[test]
    fn value_only_sources_are_the_references_quaternions() {
        let eph = AnalyticEphemeris::default();
        let targets = vec![Target::from_geodetic("a", 0.3, 1.0, 0.0), Target::from_geodetic("b", -0.8, -2.5, 100.0)];
        let refs = References::new(targets, GuidanceSettings::default()).unwrap();
        let sources = [
            Source::Target { index: 0, roll: Roll::Sun },
            Source::Target { index: 1, roll: Roll::Sun },
            Source::Target { index: 0, roll: Roll::Frozen(Vector3::new(0.3, -0.9, 0.2).normalize()) },
            Source::SunSafe,
            Source::Inertial { q_bi: Vector4::new(0.1, -0.5, 0.3, 0.8).normalize(), omega_b: Vector3::new(1e-3, 2e-3, -4e-3), t0_ns: 5_000_000_000 },
        ];
        let (r0, w) = (earth::R_EARTH_M + 525e3, (earth::MU_EARTH_M3_S2 / (earth::R_EARTH_M + 525e3).powi(3)).sqrt());
        for k in 0..60 {
            let t_ns = k * 97_300_000_000;
            let u = w * t_ns as f64 * 1e-9;
            let (c, s) = u.sin_cos();
            let o = Rva { r: Vector3::new(r0 * c, 0.1 * r0 * s, r0 * s), v: Vector3::new(-s, 0.1 * c, c) * (r0 * w), a: Vector3::new(-c, -0.1 * s, -s) * (r0 * w * w) };
            let sky = Sky::new(t_ns - 400_000_000, &eph);
            for src in &sources {
                let q = refs.eval_at::<Vector3<f64>>(src, &At::new(t_ns, &sky, &o));
                assert_eq!(q.map(f64::to_bits), refs.eval(src, t_ns, &sky, &o).q_ri.map(f64::to_bits), "{src:?} at {t_ns} ns");
            }
        }
    }

    /// At the sky's own instant the Earth orientation is the ephemeris's, as
    /// the rotation by the zero angle gives it (`==`: a zero may differ in sign).
    #[test]
    fn sky_at_its_own_instant_is_the_ephemeris_orientation() {
        let eph = AnalyticEphemeris::default();
        for t_ns in [0, 1_234_567_891, 86_400_000_000_000] {
            let sky = Sky::new(t_ns, &eph);
            let w = sky.w_e_ecef.norm();
            let rotated = heliotrope_model::attitude::frame_rotation(&nalgebra::Unit::new_unchecked(sky.w_e_ecef / w), w * sky.dt(t_ns)) * sky.c_ei0;
            assert_eq!(sky.c_ecef_eci(t_ns), rotated);
            assert_eq!(sky.c_ecef_eci(t_ns), eph.c_ecef_eci(t_ns));
        }
    }

    #[test]
    fn slew_profile_is_c2_and_reaches_one() {
        for p in [SlewProfile::design(1.0, 0.02, 0.002), SlewProfile::design(0.01, 0.02, 0.002)] {
            assert!(p.duration_s >= 2.0 * p.ramp_s - 1e-12);
            let n = 20000;
            let mut prev = p.sigma(0.0);
            let h = p.duration_s / n as f64;
            for i in 1..=n {
                let s = p.sigma(i as f64 * h);
                assert!((s.0 - prev.0 - 0.5 * (s.1 + prev.1) * h).abs() < 1e-8);
                assert!((s.1 - prev.1 - 0.5 * (s.2 + prev.2) * h).abs() < 1e-7);
                prev = s;
            }
            assert!((prev.0 - 1.0).abs() < 1e-15 && prev.1 == 0.0);
        }
    }
}
