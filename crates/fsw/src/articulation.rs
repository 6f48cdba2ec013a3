//! Articulation guidance: Sun tracking with the corrected Eq. 24 (ERRATA E4),
//! step commands at a threshold, fixed and eclipse-hold modes, the travel
//! (cable-wrap) limit with unwinding in eclipse, pre-positioning for sunrise,
//! and the nominal model of the drive's rate profile (for the coupling feedforward).
//!
//! # Travel limit and unwinding
//! The Sun-facing angle is a family `d + 2 pi k`. In sunlight the channel
//! commands the member nearest its last command that lies within
//! `|theta| <= travel_limit_rad` (the long way round only when the near one
//! is beyond the limit: a forced unwind, which costs power). The channel
//! remembers how far the drive wound either way between two unwindings. At
//! eclipse entry it unwinds, in the dark where a full-turn move costs no
//! power: it moves to the member from which the coming eclipse and sunlit
//! arc, winding as the last ones did, stay furthest inside the limit. It then holds, and
//! pre-positions for sunrise: once the predicted time to sunrise is down to
//! the drive's remaining and next move plus `preposition_margin_s`, it
//! tracks the (dark) Sun direction again, so the arrays face the Sun when it rises.
//!
//! # Drive health check
//! A drive that is not commanded cannot show that it is stuck. A Sun-tracking
//! drive whose model has rested for `check_interval_s` gets a test move:
//! `check_rad` out (towards the Sun-facing angle, or the travel limit's centre
//! when the Sun is unknown) and back, queued as two commands like any move
//! and flown with its coupling feedforward; the fault monitor judges it
//! against the encoder as any move (fdir.rs). In sunlight the tracking steps
//! keep the drive busy and a test move comes only where they pause; in
//! eclipse, where the arrays hold, it costs no power. Test moves while the
//! payload images a target ([`ArrayChannel::imaging`]) become one
//! leg, a step of `check_rad` towards the Sun-facing angle after 15 s more of
//! rest (the tracking step brought forward): a drive whose acceleration
//! differs from the model's turns each move into a reaction the feedforward
//! misses (drives at twice the nominal acceleration: pointing 2-sigma 1.97x
//! the fixed case's with out-and-back test moves in passes, 1.11x without),
//! and without any a drive stuck in a pass waited for the next tracking step
//! (up to 72 s).
//!
//! # Staggering
//! [`ArrayChannel::held`] says whether moves from rest wait this cycle; the flight software
//! sets it from the other arrays' drives (flight.rs, one rule: no two drives'
//! ramps together), and [`ArrayChannel::others_ramps_s`] holds their ramps,
//! which a move from rest must not end in: two long moves started a ramp
//! apart (both arrays unwinding in eclipse) otherwise decelerate together
//! (drives at 1.25x the nominal rate and 2x its acceleration: the wheels
//! saturated for 0.6 s at the end of an unwinding, pointing 0.12 deg in a
//! pass). A move queued behind a running one and the return leg of a test
//! move never wait. Where the Sun sweeps about the axis (a slew about
//! the joint axis turns it at the slew rate), the step grows to
//! `step_span_s` of its motion (the desired angle's rate from its samples),
//! so each drive flies fewer, longer moves and the drives' ramps fit between
//! one another's: at 1.3 deg/s, 4 deg steps are triangular moves that are all
//! ramp, and two drives stepping so overlap their reactions beyond what the
//! wheels can cancel (dispersed campaign: body rate to 1.71 deg/s in slews
//! planned at 1.5).

use std::cell::Cell;

use heliotrope_model::attitude::frame_rotation;
use nalgebra::{Unit, Vector3};

use crate::drive_id::DriveIdentifier;

/// While the payload images, a drive's test move waits this much longer than
/// `check_interval_s` [s]: the tracking steps usually come first, and a
/// stuck drive is still flagged within a minute of the fault (30 + 15 s of
/// rest, a few seconds of move).
const IMAGING_CHECK_EXTRA_S: f64 = 15.0;

/// Time constant of the desired angle's rate estimate [s] (a few FSW cycles:
/// a slew's Sun sweep shows within a second, the step's own noise does not).
const DESIRED_RATE_TAU_S: f64 = 1.0;

/// Below this `|s_perp|` (Sun component normal to the joint axis, for a unit
/// Sun vector) the Sun is taken to lie along the joint axis and the command is held.
pub const SUN_ALONG_AXIS_TOL: f64 = 1e-9;

/// Wraps an angle into (-pi, pi].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// Corrected Eq. 24 (ERRATA E4) for any joint: the joint angle that brings
/// the power-face normal closest to the Sun, within pi of `theta_est_rad`.
///
/// `axis_b`: joint axis in the parent (bus) frame; `normal0_b`: power-face
/// normal in the appendage frame, which equals its bus components at
/// theta = 0 (perpendicular to the axis); `sun_b`: Sun direction in the bus
/// frame (any length). With `C_AB = R(e, theta)` the normal in B is
/// `n(theta) = R(e, theta)^T n0`, and the increment is
/// `delta = atan2(e . (n(theta_est) x s), n(theta_est) . s)` in (-pi, pi].
/// Returns `None` (hold the last command) when the Sun lies along the joint axis.
pub fn sun_tracking_angle_axis(axis_b: &Unit<Vector3<f64>>, normal0_b: &Vector3<f64>, sun_b: &Vector3<f64>, theta_est_rad: f64) -> Option<f64> {
    sun_tracking_angle_face(axis_b, &face_normal_b(axis_b, normal0_b, theta_est_rad), sun_b, theta_est_rad)
}

/// As [`sun_tracking_angle_axis`] with the power face's normal at
/// `theta_est_rad` given (`face_b = n(theta_est)`, B, from [`face_normal_b`]).
pub fn sun_tracking_angle_face(axis_b: &Unit<Vector3<f64>>, face_b: &Vector3<f64>, sun_b: &Vector3<f64>, theta_est_rad: f64) -> Option<f64> {
    let s = sun_b.try_normalize(1e-300)?;
    let e = axis_b.as_ref();
    if (s - e * e.dot(&s)).norm() < SUN_ALONG_AXIS_TOL {
        return None;
    }
    let delta = e.dot(&face_b.cross(&s)).atan2(face_b.dot(&s));
    Some(theta_est_rad + delta)
}

/// The power face's normal in B at joint angle `theta_rad`,
/// `n(theta) = R(e, theta)^T n0` (`axis_b` = e, `normal0_b` = n0 as in
/// [`sun_tracking_angle_axis`]; the length of n0).
pub fn face_normal_b(axis_b: &Unit<Vector3<f64>>, normal0_b: &Vector3<f64>, theta_rad: f64) -> Vector3<f64> {
    frame_rotation(axis_b, theta_rad).transpose() * normal0_b
}

/// Python contract: desired angle of an X-axis joint whose power face is +Z
/// at theta = 0 (the paper's geometry), corrected Eq. 24 in incremental form:
/// `delta = atan2(-(cos th s2 + sin th s3), cos th s3 - sin th s2)`,
/// `theta_d = theta_est + delta`. Returns `theta_est_rad` (hold) when the Sun
/// lies along the joint axis.
pub fn sun_tracking_angle(sun_b: &Vector3<f64>, theta_est_rad: f64) -> f64 {
    sun_tracking_angle_axis(&Vector3::x_axis(), &Vector3::z(), sun_b, theta_est_rad).unwrap_or(theta_est_rad)
}

/// Eq. 24 exactly as printed (wrong: arccos >= 0 always turns +theta). Kept
/// only so that a test can show it fails where the corrected form passes.
pub fn sun_tracking_angle_printed_eq24(sun_b: &Vector3<f64>, theta_est_rad: f64) -> f64 {
    let (s2, s3) = (sun_b.y, sun_b.z);
    let (st, ct) = theta_est_rad.sin_cos();
    let arg = ((ct * s3 - st * s2) / (s2 * s2 + s3 * s3).sqrt()).clamp(-1.0, 1.0);
    arg.acos() + theta_est_rad
}

/// Angle between the power-face normal at `theta_rad` and the Sun [rad].
pub fn array_sun_angle(axis_b: &Unit<Vector3<f64>>, normal0_b: &Vector3<f64>, sun_b: &Vector3<f64>, theta_rad: f64) -> f64 {
    let n = frame_rotation(axis_b, theta_rad).transpose() * normal0_b;
    n.normalize().dot(&sun_b.normalize()).clamp(-1.0, 1.0).acos()
}

/// Rest-to-rest trapezoidal rate profile of the drive (the nominal model of
/// the stepper driver: constant acceleration ramps, cruise at the rate limit;
/// triangular for short moves; zero acceleration means full rate at once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveProfile {
    pub start_s: f64,
    pub from_rad: f64,
    pub to_rad: f64,
    rate: f64,
    accel: f64,
    t_ramp: f64,
    pub duration_s: f64,
}

impl MoveProfile {
    pub fn new(start_s: f64, from_rad: f64, to_rad: f64, max_rate_rad_s: f64, accel_rad_s2: f64) -> Self {
        let d = (to_rad - from_rad).abs();
        let (rate, t_ramp, duration) = if accel_rad_s2 <= 0.0 {
            (max_rate_rad_s, 0.0, d / max_rate_rad_s)
        } else if d >= max_rate_rad_s * max_rate_rad_s / accel_rad_s2 {
            let tr = max_rate_rad_s / accel_rad_s2;
            (max_rate_rad_s, tr, d / max_rate_rad_s + tr)
        } else {
            let peak = (accel_rad_s2 * d).sqrt();
            let tr = peak / accel_rad_s2;
            (peak, tr, 2.0 * tr)
        };
        MoveProfile { start_s, from_rad, to_rad, rate, accel: accel_rad_s2, t_ramp, duration_s: duration }
    }

    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// Angle, rate and acceleration at `t_s`.
    pub fn at(&self, t_s: f64) -> (f64, f64, f64) {
        let dir = (self.to_rad - self.from_rad).signum();
        let t = t_s - self.start_s;
        if t <= 0.0 {
            return (self.from_rad, 0.0, 0.0);
        }
        if t >= self.duration_s {
            return (self.to_rad, 0.0, 0.0);
        }
        let (tr, v, a, dur) = (self.t_ramp, self.rate, self.accel, self.duration_s);
        let (p, r, acc) = if tr <= 0.0 {
            (v * t, v, 0.0)
        } else if t < tr {
            (0.5 * a * t * t, a * t, a)
        } else if t <= dur - tr {
            (0.5 * a * tr * tr + v * (t - tr), v, 0.0)
        } else {
            let tau = dur - t;
            ((self.to_rad - self.from_rad).abs() - 0.5 * a * tau * tau, a * tau, -a)
        };
        (self.from_rad + dir * p, dir * r, dir * acc)
    }
}

/// What the channel knows of the light this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    Sunlit,
    /// In eclipse; the predicted time to sunrise [s] when the orbit is known.
    Eclipse { sunrise_in_s: Option<f64> },
}

/// The member of the Sun-facing family `d + 2 pi k` nearest `from_rad` within
/// `|theta| <= limit_rad` (the nearest limit when none is inside, a limit under half a turn).
pub fn travel_target(desired_rad: f64, from_rad: f64, limit_rad: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let near = from_rad + wrap_pi(desired_rad - from_rad);
    if near.abs() <= limit_rad {
        return near;
    }
    // The other members on either side of the near one, nearest `from` first.
    let mut alts = [near - tau * near.signum(), near + tau * near.signum()];
    alts.sort_by(|a, b| (a - from_rad).abs().total_cmp(&(b - from_rad).abs()));
    alts.into_iter().find(|a| a.abs() <= limit_rad).unwrap_or(wrap_pi(desired_rad).clamp(-limit_rad, limit_rad))
}

/// The member of the Sun-facing family `d + 2 pi k` within `|theta| <= limit_rad`
/// from which an arc winding `up_rad` upwards and `down_rad` downwards (both >= 0)
/// stays furthest inside the limit; ties to the one nearest `from_rad`.
pub fn unwound_target(desired_rad: f64, from_rad: f64, limit_rad: f64, up_rad: f64, down_rad: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let base = wrap_pi(desired_rad);
    let peak = |m: f64| (m + up_rad).abs().max((m - down_rad).abs());
    (-3..=3)
        .map(|k| base + tau * k as f64)
        .filter(|m| m.abs() <= limit_rad)
        .min_by(|a, b| peak(*a).total_cmp(&peak(*b)).then((a - from_rad).abs().total_cmp(&(b - from_rad).abs())))
        .unwrap_or_else(|| travel_target(desired_rad, from_rad, limit_rad))
}

/// How far the drive wound from one unwinding to the next (an eclipse's
/// pre-positioning and a sunlit arc), from its command after the first [rad].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Arc {
    start_rad: f64,
    min_rad: f64,
    max_rad: f64,
}

/// Articulation mode of one array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArrayMode {
    /// Held at a fixed angle [rad].
    Fixed(f64),
    /// Sun tracking with step commands; holds in eclipse.
    SunTrack,
}

/// What the articulation asks of one drive this cycle, and its telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArrayCommand {
    /// Drive target angle [rad] (the latest command).
    pub target_rad: f64,
    /// A new command was issued this cycle.
    pub issued: bool,
    /// Desired angle from corrected Eq. 24 [rad] (the target when holding).
    pub desired_rad: f64,
    /// `desired - theta_est` [rad].
    pub error_rad: f64,
    /// Predicted joint angle of the nominal drive model now.
    pub theta_pred_rad: f64,
    /// Predicted joint rate and acceleration for the coupling feedforward:
    /// with a feedforward interval `T > 0` ([`ArrayChannel::ff_interval_s`])
    /// the **means over the coming interval** `[t, t + T]` (angle and rate
    /// increments over `T`), which is what a torque held for one cycle must
    /// cancel, also across profile corners and on the cycle a move starts;
    /// with `T = 0` the instantaneous values at `t`.
    pub theta_dot_pred_rad_s: f64,
    pub theta_ddot_pred_rad_s2: f64,
    /// The drive model's instantaneous rate now [rad/s].
    pub theta_dot_now_rad_s: f64,
    /// Holding (eclipse, Sun along the axis, or no Sun estimate).
    pub holding: bool,
    /// Pre-positioning for sunrise (tracking the Sun direction in eclipse).
    pub prepositioning: bool,
}

/// One array's articulation channel: stateful step logic and drive model.
#[derive(Debug, Clone)]
pub struct ArrayChannel {
    pub axis_b: Unit<Vector3<f64>>,
    pub normal0_b: Vector3<f64>,
    pub mode: ArrayMode,
    step_threshold_rad: f64,
    /// The drive's rate profile as the flight software knows it (nominal,
    /// then identified from the encoder when `identify` is set).
    pub drive: DriveIdentifier,
    /// Refine the drive model from each clean move's encoder samples.
    pub identify: bool,
    target_rad: f64,
    active: Option<MoveProfile>,
    pending: Option<f64>,
    initialised: bool,
    pub steps_commanded: u64,
    /// Feedforward interval `T` [s]: the flight-software cycle over which
    /// the coupling torque is held (0: instantaneous drive rates).
    pub ff_interval_s: f64,
    /// Step lead as a fraction `f` of the threshold (0: the paper's rule).
    /// See [`ArrayChannel::update`].
    pub step_lead_fraction: f64,
    /// Desired angle when the last Sun-tracking step was issued.
    desired_at_step: Option<f64>,
    /// A step covers at least this many seconds of the desired angle's
    /// motion (0: the threshold alone): where the Sun sweeps about the axis
    /// (a slew), steps grow so the drives' ramps fit apart (flight.rs).
    pub step_span_s: f64,
    /// The desired angle's rate [rad/s] (low-passed) and the last sample `(t, d)`.
    desired_rate_rad_s: f64,
    last_desired: Option<(f64, f64)>,
    /// Since when a move from rest is due but held (None: not waiting).
    pub waiting_since_s: Option<f64>,
    /// No move starts from rest this cycle (the flight software staggers the
    /// arrays' moves, so their ramps' reaction torques do not add on the
    /// wheels); a command queued behind a move is issued as usual.
    pub held: bool,
    /// The other drives' ramps `(start, end)` [s], set by the flight software
    /// each cycle when it staggers: a move from rest also waits while its
    /// deceleration would fall within one (two long moves started a ramp apart,
    /// an unwinding, end together otherwise). Empty: no such wait.
    pub others_ramps_s: Vec<(f64, f64)>,
    /// Drive health check: a test move once the drive model has rested this long [s] (infinite: none).
    pub check_interval_s: f64,
    /// ... out by this much and back [rad].
    pub check_rad: f64,
    /// The payload images (set by the flight software): a test move is then one leg (see `check_move`).
    pub imaging: bool,
    /// Test moves commanded (each is two of `steps_commanded`).
    pub checks_commanded: u64,
    /// Since when the drive model rests [s] (None while it moves).
    rest_since_s: Option<f64>,
    /// A test move's return leg, issued on the cycle after its outward leg.
    check_return_rad: Option<f64>,
    /// The active move, and the pending one, is a test move's leg.
    active_test: bool,
    pending_test: bool,
    /// The pending move is to be identified: not a test leg, nor queued behind
    /// one (a drive faster than its model turns round before the model
    /// does, which a move's fit from rest cannot follow).
    pending_identified: bool,
    /// Cable-wrap limit: commands stay within `|theta| <= travel_limit_rad` [rad] (infinite: none).
    pub travel_limit_rad: f64,
    /// Pre-positioning for sunrise ends this long before it [s].
    pub preposition_margin_s: f64,
    /// Pre-positioning for the coming sunrise has started (until sunlit).
    prepositioning: bool,
    /// The winding since the last unwinding, and how far the previous one went up and down [rad].
    arc: Option<Arc>,
    last_winding_rad: (f64, f64),
    /// The unwinding of this eclipse has been decided.
    unwound: bool,
    /// The last power-face normal asked for ([`Self::face_b`]).
    face: Cell<Option<KeptFace>>,
}

/// A power-face normal in B with the angle [rad], axis and zero-angle normal it is of.
type KeptFace = (f64, Unit<Vector3<f64>>, Vector3<f64>, Vector3<f64>);

impl ArrayChannel {
    /// The power face's normal in B at `theta_rad` ([`face_normal_b`] of
    /// `axis_b` and `normal0_b`): kept from the last call while the three are
    /// the same (a cycle asks at its estimated angle for the Sun tracking,
    /// then for FDIR's power check).
    pub fn face_b(&self, theta_rad: f64) -> Vector3<f64> {
        match self.face.get() {
            Some((th, e, n0, n)) if th == theta_rad && e == self.axis_b && n0 == self.normal0_b => n,
            _ => {
                let n = face_normal_b(&self.axis_b, &self.normal0_b, theta_rad);
                self.face.set(Some((theta_rad, self.axis_b, self.normal0_b, n)));
                n
            }
        }
    }

    pub fn new(axis_b: Unit<Vector3<f64>>, normal0_b: Vector3<f64>, mode: ArrayMode, step_threshold_rad: f64, drive_rate_rad_s: f64, drive_accel_rad_s2: f64) -> Self {
        ArrayChannel {
            axis_b,
            normal0_b,
            mode,
            step_threshold_rad,
            drive: DriveIdentifier::new(drive_rate_rad_s, drive_accel_rad_s2, 0.0),
            identify: false,
            target_rad: 0.0,
            active: None,
            pending: None,
            initialised: false,
            steps_commanded: 0,
            ff_interval_s: 0.0,
            step_lead_fraction: 0.0,
            desired_at_step: None,
            step_span_s: 0.0,
            desired_rate_rad_s: 0.0,
            last_desired: None,
            waiting_since_s: None,
            held: false,
            others_ramps_s: Vec::new(),
            check_interval_s: f64::INFINITY,
            check_rad: 0.0,
            imaging: false,
            checks_commanded: 0,
            rest_since_s: None,
            check_return_rad: None,
            active_test: false,
            pending_test: false,
            pending_identified: true,
            travel_limit_rad: f64::INFINITY,
            preposition_margin_s: 30.0,
            prepositioning: false,
            arc: None,
            last_winding_rad: (0.0, 0.0),
            unwound: false,
            face: Cell::new(None),
        }
    }

    /// The latest commanded target [rad].
    pub fn target_rad(&self) -> f64 {
        self.target_rad
    }

    /// Whether a ramp (acceleration or deceleration) of the drive model's
    /// active or queued move falls within `[t0_s, t1_s]`: where its reaction
    /// torque on the bus peaks.
    pub fn ramps_within(&self, t0_s: f64, t1_s: f64) -> bool {
        self.ramps_s().any(|(a, b)| a < t1_s && b > t0_s)
    }

    /// The ramps `(start, end)` [s] of the drive model's active move and of
    /// the one queued behind it: acceleration, then deceleration.
    pub fn ramps_s(&self) -> impl Iterator<Item = (f64, f64)> {
        let queued = self.active.zip(self.pending).map(|(m, to)| self.profile(m.end_s(), m.to_rad, to));
        self.active.into_iter().chain(queued).flat_map(|m| [(m.start_s, m.start_s + m.t_ramp), (m.end_s() - m.t_ramp, m.end_s())])
    }

    /// The acceleration ramp of a full-rate move of the drive model [s].
    pub fn ramp_s(&self) -> f64 {
        if self.drive.accel_rad_s2 > 0.0 {
            self.drive.rate_rad_s / self.drive.accel_rad_s2
        } else {
            0.0
        }
    }

    /// Whether the drive model moves at `t_s` (a move not yet ended, or one queued).
    pub fn is_moving_at(&self, t_s: f64) -> bool {
        self.pending.is_some() || self.active.is_some_and(|m| t_s < m.end_s())
    }

    /// Whether a move may be commanded at `t_s`: always behind a running one, from rest unless held.
    fn may_command(&self, t_s: f64) -> bool {
        !self.held || self.is_moving_at(t_s)
    }

    /// Whether a move to `to_rad` may be commanded at `t_s`: as
    /// [`Self::may_command`], and from rest only if its deceleration misses
    /// the other drives' ramps ([`Self::others_ramps_s`]).
    fn may_move(&self, t_s: f64, to_rad: f64) -> bool {
        if self.is_moving_at(t_s) {
            return true;
        }
        let m = self.profile(t_s, self.target_rad, to_rad);
        let (a, b) = (m.end_s() - m.t_ramp, m.end_s());
        !self.held && !self.others_ramps_s.iter().any(|&(c, d)| a < d && b > c)
    }

    /// The test move's outward leg when one is due at `t_s`, `toward_rad`
    /// the way it should go (the Sun-facing angle's side; 0: unknown). While
    /// the payload images (`imaging`) the test waits `IMAGING_CHECK_EXTRA_S`
    /// longer and is one leg only, a step of `check_rad` towards the Sun-facing
    /// angle (the tracking step it brings forward), never without that side known.
    fn check_move(&mut self, t_s: f64, toward_rad: f64) -> bool {
        let wait_s = self.check_interval_s + if self.imaging { IMAGING_CHECK_EXTRA_S } else { 0.0 };
        let due = self.rest_since_s.is_some_and(|t0| t_s - t0 >= wait_s);
        if !due || (self.imaging && toward_rad == 0.0) || self.check_rad <= 0.0 || !self.may_command(t_s) {
            return false;
        }
        let dir = if toward_rad != 0.0 { toward_rad.signum() } else if self.target_rad > 0.0 { -1.0 } else { 1.0 };
        let back = self.target_rad;
        let out = if (back + dir * self.check_rad).abs() <= self.travel_limit_rad { back + dir * self.check_rad } else { back - dir * self.check_rad };
        if self.imaging {
            self.command(t_s, out, false);
        } else {
            self.command(t_s, out, true);
            self.check_return_rad = Some(back);
        }
        self.checks_commanded += 1;
        true
    }

    /// The nominal (or identified) profile of a move.
    fn profile(&self, start_s: f64, from_rad: f64, to_rad: f64) -> MoveProfile {
        MoveProfile::new(start_s, from_rad, to_rad, self.drive.rate_rad_s, self.drive.accel_rad_s2)
    }

    /// An encoder angle at `t_s` (for the drive identification).
    pub fn observe_encoder(&mut self, t_s: f64, angle_rad: f64) {
        if self.identify {
            self.drive.sample(t_s, angle_rad);
        }
    }

    fn issue(&mut self, t_s: f64, target: f64) {
        self.command(t_s, target, false);
    }

    /// A command to `target` at `t_s`; `test`: a test move's leg.
    fn command(&mut self, t_s: f64, target: f64, test: bool) {
        match self.active {
            // The active move goes on unchanged (the driver queues the
            // target): it stays a clean move for the identification.
            Some(m) if t_s < m.end_s() => (self.pending, self.pending_test, self.pending_identified) = (Some(target), test, !test && !self.active_test),
            _ => {
                self.active = Some(self.profile(t_s, self.target_rad, target));
                (self.pending, self.active_test) = (None, test);
                self.identify_move(t_s, self.target_rad, target, !test);
            }
        }
        self.target_rad = target;
        self.steps_commanded += 1;
        self.waiting_since_s = None;
    }

    /// Hands a move starting at `t_s` to the drive identification (`fitted`: else it is watched by none).
    fn identify_move(&mut self, t_s: f64, from_rad: f64, to_rad: f64, fitted: bool) {
        match (self.identify, fitted) {
            (false, _) => {}
            (true, true) => self.drive.start(t_s, from_rad, to_rad),
            (true, false) => self.drive.stop(),
        }
    }

    /// Advances the drive model to `t_s` (moves end; a pending target starts).
    fn advance(&mut self, t_s: f64) -> (f64, f64, f64) {
        loop {
            let Some(m) = self.active else { return (self.target_rad, 0.0, 0.0) };
            if t_s < m.end_s() {
                return m.at(t_s);
            }
            match self.pending.take() {
                Some(next) => {
                    self.active = Some(self.profile(m.end_s(), m.to_rad, next));
                    self.active_test = std::mem::take(&mut self.pending_test);
                    let fitted = std::mem::replace(&mut self.pending_identified, true);
                    self.identify_move(m.end_s(), m.to_rad, next, fitted);
                }
                None => {
                    (self.active, self.active_test) = (None, false);
                    return (m.to_rad, 0.0, 0.0);
                }
            }
        }
    }

    /// The drive model at a time at or after the last `advance` (no state
    /// change): the active move, then the pending one from the active move's end.
    fn predict(&self, t_s: f64) -> (f64, f64, f64) {
        let Some(m) = self.active else { return (self.target_rad, 0.0, 0.0) };
        if t_s < m.end_s() {
            return m.at(t_s);
        }
        match self.pending {
            Some(next) => self.profile(m.end_s(), m.to_rad, next).at(t_s),
            None => (m.to_rad, 0.0, 0.0),
        }
    }

    /// The desired angle's rate at `t_s` from its samples (first-order low
    /// pass over `DESIRED_RATE_TAU_S`), after adding the sample `d` [rad].
    fn track_desired_rate(&mut self, t_s: f64, d: f64) -> f64 {
        if let Some((t0, d0)) = self.last_desired {
            let dt = t_s - t0;
            if dt > 0.0 {
                let a = dt / (dt + DESIRED_RATE_TAU_S);
                self.desired_rate_rad_s += a * (wrap_pi(d - d0) / dt - self.desired_rate_rad_s);
            }
        } else {
            self.desired_rate_rad_s = 0.0;
        }
        self.last_desired = Some((t_s, d));
        self.desired_rate_rad_s
    }

    /// Once per eclipse, with the Sun-facing angle `d` known: a full-turn move
    /// to the member from which the coming arc, wound as the last one, stays
    /// furthest inside the travel limit (none without a limit). True when commanded.
    fn unwind(&mut self, t_s: f64, d: f64) -> bool {
        if self.unwound || !self.travel_limit_rad.is_finite() || !self.may_command(t_s) {
            return false;
        }
        let (up, down) = self.last_winding_rad;
        let to = unwound_target(d, self.target_rad, self.travel_limit_rad, up, down);
        let needed = (to - travel_target(d, self.target_rad, self.travel_limit_rad)).abs() > std::f64::consts::PI;
        if needed && !self.may_move(t_s, to) {
            return false;
        }
        self.unwound = true;
        if needed {
            self.issue(t_s, to);
        }
        needed
    }

    /// One cycle. `sun_b`: estimated Sun direction in B (None if unknown);
    /// `light`: sunlit, or eclipse with the time to sunrise; `theta_est_rad`: encoder angle.
    ///
    /// Sun tracking steps when the desired angle (corrected Eq. 24) is at
    /// least the threshold `s` from the latest command, and commands the
    /// desired angle: the error runs through `[0, s)` like a sawtooth. With
    /// a lead `L = f s` (`step_lead_fraction` f > 0) and the desired angle
    /// known to move in the direction of the error (it moved by at least
    /// `s / 4` that way since the last step), the step comes at `s - L` and
    /// commands `desired + L` ahead: the step size is still `s` but the
    /// error runs through `[-L, s - L)`, centred for `f = 1/2`. Otherwise
    /// (first step, reversal not yet confirmed, desired at rest) the plain rule applies.
    /// Commands stay within the travel limit (see the module notes).
    pub fn update(&mut self, t_s: f64, sun_b: Option<&Vector3<f64>>, light: Light, theta_est_rad: f64) -> ArrayCommand {
        if !self.initialised {
            // The driver starts synchronised to the joint.
            self.target_rad = theta_est_rad;
            self.initialised = true;
        }
        // Bring the drive model to now first: a move that ended since the
        // last cycle hands over to its pending target (at the move's end, as
        // the driver does) before a new command is queued behind it.
        self.advance(t_s);
        let mut issued = false;
        if let Some(back) = self.check_return_rad.take() {
            self.command(t_s, back, true);
            issued = true;
        }
        let mut holding = false;
        let desired = match self.mode {
            ArrayMode::Fixed(angle) => {
                if (angle - self.target_rad).abs() > 1e-12 && self.may_move(t_s, angle) {
                    self.issue(t_s, angle);
                    issued = true;
                }
                angle
            }
            ArrayMode::SunTrack => {
                let facing = sun_b.and_then(|s| sun_tracking_angle_face(&self.axis_b, &self.face_b(theta_est_rad), s, theta_est_rad));
                let d = match light {
                    Light::Sunlit => {
                        self.prepositioning = false;
                        self.unwound = false;
                        facing
                    }
                    Light::Eclipse { sunrise_in_s } => {
                        if !self.unwound {
                            if let Some(a) = self.arc.take() {
                                self.last_winding_rad = (a.max_rad - a.start_rad, a.start_rad - a.min_rad);
                            }
                        }
                        if let Some(d) = facing {
                            issued |= self.unwind(t_s, d);
                            if let (Some(dt), false) = (sunrise_in_s, self.prepositioning) {
                                let to = travel_target(d, self.target_rad, self.travel_limit_rad);
                                let busy_s = self.active.map_or(0.0, |m| (m.end_s() - t_s).max(0.0));
                                self.prepositioning = dt <= busy_s + self.profile(t_s, self.target_rad, to).duration_s + self.preposition_margin_s;
                            }
                        }
                        facing.filter(|_| self.prepositioning)
                    }
                };
                let desired = match d {
                    Some(d) => {
                        // Compare with the latest command, not the encoder, so one error gives one command.
                        let from_cmd = travel_target(d, self.target_rad, self.travel_limit_rad);
                        let e = from_cmd - self.target_rad;
                        let thr = self.step_threshold_rad.max(self.step_span_s * self.track_desired_rate(t_s, d).abs());
                        let lead = self.step_lead_fraction.clamp(0.0, 0.95) * thr;
                        let moved = self.desired_at_step.map_or(0.0, |d0| wrap_pi(d - d0));
                        let leading = lead > 0.0 && moved.abs() >= 0.25 * thr && moved * e > 0.0;
                        // Only the steady steps wait: a catch-up (an error past twice the threshold) goes at once.
                        let due = e.abs() >= if leading { thr - lead } else { thr };
                        let cmd = if leading { from_cmd + lead * e.signum() } else { from_cmd }.clamp(-self.travel_limit_rad, self.travel_limit_rad);
                        let held = due && !self.may_move(t_s, cmd);
                        // Waiting only while the step is due and held (a step no longer due, the
                        // desired angle turned back, must not keep the other drives waiting).
                        if due && held {
                            self.waiting_since_s.get_or_insert(t_s);
                        } else if !due {
                            self.waiting_since_s = None;
                        }
                        if !held && due {
                            self.desired_at_step = Some(d);
                            self.issue(t_s, cmd);
                            issued = true;
                        }
                        d
                    }
                    None => {
                        holding = true;
                        (self.last_desired, self.waiting_since_s) = (None, None);
                        self.target_rad
                    }
                };
                // The winding since the last unwinding (or the start).
                let c = self.target_rad;
                if light == Light::Sunlit || self.unwound {
                    let a = self.arc.get_or_insert(Arc { start_rad: c, min_rad: c, max_rad: c });
                    (a.min_rad, a.max_rad) = (a.min_rad.min(c), a.max_rad.max(c));
                }
                if !issued {
                    let toward = facing.map_or(0.0, |d| travel_target(d, self.target_rad, self.travel_limit_rad) - self.target_rad);
                    issued = self.check_move(t_s, toward);
                }
                desired
            }
        };
        let (p, mut v, mut a) = self.advance(t_s);
        if self.is_moving_at(t_s) {
            self.rest_since_s = None;
        } else {
            self.rest_since_s.get_or_insert(t_s);
        }
        let v_now = v;
        if self.ff_interval_s > 0.0 {
            let (p1, v1, _) = self.predict(t_s + self.ff_interval_s);
            a = (v1 - v) / self.ff_interval_s;
            v = (p1 - p) / self.ff_interval_s;
        }
        ArrayCommand {
            target_rad: self.target_rad,
            issued,
            desired_rad: desired,
            error_rad: desired - theta_est_rad,
            theta_pred_rad: p,
            theta_dot_pred_rad_s: v,
            theta_ddot_pred_rad_s2: a,
            theta_dot_now_rad_s: v_now,
            holding,
            prepositioning: self.prepositioning,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_is_continuous_and_reaches_target() {
        for &(d, a) in &[(0.07, 0.035), (0.002, 0.035), (0.07, 0.0)] {
            let m = MoveProfile::new(1.0, 0.3, 0.3 - d, 0.0175, a);
            let (p, v, _) = m.at(m.end_s());
            assert!((p - (0.3 - d)).abs() < 1e-15 && v == 0.0);
            let mut prev = m.at(1.0).0;
            let n = 1000;
            for i in 1..=n {
                let t = 1.0 + m.duration_s * i as f64 / n as f64;
                let (p, v, _) = m.at(t);
                assert!((p - prev).abs() <= 0.0175 * m.duration_s / n as f64 * 1.0001);
                assert!(v <= 0.0);
                prev = p;
            }
        }
    }

    /// With a feedforward interval the predicted rate and acceleration are
    /// the increments over the coming interval: summed over the cycles of a
    /// move they give back the move, including the cycle the move starts on
    /// (where the instantaneous acceleration is still zero).
    #[test]
    fn interval_means_integrate_to_the_move() {
        let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::Fixed(0.0), 0.07, 2f64.to_radians(), 1f64.to_radians());
        ch.ff_interval_s = 0.1;
        let first = ch.update(0.0, None, Light::Sunlit, 0.0);
        assert!(!first.issued);
        ch.mode = ArrayMode::Fixed(4f64.to_radians());
        let (mut angle, mut rate) = (0.0, 0.0);
        for k in 0..100 {
            let c = ch.update(0.1 * k as f64, None, Light::Sunlit, 0.0);
            if k == 0 {
                assert!(c.issued && c.theta_ddot_pred_rad_s2 > 0.0);
            }
            angle += c.theta_dot_pred_rad_s * 0.1;
            rate += c.theta_ddot_pred_rad_s2 * 0.1;
        }
        assert!((angle - 4f64.to_radians()).abs() < 1e-12, "{angle}");
        assert!(rate.abs() < 1e-12);
    }

    /// A move ends between two cycles with a target pending: the driver
    /// starts the pending move at the end of the first, so a command issued
    /// on the next cycle queues behind it, and the model must agree.
    #[test]
    fn a_command_after_a_move_ends_queues_behind_the_pending_one() {
        let (rate, accel) = (2f64.to_radians(), 1f64.to_radians());
        let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::Fixed(0.0), 0.07, rate, accel);
        ch.update(0.0, None, Light::Sunlit, 0.0);
        let a = 4f64.to_radians();
        ch.mode = ArrayMode::Fixed(a);
        ch.update(0.0, None, Light::Sunlit, 0.0); // move A: 0 -> 4 deg, 4 s
        ch.mode = ArrayMode::Fixed(2.0 * a);
        ch.update(1.0, None, Light::Sunlit, 0.0); // pending P: 4 -> 8 deg from t = 4 s
        ch.mode = ArrayMode::Fixed(3.0 * a);
        let c = ch.update(4.05, None, Light::Sunlit, 0.0); // after A's end: queued behind P
        let p = MoveProfile::new(4.0, a, 2.0 * a, rate, accel);
        assert!(c.issued);
        assert!((c.theta_pred_rad - p.at(4.05).0).abs() < 1e-12, "{} vs {}", c.theta_pred_rad, p.at(4.05).0);
        let c = ch.update(9.0, None, Light::Sunlit, 0.0);
        assert!((c.theta_pred_rad - MoveProfile::new(8.0, 2.0 * a, 3.0 * a, rate, accel).at(9.0).0).abs() < 1e-12);
    }

    /// A desired angle moving at a constant rate, then reversing: with a half
    /// lead the error is centred (half the plain rule's mean, within half a
    /// threshold except while a reversal is being confirmed), steps stay one
    /// threshold apart, and the start and the reversal cost a step or two each, not a chatter.
    #[test]
    fn step_lead_centres_the_sawtooth() {
        let thr = 4f64.to_radians();
        let run = |f: f64| {
            let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::SunTrack, thr, 20f64.to_radians(), 0.0);
            ch.step_lead_fraction = f;
            let (mut errs, mut steps, mut theta) = (vec![], 0, 0.0);
            for k in 0..4000 {
                let t = 0.1 * k as f64;
                // Desired -a: Sun at angle a in the YZ plane (see the config test); 0.1 deg/s, reversing at 200 s.
                let a = if t < 200.0 { 0.1 * t } else { 20.0 - 0.1 * (t - 200.0) }.to_radians();
                let c = ch.update(t, Some(&Vector3::new(0.0, a.sin(), a.cos())), Light::Sunlit, theta);
                steps += usize::from(c.issued);
                theta = c.theta_pred_rad;
                // After the first step (the plain rule, with no motion known yet).
                if t > 60.0 {
                    errs.push(c.desired_rad - c.theta_pred_rad);
                }
            }
            let max = errs.iter().fold(0.0_f64, |m, e| m.max(e.abs())).to_degrees();
            let mean = errs.iter().map(|e| e.abs()).sum::<f64>().to_degrees() / errs.len() as f64;
            (max, mean, steps)
        };
        let (max0, mean0, n0) = run(0.0);
        let (max1, mean1, n1) = run(0.5);
        assert!(max0 < 4.1 && (mean0 - 2.0).abs() < 0.2, "plain rule: sawtooth [0, 4) deg, {max0} {mean0}");
        assert!(max1 < 3.1 && mean1 < 0.6 * mean0, "half lead: centred, {max1} {mean1}");
        assert!(n1 <= n0 + 3, "steps {n1} vs {n0}");
    }

    #[test]
    fn wrap_range() {
        assert_eq!(wrap_pi(std::f64::consts::PI), std::f64::consts::PI);
        assert!((wrap_pi(-std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-15);
        assert!((wrap_pi(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-15);
    }

    /// Staggering: a held channel at rest starts no move, a steady step nor a
    /// catch-up, but a step queued behind a running move goes as usual; released, the step goes.
    #[test]
    fn held_channel_defers_moves_from_rest_only() {
        let deg = std::f64::consts::PI / 180.0;
        let axis = Unit::new_normalize(Vector3::x());
        let sun_at = |angle: f64| Vector3::new(0.0, -angle.sin(), angle.cos());
        for error in [5.0 * deg, 30.0 * deg] {
            let mut ch = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
            ch.update(0.0, Some(&sun_at(0.0)), Light::Sunlit, 0.0);
            ch.held = true;
            let c = ch.update(1.0, Some(&sun_at(error)), Light::Sunlit, 0.0);
            assert!(!c.issued && !ch.is_moving_at(1.0) && ch.waiting_since_s == Some(1.0), "the move waits");
            ch.held = false;
            let c = ch.update(1.1, Some(&sun_at(error)), Light::Sunlit, 0.0);
            assert!(c.issued && ch.ramps_within(1.1, 1.2) && ch.waiting_since_s.is_none(), "released, it goes and ramps");
            ch.held = true;
            let c = ch.update(1.2, Some(&sun_at(error + 10.0 * deg)), Light::Sunlit, 0.0);
            assert!(c.issued && ch.is_moving_at(1.2), "queued behind the move");
        }
        // A held step that is no longer due (the Sun turned back) stops waiting.
        let mut back = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
        back.update(0.0, Some(&sun_at(0.0)), Light::Sunlit, 0.0);
        back.held = true;
        back.update(1.0, Some(&sun_at(5.0 * deg)), Light::Sunlit, 0.0);
        assert_eq!(back.waiting_since_s, Some(1.0));
        back.update(1.1, Some(&sun_at(1.0 * deg)), Light::Sunlit, 0.0);
        assert_eq!(back.waiting_since_s, None, "no longer due, no longer waiting");
    }

    /// Staggering the ends: a move from rest waits while its deceleration
    /// would fall within another drive's ramp (`others_ramps_s`), and goes
    /// once it clears; a step queued behind a running move never waits.
    #[test]
    fn a_move_from_rest_waits_while_it_would_end_in_another_drives_ramp() {
        let deg = std::f64::consts::PI / 180.0;
        let axis = Unit::new_normalize(Vector3::x());
        let sun_at = |angle: f64| Vector3::new(0.0, -angle.sin(), angle.cos());
        // The other drive: 100 deg at 2 deg/s and 1 deg/s^2 from 0 s, ramps [0, 2] and [50, 52] s.
        let mut other = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
        other.update(0.0, Some(&sun_at(0.0)), Light::Sunlit, 0.0);
        assert!(other.update(0.0, Some(&sun_at(100.0 * deg)), Light::Sunlit, 0.0).issued);
        let ramps: Vec<(f64, f64)> = other.ramps_s().collect();
        assert_eq!(ramps, vec![(0.0, 2.0), (50.0, 52.0)]);
        // This one: 96 deg (50 s) from t decelerates over [t + 48, t + 50] s, within [50, 52] s for t < 4 s.
        let mut ch = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
        ch.update(0.0, Some(&sun_at(0.0)), Light::Sunlit, 0.0);
        ch.others_ramps_s = ramps;
        for t in [1.0, 2.0, 3.9] {
            let c = ch.update(t, Some(&sun_at(96.0 * deg)), Light::Sunlit, 0.0);
            assert!(!c.issued && ch.waiting_since_s == Some(1.0), "from {t} s it would end within [50, 52] s: it waits");
        }
        let c = ch.update(4.0, Some(&sun_at(96.0 * deg)), Light::Sunlit, 0.0);
        assert!(c.issued && ch.ramps_within(52.5, 54.0) && !ch.ramps_within(50.0, 52.0), "past the other's ramp, it goes");
        // Queued behind its running move, a step is issued whatever the others' ramps.
        ch.others_ramps_s = vec![(0.0, 1e9)];
        assert!(ch.update(7.0, Some(&sun_at(150.0 * deg)), Light::Sunlit, 0.0).issued);
    }

    /// A move's ramps: acceleration `[start, start + tr]`, deceleration
    /// `[end - tr, end]`, and those of the move queued behind it.
    #[test]
    fn ramps_within_sees_both_ramps_of_the_active_and_queued_moves() {
        let deg = std::f64::consts::PI / 180.0;
        let axis = Unit::new_normalize(Vector3::x());
        let sun_at = |angle: f64| Vector3::new(0.0, -angle.sin(), angle.cos());
        let mut ch = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
        ch.update(0.0, Some(&sun_at(0.0)), Light::Sunlit, 0.0);
        // 10 deg at 2 deg/s and 1 deg/s^2: ramps of 2 s, 7 s in all (0 to 7 s).
        assert!(ch.update(0.0, Some(&sun_at(10.0 * deg)), Light::Sunlit, 0.0).issued);
        assert!((ch.ramp_s() - 2.0).abs() < 1e-12);
        assert!(ch.ramps_within(1.0, 1.5) && !ch.ramps_within(2.5, 4.5) && ch.ramps_within(4.5, 5.5) && !ch.ramps_within(7.5, 9.0));
        // A step queued behind it starts at 7 s.
        assert!(ch.update(3.0, Some(&sun_at(30.0 * deg)), Light::Sunlit, 0.0).issued);
        assert!(ch.ramps_within(7.5, 8.0) && !ch.ramps_within(10.0, 12.0));
    }

    /// Where the desired angle sweeps (a slew about the joint axis), each step
    /// spans `step_span_s` of its motion: fewer, longer moves than at the threshold.
    #[test]
    fn a_sweeping_sun_gets_steps_spanning_step_span_s() {
        let deg = std::f64::consts::PI / 180.0;
        let axis = Unit::new_normalize(Vector3::x());
        let sun_at = |angle: f64| Vector3::new(0.0, -angle.sin(), angle.cos());
        let steps = |span_s: f64| {
            let mut ch = ArrayChannel::new(axis, Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.2 * deg, 1.1 * deg);
            ch.step_span_s = span_s;
            let mut theta = 0.0;
            for k in 0..=600 {
                let t = 0.1 * k as f64;
                theta = ch.update(t, Some(&sun_at(1.3 * deg * t)), Light::Sunlit, theta).theta_pred_rad;
            }
            ch.steps_commanded
        };
        // 78 deg in 60 s: about 19 steps of 4 deg, about 8 of 1.3 deg/s x 8 s = 10.4 deg.
        let (plain, spanned) = (steps(0.0), steps(8.0));
        assert!((17..=21).contains(&plain) && (6..=9).contains(&spanned), "{plain} {spanned}");
    }

    /// Drive health check: a drive held in eclipse gets a test move once it
    /// has rested `check_interval_s`: out by `check_rad` towards the
    /// Sun-facing angle, then back (queued behind it), and the drive model
    /// ends where it started; a held or paused channel waits, and a busy one (steps
    /// more often than the interval) gets none.
    #[test]
    fn an_idle_drive_gets_a_test_move_out_and_back() {
        let deg = std::f64::consts::PI / 180.0;
        let sun_at = |angle: f64| Vector3::new(0.0, -angle.sin(), angle.cos());
        let new = || {
            let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::SunTrack, 4.0 * deg, 2.0 * deg, 1.0 * deg);
            (ch.check_interval_s, ch.check_rad) = (30.0, 2.0 * deg);
            ch
        };
        let dark = Light::Eclipse { sunrise_in_s: None };
        // The Sun-facing angle is +20 deg: the test move goes that way.
        let mut ch = new();
        let (mut targets, mut theta, mut moving_s) = (vec![], 0.0, 0.0);
        for k in 0..=1000 {
            let t = 0.1 * k as f64;
            let c = ch.update(t, Some(&sun_at(20.0 * deg)), dark, theta);
            if c.issued {
                targets.push((t, c.target_rad / deg));
            }
            theta = c.theta_pred_rad;
            moving_s += if c.theta_dot_now_rad_s != 0.0 { 0.1 } else { 0.0 };
        }
        assert_eq!(ch.checks_commanded, 2, "{targets:?}");
        assert!((targets[0].0 - 30.0).abs() < 0.11 && (targets[0].1 - 2.0).abs() < 1e-9, "{targets:?}");
        assert!((targets[1].0 - targets[0].0 - 0.1).abs() < 1e-9 && targets[1].1.abs() < 1e-9, "back, queued: {targets:?}");
        // Each test move: two triangular 2 deg legs of 2 sqrt(2) s; the next one 30 s after the drive rests.
        assert!((targets[2].0 - targets[0].0 - 30.0 - 4.0 * 2f64.sqrt()).abs() < 0.2, "{targets:?}");
        assert!(theta.abs() < 1e-12 && (moving_s - 2.0 * 4.0 * 2f64.sqrt()).abs() < 0.5, "{theta} {moving_s}");
        // Held: no test move while moves wait.
        let mut held = new();
        held.held = true;
        for k in 0..=600 {
            assert!(!held.update(0.1 * k as f64, Some(&sun_at(20.0 * deg)), dark, 0.0).issued);
        }
        // While the payload images: 15 s later, one leg towards the Sun-facing angle, none with that side unknown.
        let mut imaging = new();
        imaging.imaging = true;
        let issued: Vec<(f64, f64)> = (0..=600)
            .filter_map(|k| {
                let c = imaging.update(0.1 * k as f64, Some(&sun_at(20.0 * deg)), dark, 0.0);
                c.issued.then_some((0.1 * k as f64, c.target_rad / deg))
            })
            .collect();
        assert!(issued.len() == 1 && (issued[0].0 - 45.0).abs() < 0.11 && (issued[0].1 - 2.0).abs() < 1e-9, "{issued:?}");
        let mut blind = new();
        blind.imaging = true;
        for k in 0..=600 {
            assert!(!blind.update(0.1 * k as f64, None, dark, 0.0).issued);
        }
        // Tracking a Sun moving 0.2 deg/s (a step every 20 s): the steps keep the drive busy.
        let mut busy = new();
        let mut theta = 0.0;
        for k in 0..=1200 {
            let t = 0.1 * k as f64;
            theta = busy.update(t, Some(&sun_at(0.2 * deg * t)), Light::Sunlit, theta).theta_pred_rad;
        }
        assert!(busy.steps_commanded >= 5 && busy.checks_commanded == 0, "{} {}", busy.steps_commanded, busy.checks_commanded);
    }
}
