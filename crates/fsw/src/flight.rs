//! The flight-software cycle: measurements in, actuator commands and
//! telemetry out. Built once from the nominal spacecraft, the `[fsw]`
//! configuration and the onboard models; `step` allocates nothing.

use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_model::Spacecraft;
use nalgebra::{Matrix3, Unit, Vector3, Vector4};

use crate::align::AttitudeReference;
use crate::articulation::{ArrayChannel, ArrayCommand, ArrayMode, Light};
use crate::config::{CouplingRates, FswConfig, InitialMode};
use crate::control::{AttitudeController, Bdot, MomentumManager, WheelAllocator};
use crate::coupling_id::{CouplingEstimator, MODEL_TRACKING_RAD};
use crate::earth;
use crate::fdir::{next_eclipse_s, EventKind, Fdir, FdirInput};
use crate::guidance::{Guidance, GuidanceInput, Mode, References, Rva, Sky};
use crate::models::{OnboardEphemeris, OnboardOrbitModel};
use crate::nav::{css_sun_vector_b, triad, GpsFix, HeadModel, JointEstimator, Mekf, OrbitEstimator, OrbitSource};
use crate::nominal::Nominal;
use crate::sunrise::sunrise_in_s;
use heliotrope_model::attitude as quat;

/// A gyro sample: body rate [rad/s] (the mean over the interval ending at `t_ns`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroSample {
    pub t_ns: i64,
    pub omega_b_rad_s: Vector3<f64>,
}

/// A star-tracker attitude taken at `t_ns` (may be before the cycle time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarTrackerSample {
    pub t_ns: i64,
    pub q_bi: Vector4<f64>,
}

/// A magnetometer sample [T], body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetometerSample {
    pub t_ns: i64,
    pub b_b_t: Vector3<f64>,
}

/// Everything the sensors delivered this cycle (`None`: nothing new or
/// invalid), one slot per unit of each kind: every unit is used (gyros and
/// magnetometers averaged, each star-tracker head and fine Sun sensor an
/// update of its own). Preallocate with [`Measurements::new`] and reuse.
#[derive(Debug, Clone)]
pub struct Measurements {
    pub gyros: Vec<Option<GyroSample>>,
    /// One per star-tracker head, in the order of `[fsw.nav] star_tracker`.
    pub star_trackers: Vec<Option<StarTrackerSample>>,
    /// Fine Sun sensor directions in B (unit), one per head.
    pub fine_sun_b: Vec<Option<Vector3<f64>>>,
    /// Coarse Sun sensor currents (same order as `css_normals_b`); `css_valid` says whether they are new.
    pub css_currents: Vec<f64>,
    pub css_valid: bool,
    pub magnetometers: Vec<Option<MagnetometerSample>>,
    pub gps: Option<GpsFix>,
    /// Encoder angle of each appendage joint [rad] (body order without the bus).
    pub encoder_rad: Vec<Option<f64>>,
    /// Wheel speeds relative to the bus [rad/s] (tachometers).
    pub wheel_speed_rad_s: Vec<f64>,
    /// The battery's depth of discharge from the power system's telemetry [-] (None: no new reading).
    pub battery_dod: Option<f64>,
}

impl Measurements {
    /// One gyro, fine Sun sensor and magnetometer, and the flight software's star-tracker heads.
    pub fn new(fsw: &Fsw) -> Self {
        Self::with_units(fsw, 1, 1, 1)
    }

    /// For `gyros`, `fine_sun_sensors` and `magnetometers` units.
    pub fn with_units(fsw: &Fsw, gyros: usize, fine_sun_sensors: usize, magnetometers: usize) -> Self {
        Measurements {
            gyros: vec![None; gyros],
            star_trackers: vec![None; fsw.star_tracker_heads()],
            fine_sun_b: vec![None; fine_sun_sensors],
            css_currents: vec![0.0; fsw.cfg.css_normals_b.len()],
            css_valid: false,
            magnetometers: vec![None; magnetometers],
            gps: None,
            encoder_rad: vec![None; fsw.nominal.n_joints()],
            wheel_speed_rad_s: vec![0.0; fsw.alloc.n()],
            battery_dod: None,
        }
    }

    /// Marks every sample as not new (keeps the buffers).
    pub fn clear(&mut self) {
        self.gyros.iter_mut().for_each(|g| *g = None);
        self.star_trackers.iter_mut().for_each(|s| *s = None);
        self.fine_sun_b.iter_mut().for_each(|s| *s = None);
        self.css_valid = false;
        self.magnetometers.iter_mut().for_each(|m| *m = None);
        self.gps = None;
        self.encoder_rad.iter_mut().for_each(|e| *e = None);
        self.battery_dod = None;
    }

    /// The mean of this cycle's gyro samples (those of the latest sample time).
    pub fn gyro(&self) -> Option<GyroSample> {
        let t = self.gyros.iter().flatten().map(|g| g.t_ns).max()?;
        let (sum, n) = self.gyros.iter().flatten().filter(|g| g.t_ns == t).fold((Vector3::zeros(), 0.0), |(s, n), g| (s + g.omega_b_rad_s, n + 1.0));
        Some(GyroSample { t_ns: t, omega_b_rad_s: sum / n })
    }

    /// The mean of this cycle's magnetometer samples (those of the latest sample time).
    pub fn magnetometer(&self) -> Option<MagnetometerSample> {
        let t = self.magnetometers.iter().flatten().map(|m| m.t_ns).max()?;
        let (sum, n) = self.magnetometers.iter().flatten().filter(|m| m.t_ns == t).fold((Vector3::zeros(), 0.0), |(s, n), m| (s + m.b_b_t, n + 1.0));
        Some(MagnetometerSample { t_ns: t, b_b_t: sum / n })
    }

    /// The first fine Sun sensor with a valid direction this cycle.
    pub fn fine_sun(&self) -> Option<Vector3<f64>> {
        self.fine_sun_b.iter().flatten().next().copied()
    }
}

/// Which measurements the attitude filter used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavMode {
    /// Not initialised yet.
    Uninitialised,
    StarTracker,
    /// Sun sensors + magnetometer.
    Fallback,
    /// Gyro propagation only.
    Propagating,
}

/// Flight-software telemetry of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Telemetry {
    pub t_ns: i64,
    pub mode: Mode,
    pub nav_mode: NavMode,
    pub q_bi_est: Vector4<f64>,
    pub omega_b_est_rad_s: Vector3<f64>,
    pub gyro_bias_b_rad_s: Vector3<f64>,
    pub attitude_3sigma_b_rad: Vector3<f64>,
    pub reference: AttitudeReference,
    pub attitude_error_b_rad: Vector3<f64>,
    pub rate_error_b_rad_s: Vector3<f64>,
    /// Angle between the estimated and the reference payload axis [rad].
    pub pointing_error_est_rad: f64,
    pub target: Option<usize>,
    pub target_visible: bool,
    pub payload_operation: bool,
    pub roll_frozen: bool,
    /// A slew or roll switch is in progress.
    pub blending: bool,
    pub slew_count: u64,
    pub last_slew_duration_s: f64,
    pub last_settle_s: f64,
    pub torque_cmd_b_nm: Vector3<f64>,
    pub coupling_torque_b_nm: Vector3<f64>,
    pub mtq_torque_b_nm: Vector3<f64>,
    pub wheel_scale: f64,
    pub wheel_speed_saturated: bool,
    pub wheel_momentum_b_nms: Vector3<f64>,
    pub orbit_source: OrbitSource,
    pub r_eci_est_m: Vector3<f64>,
    pub v_eci_est_m_s: Vector3<f64>,
    pub sunlit_est: bool,
    pub sun_b_est: Vector3<f64>,
    pub i_sys_b_kg_m2: Matrix3<f64>,
    /// Power-safe mode (FDIR) is on.
    pub power_safe: bool,
    /// FDIR detections and mode changes so far.
    pub fdir_events: u64,
}

/// Actuator commands and telemetry.
#[derive(Debug, Clone)]
pub struct FswOutput {
    /// Rotor torques, wheel order [N m].
    pub wheel_torque_nm: Vec<f64>,
    /// Magnetorquer dipole, B [A m^2].
    pub mtq_dipole_b_am2: Vector3<f64>,
    /// Array drive commands, appendage order.
    pub array: Vec<ArrayCommand>,
    /// Estimated joint angles and rates, appendage order.
    pub theta_est_rad: Vec<f64>,
    pub theta_dot_est_rad_s: Vec<f64>,
    pub telemetry: Telemetry,
}

/// Problems building the flight software from its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    #[error("{0}")]
    Invalid(String),
}

/// The flight software.
pub struct Fsw {
    pub cfg: FswConfig,
    nominal: Nominal,
    mekf: Mekf,
    orbit: OrbitEstimator,
    joints: Vec<JointEstimator>,
    guidance: Guidance,
    ctrl: AttitudeController,
    alloc: WheelAllocator,
    momentum: MomentumManager,
    bdot: Bdot,
    arrays: Vec<ArrayChannel>,
    /// How far each array's true coupling is from the nominal one.
    coupling_id: CouplingEstimator,
    /// Scratch: the feedforward gain `1 + eps_j` and the coupling momentum `c_j theta_dot_j` per array.
    coupling_gain: Vec<f64>,
    coupling_phi: Vec<Vector3<f64>>,
    ephem: Box<dyn OnboardEphemeris>,
    tle: Option<Box<dyn OnboardOrbitModel>>,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    theta_ddot: Vec<f64>,
    out: FswOutput,
    last_t_ns: Option<i64>,
    /// The first cycle's time: the star tracker is awaited from there.
    start_ns: Option<i64>,
    last_st_ns: Option<i64>,
    /// No star-tracker sample for `BLACKOUT_S`.
    in_blackout: bool,
    field_cache: Option<(i64, Vector3<f64>)>,
    last_omega_dot_cmd: Vector3<f64>,
    /// In eclipse: the predicted sunrise [ns] and when it was predicted.
    sunrise: Option<(i64, i64)>,
    fdir: Fdir,
    /// Scratch for FDIR: each array's predicted drive angle, each head's validity and boresight.
    drive_pred: Vec<f64>,
    drive_moving: Vec<bool>,
    st_valid: Vec<bool>,
    st_boresights_b: Vec<Vector3<f64>>,
    last_eclipse: Option<(i64, (f64, f64))>,
    /// The latest magnetometer update of the attitude filter.
    last_mag_update_ns: Option<i64>,
}

/// The commanded body rate is capped at this fraction of the star trackers' tracking limit.
const RATE_CAP_FRACTION: f64 = 0.9;

/// The feedback's angular-acceleration authority [rad/s^2]: the wheels'
/// worst-direction torque over the largest nominal inertia.
fn feedback_authority_rad_s2(alloc: &WheelAllocator, nominal: &Nominal) -> f64 {
    alloc.torque_envelope_nm / nominal.i_sys_b_kg_m2().symmetric_eigenvalues().max()
}

/// How far ahead the sunrise is searched [s] (longer than any eclipse in low orbit).
const SUNRISE_HORIZON_S: f64 = 7200.0;
/// The sunrise prediction is refreshed this often in eclipse (the orbit estimate moves) [s].
const SUNRISE_REFRESH_S: f64 = 60.0;
/// A star-tracker silence this long [s] is a blackout: the gyro bias
/// uncertainty is re-opened to `fallback_bias_sigma_deg_h` (an unflagged
/// 10 deg/h step drifts 0.08 deg in it, about the fallback's own 3-sigma).
const BLACKOUT_S: f64 = 30.0;

impl Fsw {
    /// Builds the flight software for the nominal spacecraft `sc`.
    pub fn new(sc: Spacecraft, cfg: FswConfig, ephem: Box<dyn OnboardEphemeris>, tle: Option<Box<dyn OnboardOrbitModel>>) -> Result<Self, BuildError> {
        let c = &cfg.control;
        let alloc = WheelAllocator::new(&sc, c.wheel_max_torque_nm, c.wheel_max_speed_rad_s, c.null_gain_per_s, c.null_bias_nms).map_err(BuildError::Invalid)?;
        let mut gs = cfg.guidance;
        gs.torque_limit_nm = alloc.torque_envelope_nm;
        gs.momentum_limit_nms = alloc.momentum_envelope_nms;
        let refs = References::new(cfg.targets.clone(), gs).map_err(|e| BuildError::Invalid(e.to_string()))?;
        let nominal = Nominal::new(sc);
        let n = nominal.n_joints();
        let a = &cfg.articulation;
        a.check_travel_limits(n).map_err(|e| BuildError::Invalid(format!("fsw.articulation.travel_limit_deg: {e}")))?;
        let arrays = (1..=n)
            .map(|k| {
                let pose = &nominal.poses().bodies[k];
                let mode = if a.sun_track { ArrayMode::SunTrack } else { ArrayMode::Fixed(a.fixed_angle_rad) };
                let mut ch = ArrayChannel::new(Unit::new_normalize(pose.axis_b), a.power_normal_a, mode, a.step_threshold_rad, a.drive_rate_rad_s, a.drive_accel_rad_s2);
                // The coupling torque is held for one cycle: feed forward the drive's mean motion over it.
                ch.ff_interval_s = 1.0 / cfg.cycle_hz;
                ch.step_lead_fraction = a.step_lead_fraction;
                // Staggered, the n drives' two ramps per step fit one after another within a step's span (10 % margin).
                ch.step_span_s = if a.stagger_steps { 1.1 * 2.0 * n as f64 * a.drive_rate_rad_s / a.drive_accel_rad_s2.max(1e-9) } else { 0.0 };
                ch.identify = a.identify_drive;
                ch.drive = crate::drive_id::DriveIdentifier::new(a.drive_rate_rad_s, a.drive_accel_rad_s2, a.encoder_sigma_rad);
                ch.travel_limit_rad = a.travel_limit_of(k - 1);
                ch.preposition_margin_s = a.preposition_margin_s;
                // Each other drive's ramps: two for its move, two for the one queued behind it.
                ch.others_ramps_s = Vec::with_capacity(4 * (n - 1));
                if cfg.fdir.enabled {
                    (ch.check_interval_s, ch.check_rad) = (cfg.fdir.drive_check_interval_s, cfg.fdir.drive_check_rad);
                }
                ch
            })
            .collect();
        let i_min = nominal.i_sys_b_kg_m2().symmetric_eigenvalues().min();
        let bdot_gain = if c.bdot_gain_nms > 0.0 { c.bdot_gain_nms } else { 4.0 * 1.1e-3 * i_min };
        let mut guidance = Guidance::new(refs, cfg.initial_mode == InitialMode::Detumble);
        if cfg.initial_mode == InitialMode::Safe {
            guidance.refs.targets.clear();
        }
        let nw = alloc.n();
        let rate_sigma = cfg.nav.mekf.arw_rad_rt_s * cfg.cycle_hz.sqrt();
        let m = &cfg.nav.mekf;
        let mut ctrl = AttitudeController::new(c.gains, c.flags);
        if c.limit_feedback {
            ctrl.rate_limit_rad_s = cfg.guidance.slew_rate_max_rad_s;
            ctrl.rate_cap_rad_s = cfg.guidance.slew_rate_max_rad_s.min(RATE_CAP_FRACTION * cfg.nav.star_tracker_max_rate_rad_s);
            ctrl.accel_limit_rad_s2 = feedback_authority_rad_s2(&alloc, &nominal);
        }
        let mekf = if cfg.nav.star_trackers.is_empty() {
            Mekf::new(cfg.nav.mekf)
        } else {
            Mekf::with_heads(cfg.nav.mekf, cfg.nav.star_trackers.iter().map(|h| HeadModel::new(&h.boresight_b, h.cross_rad, h.about_rad, h.alignment_rad)).collect())
        };
        let st_boresights_b: Vec<Vector3<f64>> = if cfg.nav.star_trackers.is_empty() { vec![m.st_boresight_b] } else { cfg.nav.star_trackers.iter().map(|h| h.boresight_b).collect() };
        let fdir = Fdir::new(cfg.fdir, nw, n, st_boresights_b.len());
        Ok(Fsw {
            coupling_id: CouplingEstimator::new(n, rate_sigma),
            coupling_gain: vec![1.0; n],
            coupling_phi: vec![Vector3::zeros(); n],
            mekf,
            orbit: OrbitEstimator::new(cfg.nav.gps_timeout_s),
            joints: vec![JointEstimator::new(cfg.nav.encoder_alpha, cfg.nav.encoder_beta, cfg.nav.encoder_gamma); n],
            guidance,
            ctrl,
            momentum: MomentumManager { gain_per_s: c.momentum_gain_per_s, set_point_b_nms: c.momentum_set_point_b_nms, max_dipole_am2: c.mtq_max_dipole_am2 },
            bdot: Bdot::new(bdot_gain, c.mtq_max_dipole_am2, 2.0),
            arrays,
            ephem,
            tle,
            theta: vec![0.0; n],
            theta_dot: vec![0.0; n],
            theta_ddot: vec![0.0; n],
            out: FswOutput {
                wheel_torque_nm: vec![0.0; nw],
                mtq_dipole_b_am2: Vector3::zeros(),
                array: vec![ArrayCommand::default(); n],
                theta_est_rad: vec![0.0; n],
                theta_dot_est_rad_s: vec![0.0; n],
                telemetry: Telemetry {
                    t_ns: 0,
                    mode: Mode::SunSafe,
                    nav_mode: NavMode::Uninitialised,
                    q_bi_est: Vector4::new(0.0, 0.0, 0.0, 1.0),
                    omega_b_est_rad_s: Vector3::zeros(),
                    gyro_bias_b_rad_s: Vector3::zeros(),
                    attitude_3sigma_b_rad: Vector3::zeros(),
                    reference: AttitudeReference::fixed(Vector4::new(0.0, 0.0, 0.0, 1.0)),
                    attitude_error_b_rad: Vector3::zeros(),
                    rate_error_b_rad_s: Vector3::zeros(),
                    pointing_error_est_rad: 0.0,
                    target: None,
                    target_visible: false,
                    payload_operation: false,
                    roll_frozen: false,
                    blending: false,
                    slew_count: 0,
                    last_slew_duration_s: f64::NAN,
                    last_settle_s: f64::NAN,
                    torque_cmd_b_nm: Vector3::zeros(),
                    coupling_torque_b_nm: Vector3::zeros(),
                    mtq_torque_b_nm: Vector3::zeros(),
                    wheel_scale: 1.0,
                    wheel_speed_saturated: false,
                    wheel_momentum_b_nms: Vector3::zeros(),
                    orbit_source: OrbitSource::None,
                    r_eci_est_m: Vector3::zeros(),
                    v_eci_est_m_s: Vector3::zeros(),
                    sunlit_est: true,
                    sun_b_est: Vector3::zeros(),
                    i_sys_b_kg_m2: nominal.i_sys_b_kg_m2(),
                    power_safe: false,
                    fdir_events: 0,
                },
            },
            nominal,
            alloc,
            cfg,
            last_t_ns: None,
            start_ns: None,
            last_st_ns: None,
            in_blackout: false,
            field_cache: None,
            last_omega_dot_cmd: Vector3::zeros(),
            sunrise: None,
            fdir,
            drive_pred: vec![0.0; n],
            drive_moving: vec![false; n],
            st_valid: vec![false; st_boresights_b.len()],
            st_boresights_b,
            last_eclipse: None,
            last_mag_update_ns: None,
        })
    }

    /// The star-tracker heads the flight software knows (at least one).
    pub fn star_tracker_heads(&self) -> usize {
        self.st_boresights_b.len()
    }

    pub fn cycle_ns(&self) -> i64 {
        (1e9 / self.cfg.cycle_hz).round() as i64
    }

    pub fn mekf(&self) -> &Mekf {
        &self.mekf
    }

    pub fn mekf_mut(&mut self) -> &mut Mekf {
        &mut self.mekf
    }

    pub fn guidance(&self) -> &Guidance {
        &self.guidance
    }

    pub fn guidance_mut(&mut self) -> &mut Guidance {
        &mut self.guidance
    }

    pub fn nominal(&self) -> &Nominal {
        &self.nominal
    }

    pub fn output(&self) -> &FswOutput {
        &self.out
    }

    /// The articulation channel of appendage `j` (its step logic and drive model).
    pub fn articulation(&self, j: usize) -> &ArrayChannel {
        &self.arrays[j]
    }

    pub fn allocator(&self) -> &WheelAllocator {
        &self.alloc
    }

    /// Fault detection and recovery: its verdicts and events.
    pub fn fdir(&self) -> &Fdir {
        &self.fdir
    }

    /// Switches control-law terms on or off (for comparisons).
    pub fn set_control_flags(&mut self, flags: crate::control::ControlFlags) {
        self.ctrl.flags = flags;
    }

    /// Onboard geomagnetic field in ECI at the estimated position, refreshed every `field_model_period_s`.
    fn field_eci(&mut self, t_ns: i64) -> Option<Vector3<f64>> {
        if !self.orbit.is_valid() {
            return None;
        }
        let period = (self.cfg.control.field_model_period_s * 1e9) as i64;
        match self.field_cache {
            Some((t0, b)) if t_ns - t0 < period && t_ns >= t0 => Some(b),
            _ => {
                let b = self.ephem.b_field_eci_t(t_ns, &self.orbit.r_eci_m);
                self.field_cache = Some((t_ns, b));
                Some(b)
            }
        }
    }

    /// Feeds the coupling estimator one cycle: the momentum the nominal model
    /// gives for the estimated bus rate, the drive models' rates now and the
    /// wheels, against the magnetorquer torque of the cycle that just ended.
    fn learn_coupling(&mut self, t_ns: i64, omega_b: &Vector3<f64>, omega_ref_b: &Vector3<f64>, h_wheels_b: &Vector3<f64>) {
        let (mut moving, mut model_tracks) = (false, true);
        let mut h = self.nominal.i_sys_b_kg_m2() * omega_b + h_wheels_b;
        for j in 0..self.coupling_phi.len() {
            let rate = self.out.array[j].theta_dot_now_rad_s;
            moving |= rate != 0.0 || self.out.array[j].theta_dot_pred_rad_s != 0.0;
            model_tracks &= (self.out.array[j].theta_pred_rad - self.theta[j]).abs() <= MODEL_TRACKING_RAD;
            self.coupling_phi[j] = self.nominal.joint_momentum_b(j) * rate;
            h += self.coupling_phi[j];
        }
        let i_scale = self.nominal.i_sys_b_kg_m2().trace() / 3.0;
        let tau_known = self.out.telemetry.mtq_torque_b_nm;
        self.coupling_id.update(t_ns, moving, model_tracks, &h, omega_b, omega_ref_b, &tau_known, i_scale, &self.coupling_phi);
    }

    /// The staggering rule: which of array `j`'s moves from rest wait at
    /// `t_s`. With `stagger_steps` a move from rest waits while a ramp of
    /// another drive (acceleration or deceleration, of its move or the one
    /// queued behind it) falls within this move's first ramp, where the
    /// reaction torques would add on the wheels (its last ramp is kept out of
    /// theirs by the channel: [`ArrayChannel::others_ramps_s`]), and while another drive has
    /// waited longer for its own move (so neither starves). Each step then
    /// spans at least `step_span_s` of the Sun's motion about the axis, so
    /// the n drives' ramps fit apart even where the Sun sweeps round in a
    /// slew. With a wheel lost the torque left about the drive axes may not
    /// cancel two drives' reactions at once: then every move from rest waits
    /// while another drive moves at all.
    fn stagger(&self, j: usize, t_s: f64) -> bool {
        let own = &self.arrays[j];
        if self.wheel_lost() {
            self.other_channels(j).any(|ch| ch.is_moving_at(t_s))
        } else {
            self.cfg.articulation.stagger_steps
                && self.other_channels(j).any(|ch| ch.waiting_since_s.is_some_and(|w| own.waiting_since_s.is_none_or(|w0| w < w0)) || ch.ramps_within(t_s, t_s + own.ramp_s()))
        }
    }

    /// The ramps of the other working drives that array `j`'s moves from rest
    /// must not end in ([`ArrayChannel::others_ramps_s`]), into `out`: none
    /// unless the ramp staggering applies (with a wheel lost, [`Self::stagger`]
    /// holds every move from rest while another drive moves).
    fn others_ramps_into(&self, j: usize, out: &mut Vec<(f64, f64)>) {
        out.clear();
        if self.cfg.articulation.stagger_steps && !self.wheel_lost() {
            out.extend(self.other_channels(j).flat_map(ArrayChannel::ramps_s));
        }
    }

    /// The channels of the arrays other than `j` whose drives work.
    fn other_channels(&self, j: usize) -> impl Iterator<Item = &ArrayChannel> {
        self.arrays.iter().enumerate().filter(move |(k, _)| *k != j && !self.fdir.state.array_failed[*k]).map(|(_, ch)| ch)
    }

    fn wheel_lost(&self) -> bool {
        self.fdir.state.wheel_failed.iter().any(|f| *f)
    }

    /// In eclipse: seconds to the predicted sunrise (from the orbit estimate,
    /// refreshed every `SUNRISE_REFRESH_S`); `None` without an orbit or beyond the horizon.
    fn sunrise_in_s(&mut self, t_ns: i64) -> Option<f64> {
        if !self.orbit.is_valid() {
            return None;
        }
        let stale = self.sunrise.is_none_or(|(_, at)| (t_ns - at) as f64 * 1e-9 >= SUNRISE_REFRESH_S);
        if stale {
            let dt = sunrise_in_s(&self.orbit.predictor(), self.ephem.as_ref(), t_ns, SUNRISE_HORIZON_S);
            self.sunrise = dt.map(|dt| (t_ns + (dt * 1e9) as i64, t_ns));
        }
        self.sunrise.map(|(rise, _)| (rise - t_ns) as f64 * 1e-9)
    }

    /// The time of the last cycle [ns] (None before the first).
    pub fn last_step_ns(&self) -> Option<i64> {
        self.last_t_ns
    }

    /// How far the flight software believes each array's coupling is from the nominal (`eps_j`).
    pub fn coupling_error(&self) -> &[f64] {
        &self.coupling_id.eps
    }

    /// One flight-software cycle at `t_ns`.
    pub fn step(&mut self, t_ns: i64, m: &Measurements) -> &FswOutput {
        let dt = self.last_t_ns.map_or(0.0, |t0| (t_ns - t0) as f64 * 1e-9);
        self.last_t_ns = Some(t_ns);
        let start_ns = *self.start_ns.get_or_insert(t_ns);

        // --- Orbit and joints.
        self.orbit.update(t_ns, m.gps.as_ref(), self.ephem.as_ref(), self.tle.as_deref());
        for (j, est) in self.joints.iter_mut().enumerate() {
            if let Some(a) = m.encoder_rad[j] {
                est.update(t_ns, a);
                self.arrays[j].observe_encoder(t_ns as f64 * 1e-9, a);
            }
            self.theta[j] = est.theta_rad;
        }
        self.nominal.set_angles(&self.theta);
        let i_sys = self.nominal.i_sys_b_kg_m2();

        // --- Attitude determination.
        let gyro = m.gyro();
        let magnetometer = m.magnetometer();
        if self.mekf.is_initialised() {
            match gyro {
                Some(g) => self.mekf.propagate_gyro(t_ns, &g.omega_b_rad_s),
                None => {
                    let w = self.mekf.omega_b_rad_s() + self.last_omega_dot_cmd * dt;
                    self.mekf.propagate_model(t_ns, &w, 1e-4);
                }
            }
        }
        let sun_eci = self.ephem.sun_dir_eci(t_ns);
        let field_eci = self.field_eci(t_ns);
        let mut nav_mode = if self.mekf.is_initialised() { NavMode::Propagating } else { NavMode::Uninitialised };
        for (head, st) in m.star_trackers.iter().enumerate().take(self.st_boresights_b.len()) {
            if let Some(st) = st {
                if self.mekf.update_star_tracker_head(st.t_ns.min(t_ns), &st.q_bi, head) {
                    self.last_st_ns = Some(t_ns);
                    nav_mode = NavMode::StarTracker;
                }
            }
        }
        let sun_meas_b = m.fine_sun().map(|s| (s, self.mekf.settings.sun_sigma_rad)).or_else(|| {
            let peak = m.css_currents.iter().fold(0.0_f64, |a, b| a.max(*b));
            // Below `css_min_peak` the cells read their noise floor (eclipse):
            // a solution from it would point anywhere.
            if m.css_valid && !self.cfg.css_normals_b.is_empty() && peak >= self.cfg.nav.css_min_peak {
                css_sun_vector_b(&self.cfg.css_normals_b, &m.css_currents, self.cfg.nav.css_threshold * peak).map(|s| (s, self.cfg.nav.css_sigma_rad))
            } else {
                None
            }
        });
        // The fallback waits `fallback_after_s` for the tracker from the start too.
        let st_silent_s = (t_ns - self.last_st_ns.unwrap_or(start_ns)) as f64 * 1e-9;
        let st_stale = st_silent_s > self.cfg.nav.fallback_after_s;
        // A blackout: the bias-step monitor (fdir.rs) is blind without the tracker. Short gaps
        // (head hand-overs, a few seconds) are left alone: an unflagged step drifts little in them.
        let blackout = st_silent_s > BLACKOUT_S;
        if blackout && !self.in_blackout && self.mekf.is_initialised() && self.cfg.nav.fallback_bias_sigma_rad_s > 0.0 {
            self.mekf.reopen_bias(self.cfg.nav.fallback_bias_sigma_rad_s);
        }
        self.in_blackout = blackout;
        if st_stale {
            if !self.mekf.is_initialised() {
                if let (Some((s, sun_sigma)), Some(mag), Some(b_i)) = (sun_meas_b, magnetometer, field_eci) {
                    if let Some(q) = triad(&s, &sun_eci, &mag.b_b_t, &b_i) {
                        // As uncertain as its worse vector (not the star-tracker-class default).
                        self.mekf.initialise_with_sigma(t_ns, &q, sun_sigma.max(self.mekf.settings.mag_sigma_rad));
                        nav_mode = NavMode::Fallback;
                    }
                }
            } else {
                let mut used = false;
                // Only the fine Sun sensor updates a running filter: the coarse
                // cells' solution carries a slowly varying bias of degrees (field
                // of view cut-offs, no albedo model) that 10 Hz updates treated as
                // white noise would average into the estimate. The coarse
                // solution initialises the filter (above).
                for s in m.fine_sun_b.iter().flatten() {
                    used |= self.mekf.update_vector(s, &sun_eci, self.mekf.settings.sun_sigma_rad);
                }
                if let (Some(mag), Some(b_i)) = (magnetometer, field_eci) {
                    // A correlated error is one measurement per correlation time, however often sampled.
                    let gap_s = self.last_mag_update_ns.map_or(f64::INFINITY, |t0| (t_ns - t0) as f64 * 1e-9);
                    let sigma = self.mekf.settings.mag_sigma_rad * (self.cfg.nav.magnetometer_correlation_s / gap_s).max(1.0).sqrt();
                    if self.mekf.update_magnetometer(&mag.b_b_t, &b_i, sigma) {
                        used = true;
                        self.last_mag_update_ns = Some(t_ns);
                    }
                }
                if used {
                    nav_mode = NavMode::Fallback;
                }
            }
        }
        let q_est = self.mekf.q_bi();
        let omega_est = match (self.mekf.is_initialised(), gyro) {
            (true, _) => self.mekf.omega_b_rad_s(),
            (false, Some(g)) => g.omega_b_rad_s,
            (false, None) => Vector3::zeros(),
        };
        let c_bi = dcm_from_quat(&q_est);
        let sun_b = if self.mekf.is_initialised() { Some(c_bi * sun_eci) } else { sun_meas_b.map(|s| s.0) };
        let sunlit = if self.orbit.is_valid() { !earth::in_shadow(&self.orbit.r_eci_m, &sun_eci) } else { sun_meas_b.is_some() };
        let h_w = self.alloc.momentum_b_nms(&m.wheel_speed_rad_s);

        // --- Guidance.
        let (reference, gout) = if self.mekf.is_initialised() && self.orbit.is_valid() {
            let sky = Sky::new(t_ns, self.ephem.as_ref());
            let pred = self.orbit.predictor();
            let (r, v, a) = self.orbit.rva_near(t_ns);
            let inp = GuidanceInput { t_ns, sky: &sky, orbit_now: Rva { r, v, a }, orbit: &pred, q_bi_est: q_est, omega_b_est: omega_est, i_sys, h_wheels_b: h_w };
            let g = self.guidance.update(&inp);
            (g.reference, Some(g))
        } else {
            // No attitude or no orbit yet: hold the estimated attitude.
            (AttitudeReference::fixed(q_est), None)
        };
        let mode = gout.map_or(if self.guidance.is_detumbling() { Mode::Detumble } else { Mode::SunSafe }, |g| g.mode);

        // --- Articulation.
        let t_s = t_ns as f64 * 1e-9;
        let light = if sunlit { Light::Sunlit } else { Light::Eclipse { sunrise_in_s: self.sunrise_in_s(t_ns) } };
        if sunlit {
            self.sunrise = None;
        }
        let imaging = gout.is_some_and(|g| g.mode == Mode::Target && g.target_visible);
        for j in 0..self.arrays.len() {
            let held = self.stagger(j, t_s);
            let mut others_ramps = std::mem::take(&mut self.arrays[j].others_ramps_s);
            self.others_ramps_into(j, &mut others_ramps);
            let ch = &mut self.arrays[j];
            ch.held = held;
            ch.others_ramps_s = others_ramps;
            ch.imaging = imaging;
            let pose = &self.nominal.poses().bodies[j + 1];
            ch.axis_b = Unit::new_normalize(pose.axis_b);
            let parent = self.nominal.spacecraft().joint(j + 1).parent;
            ch.normal0_b = self.nominal.poses().bodies[parent].c_bk * self.cfg.articulation.power_normal_a;
            if self.fdir.state.array_failed[j] {
                // A failed drive gets no steps and no feedforward: the array is where its encoder says.
                let (at, hold) = (self.theta[j], self.out.array[j].target_rad);
                self.out.array[j] = ArrayCommand { target_rad: hold, desired_rad: hold, error_rad: hold - at, theta_pred_rad: at, holding: true, ..ArrayCommand::default() };
                (self.theta_dot[j], self.theta_ddot[j]) = (0.0, 0.0);
                self.drive_pred[j] = at;
                self.drive_moving[j] = false;
                self.out.theta_est_rad[j] = at;
                self.out.theta_dot_est_rad_s[j] = self.joints[j].theta_dot_rad_s;
                continue;
            }
            let cmd = ch.update(t_s, sun_b.as_ref(), light, self.theta[j]);
            self.out.array[j] = cmd;
            self.drive_pred[j] = cmd.theta_pred_rad;
            // Moving now or over the coming cycle (a move starts at rest).
            self.drive_moving[j] = cmd.theta_dot_now_rad_s != 0.0 || cmd.theta_dot_pred_rad_s != 0.0;
            (self.theta_dot[j], self.theta_ddot[j]) = match self.cfg.control.coupling_rates {
                CouplingRates::Profile => (cmd.theta_dot_pred_rad_s, cmd.theta_ddot_pred_rad_s2),
                CouplingRates::Encoder => (self.joints[j].theta_dot_rad_s, self.joints[j].theta_ddot_rad_s2),
            };
            self.out.theta_est_rad[j] = self.theta[j];
            self.out.theta_dot_est_rad_s[j] = self.joints[j].theta_dot_rad_s;
        }

        // --- Fault detection and recovery (before control: a failed wheel gets no torque this cycle).
        self.detect_and_recover(t_ns, m, &c_bi, &sun_eci, sun_b, sunlit, &omega_est, magnetometer.is_some());

        // --- Control.
        let b_b = field_eci.map(|b| c_bi * b).or(magnetometer.map(|s| s.b_b_t));
        let mut torque_cmd = Vector3::zeros();
        let mut coupling = Vector3::zeros();
        let mut mtq_torque = Vector3::zeros();
        let (mut att_err, mut rate_err) = (Vector3::zeros(), Vector3::zeros());
        let mut wheel_scale = 1.0;
        let mut speed_sat = false;
        if mode == Mode::Detumble {
            if let Some(mag) = magnetometer {
                self.out.mtq_dipole_b_am2 = self.bdot.update(mag.t_ns, &mag.b_b_t);
            }
            self.out.wheel_torque_nm.iter_mut().for_each(|t| *t = 0.0);
            self.ctrl.reset_integral();
            self.last_omega_dot_cmd = Vector3::zeros();
        } else {
            self.bdot.reset();
            let c = self.ctrl.update(dt, &q_est, &omega_est, &reference);
            att_err = c.error_b_rad;
            rate_err = c.rate_error_b_rad_s;
            let i_eff = self.nominal.i_eff_b_kg_m2();
            torque_cmd = i_eff * c.omega_dot_cmd_b;
            if self.ctrl.flags.gyroscopic {
                torque_cmd += omega_est.cross(&(i_sys * omega_est + h_w));
            }
            if self.ctrl.flags.coupling_compensation {
                if self.cfg.control.adapt_coupling {
                    self.learn_coupling(t_ns, &omega_est, &c.omega_ref_b_rad_s, &h_w);
                }
                for (g, e) in self.coupling_gain.iter_mut().zip(&self.coupling_id.eps) {
                    *g = 1.0 + if self.cfg.control.adapt_coupling { *e } else { 0.0 };
                }
                coupling = self.nominal.coupling_torque_scaled_b(&omega_est, &c.omega_dot_cmd_b, &self.theta_dot, &self.theta_ddot, &self.coupling_gain);
                torque_cmd += coupling;
            }
            self.last_omega_dot_cmd = c.omega_dot_cmd_b;
            let dipole = match b_b {
                Some(b) if self.mekf.is_initialised() => {
                    let mdip = self.momentum.dipole_b_am2(&h_w, &b);
                    mtq_torque = mdip.cross(&b);
                    mdip
                }
                _ => Vector3::zeros(),
            };
            self.out.mtq_dipole_b_am2 = dipole;
            let a = self.alloc.allocate(&(torque_cmd - mtq_torque), &m.wheel_speed_rad_s, &self.momentum.set_point_b_nms, &mut self.out.wheel_torque_nm);
            wheel_scale = a.scale;
            speed_sat = a.speed_saturated;
        }
        let pb = self.guidance.refs.settings.payload_axis_b;
        let q_br = quat::mul(&q_est, &quat::conj(&reference.q_ri));
        let pointing = (dcm_from_quat(&q_br).transpose() * pb).dot(&pb).clamp(-1.0, 1.0).acos();
        self.guidance.report_errors(t_ns, pointing, rate_err.norm());

        let rep = self.guidance.report;
        self.out.telemetry = Telemetry {
            t_ns,
            mode,
            nav_mode,
            q_bi_est: q_est,
            omega_b_est_rad_s: omega_est,
            gyro_bias_b_rad_s: self.mekf.bias_b_rad_s(),
            attitude_3sigma_b_rad: self.mekf.attitude_3sigma_rad(),
            reference,
            attitude_error_b_rad: att_err,
            rate_error_b_rad_s: rate_err,
            pointing_error_est_rad: pointing,
            target: gout.and_then(|g| g.target),
            target_visible: gout.is_some_and(|g| g.target_visible),
            payload_operation: gout.is_some_and(|g| g.payload_operation),
            roll_frozen: gout.is_some_and(|g| g.roll_frozen),
            blending: gout.is_some_and(|g| g.blending),
            slew_count: rep.count,
            last_slew_duration_s: rep.last_duration_s,
            last_settle_s: rep.last_settle_s,
            torque_cmd_b_nm: torque_cmd,
            coupling_torque_b_nm: coupling,
            mtq_torque_b_nm: mtq_torque,
            wheel_scale,
            wheel_speed_saturated: speed_sat,
            wheel_momentum_b_nms: h_w,
            orbit_source: self.orbit.source,
            r_eci_est_m: self.orbit.r_eci_m,
            v_eci_est_m_s: self.orbit.v_eci_m_s,
            sunlit_est: sunlit,
            sun_b_est: sun_b.unwrap_or_else(Vector3::zeros),
            i_sys_b_kg_m2: i_sys,
            power_safe: self.fdir.state.power_safe,
            fdir_events: self.fdir.events.len() as u64,
        };
        &self.out
    }

    /// One FDIR cycle from this cycle's measurements and last cycle's wheel
    /// commands, then the recovery of whatever it newly found.
    #[allow(clippy::too_many_arguments)]
    fn detect_and_recover(&mut self, t_ns: i64, m: &Measurements, c_bi: &Matrix3<f64>, sun_eci: &Vector3<f64>, sun_b: Option<Vector3<f64>>, sunlit: bool, omega_b: &Vector3<f64>, magnetometer_valid: bool) {
        for (v, st) in self.st_valid.iter_mut().zip(&m.star_trackers) {
            *v = st.is_some();
        }
        let orbit = self.orbit.is_valid().then_some((self.orbit.r_eci_m, self.orbit.v_eci_m_s));
        // The next eclipse, refreshed every minute (a sweep of the orbit).
        if orbit.is_some() && self.last_eclipse.is_none_or(|(t0, _)| t_ns - t0 >= 60_000_000_000) {
            let (r, v) = (self.orbit.r_eci_m, self.orbit.v_eci_m_s);
            self.last_eclipse = next_eclipse_s(&r, &v, sun_eci).map(|e| (t_ns, e));
        }
        let eclipse_s = self.last_eclipse.map(|(t0, (to, len))| {
            let since = (t_ns - t0) as f64 * 1e-9;
            if since <= to { (to - since, len) } else { (0.0, (to + len - since).max(0.0)) }
        });
        let init = self.mekf.is_initialised();
        // The arrays' estimated output: each power face's cosine to the estimated Sun.
        let array_cosines = match sun_b.filter(|_| sunlit) {
            Some(s) => self.arrays.iter().zip(&self.theta).map(|(ch, th)| ch.face_b(*th).normalize().dot(&s.normalize()).max(0.0)).sum(),
            None => 0.0,
        };
        let inp = FdirInput {
            t_ns,
            wheel_speed_rad_s: &m.wheel_speed_rad_s,
            wheel_torque_cmd_nm: &self.out.wheel_torque_nm,
            wheel_spin_inertia_kg_m2: self.alloc.spin_inertia_kg_m2(),
            wheel_max_speed_rad_s: self.alloc.max_speed_rad_s,
            encoder_rad: &m.encoder_rad,
            drive_pred_rad: &self.drive_pred,
            drive_moving: &self.drive_moving,
            star_tracker_valid: &self.st_valid,
            star_tracker_boresight_b: &self.st_boresights_b,
            sun_b: sun_b.filter(|_| init),
            nadir_b: orbit.filter(|_| init).map(|(r, _)| -(c_bi * r).normalize()),
            earth_radius_rad: orbit.map_or(0.0, |(r, _)| (earth::R_EARTH_M / r.norm()).min(1.0).asin()),
            omega_b_rad_s: *omega_b,
            magnetometer_valid,
            gps_fix_age_s: self.orbit.fix_age_s(t_ns),
            gps_timeout_s: self.cfg.nav.gps_timeout_s,
            gyro_bias_b_rad_s: init.then(|| self.mekf.bias_b_rad_s()),
            gyro_bias_3sigma_rad_s: self.mekf.bias_3sigma_rad_s().max(),
            dod: m.battery_dod,
            array_cosines,
            eclipse_s,
            sunlit,
        };
        let first_new = self.fdir.events.len();
        if !self.fdir.update(&inp) {
            return;
        }
        for k in first_new..self.fdir.events.len() {
            let e = self.fdir.events[k];
            match e.kind {
                EventKind::WheelFailed => {
                    // Fewer than three usable wheels: the allocation stays as it was (nothing better to do).
                    if self.alloc.disable_wheel(e.unit).is_ok() {
                        let g = &mut self.guidance.refs.settings;
                        (g.torque_limit_nm, g.momentum_limit_nms) = (self.alloc.torque_envelope_nm, self.alloc.momentum_envelope_nms);
                        // The feedback's authority shrinks with the wheels: its rate command must
                        // decelerate with what the remaining three can give.
                        if self.ctrl.accel_limit_rad_s2.is_finite() {
                            self.ctrl.accel_limit_rad_s2 = feedback_authority_rad_s2(&self.alloc, &self.nominal);
                        }
                    }
                    self.out.wheel_torque_nm[e.unit] = 0.0;
                }
                EventKind::GyroBiasStep => self.mekf.reopen_bias(self.cfg.nav.mekf.init_bias_sigma_rad_s),
                EventKind::PowerSafeEntered | EventKind::PowerSafeLeft | EventKind::DriveFailed => {}
                EventKind::StarTrackerLost | EventKind::MagnetometerLost | EventKind::GpsLost => {}
            }
        }
        self.set_power_safe_axis();
        self.guidance.set_power_safe(self.fdir.state.power_safe);
    }

    /// Safe mode's Sun axis: the failed arrays' power faces (the sum of their
    /// normals in B, which brings the most of their summed output to the Sun;
    /// the working arrays turn to the Sun anyway), else the configured one.
    fn set_power_safe_axis(&mut self) {
        let failed: Vector3<f64> = (0..self.arrays.len())
            .filter(|j| self.fdir.state.array_failed[*j])
            .map(|j| {
                let ch = &self.arrays[j];
                ch.face_b(self.theta[j]).normalize()
            })
            .sum();
        let axis = failed.try_normalize(1e-6).unwrap_or(self.cfg.guidance.safe_sun_axis_b);
        self.guidance.refs.set_safe_sun_axis(&axis);
    }
}
