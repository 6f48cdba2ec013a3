//! Stepper-motor array drive: a hybrid stepper behind a gearbox turning a
//! revolute joint.
//!
//! # Model (all angles at the gearbox output, i.e. the joint angle theta)
//! * Full step `d_f = motor_step / gear_ratio`, microstep `d_m = d_f / microsteps`.
//! * The driver holds an integer field position `n` (microsteps); the field
//!   angle is `theta_e = n d_m`. Moves follow a trapezoidal rate profile
//!   (`max_rate_deg_s`, `accel_deg_s2`; 0 acceleration starts at full rate)
//!   and the field advances one microstep each time the profile crosses a
//!   microstep boundary, so the output moves in discrete steps.
//! * Powered torque on the joint (the hybrid stepper's sinusoidal
//!   torque-angle curve, one electrical cycle = 4 full steps):
//!   `tau = -T_h sin((pi/2)(theta - theta_e)/d_f) - c (theta_dot - omega_p)`
//!   with `T_h = holding_torque_nm`, holding stiffness
//!   `k = T_h pi / (2 d_f)`, and damping `c` acting on the slip rate against
//!   the profile rate `omega_p` (back-EMF/driver damping).
//! * **Maximum torque and missed steps.** The largest restoring torque is
//!   `T_h`, reached one full step behind the field. A load above `T_h` (or a
//!   field that runs away from an inertia it cannot accelerate) pushes the
//!   rotor past that point; it then falls into the next stable equilibrium
//!   one electrical cycle away, so steps are lost in multiples of **4 full
//!   steps**, and the driver does not know (open loop): the joint ends
//!   `4 k d_f` short of its command. `StepperOutput::slip_full_steps` reports
//!   that count (truth-side diagnostic); an encoder sees the resulting angle.
//!   Pull-out torque is taken equal to `T_h` at all step rates (array drives
//!   step at tens of full steps per second, far below the motor's corner speed).
//! * **Gearbox.** A torsional stiffness `k_g` (`gear_stiffness_nm_rad`; 0
//!   means rigid) in series with the magnetic stiffness, and a backlash
//!   (total free play `b`, `backlash_deg`) inside which no torque passes.
//!   The rotor's inertia is reflected into the joint (below), so the rotor
//!   angle is quasi-static: for the joint's lead `d` over the field (less
//!   half the backlash) the chain carries the torque `T` with
//!   `T_h sin((pi/2) d_m / d_f) = k_g (d - d_m)`, solved (Newton, tabulated once per drive: [`crate::chain`]) on the
//!   stable branch `|d_m| <= d_f`; the small-angle stiffness is
//!   `k k_g / (k + k_g)`. When the gear demands more than `T_h` the rotor
//!   slips one electrical cycle (4 full steps) toward the joint: the drive
//!   keeps that count (`StepperOutput::slip_full_steps`). With a rigid gear
//!   the joint itself sits on the torque-angle curve (below).
//! * **Joint friction and harness**: Coulomb `T_c tanh(theta_dot / v_s)`
//!   (smoothed over `v_s`) plus viscous `c_v theta_dot` at the output, and a
//!   cable-harness spring `-k_h (theta - theta_h)`, in every mode.
//! * Unpowered: detent torque `-T_d sin(2 pi theta / d_f)` (period one full step) plus the same damping.
//! * Locked (the fixed-array case): powered hold at the angle where the lock
//!   was engaged; commands are refused.
//! * Reflected rotor inertia `N^2 J_r` belongs to the joint's inertia;
//!   [`ArrayDrive::apply_reflected_inertia`] adds it to the appendage's
//!   inertia about the joint axis in the spacecraft model, which is exact
//!   for the joint-rate term and overstates the rotor's coupling to bus rates
//!   (by `(N^2 - N) J_r` on the cross term, `(N^2 - 1) J_r` on the bus axis).
//!
//! * **Missed-step burst** (a fault, [`ArrayDrive::miss_steps`]): the next
//!   `k` full steps the driver counts never reach the rotor (its field stays
//!   put while the count runs on), so the joint ends `k` full steps short of
//!   every later command and the driver does not know.
//!
//! [`ArrayDrive::torque_at`] evaluates the torque at any state without
//! changing the drive (an integrator's trial stages); [`ArrayDrive::commit`]
//! then advances the driver and the slip count to an accepted state.
//! [`ArrayDrive::torque`] does both, for a caller that holds the torque
//! between calls: it must call at a rate well above the holding-mode
//! natural frequency ([`ArrayDrive::recommended_dt_s`] gives `0.1 / omega_n`).

use heliotrope_model::config::{Fields, Problems};

use crate::chain::GearChain;
use heliotrope_model::Spacecraft;

use crate::spec::{self, Range, DEG};

/// Finest output microstep a drive may have [rad].
pub const MIN_STEP_RAD: f64 = 1e-7;

/// Operating mode of the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveMode {
    /// Powered, following commands.
    Stepping,
    /// Powered hold, commands refused (fixed-array case).
    Locked,
    /// Windings off: detent torque only.
    Unpowered,
}

/// How the mission integrates a drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveModel {
    /// The drive applies its torque to the joint (the default).
    Compliant,
    /// The joint follows the smooth rate profile exactly (perfectly stiff
    /// drive, torque an output): an explicit simplification for ablations.
    Kinematic,
}

/// Array drive parameters. Defaults: a 1.8 deg hybrid stepper behind a 100:1
/// harmonic gear (0.018 deg output full step), 2 N m output holding torque,
/// 0.1 N m detent, rotor 2e-6 kg m^2 (NEMA-11/14 class; 0.02 kg m^2 reflected),
/// 1 deg/s slew with 2 deg/s^2 ramps. Damping 25 N m s/rad gives about 10 %
/// of critical on the reference 1.6 kg m^2 array.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayDriveSpec {
    /// Body name of the driven appendage.
    pub joint: String,
    /// Motor full-step angle [deg] (default 1.8).
    pub motor_step_deg: f64,
    /// Gear ratio, motor turns per output turn (default 100).
    pub gear_ratio: f64,
    /// Microsteps per full step (default 1).
    pub microsteps: u64,
    /// Powered holding (= pull-out) torque at the output [N m] (default 2.0).
    pub holding_torque_nm: f64,
    /// Unpowered detent torque at the output [N m] (default 0.1).
    pub detent_torque_nm: f64,
    /// Damping on the slip rate [N m s/rad] (default 25).
    pub damping_nm_s_rad: f64,
    /// Motor rotor inertia [kg m^2] (default 2e-6).
    pub rotor_inertia_kg_m2: f64,
    /// Output slew rate [deg/s] (default 1.0).
    pub max_rate_deg_s: f64,
    /// Output ramp acceleration [deg/s^2]; 0 starts and stops at full rate (default 2.0).
    pub accel_deg_s2: f64,
    /// Initial mode: "stepping" (default), "locked" or "unpowered".
    pub mode: DriveMode,
    /// Gearbox torsional stiffness at the output [N m/rad] (default 0: rigid).
    pub gear_stiffness_nm_rad: f64,
    /// Gearbox backlash, total free play at the output [deg] (default 0).
    pub backlash_deg: f64,
    /// Joint Coulomb friction at the output [N m] (default 0).
    pub friction_coulomb_nm: f64,
    /// Speed over which the Coulomb friction is smoothed [deg/s] (default 0.1).
    pub friction_smoothing_deg_s: f64,
    /// Joint viscous friction [N m s/rad] (default 0).
    pub friction_viscous_nm_s_rad: f64,
    /// Cable-harness torsional stiffness across the joint [N m/rad] (default 0: slip rings).
    pub harness_stiffness_nm_rad: f64,
    /// Joint angle at which the harness is relaxed [deg] (default 0).
    pub harness_rest_deg: f64,
    /// "compliant" (default) or "kinematic".
    pub drive_model: DriveModel,
}

impl Default for ArrayDriveSpec {
    fn default() -> Self {
        ArrayDriveSpec {
            joint: String::new(),
            motor_step_deg: 1.8,
            gear_ratio: 100.0,
            microsteps: 1,
            holding_torque_nm: 2.0,
            detent_torque_nm: 0.1,
            damping_nm_s_rad: 25.0,
            rotor_inertia_kg_m2: 2e-6,
            max_rate_deg_s: 1.0,
            accel_deg_s2: 2.0,
            mode: DriveMode::Stepping,
            gear_stiffness_nm_rad: 0.0,
            backlash_deg: 0.0,
            friction_coulomb_nm: 0.0,
            friction_smoothing_deg_s: 0.1,
            friction_viscous_nm_s_rad: 0.0,
            harness_stiffness_nm_rad: 0.0,
            harness_rest_deg: 0.0,
            drive_model: DriveModel::Compliant,
        }
    }
}

impl ArrayDriveSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = ArrayDriveSpec::default();
        let mode = match t.opt_str("mode", errs) {
            None | Some("stepping") => DriveMode::Stepping,
            Some("locked") => DriveMode::Locked,
            Some("unpowered") => DriveMode::Unpowered,
            Some(other) => {
                errs.push(t.key_path("mode"), format!("unknown mode '{other}' (expected \"stepping\", \"locked\" or \"unpowered\")"));
                DriveMode::Stepping
            }
        };
        let drive_model = match t.opt_str("drive_model", errs) {
            None | Some("compliant") => DriveModel::Compliant,
            Some("kinematic") => DriveModel::Kinematic,
            Some(other) => {
                errs.push(t.key_path("drive_model"), format!("unknown drive model '{other}' (expected \"compliant\" or \"kinematic\")"));
                DriveModel::Compliant
            }
        };
        let s = ArrayDriveSpec {
            joint: t.name("joint", errs).unwrap_or_default().to_string(),
            motor_step_deg: spec::num(t, "motor_step_deg", d.motor_step_deg, Range::Within(1e-6, 90.0), errs),
            gear_ratio: spec::num(t, "gear_ratio", d.gear_ratio, Range::Within(1e-3, 1e6), errs),
            microsteps: spec::count(t, "microsteps", d.microsteps, 1, errs),
            holding_torque_nm: spec::num(t, "holding_torque_nm", d.holding_torque_nm, Range::Positive, errs),
            detent_torque_nm: spec::num(t, "detent_torque_nm", d.detent_torque_nm, Range::NonNegative, errs),
            damping_nm_s_rad: spec::num(t, "damping_nm_s_rad", d.damping_nm_s_rad, Range::NonNegative, errs),
            // Stepper rotors are 1e-7 to 1e-3 kg m^2.
            rotor_inertia_kg_m2: spec::num(t, "rotor_inertia_kg_m2", d.rotor_inertia_kg_m2, Range::Within(0.0, 1.0), errs),
            // Slower than 1e-3 deg/s no drive tracks the Sun (0.06 deg/s in orbit);
            // the bounds keep every move's duration a representable number of nanoseconds.
            max_rate_deg_s: spec::num(t, "max_rate_deg_s", d.max_rate_deg_s, Range::Within(1e-3, 1e4), errs),
            accel_deg_s2: spec::num(t, "accel_deg_s2", d.accel_deg_s2, Range::Within(0.0, 1e6), errs),
            mode,
            gear_stiffness_nm_rad: spec::num(t, "gear_stiffness_nm_rad", d.gear_stiffness_nm_rad, Range::NonNegative, errs),
            backlash_deg: spec::num(t, "backlash_deg", d.backlash_deg, Range::Within(0.0, 10.0), errs),
            friction_coulomb_nm: spec::num(t, "friction_coulomb_nm", d.friction_coulomb_nm, Range::NonNegative, errs),
            friction_smoothing_deg_s: spec::num(t, "friction_smoothing_deg_s", d.friction_smoothing_deg_s, Range::Positive, errs),
            friction_viscous_nm_s_rad: spec::num(t, "friction_viscous_nm_s_rad", d.friction_viscous_nm_s_rad, Range::NonNegative, errs),
            harness_stiffness_nm_rad: spec::num(t, "harness_stiffness_nm_rad", d.harness_stiffness_nm_rad, Range::NonNegative, errs),
            harness_rest_deg: spec::num(t, "harness_rest_deg", d.harness_rest_deg, Range::Any, errs),
            drive_model,
        };
        // The driver counts microsteps in an i64: a resolution below 1e-7 rad
        // (0.02 arcsec) is beyond any drive and would overflow the count.
        if s.step_rad() < MIN_STEP_RAD {
            errs.push(t.key_path("microsteps"), format!("output microstep motor_step_deg / gear_ratio / microsteps = {:.3e} rad is below {MIN_STEP_RAD:e} rad", s.step_rad()));
        }
        s
    }

    /// Output full-step angle [rad].
    pub fn full_step_rad(&self) -> f64 {
        self.motor_step_deg * DEG / self.gear_ratio
    }

    /// Output microstep angle [rad]: the step resolution.
    pub fn step_rad(&self) -> f64 {
        self.full_step_rad() / self.microsteps as f64
    }

    /// Small-angle magnetic holding stiffness at the output [N m/rad].
    pub fn magnetic_stiffness_nm_rad(&self) -> f64 {
        self.holding_torque_nm * std::f64::consts::FRAC_PI_2 / self.full_step_rad()
    }

    /// Small-angle stiffness of the whole chain (magnet in series with the gear) [N m/rad].
    pub fn stiffness_nm_rad(&self) -> f64 {
        let k = self.magnetic_stiffness_nm_rad();
        match self.gear_stiffness_nm_rad {
            g if g > 0.0 => k * g / (k + g),
            _ => k,
        }
    }

    /// Damping-like slope of the torque in the joint rate at `theta_dot_rad_s`
    /// [N m s/rad]: driver damping, viscous friction and the smoothed Coulomb
    /// friction (steepest at rest: `T_c / v_s`).
    pub fn damping_slope_nm_s_rad(&self, theta_dot_rad_s: f64) -> f64 {
        let vs = self.friction_smoothing_deg_s * DEG;
        let sech = 1.0 / (theta_dot_rad_s / vs).cosh();
        self.damping_nm_s_rad + self.friction_viscous_nm_s_rad + self.friction_coulomb_nm / vs * sech * sech
    }

    /// `N^2 J_r` [kg m^2].
    pub fn reflected_inertia_kg_m2(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.rotor_inertia_kg_m2
    }

    /// Duration of a move of `distance_rad` from rest to rest [s].
    pub fn move_duration_s(&self, distance_rad: f64) -> f64 {
        Profile::new(distance_rad.abs(), self.max_rate_deg_s * DEG, self.accel_deg_s2 * DEG).duration_s
    }
}

/// A rest-to-rest trapezoidal (or triangular, or constant-rate) profile.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Profile {
    distance: f64,
    v: f64,
    a: f64,
    t_acc: f64,
    duration_s: f64,
}

impl Profile {
    fn new(distance: f64, vmax: f64, a: f64) -> Self {
        if a <= 0.0 {
            return Profile { distance, v: vmax, a: 0.0, t_acc: 0.0, duration_s: distance / vmax };
        }
        if distance >= vmax * vmax / a {
            let t_acc = vmax / a;
            Profile { distance, v: vmax, a, t_acc, duration_s: distance / vmax + t_acc }
        } else {
            let t_acc = (distance / a).sqrt();
            Profile { distance, v: a * t_acc, a, t_acc, duration_s: 2.0 * t_acc }
        }
    }

    /// Acceleration at time `t` into the move (positive while speeding up).
    fn accel_at(&self, t: f64) -> f64 {
        if self.a == 0.0 || t <= 0.0 || t >= self.duration_s {
            0.0
        } else if t < self.t_acc {
            self.a
        } else if t <= self.duration_s - self.t_acc {
            0.0
        } else {
            -self.a
        }
    }

    /// Distance covered and rate at time `t` into the move.
    fn at(&self, t: f64) -> (f64, f64) {
        if t >= self.duration_s {
            return (self.distance, 0.0);
        }
        if t <= 0.0 {
            return (0.0, 0.0);
        }
        if self.a == 0.0 {
            return (self.v * t, self.v);
        }
        let t_dec = self.duration_s - self.t_acc;
        if t < self.t_acc {
            (0.5 * self.a * t * t, self.a * t)
        } else if t <= t_dec {
            (0.5 * self.a * self.t_acc * self.t_acc + self.v * (t - self.t_acc), self.v)
        } else {
            let r = self.duration_s - t;
            (self.distance - 0.5 * self.a * r * r, self.a * r)
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Move {
    start_ns: i64,
    end_ns: i64,
    n0: i64,
    steps: i64,
    dir: i64,
    profile: Profile,
}

impl Move {
    /// Whether the profile's acceleration jumps within `[from_ns, to_ns]`:
    /// the start, the ends of the acceleration phases, the end.
    fn corner_within(&self, from_ns: i64, to_ns: i64) -> bool {
        let t_acc_ns = spec::s_to_ns(self.profile.t_acc);
        let near = |c: i64| c >= from_ns && c <= to_ns;
        near(self.start_ns) || near(self.end_ns) || (self.profile.a > 0.0 && (near(self.start_ns + t_acc_ns) || near(self.end_ns - t_acc_ns)))
    }
}

/// A drive's field through an interval without commands ([`ArrayDrive::field_through`]),
/// and the Coulomb friction at the last joint rate asked ([`ArrayDrive::torque_in`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSpan {
    field: Span,
    /// The rate's bits and its Coulomb friction [N m].
    coulomb: (u64, f64),
}

impl FieldSpan {
    /// Whether the field is held (no move in progress) through the interval.
    pub fn is_held(&self) -> bool {
        matches!(self.field, Span::Held(_))
    }

    /// Whether the field follows one move's profile through the interval (neither held nor re-derived).
    pub fn on_profile(&self) -> bool {
        matches!(self.field, Span::Moving { .. })
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Span {
    /// The field angle, held [rad].
    Held(f64),
    /// On `mv`'s smooth profile, less the microsteps lost before `miss` [rad].
    Moving { mv: Move, miss: f64 },
    /// A move ends or a burst is consumed within the interval.
    General,
}

/// One drive evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepperOutput {
    /// Joint torque on the appendage about +e_j [N m] (reaction on the bus).
    pub torque_nm: f64,
    /// Field (commanded electrical) angle [rad].
    pub field_angle_rad: f64,
    /// Profile rate [rad/s].
    pub profile_rate_rad_s: f64,
    /// A move is in progress.
    pub moving: bool,
    /// Full steps the output is behind the field, in whole electrical cycles
    /// (a multiple of 4; positive when the joint lags in +theta): steps missed.
    pub slip_full_steps: i64,
}

/// The smooth motion of a drive treated as rigid ([`ArrayDrive::rigid_motion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    /// Joint angle on the rate profile [rad].
    pub theta_rad: f64,
    pub theta_dot_rad_s: f64,
    pub theta_ddot_rad_s2: f64,
    pub moving: bool,
}

/// The driver's bookkeeping: field position and the active and pending moves.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Driver {
    n: i64,
    active: Option<Move>,
    pending: Option<i64>,
    /// When the last move ended (None while one is in progress or before any).
    idle_since_ns: Option<i64>,
}

/// The drive: spec, driver state (field position, active and pending move,
/// mode) and the rotor's slip count.
#[derive(Debug, Clone)]
pub struct ArrayDrive {
    spec: ArrayDriveSpec,
    d_f: f64,
    d_m: f64,
    mode: DriveMode,
    driver: Driver,
    target_n: i64,
    /// Electrical cycles the rotor sits ahead of the field (quasi-static
    /// rotor behind a compliant gear; always 0 with a rigid gear).
    well: i64,
    /// Microsteps counted by the driver that the field never made (signed, along +theta).
    lost_n: i64,
    /// A missed-step burst being consumed: from the count `from_n`, the next `len_n` microsteps are lost.
    burst: Option<(i64, i64)>,
    /// The magnet-gear chain's torque-lead curve.
    chain: GearChain,
    /// From the spec, for the torque's hot path: half the backlash [rad],
    /// the Coulomb friction's smoothing rate [rad/s], the harness's rest angle [rad].
    half_backlash_rad: f64,
    friction_smoothing_rad_s: f64,
    harness_rest_rad: f64,
    /// The damping slope at the top rate [N m s/rad] ([`Self::settle_time_moving_s`]).
    moving_damping_nm_s_rad: f64,
}

impl ArrayDrive {
    /// A drive synchronised (field at the nearest microstep) to the joint angle `theta0_rad`.
    pub fn new(spec: ArrayDriveSpec, theta0_rad: f64) -> Self {
        let d_f = spec.full_step_rad();
        let d_m = spec.step_rad();
        let n = (theta0_rad / d_m).round() as i64;
        let chain = GearChain::new(spec.holding_torque_nm, d_f, spec.gear_stiffness_nm_rad);
        ArrayDrive {
            mode: spec.mode,
            d_f,
            d_m,
            driver: Driver { n, active: None, pending: None, idle_since_ns: None },
            target_n: n,
            well: 0,
            lost_n: 0,
            burst: None,
            chain,
            half_backlash_rad: 0.5 * spec.backlash_deg * DEG,
            friction_smoothing_rad_s: spec.friction_smoothing_deg_s * DEG,
            harness_rest_rad: spec.harness_rest_deg * DEG,
            moving_damping_nm_s_rad: spec.damping_slope_nm_s_rad(spec.max_rate_deg_s.to_radians()),
            spec,
        }
    }

    pub fn spec(&self) -> &ArrayDriveSpec {
        &self.spec
    }

    pub fn mode(&self) -> DriveMode {
        self.mode
    }

    /// Changes mode; entering `Locked` or `Unpowered` abandons any move (the
    /// field stays where it is).
    pub fn set_mode(&mut self, mode: DriveMode) {
        if mode != DriveMode::Stepping {
            self.driver.active = None;
            self.driver.pending = None;
            self.target_n = self.driver.n;
        }
        self.mode = mode;
    }

    /// The field angle the driver believes the joint is at [rad].
    pub fn field_angle_rad(&self) -> f64 {
        self.driver.n as f64 * self.d_m
    }

    /// Microsteps the field is behind the driver's count `n` (signed, along
    /// +theta): those lost before and those of a burst being consumed.
    fn missed_n(&self, n: i64) -> i64 {
        self.lost_n + self.burst.map_or(0, |(from, len)| (n - from).signum() * (n - from).abs().min(len))
    }

    /// Whether a burst is swallowing the driver's steps at count `n` (the field does not move).
    fn stalled(&self, n: i64) -> bool {
        self.burst.is_some_and(|(from, len)| (n - from).abs() < len)
    }

    /// A missed-step burst from `t_ns`: the next `full_steps` full steps the
    /// driver counts (in whichever direction it moves) never reach the
    /// rotor. Its field stays put meanwhile, so no torque spike comes of it;
    /// the joint ends that far short of every later command.
    pub fn miss_steps(&mut self, t_ns: i64, full_steps: u64) {
        self.driver = self.driver_at(t_ns);
        self.settle_burst();
        let n = self.driver.n;
        self.burst = Some((n, full_steps as i64 * self.spec.microsteps as i64));
    }

    /// Books a fully consumed burst as lost.
    fn settle_burst(&mut self) {
        if let Some((from, len)) = self.burst {
            if (self.driver.n - from).abs() >= len {
                self.lost_n += (self.driver.n - from).signum() * len;
                self.burst = None;
            }
        }
    }

    /// The latest commanded target [rad] (quantised).
    pub fn target_rad(&self) -> f64 {
        self.target_n as f64 * self.d_m
    }

    pub fn is_moving(&self) -> bool {
        self.driver.active.is_some() || self.driver.pending.is_some()
    }

    /// Whether the field's acceleration jumps within `[t_ns - before_ns,
    /// t1_ns]` for the move in progress at `t_ns`: its start, the ends of its
    /// acceleration phases, its end (where a queued move starts), or whether it
    /// consumes a missed-step burst (the field stalls and resumes).
    /// These are the instants that excite the drive chain's own mode; between
    /// them the field's acceleration is constant and the chain follows it
    /// quasi-statically. A move ended before `t_ns` is not seen
    /// ([`Self::idle_since_ns`] is its end).
    pub fn corner_near(&self, t_ns: i64, before_ns: i64, t1_ns: i64) -> bool {
        let Some(mv) = self.driver_at(t_ns).active else { return false };
        self.burst.is_some() || mv.corner_within(t_ns - before_ns, t1_ns)
    }

    /// [`Self::corner_near`] for `span`, the field through `[t_ns, t1_ns]`
    /// ([`Self::field_through`]), without re-deriving the driver: a held
    /// field has no move, a field on one move's profile no burst.
    pub fn corner_near_in(&self, span: &FieldSpan, t_ns: i64, before_ns: i64, t1_ns: i64) -> bool {
        match span.field {
            Span::Held(_) => false,
            Span::Moving { ref mv, .. } => mv.corner_within(t_ns - before_ns, t1_ns),
            Span::General => self.corner_near(t_ns, before_ns, t1_ns),
        }
    }

    /// When the last move ended, if the drive is at rest [ns].
    pub fn idle_since_ns(&self) -> Option<i64> {
        if self.is_moving() {
            None
        } else {
            self.driver.idle_since_ns
        }
    }

    /// Holding-mode natural frequency for a joint inertia (appendage about
    /// its joint axis plus reflected rotor) [rad/s].
    pub fn natural_frequency_rad_s(&self, joint_inertia_kg_m2: f64) -> f64 {
        (self.spec.stiffness_nm_rad() / joint_inertia_kg_m2).sqrt()
    }

    /// Largest advisable interval between drive calls, `0.1 / omega_n` [s].
    pub fn recommended_dt_s(&self, joint_inertia_kg_m2: f64) -> f64 {
        0.1 / self.natural_frequency_rad_s(joint_inertia_kg_m2)
    }

    /// Settling time of the holding mode for a joint inertia, the joint
    /// moving at `theta_dot_rad_s` (0 after a move): the ringing envelope
    /// `exp(-c t / 2J)` falls to `exp(-4)` (1.8 %) in `8 J / c` [s], `c` the
    /// damping slope at that rate (the smoothed Coulomb friction damps only
    /// near zero rate: in the sample drive 54 N m s/rad at rest, 25 moving).
    pub fn settle_time_s(&self, joint_inertia_kg_m2: f64, theta_dot_rad_s: f64) -> f64 {
        Self::settle_time_with(joint_inertia_kg_m2, self.spec.damping_slope_nm_s_rad(theta_dot_rad_s))
    }

    /// [`Self::settle_time_s`] at the drive's top rate `max_rate_deg_s`,
    /// where its chain is least damped (the damping slope taken once) [s].
    pub fn settle_time_moving_s(&self, joint_inertia_kg_m2: f64) -> f64 {
        Self::settle_time_with(joint_inertia_kg_m2, self.moving_damping_nm_s_rad)
    }

    /// `8 J / c` [s].
    fn settle_time_with(joint_inertia_kg_m2: f64, damping_nm_s_rad: f64) -> f64 {
        8.0 * joint_inertia_kg_m2 / damping_nm_s_rad
    }

    /// Adds the reflected rotor inertia `N^2 J_r e e^T` to the driven
    /// appendage of `sc` (see the module notes); errors if the joint is unknown.
    pub fn apply_reflected_inertia(&self, sc: &mut Spacecraft) -> Result<(), String> {
        let k = sc.bodies.iter().position(|b| b.name == self.spec.joint && b.joint.is_some()).ok_or_else(|| format!("no appendage named '{}'", self.spec.joint))?;
        let e = sc.joint(k).axis.into_inner();
        sc.bodies[k].inertia_kg_m2 += e * e.transpose() * self.spec.reflected_inertia_kg_m2();
        Ok(())
    }

    /// Commands a move to `target_rad` (rounded to the step resolution) at
    /// `t_ns`. If a move is in progress the target is latched and executed
    /// when it ends (the latest command replaces an earlier pending one).
    /// Returns false (and does nothing) unless the mode is `Stepping`.
    pub fn command_angle(&mut self, t_ns: i64, target_rad: f64) -> bool {
        if self.mode != DriveMode::Stepping {
            return false;
        }
        self.driver = self.driver_at(t_ns);
        let target = (target_rad / self.d_m).round() as i64;
        self.target_n = target;
        if self.driver.active.is_some() {
            self.driver.pending = Some(target);
        } else {
            self.driver.active = self.move_from(t_ns, self.driver.n, target);
        }
        true
    }

    /// Commands a move by `delta_rad` relative to the latest target.
    pub fn command_step(&mut self, t_ns: i64, delta_rad: f64) -> bool {
        let target = self.target_rad() + delta_rad;
        self.command_angle(t_ns, target)
    }

    /// The move from field position `n0` to `target` starting at `t_ns` (None if already there).
    fn move_from(&self, t_ns: i64, n0: i64, target: i64) -> Option<Move> {
        let steps = (target - n0).abs();
        if steps == 0 {
            return None;
        }
        let profile = Profile::new(steps as f64 * self.d_m, self.spec.max_rate_deg_s * DEG, self.spec.accel_deg_s2 * DEG);
        Some(Move { start_ns: t_ns, end_ns: t_ns + spec::s_to_ns(profile.duration_s), n0, steps, dir: (target - n0).signum(), profile })
    }

    /// The driver at `t_ns` (at or after its last update): moves that ended
    /// are finished and a pending one started at their end; the field
    /// position follows the active move's profile in whole microsteps.
    fn driver_at(&self, t_ns: i64) -> Driver {
        let mut d = self.driver;
        while let Some(mv) = d.active {
            if t_ns >= mv.end_ns {
                d.n = mv.n0 + mv.dir * mv.steps;
                d.active = d.pending.take().and_then(|next| self.move_from(mv.end_ns, d.n, next));
                if d.active.is_none() {
                    d.idle_since_ns = Some(mv.end_ns);
                }
                continue;
            }
            let (p, _) = mv.profile.at(spec::ns_to_s(t_ns - mv.start_ns));
            let k = ((p / self.d_m) + 1e-9).floor() as i64;
            d.n = mv.n0 + mv.dir * k.min(mv.steps);
            break;
        }
        d
    }

    /// The move in progress at `t_ns` and the time into it [s].
    fn move_at(d: &Driver, t_ns: i64) -> Option<(Move, f64)> {
        d.active.map(|mv| (mv, spec::ns_to_s(t_ns - mv.start_ns)))
    }

    /// Advances the driver to `t_ns` and returns the motion of a perfectly
    /// stiff drive: the joint on the smooth trapezoidal profile, without the
    /// microstep staircase and the holding compliance of [`Self::torque`]
    /// (the `"kinematic"` drive model).
    pub fn rigid_motion(&mut self, t_ns: i64) -> RigidMotion {
        self.driver = self.driver_at(t_ns);
        match Self::move_at(&self.driver, t_ns) {
            Some((mv, t)) => {
                let (p, v) = mv.profile.at(t);
                let dir = mv.dir as f64;
                let (miss, stalled) = (self.missed_n(self.driver.n) as f64 * self.d_m, self.stalled(self.driver.n));
                let (v, a) = if stalled { (0.0, 0.0) } else { (dir * v, dir * mv.profile.accel_at(t)) };
                RigidMotion { theta_rad: mv.n0 as f64 * self.d_m + dir * p - miss, theta_dot_rad_s: v, theta_ddot_rad_s2: a, moving: true }
            }
            None => RigidMotion { theta_rad: self.motor_angle_rad(), theta_dot_rad_s: 0.0, theta_ddot_rad_s2: 0.0, moving: false },
        }
    }

    /// Field angle and profile rate at `t_ns` without changing the drive:
    /// the microstep staircase, or with `smooth` its running mean (the
    /// smooth profile).
    fn field_at(&self, t_ns: i64, smooth: bool) -> (f64, f64) {
        let d = self.driver_at(t_ns);
        let miss = self.missed_n(d.n) as f64 * self.d_m;
        match Self::move_at(&d, t_ns) {
            Some((mv, t)) => {
                let (p, v) = mv.profile.at(t);
                let dir = mv.dir as f64;
                let rate = if self.stalled(d.n) { 0.0 } else { dir * v };
                (if smooth { mv.n0 as f64 * self.d_m + dir * p } else { d.n as f64 * self.d_m } - miss, rate)
            }
            None => (d.n as f64 * self.d_m - miss, 0.0),
        }
    }

    /// The field's actual angle now: the driver's count less the missed steps [rad].
    fn motor_angle_rad(&self) -> f64 {
        (self.driver.n - self.missed_n(self.driver.n)) as f64 * self.d_m
    }

    /// Lead of the joint over the rotor's stable equilibrium, less half the
    /// backlash (0 inside it) [rad].
    #[inline]
    fn lead(&self, theta_e: f64, theta_rad: f64) -> f64 {
        let d = theta_rad - theta_e - 4.0 * self.d_f * self.well as f64;
        if self.half_backlash_rad == 0.0 {
            // What the general form gives without backlash, signed zeros and NaN included.
            return d;
        }
        d.signum() * (d.abs() - self.half_backlash_rad).max(0.0)
    }

    /// Torque of the magnet-gear chain on the joint for a lead `d` [N m]
    /// (quasi-static rotor: [`crate::chain`]).
    #[inline]
    fn chain_torque(&self, d: f64) -> f64 {
        self.chain.torque_nm(d)
    }

    /// Magnitude-signed Coulomb friction at the joint rate (smoothed through
    /// zero rate), opposing the motion [N m].
    #[inline]
    fn coulomb_nm(&self, theta_dot_rad_s: f64) -> f64 {
        let s = &self.spec;
        s.friction_coulomb_nm * crate::smooth_sign(theta_dot_rad_s / self.friction_smoothing_rad_s)
    }

    /// Friction and harness torque on the joint, the Coulomb part given ([`Self::coulomb_nm`]) [N m].
    #[inline]
    fn passive_torque(&self, theta_rad: f64, theta_dot_rad_s: f64, coulomb_nm: f64) -> f64 {
        let s = &self.spec;
        -s.friction_viscous_nm_s_rad * theta_dot_rad_s - coulomb_nm - s.harness_stiffness_nm_rad * (theta_rad - self.harness_rest_rad)
    }

    /// Torque of the drive assembly on the joint (about +e_j, reaction on
    /// the parent) at `t_ns` for the joint at `theta_rad`, `theta_dot_rad_s`,
    /// without changing the drive [N m].
    pub fn torque_at(&self, t_ns: i64, theta_rad: f64, theta_dot_rad_s: f64) -> f64 {
        let (theta_e, rate) = self.field_at(t_ns, false);
        self.torque_given(theta_e, rate, theta_rad, theta_dot_rad_s)
    }

    /// As [`Self::torque_at`] with the field's microstep staircase replaced
    /// by its running mean, the smooth rate profile. The staircase forces
    /// the joint at the microstep rate `omega_p / d_m`; where that is well
    /// above the holding-mode frequency the joint filters it (by
    /// `(omega_n d_m / omega_p)^2`), and an integrator may then take steps
    /// longer than a microstep. The joint then lags the staircase's mean by
    /// nothing instead of about half a microstep.
    pub fn torque_at_smooth(&self, t_ns: i64, theta_rad: f64, theta_dot_rad_s: f64) -> f64 {
        let (theta_e, rate) = self.field_at(t_ns, true);
        self.torque_given(theta_e, rate, theta_rad, theta_dot_rad_s)
    }

    /// The field over `[t0_ns, t1_ns]`, an interval in which the driver
    /// takes no command, for the smooth torque at many instants of it
    /// ([`Self::torque_in`]): held (no move in progress at `t0_ns`: a move
    /// starts only by a command), on one move's profile (a move in progress
    /// past `t1_ns` and no missed-step burst being consumed), or else
    /// re-derived at each instant.
    pub fn field_through(&self, t0_ns: i64, t1_ns: i64) -> FieldSpan {
        let d = self.driver_at(t0_ns);
        let field = match d.active {
            None => Span::Held(d.n as f64 * self.d_m - self.missed_n(d.n) as f64 * self.d_m),
            Some(mv) if mv.end_ns > t1_ns && self.burst.is_none() => Span::Moving { mv, miss: self.lost_n as f64 * self.d_m },
            Some(_) => Span::General,
        };
        // NaN's bits: no rate asked yet.
        FieldSpan { field, coulomb: (f64::NAN.to_bits(), f64::NAN) }
    }

    /// [`Self::torque_at_smooth`] at `t_ns` within the interval of `span`
    /// ([`Self::field_through`]): the same torque to the bit, the field not
    /// re-derived from the driver, and the Coulomb friction of the last joint
    /// rate asked reused (the trapezoidal sub-step asks twice at each rate) [N m].
    #[inline]
    pub fn torque_in(&self, span: &mut FieldSpan, t_ns: i64, theta_rad: f64, theta_dot_rad_s: f64) -> f64 {
        let (theta_e, rate) = self.field_in(span, t_ns);
        if span.coulomb.0 != theta_dot_rad_s.to_bits() {
            span.coulomb = (theta_dot_rad_s.to_bits(), self.coulomb_nm(theta_dot_rad_s));
        }
        self.torque_with(theta_e, rate, theta_rad, theta_dot_rad_s, span.coulomb.1)
    }

    fn torque_given(&self, theta_e: f64, rate: f64, theta_rad: f64, theta_dot_rad_s: f64) -> f64 {
        self.torque_with(theta_e, rate, theta_rad, theta_dot_rad_s, self.coulomb_nm(theta_dot_rad_s))
    }

    /// The drive torque against the field `theta_e` moving at `rate`, the Coulomb friction given [N m].
    #[inline]
    fn torque_with(&self, theta_e: f64, rate: f64, theta_rad: f64, theta_dot_rad_s: f64, coulomb_nm: f64) -> f64 {
        let s = &self.spec;
        let drive = match self.mode {
            DriveMode::Stepping | DriveMode::Locked => self.chain_torque(self.lead(theta_e, theta_rad)) - s.damping_nm_s_rad * (theta_dot_rad_s - rate),
            DriveMode::Unpowered => -s.detent_torque_nm * (std::f64::consts::TAU * theta_rad / self.d_f).sin() - s.damping_nm_s_rad * theta_dot_rad_s,
        };
        drive + self.passive_torque(theta_rad, theta_dot_rad_s, coulomb_nm)
    }

    /// The joint's lead over the smooth field at `t_ns` as a fraction of the
    /// pull-out distance (1: the torque-angle curve's peak; beyond it the
    /// rotor slips). A rigid gear's pull-out distance is one full step.
    pub fn lead_fraction(&self, t_ns: i64, theta_rad: f64) -> f64 {
        self.fraction_of_pull_out(self.field_at(t_ns, true).0, theta_rad)
    }

    /// [`Self::lead_fraction`] at `t_ns` within the interval of `span`
    /// ([`Self::field_through`]), the field not re-derived from the driver.
    pub fn lead_fraction_in(&self, span: &FieldSpan, t_ns: i64, theta_rad: f64) -> f64 {
        self.fraction_of_pull_out(self.field_in(span, t_ns).0, theta_rad)
    }

    /// The lead over the field `theta_e` as a fraction of the pull-out distance.
    fn fraction_of_pull_out(&self, theta_e: f64, theta_rad: f64) -> f64 {
        let kg = self.spec.gear_stiffness_nm_rad;
        let pull_out = self.d_f + if kg > 0.0 { self.spec.holding_torque_nm / kg } else { 0.0 };
        self.lead(theta_e, theta_rad).abs() / pull_out
    }

    /// The smooth field's angle [rad] and rate [rad/s] at `t_ns` within the
    /// interval of `span`: the same as `field_at(t_ns, true)`.
    #[inline]
    fn field_in(&self, span: &FieldSpan, t_ns: i64) -> (f64, f64) {
        match span.field {
            Span::Held(theta_e) => (theta_e, 0.0),
            Span::Moving { ref mv, miss } => {
                let (p, v) = mv.profile.at(spec::ns_to_s(t_ns - mv.start_ns));
                let dir = mv.dir as f64;
                (mv.n0 as f64 * self.d_m + dir * p - miss, dir * v)
            }
            Span::General => self.field_at(t_ns, true),
        }
    }

    /// Advances the driver to `t_ns` with the joint at `theta_rad`: moves
    /// end, and a rotor pulled past its pull-out point (compliant gear) slips
    /// one electrical cycle toward the joint, as often as needed.
    pub fn commit(&mut self, t_ns: i64, theta_rad: f64) {
        self.driver = self.driver_at(t_ns);
        self.settle_burst();
        let kg = self.spec.gear_stiffness_nm_rad;
        if kg <= 0.0 || self.mode == DriveMode::Unpowered {
            return;
        }
        let pull_out = self.d_f + self.spec.holding_torque_nm / kg;
        let theta_e = self.field_at(t_ns, true).0;
        let d = self.lead(theta_e, theta_rad);
        if d.is_finite() && d.abs() > pull_out {
            // Whole cycles past pull-out, toward the joint.
            self.well += d.signum() as i64 * ((d.abs() - pull_out) / (4.0 * self.d_f)).ceil() as i64;
        }
    }

    /// Full steps the joint lags the field, in whole electrical cycles (positive: behind in +theta).
    /// With a compliant gear the rotor's slips are counted; with a rigid one
    /// the joint itself sits in the well nearest it.
    pub fn slip_full_steps(&self, theta_rad: f64) -> i64 {
        if self.spec.gear_stiffness_nm_rad > 0.0 {
            -4 * self.well + self.missed_n(self.driver.n) / self.spec.microsteps as i64
        } else {
            4 * ((self.field_angle_rad() - theta_rad) / (4.0 * self.d_f)).round() as i64
        }
    }

    /// Advances the driver to `t_ns` ([`Self::commit`]) and returns the
    /// joint torque for the coming interval, given the true joint angle and rate.
    pub fn torque(&mut self, t_ns: i64, theta_rad: f64, theta_dot_rad_s: f64) -> StepperOutput {
        self.commit(t_ns, theta_rad);
        let rate = if self.stalled(self.driver.n) { 0.0 } else { Self::move_at(&self.driver, t_ns).map_or(0.0, |(mv, t)| mv.dir as f64 * mv.profile.at(t).1) };
        let theta_e = self.motor_angle_rad();
        StepperOutput {
            torque_nm: self.torque_given(theta_e, rate, theta_rad, theta_dot_rad_s),
            field_angle_rad: theta_e,
            profile_rate_rad_s: rate,
            moving: self.driver.active.is_some(),
            slip_full_steps: self.slip_full_steps(theta_rad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_backlash_the_lead_is_the_general_form() {
        let drive = ArrayDrive::new(ArrayDriveSpec { backlash_deg: 0.0, ..ArrayDriveSpec::default() }, 0.0);
        for theta in [0.0, -0.0, 1e-300, -3e-5, 0.02, -0.7, f64::INFINITY, f64::NAN] {
            let d = theta - 0.0 - 4.0 * drive.d_f * drive.well as f64;
            let general = d.signum() * (d.abs() - drive.half_backlash_rad).max(0.0);
            let lead = drive.lead(0.0, theta);
            assert!(lead.to_bits() == general.to_bits() || (lead.is_nan() && general.is_nan()), "{theta}: {lead} against {general}");
        }
    }
}
