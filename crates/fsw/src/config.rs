//! The `[fsw]` table of a scenario: every setting with its unit in the key,
//! defaults documented here, all problems collected with their paths.
//!
//! ```toml
//! [fsw]
//! cycle_hz = 10.0                  # FSW cycle rate
//! initial_mode = "schedule"        # "schedule" | "detumble" | "safe"
//!
//! [fsw.nav]
//! gyro_arw_deg_rt_h = 0.15         # angle random walk
//! gyro_rrw_deg_h_rt_h = 0.3        # rate random walk
//! star_tracker_cross_arcsec = 6.0  # 1 sigma across the boresight
//! star_tracker_about_arcsec = 40.0 # 1 sigma about the boresight
//! star_tracker_boresight_b = [0.0, 0.0, -1.0]
//! star_tracker_alignment_arcsec = 0.0 # 1 sigma per axis: how well the head's mounting is known (considered, not estimated)
//! [[fsw.nav.star_tracker]]          # one table per head, in [hw] order (several heads);
//! boresight_b = [0.0, 0.0, -1.0]    #   absent keys take the star_tracker_* values above
//! cross_arcsec = 6.0
//! about_arcsec = 40.0
//! alignment_arcsec = 0.0
//! sun_sensor_sigma_deg = 0.5       # fine Sun sensor direction noise
//! css_sigma_deg = 5.0              # coarse Sun sensor solution noise
//! css_normals_b = [[1,0,0], ...]   # coarse Sun sensor normals (optional)
//! css_threshold = 0.05             # lit when current > threshold x peak
//! css_min_peak = 0.3               # no Sun solution unless the brightest cell reads this (full scale)
//! magnetometer_sigma_deg = 2.0     # direction noise incl. onboard field model error
//! magnetometer_correlation_s = 0.0 # its correlation time: the filter takes in at most one sigma's worth per this long (0: white)
//! magnetometer_bias_nt = 0.0       # the unit's bias (1 sigma per axis), considered, not estimated (0: none)
//! initial_attitude_sigma_deg = 2.0
//! initial_bias_sigma_deg_h = 20.0
//! gate_chi2 = 50.0                 # innovation gate (squared Mahalanobis)
//! star_tracker_reset_after = 5     # restart from the tracker after this many gated in a row
//! fallback_after_s = 2.0           # Sun+mag updates after this long without a star tracker
//! fallback_bias_sigma_deg_h = 0.0  # gyro bias uncertainty re-opened to this on a 30 s tracker blackout (0: kept)
//! star_tracker_max_rate_deg_s = 2.0 # the trackers lose track above this body rate (slews stay below)
//! gps_timeout_s = 60.0             # then the onboard TLE model
//! encoder_alpha = 0.5              # joint alpha-beta-gamma tracker
//! encoder_beta = 0.1
//! encoder_gamma = 0.005            # acceleration gain (0: alpha-beta; coupling_rates = "encoder" uses it)
//!
//! [fsw.control]
//! natural_frequency_hz = 0.08      # closed-loop bandwidth per axis
//! damping = 0.9
//! integral_frequency_hz = 0.0      # integral pole (0: PD)
//! feedforward = true               # rate + trajectory acceleration feedforward
//! gyroscopic = true                # w x (I_sys w + h_wheels)
//! coupling_compensation = true     # articulation coupling feedforward
//! coupling_rates = "profile"       # joint rates from the drive model or "encoder"
//! adapt_coupling = true            # learn each array's coupling error from the momentum balance (coupling_id.rs)
//! wheel_max_torque_nm = 0.02
//! wheel_max_speed_rpm = 6000.0
//! null_gain_per_s = 0.01           # null-space wheel momentum management
//! null_bias_nms = 0.0              # spin bias along the null direction
//! momentum_gain_per_s = 0.002      # magnetorquer cross-product law
//! momentum_set_point_b_nms = [0.0, 0.0, 0.0]
//! mtq_max_dipole_am2 = [1.0, 1.0, 1.0]
//! bdot_gain_nms = 0.0              # 0: 4 n I_min (orbit rate n)
//! field_model_period_s = 1.0       # onboard field model refresh
//! limit_feedback = true            # attitude feedback within the slew rate limit and the wheels' authority
//!
//! [fsw.guidance]
//! payload_axis_b = [0, 0, 1]
//! sun_axis_b = [0, 1, 0]
//! elevation_mask_deg = 0.0
//! slew_rate_max_deg_s = 1.5
//! slew_accel_max_deg_s2 = 0.1
//! slew_margin = 0.9
//! sun_aware_slew = true          # Sun-constrained roll along slews where it costs no time (guidance.rs)
//! degenerate_angle_deg = 5.0
//! roll_rate_fraction = 0.6
//! lookahead_s = 30.0
//! settle_error_deg = 0.05
//! settle_rate_deg_s = 0.05
//! settle_hold_s = 10.0
//! safe_sun_axis_b = [0, 1, 0]
//! safe_secondary_b = [1, 0, 0]
//! detumble_exit_rate_deg_s = 0.3
//! detumble_exit_hold_s = 30.0
//! detumble_entry_rate_deg_s = 5.0  # 0 disables
//! detumble_entry_hold_s = 10.0     # ... for this long (a tumble, not a transient)
//! target_wait_max_s = 0.0          # 0: wait for a target however long
//! [[fsw.guidance.target]]
//! name = "t0"
//! lat_deg = 43.7
//! lon_deg = -79.4
//! alt_m = 0.0
//!
//! [fsw.articulation]
//! mode = "sun_track"               # or "fixed"
//! fixed_angle_deg = 0.0
//! step_threshold_deg = 4.0
//! drive_rate_deg_s = 1.0           # nominal drive profile (as the drive's spec)
//! drive_accel_deg_s2 = 2.0
//! step_lead_fraction = 0.0         # step ahead by this fraction of the threshold (0.5: centred error)
//! power_normal_a = [0, 0, 1]       # power-face normal in the array frame
//! identify_drive = true            # refine the drive profile from the encoder (drive_id.rs)
//! encoder_sigma_deg = 0.0063       # encoder error, 1 sigma (14-bit: 360/16384/sqrt(12))
//! stagger_steps = true             # no two arrays' ramps together; steps span the Sun's sweep (articulation.rs)
//! travel_limit_deg = 270.0         # cable wrap: |theta| <= this, one value or one per array (0: no limit)
//! preposition_margin_s = 30.0      # pre-positioning for sunrise ends this long before it
//!
//! [fsw.fdir]                       # fault detection and recovery (fdir.rs)
//! enabled = true
//! wheel_residual_nm = 0.001        # torque a wheel's speed response leaves unexplained
//! wheel_confirm_s = 3.0            # ... filtered over and held this long: the wheel failed
//! drive_error_deg = 0.5            # encoder off the drive model by this much (stuck: twice it, standing still)
//! drive_confirm_s = 1.0            # ... this long: the drive is stuck or slipped
//! drive_check_interval_s = 30.0    # an idle drive gets a test move this often (0: never)
//! drive_check_deg = 2.0            # ... this far out and back (more than twice drive_error_deg)
//! star_tracker_timeout_s = 60.0    # a head silent this long with its view predicted clear
//! star_tracker_sun_clear_deg = 50.0
//! star_tracker_earth_clear_deg = 30.0  # from the Earth limb
//! star_tracker_rate_limit_deg_s = 1.5  # silence above this rate is expected
//! magnetometer_timeout_s = 10.0
//! gyro_bias_jump_deg_h = 3.0       # filter bias estimate moving this much
//! gyro_bias_window_s = 600.0       # ... within this window
//! power_safe = true                # power-safe mode on a predicted DoD above the limit
//! dod_limit = 0.2                  # default: [power.battery] dod_limit
//! dod_margin = 0.01                # leave once a whole eclipse fits below the limit by this
//! ```

use heliotrope_model::config::{parse_toml, read_vec3, show, ConfigError, Fields, Problems};
use nalgebra::Vector3;
use toml::Value;

use crate::control::{ControlFlags, Gains};
use crate::fdir::FdirConfig;
use crate::guidance::{GuidanceSettings, SlewProfile, Target};
use crate::nav::MekfSettings;

const DEG: f64 = std::f64::consts::PI / 180.0;
/// Longest 180 deg slew the guidance settings may give [s] (two hours, more than an orbit).
const MAX_HALF_TURN_SLEW_S: f64 = 7200.0;
const ARCSEC: f64 = DEG / 3600.0;

/// Joint rates used by the coupling feedforward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CouplingRates {
    Profile,
    Encoder,
}

/// How the FSW starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialMode {
    Schedule,
    Detumble,
    Safe,
}

/// A star-tracker head as the flight software knows it: its design mounting and noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarTrackerHead {
    pub boresight_b: Vector3<f64>,
    pub cross_rad: f64,
    pub about_rad: f64,
    /// Uncertainty of its mounting, 1 sigma per body axis [rad].
    pub alignment_rad: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NavConfig {
    pub mekf: MekfSettings,
    /// The star-tracker heads, in the hardware's order (default: the one of `mekf`).
    pub star_trackers: Vec<StarTrackerHead>,
    pub css_sigma_rad: f64,
    pub css_threshold: f64,
    /// Brightest-cell reading below which the coarse Sun sensors give no Sun
    /// direction [full scale]: in sunlight one of six face cells reads at
    /// least cos 54.7 deg = 0.58, in eclipse they read noise (about 0.01).
    pub css_min_peak: f64,
    pub fallback_after_s: f64,
    /// On a star-tracker blackout (no sample for `flight::BLACKOUT_S`), the
    /// gyro bias uncertainty is re-opened to at least this (1 sigma per axis)
    /// [rad/s] (0: kept): the bias-step monitor is blind without the tracker,
    /// so a step it has not yet flagged would leave the fallback overconfident.
    pub fallback_bias_sigma_rad_s: f64,
    /// Correlation time of the magnetometer's direction error (bias, scale,
    /// misalignment, field model) [s]: updates closer together than this
    /// are de-weighted so the information per correlation time is one
    /// measurement's (0: white noise).
    pub magnetometer_correlation_s: f64,
    pub gps_timeout_s: f64,
    pub encoder_alpha: f64,
    pub encoder_beta: f64,
    pub encoder_gamma: f64,
    /// Body rate above which the star trackers give no attitude [rad/s].
    pub star_tracker_max_rate_rad_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    pub gains: Gains,
    pub flags: ControlFlags,
    pub coupling_rates: CouplingRates,
    /// Scale each array's coupling feedforward by its learnt error (`coupling_id`).
    pub adapt_coupling: bool,
    pub wheel_max_torque_nm: f64,
    pub wheel_max_speed_rad_s: f64,
    pub null_gain_per_s: f64,
    pub null_bias_nms: f64,
    pub momentum_gain_per_s: f64,
    pub momentum_set_point_b_nms: Vector3<f64>,
    pub mtq_max_dipole_am2: Vector3<f64>,
    /// 0: automatic (4 n I_min).
    pub bdot_gain_nms: f64,
    pub field_model_period_s: f64,
    /// Limit the attitude feedback to the slew rate limit and the wheels' authority.
    pub limit_feedback: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ArticulationConfig {
    pub sun_track: bool,
    pub fixed_angle_rad: f64,
    pub step_threshold_rad: f64,
    pub drive_rate_rad_s: f64,
    pub drive_accel_rad_s2: f64,
    /// Step lead as a fraction of the threshold, in [0, 1) (see `ArrayChannel::update`).
    pub step_lead_fraction: f64,
    pub power_normal_a: Vector3<f64>,
    /// Refine the drive profile from each clean move's encoder samples.
    pub identify_drive: bool,
    /// The encoders' error, 1 sigma [rad].
    pub encoder_sigma_rad: f64,
    /// A Sun-tracking step from rest waits while another array accelerates.
    pub stagger_steps: bool,
    /// Cable-wrap limit `|theta| <= limit` [rad]: one value for every array
    /// or one per array (appendage order); infinite: no limit.
    pub travel_limit_rad: Vec<f64>,
    /// Pre-positioning for sunrise is planned to end this long before it [s].
    pub preposition_margin_s: f64,
}

impl ArticulationConfig {
    /// Array `j`'s travel limit [rad] (one value given: the same for every array).
    pub fn travel_limit_of(&self, j: usize) -> f64 {
        self.travel_limit_rad.get(j).or(self.travel_limit_rad.last()).copied().unwrap_or(f64::INFINITY)
    }

    /// `Err` (the problem, for `fsw.articulation.travel_limit_deg`) unless
    /// the travel limits are one value or one per array of `n_arrays`.
    pub fn check_travel_limits(&self, n_arrays: usize) -> Result<(), String> {
        let given = self.travel_limit_rad.len();
        if given > 1 && given != n_arrays {
            return Err(format!("expected one value or {n_arrays} (one per array of the flight software's model), found {given}"));
        }
        Ok(())
    }
}

/// The whole flight-software configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FswConfig {
    pub cycle_hz: f64,
    pub initial_mode: InitialMode,
    pub nav: NavConfig,
    pub css_normals_b: Vec<Vector3<f64>>,
    pub control: ControlConfig,
    pub guidance: GuidanceSettings,
    pub targets: Vec<Target>,
    pub articulation: ArticulationConfig,
    pub fdir: FdirConfig,
}

impl Default for FswConfig {
    fn default() -> Self {
        FswConfig {
            cycle_hz: 10.0,
            initial_mode: InitialMode::Schedule,
            nav: NavConfig { mekf: MekfSettings::default(), star_trackers: Vec::new(), css_sigma_rad: 5.0 * DEG, css_threshold: 0.05, css_min_peak: 0.3, fallback_after_s: 2.0, fallback_bias_sigma_rad_s: 0.0, magnetometer_correlation_s: 0.0, gps_timeout_s: 60.0, encoder_alpha: 0.5, encoder_beta: 0.1, encoder_gamma: 0.005, star_tracker_max_rate_rad_s: 2.0 * DEG },
            css_normals_b: Vec::new(),
            control: ControlConfig {
                gains: Gains { natural_frequency_rad_s: 0.08 * std::f64::consts::TAU, damping: 0.9, integral_rad_s: 0.0 },
                flags: ControlFlags::default(),
                coupling_rates: CouplingRates::Profile,
                adapt_coupling: true,
                wheel_max_torque_nm: 0.02,
                wheel_max_speed_rad_s: 6000.0 * std::f64::consts::TAU / 60.0,
                null_gain_per_s: 0.01,
                null_bias_nms: 0.0,
                momentum_gain_per_s: 0.002,
                momentum_set_point_b_nms: Vector3::zeros(),
                mtq_max_dipole_am2: Vector3::repeat(1.0),
                bdot_gain_nms: 0.0,
                field_model_period_s: 1.0,
                limit_feedback: true,
            },
            guidance: GuidanceSettings::default(),
            targets: Vec::new(),
            articulation: ArticulationConfig {
                sun_track: true,
                fixed_angle_rad: 0.0,
                step_threshold_rad: 4.0 * DEG,
                drive_rate_rad_s: 1.0 * DEG,
                drive_accel_rad_s2: 2.0 * DEG,
                step_lead_fraction: 0.0,
                power_normal_a: Vector3::z(),
                identify_drive: true,
                encoder_sigma_rad: std::f64::consts::TAU / 16384.0 / 12f64.sqrt(),
                stagger_steps: true,
                travel_limit_rad: vec![270.0 * DEG],
                preposition_margin_s: 30.0,
            },
            fdir: FdirConfig::default(),
        }
    }
}

/// Value checks.
#[derive(Clone, Copy)]
enum Check {
    Positive,
    NonNegative,
    Fraction,
    /// In [0, 1).
    BelowOne,
    /// In [0, hi].
    NonNegativeAtMost(f64),
    Any,
}

/// Reads `key` in its user unit and returns it in SI (`x * scale`); an
/// absent key (or a bad value, which is reported) gives `default`, which is
/// already in SI: callers pass the SI field of the defaults, never a number
/// in the key's unit.
fn num(t: &mut Fields<'_>, key: &str, default: f64, scale: f64, check: Check, errs: &mut Problems) -> f64 {
    let Some(x) = t.opt_f64(key, errs) else { return default };
    let bad = match check {
        Check::Positive => (x <= 0.0).then_some("must be positive"),
        Check::NonNegative => (x < 0.0).then_some("must be >= 0"),
        Check::Fraction => (x <= 0.0 || x > 1.0).then_some("must be in (0, 1]"),
        Check::BelowOne => (!(0.0..1.0).contains(&x)).then_some("must be in [0, 1)"),
        Check::NonNegativeAtMost(hi) if !(0.0..=hi).contains(&x) => {
            errs.push(t.key_path(key), format!("must be in [0, {}], found {}", show(hi), show(x)));
            return default;
        }
        Check::NonNegativeAtMost(_) => None,
        Check::Any => None,
    };
    match bad {
        Some(msg) => {
            errs.push(t.key_path(key), format!("{msg}, found {}", show(x)));
            default
        }
        None => x * scale,
    }
}

fn flag(t: &mut Fields<'_>, key: &str, default: bool, errs: &mut Problems) -> bool {
    t.opt_bool(key, errs).unwrap_or(default)
}

fn axis(t: &mut Fields<'_>, key: &str, default: Vector3<f64>, errs: &mut Problems) -> Vector3<f64> {
    match t.opt_vec3(key, errs) {
        Some(v) if v.norm() > 1e-12 => v.normalize(),
        Some(_) => {
            errs.push(t.key_path(key), "must be a non-zero vector");
            default
        }
        None => default,
    }
}

fn vec3_nonneg(t: &mut Fields<'_>, key: &str, default: Vector3<f64>, errs: &mut Problems) -> Vector3<f64> {
    match t.opt_vec3(key, errs) {
        Some(v) if v.iter().all(|x| *x >= 0.0) => v,
        Some(v) => {
            errs.push(t.key_path(key), format!("components must be >= 0, found {v:?}"));
            default
        }
        None => default,
    }
}

fn sub<'a>(t: &mut Fields<'a>, key: &str, errs: &mut Problems) -> Option<Fields<'a>> {
    t.opt_table(key, errs)
}

impl FswConfig {
    /// Parses a document whose top level is the contents of `[fsw]`.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let v = parse_toml(text)?;
        Self::from_value(&v, "fsw")
    }

    /// Reads an `[fsw]` table already parsed (`path` names it in messages).
    pub fn from_value(value: &Value, path: &str) -> Result<Self, ConfigError> {
        let mut errs = Problems::default();
        let cfg = match Fields::new(value, path, &mut errs) {
            Some(mut t) => {
                let c = Self::read(&mut t, &mut errs);
                t.finish(&mut errs);
                c
            }
            None => FswConfig::default(),
        };
        errs.into_result(|| cfg)
    }

    /// Reads the fields of an `[fsw]` table, recording every problem in `errs`.
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = FswConfig::default();
        let mut c = FswConfig { cycle_hz: num(t, "cycle_hz", d.cycle_hz, 1.0, Check::Positive, errs), ..d.clone() };
        c.initial_mode = match t.opt_str("initial_mode", errs) {
            None | Some("schedule") => InitialMode::Schedule,
            Some("detumble") => InitialMode::Detumble,
            Some("safe") => InitialMode::Safe,
            Some(o) => {
                errs.push(t.key_path("initial_mode"), format!("unknown mode '{o}' (expected \"schedule\", \"detumble\" or \"safe\")"));
                InitialMode::Schedule
            }
        };
        if let Some(mut n) = sub(t, "nav", errs) {
            let (dn, dm) = (d.nav.clone(), d.nav.mekf);
            let m = MekfSettings {
                arw_rad_rt_s: num(&mut n, "gyro_arw_deg_rt_h", dm.arw_rad_rt_s, DEG / 60.0, Check::NonNegative, errs),
                rrw_rad_s_rt_s: num(&mut n, "gyro_rrw_deg_h_rt_h", dm.rrw_rad_s_rt_s, DEG / 3600.0 / 60.0, Check::NonNegative, errs),
                st_cross_rad: num(&mut n, "star_tracker_cross_arcsec", dm.st_cross_rad, ARCSEC, Check::Positive, errs),
                st_about_rad: num(&mut n, "star_tracker_about_arcsec", dm.st_about_rad, ARCSEC, Check::Positive, errs),
                st_boresight_b: axis(&mut n, "star_tracker_boresight_b", dm.st_boresight_b, errs),
                st_alignment_rad: num(&mut n, "star_tracker_alignment_arcsec", dm.st_alignment_rad, ARCSEC, Check::NonNegative, errs),
                sun_sigma_rad: num(&mut n, "sun_sensor_sigma_deg", dm.sun_sigma_rad, DEG, Check::Positive, errs),
                mag_sigma_rad: num(&mut n, "magnetometer_sigma_deg", dm.mag_sigma_rad, DEG, Check::Positive, errs),
                mag_bias_t: num(&mut n, "magnetometer_bias_nt", dm.mag_bias_t, 1e-9, Check::NonNegative, errs),
                init_att_sigma_rad: num(&mut n, "initial_attitude_sigma_deg", dm.init_att_sigma_rad, DEG, Check::Positive, errs),
                init_bias_sigma_rad_s: num(&mut n, "initial_bias_sigma_deg_h", dm.init_bias_sigma_rad_s, DEG / 3600.0, Check::Positive, errs),
                gate_chi2: num(&mut n, "gate_chi2", dm.gate_chi2, 1.0, Check::Positive, errs),
                st_reset_after: heliotrope_model::config::count(&mut n, "star_tracker_reset_after", dm.st_reset_after.into(), 1, errs).min(u32::MAX.into()) as u32,
            };
            let heads = n
                .tables("star_tracker", errs)
                .into_iter()
                .map(|mut h| {
                    let head = StarTrackerHead {
                        boresight_b: axis(&mut h, "boresight_b", m.st_boresight_b, errs),
                        cross_rad: num(&mut h, "cross_arcsec", m.st_cross_rad, ARCSEC, Check::Positive, errs),
                        about_rad: num(&mut h, "about_arcsec", m.st_about_rad, ARCSEC, Check::Positive, errs),
                        alignment_rad: num(&mut h, "alignment_arcsec", m.st_alignment_rad, ARCSEC, Check::NonNegative, errs),
                    };
                    h.finish(errs);
                    head
                })
                .collect();
            c.nav = NavConfig {
                mekf: m,
                star_trackers: heads,
                css_sigma_rad: num(&mut n, "css_sigma_deg", dn.css_sigma_rad, DEG, Check::Positive, errs),
                css_threshold: num(&mut n, "css_threshold", dn.css_threshold, 1.0, Check::NonNegative, errs),
                css_min_peak: num(&mut n, "css_min_peak", dn.css_min_peak, 1.0, Check::Fraction, errs),
                fallback_after_s: num(&mut n, "fallback_after_s", dn.fallback_after_s, 1.0, Check::NonNegative, errs),
                fallback_bias_sigma_rad_s: num(&mut n, "fallback_bias_sigma_deg_h", dn.fallback_bias_sigma_rad_s, DEG / 3600.0, Check::NonNegative, errs),
                magnetometer_correlation_s: num(&mut n, "magnetometer_correlation_s", dn.magnetometer_correlation_s, 1.0, Check::NonNegative, errs),
                gps_timeout_s: num(&mut n, "gps_timeout_s", dn.gps_timeout_s, 1.0, Check::NonNegative, errs),
                encoder_alpha: num(&mut n, "encoder_alpha", dn.encoder_alpha, 1.0, Check::Fraction, errs),
                encoder_beta: num(&mut n, "encoder_beta", dn.encoder_beta, 1.0, Check::NonNegative, errs),
                encoder_gamma: num(&mut n, "encoder_gamma", dn.encoder_gamma, 1.0, Check::NonNegative, errs),
                star_tracker_max_rate_rad_s: num(&mut n, "star_tracker_max_rate_deg_s", dn.star_tracker_max_rate_rad_s, DEG, Check::Positive, errs),
            };
            // The tracker is stable inside 0 < alpha, 0 <= beta < 4 - 2 alpha.
            let (alpha, beta) = (c.nav.encoder_alpha, c.nav.encoder_beta);
            if beta >= 4.0 - 2.0 * alpha {
                errs.push(n.key_path("encoder_beta"), format!("the alpha-beta tracker is unstable unless encoder_beta < 4 - 2 encoder_alpha = {}, found {}", show(4.0 - 2.0 * alpha), show(beta)));
            }
            // With the acceleration gain, also gamma < alpha beta / (2 - alpha) (Tenne & Singh).
            let gamma = c.nav.encoder_gamma;
            if gamma > 0.0 && gamma >= alpha * beta / (2.0 - alpha) {
                errs.push(n.key_path("encoder_gamma"), format!("the alpha-beta-gamma tracker is unstable unless encoder_gamma < encoder_alpha encoder_beta / (2 - encoder_alpha) = {}, found {}", show(alpha * beta / (2.0 - alpha)), show(gamma)));
            }
            if let Some(v) = n.raw("css_normals_b") {
                let path = n.key_path("css_normals_b");
                match v.as_array() {
                    Some(items) => {
                        for (i, item) in items.iter().enumerate() {
                            if let Some(x) = read_vec3(item, &format!("{path}[{i}]"), errs) {
                                if x.norm() < 1e-12 {
                                    errs.push(format!("{path}[{i}]"), "must be a non-zero vector");
                                } else {
                                    c.css_normals_b.push(x.normalize());
                                }
                            }
                        }
                    }
                    None => errs.push(path, "expected an array of 3-vectors"),
                }
            }
            n.finish(errs);
        }
        if let Some(mut k) = sub(t, "control", errs) {
            let dc = d.control;
            let tau = std::f64::consts::TAU;
            c.control = ControlConfig {
                gains: Gains {
                    natural_frequency_rad_s: num(&mut k, "natural_frequency_hz", dc.gains.natural_frequency_rad_s, tau, Check::Positive, errs),
                    damping: num(&mut k, "damping", dc.gains.damping, 1.0, Check::Positive, errs),
                    integral_rad_s: num(&mut k, "integral_frequency_hz", dc.gains.integral_rad_s, tau, Check::NonNegative, errs),
                },
                flags: ControlFlags {
                    feedforward: flag(&mut k, "feedforward", true, errs),
                    gyroscopic: flag(&mut k, "gyroscopic", true, errs),
                    coupling_compensation: flag(&mut k, "coupling_compensation", true, errs),
                },
                coupling_rates: match k.opt_str("coupling_rates", errs) {
                    None | Some("profile") => CouplingRates::Profile,
                    Some("encoder") => CouplingRates::Encoder,
                    Some(o) => {
                        errs.push(k.key_path("coupling_rates"), format!("unknown source '{o}' (expected \"profile\" or \"encoder\")"));
                        CouplingRates::Profile
                    }
                },
                adapt_coupling: flag(&mut k, "adapt_coupling", dc.adapt_coupling, errs),
                wheel_max_torque_nm: num(&mut k, "wheel_max_torque_nm", dc.wheel_max_torque_nm, 1.0, Check::Positive, errs),
                wheel_max_speed_rad_s: num(&mut k, "wheel_max_speed_rpm", dc.wheel_max_speed_rad_s, tau / 60.0, Check::Positive, errs),
                null_gain_per_s: num(&mut k, "null_gain_per_s", dc.null_gain_per_s, 1.0, Check::NonNegative, errs),
                null_bias_nms: num(&mut k, "null_bias_nms", dc.null_bias_nms, 1.0, Check::Any, errs),
                momentum_gain_per_s: num(&mut k, "momentum_gain_per_s", dc.momentum_gain_per_s, 1.0, Check::NonNegative, errs),
                momentum_set_point_b_nms: k.opt_vec3("momentum_set_point_b_nms", errs).unwrap_or(dc.momentum_set_point_b_nms),
                mtq_max_dipole_am2: vec3_nonneg(&mut k, "mtq_max_dipole_am2", dc.mtq_max_dipole_am2, errs),
                bdot_gain_nms: num(&mut k, "bdot_gain_nms", dc.bdot_gain_nms, 1.0, Check::NonNegative, errs),
                field_model_period_s: num(&mut k, "field_model_period_s", dc.field_model_period_s, 1.0, Check::NonNegative, errs),
                limit_feedback: flag(&mut k, "limit_feedback", dc.limit_feedback, errs),
            };
            k.finish(errs);
        }
        if let Some(mut g) = sub(t, "guidance", errs) {
            let dg = d.guidance;
            c.guidance = GuidanceSettings {
                payload_axis_b: axis(&mut g, "payload_axis_b", dg.payload_axis_b, errs),
                sun_axis_b: axis(&mut g, "sun_axis_b", dg.sun_axis_b, errs),
                elevation_mask_rad: num(&mut g, "elevation_mask_deg", dg.elevation_mask_rad, DEG, Check::Any, errs),
                slew_rate_max_rad_s: num(&mut g, "slew_rate_max_deg_s", dg.slew_rate_max_rad_s, DEG, Check::Positive, errs),
                slew_accel_max_rad_s2: num(&mut g, "slew_accel_max_deg_s2", dg.slew_accel_max_rad_s2, DEG, Check::Positive, errs),
                slew_margin: num(&mut g, "slew_margin", dg.slew_margin, 1.0, Check::Fraction, errs),
                sun_aware_slew: flag(&mut g, "sun_aware_slew", dg.sun_aware_slew, errs),
                degenerate_angle_rad: num(&mut g, "degenerate_angle_deg", dg.degenerate_angle_rad, DEG, Check::Positive, errs),
                roll_rate_fraction: num(&mut g, "roll_rate_fraction", dg.roll_rate_fraction, 1.0, Check::Fraction, errs),
                // The roll check predicts the orbit this far ahead every cycle.
                lookahead_s: num(&mut g, "lookahead_s", dg.lookahead_s, 1.0, Check::NonNegativeAtMost(3600.0), errs),
                settle_error_rad: num(&mut g, "settle_error_deg", dg.settle_error_rad, DEG, Check::Positive, errs),
                settle_rate_rad_s: num(&mut g, "settle_rate_deg_s", dg.settle_rate_rad_s, DEG, Check::Positive, errs),
                settle_hold_s: num(&mut g, "settle_hold_s", dg.settle_hold_s, 1.0, Check::NonNegative, errs),
                safe_sun_axis_b: axis(&mut g, "safe_sun_axis_b", dg.safe_sun_axis_b, errs),
                safe_secondary_b: axis(&mut g, "safe_secondary_b", dg.safe_secondary_b, errs),
                detumble_exit_rate_rad_s: num(&mut g, "detumble_exit_rate_deg_s", dg.detumble_exit_rate_rad_s, DEG, Check::Positive, errs),
                detumble_exit_hold_s: num(&mut g, "detumble_exit_hold_s", dg.detumble_exit_hold_s, 1.0, Check::NonNegative, errs),
                detumble_entry_rate_rad_s: num(&mut g, "detumble_entry_rate_deg_s", dg.detumble_entry_rate_rad_s, DEG, Check::NonNegative, errs),
                detumble_entry_hold_s: num(&mut g, "detumble_entry_hold_s", dg.detumble_entry_hold_s, 1.0, Check::NonNegative, errs),
                target_wait_max_s: num(&mut g, "target_wait_max_s", dg.target_wait_max_s, 1.0, Check::NonNegative, errs),
                ..dg
            };
            // The planner predicts the orbit over each slew it designs, every
            // cycle: a half-turn taking hours would cost hours of prediction.
            let gs = &c.guidance;
            let half_turn = SlewProfile::design(std::f64::consts::PI, gs.slew_rate_max_rad_s * gs.slew_margin, gs.slew_accel_max_rad_s2 * gs.slew_margin).duration_s;
            if !(half_turn <= MAX_HALF_TURN_SLEW_S) {
                errs.push(g.path().to_string(), format!("a 180 deg slew at slew_rate_max_deg_s, slew_accel_max_deg_s2 and slew_margin takes {} s, longer than {MAX_HALF_TURN_SLEW_S} s", show(half_turn)));
            }
            for (path, a, b) in [("payload_axis_b", c.guidance.payload_axis_b, c.guidance.sun_axis_b), ("safe_sun_axis_b", c.guidance.safe_sun_axis_b, c.guidance.safe_secondary_b)] {
                if a.cross(&b).norm() < 1e-6 {
                    errs.push(g.key_path(path), "is parallel to its secondary axis: the roll would be undefined");
                }
            }
            for mut tt in g.tables("target", errs) {
                let name = tt.opt_str("name", errs).map(str::to_string).unwrap_or_else(|| format!("target[{}]", c.targets.len()));
                let lat = tt.f64("lat_deg", errs);
                let lon = tt.f64("lon_deg", errs);
                let alt = tt.opt_f64("alt_m", errs).unwrap_or(0.0);
                if let Some(l) = lat.filter(|l| l.abs() > 90.0) {
                    errs.push(tt.key_path("lat_deg"), format!("must be within [-90, 90], found {l}"));
                }
                if let (Some(lat), Some(lon)) = (lat, lon) {
                    c.targets.push(Target::from_geodetic(name, lat * DEG, lon * DEG, alt));
                }
                tt.finish(errs);
            }
            g.finish(errs);
        }
        if let Some(mut a) = sub(t, "articulation", errs) {
            let da = d.articulation.clone();
            c.articulation = ArticulationConfig {
                sun_track: match a.opt_str("mode", errs) {
                    None | Some("sun_track") => true,
                    Some("fixed") => false,
                    Some(o) => {
                        errs.push(a.key_path("mode"), format!("unknown mode '{o}' (expected \"sun_track\" or \"fixed\")"));
                        true
                    }
                },
                fixed_angle_rad: num(&mut a, "fixed_angle_deg", da.fixed_angle_rad, DEG, Check::Any, errs),
                step_threshold_rad: num(&mut a, "step_threshold_deg", da.step_threshold_rad, DEG, Check::Positive, errs),
                drive_rate_rad_s: num(&mut a, "drive_rate_deg_s", da.drive_rate_rad_s, DEG, Check::Positive, errs),
                drive_accel_rad_s2: num(&mut a, "drive_accel_deg_s2", da.drive_accel_rad_s2, DEG, Check::NonNegative, errs),
                step_lead_fraction: num(&mut a, "step_lead_fraction", da.step_lead_fraction, 1.0, Check::BelowOne, errs),
                power_normal_a: axis(&mut a, "power_normal_a", da.power_normal_a, errs),
                identify_drive: flag(&mut a, "identify_drive", da.identify_drive, errs),
                encoder_sigma_rad: num(&mut a, "encoder_sigma_deg", da.encoder_sigma_rad, DEG, Check::Positive, errs),
                stagger_steps: flag(&mut a, "stagger_steps", da.stagger_steps, errs),
                travel_limit_rad: travel_limits(&mut a, da.travel_limit_rad, errs),
                preposition_margin_s: num(&mut a, "preposition_margin_s", da.preposition_margin_s, 1.0, Check::NonNegative, errs),
            };
            a.finish(errs);
        }
        let (slew, tracker) = (c.guidance.slew_rate_max_rad_s, c.nav.star_tracker_max_rate_rad_s);
        if slew > tracker {
            errs.push(
                format!("{}.guidance.slew_rate_max_deg_s", t.path()),
                format!("{} deg/s is above the star trackers' tracking limit [fsw.nav] star_tracker_max_rate_deg_s = {} deg/s: every slew would lose the trackers", show(slew / DEG), show(tracker / DEG)),
            );
        }
        if let Some(mut f) = sub(t, "fdir", errs) {
            let df = d.fdir;
            c.fdir = FdirConfig {
                enabled: flag(&mut f, "enabled", df.enabled, errs),
                wheel_residual_nm: num(&mut f, "wheel_residual_nm", df.wheel_residual_nm, 1.0, Check::Positive, errs),
                wheel_confirm_s: num(&mut f, "wheel_confirm_s", df.wheel_confirm_s, 1.0, Check::Positive, errs),
                drive_error_rad: num(&mut f, "drive_error_deg", df.drive_error_rad, DEG, Check::Positive, errs),
                drive_confirm_s: num(&mut f, "drive_confirm_s", df.drive_confirm_s, 1.0, Check::NonNegative, errs),
                drive_check_interval_s: match num(&mut f, "drive_check_interval_s", df.drive_check_interval_s, 1.0, Check::NonNegative, errs) {
                    x if x == 0.0 => f64::INFINITY,
                    x => x,
                },
                drive_check_rad: num(&mut f, "drive_check_deg", df.drive_check_rad, DEG, Check::Positive, errs),
                star_tracker_timeout_s: num(&mut f, "star_tracker_timeout_s", df.star_tracker_timeout_s, 1.0, Check::Positive, errs),
                star_tracker_sun_clear_rad: num(&mut f, "star_tracker_sun_clear_deg", df.star_tracker_sun_clear_rad, DEG, Check::NonNegativeAtMost(180.0), errs),
                star_tracker_earth_clear_rad: num(&mut f, "star_tracker_earth_clear_deg", df.star_tracker_earth_clear_rad, DEG, Check::NonNegativeAtMost(180.0), errs),
                star_tracker_rate_limit_rad_s: num(&mut f, "star_tracker_rate_limit_deg_s", df.star_tracker_rate_limit_rad_s, DEG, Check::Positive, errs),
                magnetometer_timeout_s: num(&mut f, "magnetometer_timeout_s", df.magnetometer_timeout_s, 1.0, Check::Positive, errs),
                gyro_bias_jump_rad_s: num(&mut f, "gyro_bias_jump_deg_h", df.gyro_bias_jump_rad_s, DEG / 3600.0, Check::Positive, errs),
                gyro_bias_window_s: num(&mut f, "gyro_bias_window_s", df.gyro_bias_window_s, 1.0, Check::Positive, errs),
                power_safe: flag(&mut f, "power_safe", df.power_safe, errs),
                dod_limit: num(&mut f, "dod_limit", df.dod_limit, 1.0, Check::Fraction, errs),
                dod_margin: num(&mut f, "dod_margin", df.dod_margin, 1.0, Check::NonNegativeAtMost(1.0), errs),
                ..df
            };
            if c.fdir.drive_check_rad <= 2.0 * c.fdir.drive_error_rad {
                errs.push(
                    format!("{}.fdir.drive_check_deg", t.path()),
                    format!("{} deg is not above twice drive_error_deg ({} deg): a stuck drive's test move would not show", show(c.fdir.drive_check_rad / DEG), show(c.fdir.drive_error_rad / DEG)),
                );
            }
            f.finish(errs);
        }
        c
    }
}

/// `travel_limit_deg`: one number for every array or a list, one per
/// array; each 0 (no limit) or positive. Returned in rad, no limit as infinity.
fn travel_limits(t: &mut Fields<'_>, default: Vec<f64>, errs: &mut Problems) -> Vec<f64> {
    let key = "travel_limit_deg";
    let Some(v) = t.raw(key) else { return default };
    let values = match heliotrope_model::config::as_f64(v) {
        Some(x) => vec![x],
        None => match t.opt_numbers(key, None, errs) {
            Some(v) => v,
            None => return default,
        },
    };
    let path = t.key_path(key);
    let mut ok = true;
    for (i, x) in values.iter().enumerate() {
        let at = if values.len() == 1 && v.as_array().is_none() { path.clone() } else { format!("{path}[{i}]") };
        if !x.is_finite() || *x < 0.0 {
            errs.push(at, format!("must be 0 (no limit) or a positive angle, found {}", show(*x)));
            ok = false;
        }
    }
    if values.is_empty() {
        errs.push(path, "expected one number or a list of one per array");
        return default;
    }
    if !ok {
        return default;
    }
    values.iter().map(|x| if *x == 0.0 { f64::INFINITY } else { x * DEG }).collect()
}
