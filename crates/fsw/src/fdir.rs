//! Fault detection, isolation and recovery, from measurements only.
//!
//! * **Wheels**: each wheel's tachometer against its commanded torque. The
//!   residual `J dw/dt - tau_cmd` (the torque the command does not explain:
//!   friction, or all of it for a dead motor) is low-pass filtered over
//!   `wheel_confirm_s`, and so is the wheel's torque gain, the correlation
//!   of its response `J dw/dt` with the command over the command's own power
//!   (1 for a working motor, 0 for a dead one: a command that changes sign
//!   as the loop works averages out of the residual, but not out of the
//!   gain; a wheel failed in a slew, its command swinging +-20 mN m, went unseen
//!   for 109 s on the residual alone). A wheel whose filtered residual stays above
//!   `wheel_residual_nm`, or whose gain stays below one half while its command's
//!   RMS is above twice that, for `wheel_confirm_s` is declared failed and the
//!   allocation goes to the others (the flight software then re-derives its
//!   slew limits and steps its arrays one at a time: two drives' reactions
//!   at once may exceed what three wheels give about the drive axis). Wheels at their speed limit are not
//!   judged (the motor cuts out by design there).
//! * **Array drives**: each encoder against the drive model's predicted
//!   angle, judged on what no healthy drive does whatever its true rate and
//!   timing: its encoder has stood still (within half `drive_error_deg`) for
//!   `STILL_S` while the model went on away from it by more than twice
//!   `drive_error_deg` (stuck, wherever in a move it stopped), or with the
//!   model at rest it has been off the model by more than `drive_error_deg`
//!   for `ARRIVAL_S`, counted over the rests since it was last on the model
//!   (slipped: a healthy drive arrives well within that), for
//!   `drive_confirm_s`: its array is marked failed (no more steps, no
//!   coupling feedforward). A drive at rest shows neither, so the
//!   articulation gives an idle drive a test move every `drive_check_interval_s`
//!   (`drive_check_deg` out and back, articulation.rs): a stuck drive is found
//!   within about that interval wherever the fault falls (eclipse holds included).
//! * **Star-tracker heads**: a head silent for `star_tracker_timeout_s`
//!   while its boresight is predicted clear (estimated Sun more than
//!   `star_tracker_sun_clear_deg` and the estimated Earth limb more than
//!   `star_tracker_earth_clear_deg` away, body rate below
//!   `star_tracker_rate_limit_deg_s`) is declared lost; it comes back with its next valid output.
//! * **Magnetometer**: no valid sample for `magnetometer_timeout_s`.
//! * **GPS**: no fix for the navigation's `gps_timeout_s` (the orbit estimate
//!   goes over to the onboard TLE then).
//! * **Gyro bias**: the filter's bias estimate moved by more than
//!   `gyro_bias_jump_deg_h` within `gyro_bias_window_s`, judged once the
//!   filter's own bias 3-sigma is below that jump (not while it converges).
//! * **Power-safe mode**: from the measured depth of discharge, the net
//!   power of the sunlit arc (the arrays' estimated output -- cosine of each
//!   power face's estimated Sun angle at its encoder angle -- less the load,
//!   averaged over five minutes) and the next eclipse predicted from the
//!   orbit estimate, the DoD at the end of the next eclipse (once five
//!   minutes of sunlit estimates are in). Above `dod_limit` the
//!   craft goes to power-safe mode (the working arrays' power faces to the
//!   Sun, payload off); it leaves once the battery holds a whole eclipse
//!   from where it stands, and the prediction too, with `dod_margin` to spare.
//!   While in the mode the prediction keeps the net power the craft had when
//!   it entered (what it will have again once back on its targets), not the
//!   Sun-pointed one: judged on the mode's own power, it would leave as soon
//!   as the arrays face the Sun and re-enter once back (a chatter of slews).
//!
//! Every detection and mode change is an [`Event`]; [`Fdir::state`] holds the
//! current verdicts for telemetry.

use nalgebra::Vector3;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// `[fsw.fdir]`: thresholds and switches (defaults in [`FdirConfig::default`]).
/// After a burst of moves a healthy drive is at the model's angle within this long [s]
/// (a drive 30 % slower than the model on a 100 s unwinding move).
const ARRIVAL_S: f64 = 30.0;
/// A healthy drive's encoder stands still (within half `drive_error_deg`) while its model
/// moves for less than this [s]: the longest is the turnaround of a test move at half the
/// nominal acceleration (2 sqrt(2 x 0.25 deg / 0.55 deg/s^2) = 1.9 s).
const STILL_S: f64 = 3.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdirConfig {
    pub enabled: bool,
    pub wheel_residual_nm: f64,
    pub wheel_confirm_s: f64,
    pub drive_error_rad: f64,
    pub drive_confirm_s: f64,
    /// Drive health check: an idle drive's test move, this often [s] (infinite: none), this far out and back [rad].
    pub drive_check_interval_s: f64,
    pub drive_check_rad: f64,
    pub star_tracker_timeout_s: f64,
    pub star_tracker_sun_clear_rad: f64,
    pub star_tracker_earth_clear_rad: f64,
    pub star_tracker_rate_limit_rad_s: f64,
    pub magnetometer_timeout_s: f64,
    pub gyro_bias_jump_rad_s: f64,
    pub gyro_bias_window_s: f64,
    pub power_safe: bool,
    /// The battery's design: capacity [Wh], the bus load [W], charge and discharge efficiencies.
    pub battery_capacity_wh: f64,
    pub load_w: f64,
    pub charge_efficiency: f64,
    pub discharge_efficiency: f64,
    /// One array's output at normal incidence, full Sun (design) [W].
    pub array_power_w: f64,
    pub dod_limit: f64,
    pub dod_margin: f64,
}

impl Default for FdirConfig {
    fn default() -> Self {
        FdirConfig {
            enabled: true,
            // 4 x a microwheel's bearing friction (0.1-0.3 mN m), 2 % of a 50 mN m motor.
            wheel_residual_nm: 1e-3,
            wheel_confirm_s: 3.0,
            // Above the drive model's lead error (a few tenths of a degree before identification).
            drive_error_rad: 0.5 * DEG,
            drive_confirm_s: 1.0,
            // Every ~30 s, so a stuck drive is flagged within a minute; 2 deg: the model moves more than
            // twice drive_error_deg for about 2.8 s of the move at 1 deg/s^2, above drive_confirm_s.
            drive_check_interval_s: 30.0,
            drive_check_rad: 2.0 * DEG,
            star_tracker_timeout_s: 60.0,
            // The heads' 40 deg Sun and 20 deg Earth-limb exclusions plus 10 deg for the estimates.
            star_tracker_sun_clear_rad: 50.0 * DEG,
            star_tracker_earth_clear_rad: 30.0 * DEG,
            star_tracker_rate_limit_rad_s: 1.5 * DEG,
            magnetometer_timeout_s: 10.0,
            gyro_bias_jump_rad_s: 3.0 * DEG / 3600.0,
            gyro_bias_window_s: 600.0,
            power_safe: true,
            battery_capacity_wh: 0.0,
            load_w: 0.0,
            charge_efficiency: 1.0,
            discharge_efficiency: 1.0,
            array_power_w: 0.0,
            dod_limit: 1.0,
            dod_margin: 0.01,
        }
    }
}

/// What was detected, or which mode changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    WheelFailed,
    DriveFailed,
    StarTrackerLost,
    MagnetometerLost,
    GpsLost,
    GyroBiasStep,
    PowerSafeEntered,
    PowerSafeLeft,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            EventKind::WheelFailed => "wheel_failed",
            EventKind::DriveFailed => "drive_failed",
            EventKind::StarTrackerLost => "star_tracker_lost",
            EventKind::MagnetometerLost => "magnetometer_lost",
            EventKind::GpsLost => "gps_lost",
            EventKind::GyroBiasStep => "gyro_bias_step",
            EventKind::PowerSafeEntered => "power_safe_entered",
            EventKind::PowerSafeLeft => "power_safe_left",
        }
    }

    /// What the flight software does about it.
    pub fn response(self) -> &'static str {
        match self {
            EventKind::WheelFailed => "wheel isolated; torque allocated to the remaining wheels, slew limits re-derived, arrays stepped one at a time",
            EventKind::DriveFailed => "array marked failed: no more steps, its coupling feedforward stopped",
            EventKind::StarTrackerLost => "head isolated; attitude from the other heads or the Sun sensor + magnetometer fallback",
            EventKind::MagnetometerLost => "fallback and detumble without the magnetometer; momentum dumping on the onboard field model",
            EventKind::GpsLost => "orbit propagated from the last fix, then the onboard TLE",
            EventKind::GyroBiasStep => "bias re-estimated by the attitude filter (its bias uncertainty re-opened to its initial value)",
            EventKind::PowerSafeEntered => "power-safe mode: working arrays' power faces to the Sun, payload off",
            EventKind::PowerSafeLeft => "battery recharged: back to the target schedule",
        }
    }
}

/// One detection or mode change at `t_ns`; `unit` indexes the unit of its kind (0 for the battery).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    pub kind: EventKind,
    pub unit: usize,
    pub t_ns: i64,
}

/// The current verdicts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FdirState {
    pub wheel_failed: Vec<bool>,
    pub array_failed: Vec<bool>,
    pub star_tracker_lost: Vec<bool>,
    pub magnetometer_lost: bool,
    pub gps_lost: bool,
    pub power_safe: bool,
    /// The predicted DoD at the end of the next eclipse (NaN until known).
    pub dod_predicted: f64,
}

/// One cycle's view of the hardware, as measured and commanded.
pub struct FdirInput<'a> {
    pub t_ns: i64,
    /// Tachometer speeds [rad/s] and the rotor torques commanded last cycle [N m].
    pub wheel_speed_rad_s: &'a [f64],
    pub wheel_torque_cmd_nm: &'a [f64],
    pub wheel_spin_inertia_kg_m2: &'a [f64],
    pub wheel_max_speed_rad_s: f64,
    /// Per array: encoder angle (None: no new sample) and the drive model's predicted angle [rad].
    pub encoder_rad: &'a [Option<f64>],
    pub drive_pred_rad: &'a [f64],
    /// Per array: the drive model is moving.
    pub drive_moving: &'a [bool],
    /// Per star-tracker head: a valid output this cycle, and its boresight in B.
    pub star_tracker_valid: &'a [bool],
    pub star_tracker_boresight_b: &'a [Vector3<f64>],
    /// Estimated Sun and Earth-centre directions in B (unit; None when unknown), Earth angular radius [rad].
    pub sun_b: Option<Vector3<f64>>,
    pub nadir_b: Option<Vector3<f64>>,
    pub earth_radius_rad: f64,
    pub omega_b_rad_s: Vector3<f64>,
    pub magnetometer_valid: bool,
    /// Age of the latest GPS fix [s] (None: none yet) and how old it may get.
    pub gps_fix_age_s: Option<f64>,
    pub gps_timeout_s: f64,
    pub gyro_bias_b_rad_s: Option<Vector3<f64>>,
    /// The filter's largest bias 3-sigma [rad/s].
    pub gyro_bias_3sigma_rad_s: f64,
    /// Measured depth of discharge, and the predicted eclipse: (time to its start, its length) [s]; (0, remaining) inside it.
    pub dod: Option<f64>,
    /// The arrays' estimated output as a multiple of one array at normal incidence (sum of power-face cosines).
    pub array_cosines: f64,
    pub eclipse_s: Option<(f64, f64)>,
    pub sunlit: bool,
}

/// The monitors' memory.
#[derive(Debug, Clone)]
pub struct Fdir {
    pub cfg: FdirConfig,
    pub state: FdirState,
    pub events: Vec<Event>,
    last_t_ns: Option<i64>,
    wheel_prev_rad_s: Vec<f64>,
    wheel_residual_nm: Vec<f64>,
    /// Per wheel, low-passed: the command's power `tau^2` [N^2 m^2] and its correlation with the response `J dw/dt tau`.
    wheel_gain: Vec<(f64, f64)>,
    wheel_over_s: Vec<f64>,
    drive_over_s: Vec<f64>,
    /// Per drive: where its encoder stands still, since when [ns], and the smallest
    /// encoder-to-model gap since then [rad] (None before the first sample).
    drive_still: Vec<Option<(f64, i64, f64)>>,
    /// Per drive: how long it has been off the model at rest since it was last on it [s].
    drive_off_rest_s: Vec<f64>,
    st_silent_s: Vec<f64>,
    mag_silent_s: f64,
    /// Bias estimates every tenth of the window, oldest first (fixed ring).
    bias_ring: [(i64, Vector3<f64>); 11],
    bias_len: usize,
    /// Net power over the sunlit arc, filtered [W], and the sunlit time it has seen [s].
    net_w: f64,
    net_s: f64,
    /// The filtered net power when power-safe mode was entered [W].
    net_out_w: f64,
}

impl Fdir {
    pub fn new(cfg: FdirConfig, n_wheels: usize, n_arrays: usize, n_heads: usize) -> Self {
        Fdir {
            cfg,
            state: FdirState { wheel_failed: vec![false; n_wheels], array_failed: vec![false; n_arrays], star_tracker_lost: vec![false; n_heads], dod_predicted: f64::NAN, ..Default::default() },
            events: Vec::with_capacity(64),
            last_t_ns: None,
            wheel_prev_rad_s: vec![f64::NAN; n_wheels],
            wheel_residual_nm: vec![0.0; n_wheels],
            wheel_gain: vec![(0.0, 0.0); n_wheels],
            wheel_over_s: vec![0.0; n_wheels],
            drive_over_s: vec![0.0; n_arrays],
            drive_still: vec![None; n_arrays],
            drive_off_rest_s: vec![0.0; n_arrays],
            st_silent_s: vec![0.0; n_heads],
            mag_silent_s: 0.0,
            bias_ring: [(0, Vector3::zeros()); 11],
            bias_len: 0,
            net_w: 0.0,
            net_s: 0.0,
            net_out_w: 0.0,
        }
    }

    fn emit(&mut self, kind: EventKind, unit: usize, t_ns: i64) {
        self.events.push(Event { kind, unit, t_ns });
    }

    /// One cycle; returns whether a verdict changed (the caller reconfigures).
    pub fn update(&mut self, inp: &FdirInput) -> bool {
        let dt = self.last_t_ns.map_or(0.0, |t| (inp.t_ns - t) as f64 * 1e-9);
        self.last_t_ns = Some(inp.t_ns);
        if !self.cfg.enabled || dt <= 0.0 {
            self.wheel_prev_rad_s.copy_from_slice(inp.wheel_speed_rad_s);
            return false;
        }
        let n_events = self.events.len();
        self.wheels(inp, dt);
        self.drives(inp, dt);
        self.star_trackers(inp, dt);
        self.magnetometer(inp, dt);
        self.gps(inp);
        self.gyro_bias(inp);
        if self.cfg.power_safe {
            self.power(inp, dt);
        }
        self.events.len() != n_events
    }

    fn wheels(&mut self, inp: &FdirInput, dt: f64) {
        let c = self.cfg;
        let a = dt / (c.wheel_confirm_s + dt);
        for w in 0..self.wheel_prev_rad_s.len() {
            let (speed, prev) = (inp.wheel_speed_rad_s[w], self.wheel_prev_rad_s[w]);
            self.wheel_prev_rad_s[w] = speed;
            if self.state.wheel_failed[w] || prev.is_nan() {
                continue;
            }
            if speed.abs() >= inp.wheel_max_speed_rad_s * 0.99 {
                self.wheel_over_s[w] = 0.0;
                continue;
            }
            let (response, cmd) = (inp.wheel_spin_inertia_kg_m2[w] * (speed - prev) / dt, inp.wheel_torque_cmd_nm[w]);
            self.wheel_residual_nm[w] += (response - cmd - self.wheel_residual_nm[w]) * a;
            let (power, correlation) = &mut self.wheel_gain[w];
            *power += (cmd * cmd - *power) * a;
            *correlation += (response * cmd - *correlation) * a;
            let dead = *power > (2.0 * c.wheel_residual_nm).powi(2) && *correlation < 0.5 * *power;
            self.wheel_over_s[w] = if self.wheel_residual_nm[w].abs() > c.wheel_residual_nm || dead { self.wheel_over_s[w] + dt } else { 0.0 };
            if self.wheel_over_s[w] >= c.wheel_confirm_s {
                self.state.wheel_failed[w] = true;
                self.emit(EventKind::WheelFailed, w, inp.t_ns);
            }
        }
    }

    fn drives(&mut self, inp: &FdirInput, dt: f64) {
        let err = self.cfg.drive_error_rad;
        for j in 0..self.drive_over_s.len() {
            if self.state.array_failed[j] {
                continue;
            }
            let Some(angle) = inp.encoder_rad[j] else { continue };
            let gap = (inp.drive_pred_rad[j] - angle).abs();
            // Stuck: standing still while the model goes on away from it.
            let (at, since, min_gap) = match self.drive_still[j] {
                Some((at, since, g)) if (angle - at).abs() < 0.5 * err => (at, since, g.min(gap)),
                _ => (angle, inp.t_ns, gap),
            };
            self.drive_still[j] = Some((at, since, min_gap));
            let stuck = (inp.t_ns - since) as f64 * 1e-9 >= STILL_S && gap - min_gap > 2.0 * err;
            // Slipped: off the model at rest for longer than a healthy drive takes to arrive.
            if !inp.drive_moving[j] {
                self.drive_off_rest_s[j] = if gap <= err { 0.0 } else { self.drive_off_rest_s[j] + dt };
            }
            let slipped = self.drive_off_rest_s[j] >= ARRIVAL_S;
            self.drive_over_s[j] = if stuck || slipped { self.drive_over_s[j] + dt } else { 0.0 };
            if self.drive_over_s[j] >= self.cfg.drive_confirm_s {
                self.state.array_failed[j] = true;
                self.emit(EventKind::DriveFailed, j, inp.t_ns);
            }
        }
    }

    fn star_trackers(&mut self, inp: &FdirInput, dt: f64) {
        let c = self.cfg;
        for h in 0..self.st_silent_s.len() {
            if inp.star_tracker_valid[h] {
                self.st_silent_s[h] = 0.0;
                self.state.star_tracker_lost[h] = false;
                continue;
            }
            let b = inp.star_tracker_boresight_b[h];
            let sun_clear = inp.sun_b.is_some_and(|s| b.angle(&s) > c.star_tracker_sun_clear_rad);
            let earth_clear = inp.nadir_b.is_some_and(|n| b.angle(&n) > inp.earth_radius_rad + c.star_tracker_earth_clear_rad);
            if sun_clear && earth_clear && inp.omega_b_rad_s.norm() < c.star_tracker_rate_limit_rad_s {
                self.st_silent_s[h] += dt;
            }
            if !self.state.star_tracker_lost[h] && self.st_silent_s[h] >= c.star_tracker_timeout_s {
                self.state.star_tracker_lost[h] = true;
                self.emit(EventKind::StarTrackerLost, h, inp.t_ns);
            }
        }
    }

    fn magnetometer(&mut self, inp: &FdirInput, dt: f64) {
        self.mag_silent_s = if inp.magnetometer_valid { 0.0 } else { self.mag_silent_s + dt };
        let lost = self.mag_silent_s >= self.cfg.magnetometer_timeout_s;
        if lost && !self.state.magnetometer_lost {
            self.emit(EventKind::MagnetometerLost, 0, inp.t_ns);
        }
        self.state.magnetometer_lost = lost;
    }

    fn gps(&mut self, inp: &FdirInput) {
        let lost = inp.gps_fix_age_s.is_some_and(|a| a > inp.gps_timeout_s);
        if lost && !self.state.gps_lost {
            self.emit(EventKind::GpsLost, 0, inp.t_ns);
        }
        self.state.gps_lost = lost;
    }

    fn gyro_bias(&mut self, inp: &FdirInput) {
        // Judged once the filter knows its bias to a third of the jump (3-sigma below it: with the
        // star tracker, the filter's stated 2 deg/h/rt-h random walk holds its bias 3-sigma near 1.9 deg/h).
        // While it does not (converging, or re-learning after a blackout re-opened it) the window
        // keeps the samples from before: a step inside a blackout shows once the filter has re-learned.
        let Some(b) = inp.gyro_bias_b_rad_s.filter(|_| inp.gyro_bias_3sigma_rad_s < self.cfg.gyro_bias_jump_rad_s) else {
            return;
        };
        let slot_ns = (self.cfg.gyro_bias_window_s * 1e8) as i64;
        let n = self.bias_ring.len();
        if self.bias_len > 0 && inp.t_ns - self.bias_ring[self.bias_len - 1].0 < slot_ns {
            // Between slots: compare with the oldest kept sample, once one slot old (after a
            // reported step the window restarts: waiting for it to fill would delay the next report).
            if self.bias_len >= 2 && (b - self.bias_ring[0].1).norm() > self.cfg.gyro_bias_jump_rad_s {
                self.emit(EventKind::GyroBiasStep, 0, inp.t_ns);
                // One report per step: restart the window from here.
                self.bias_len = 0;
            }
            return;
        }
        if self.bias_len == n {
            self.bias_ring.rotate_left(1);
            self.bias_len -= 1;
        }
        self.bias_ring[self.bias_len] = (inp.t_ns, b);
        self.bias_len += 1;
    }

    fn power(&mut self, inp: &FdirInput, dt: f64) {
        let c = self.cfg;
        if c.battery_capacity_wh <= 0.0 {
            return;
        }
        if inp.sunlit {
            // Over about five minutes of the sunlit arc.
            let net = inp.array_cosines * c.array_power_w - c.load_w;
            self.net_w += (net - self.net_w) * dt / (300.0 + dt);
            self.net_s += dt;
        }
        let (Some(dod), Some((to_eclipse_s, eclipse_s))) = (inp.dod, inp.eclipse_s) else { return };
        if inp.sunlit && self.net_s < 300.0 {
            return;
        }
        let per_wh = 1.0 / c.battery_capacity_wh;
        let eclipse_dod = c.load_w * eclipse_s / 3600.0 / c.discharge_efficiency * per_wh;
        // Charge (or drain) until the eclipse; a full battery takes no more.
        let net_w = if self.state.power_safe { self.net_out_w } else { self.net_w };
        let energy_wh = net_w * to_eclipse_s / 3600.0;
        let stored_wh = if energy_wh > 0.0 { energy_wh * c.charge_efficiency } else { energy_wh / c.discharge_efficiency };
        let before = if inp.sunlit { (dod - stored_wh * per_wh).max(0.0) } else { dod };
        let predicted = before + eclipse_dod;
        self.state.dod_predicted = predicted;
        if !self.state.power_safe && predicted > c.dod_limit {
            self.state.power_safe = true;
            self.net_out_w = self.net_w;
            self.emit(EventKind::PowerSafeEntered, 0, inp.t_ns);
        } else if self.state.power_safe && inp.sunlit && predicted.max(dod + eclipse_dod) <= c.dod_limit - c.dod_margin {
            self.state.power_safe = false;
            self.net_w = self.net_out_w;
            self.emit(EventKind::PowerSafeLeft, 0, inp.t_ns);
        }
    }
}

/// The next eclipse of a circular orbit through `r_m`, `v_m_s` (ECI) for
/// the Sun along `sun_dir` (unit), cylindrical shadow: (time to its start,
/// its length) [s], or (0, time left) inside it; None without one.
pub fn next_eclipse_s(r_m: &Vector3<f64>, v_m_s: &Vector3<f64>, sun_dir: &Vector3<f64>) -> Option<(f64, f64)> {
    let r = r_m.norm();
    let h = r_m.cross(v_m_s);
    let (u, w) = (r_m / r, h.cross(r_m).normalize());
    let n_rad_s = v_m_s.norm() / r;
    let shadow = |phi: f64| crate::earth::in_shadow(&((u * phi.cos() + w * phi.sin()) * r), sun_dir);
    const STEPS: usize = 720;
    let d = std::f64::consts::TAU / STEPS as f64;
    let now = shadow(0.0);
    let mut start = if now { Some(0.0) } else { None };
    for k in 1..=STEPS {
        let phi = k as f64 * d;
        match (start, shadow(phi)) {
            (None, true) => start = Some(phi),
            (Some(s), false) => return Some((s / n_rad_s, (phi - s) / n_rad_s)),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input<'a>(t_ns: i64, speed: &'a [f64], cmd: &'a [f64], j: &'a [f64]) -> FdirInput<'a> {
        FdirInput {
            t_ns,
            wheel_speed_rad_s: speed,
            wheel_torque_cmd_nm: cmd,
            wheel_spin_inertia_kg_m2: j,
            wheel_max_speed_rad_s: 1e4,
            encoder_rad: &[],
            drive_pred_rad: &[],
            drive_moving: &[],
            star_tracker_valid: &[],
            star_tracker_boresight_b: &[],
            sun_b: None,
            nadir_b: None,
            earth_radius_rad: 1.0,
            omega_b_rad_s: Vector3::zeros(),
            magnetometer_valid: true,
            gps_fix_age_s: Some(0.0),
            gps_timeout_s: 60.0,
            gyro_bias_b_rad_s: None,
            gyro_bias_3sigma_rad_s: 0.0,
            dod: None,
            array_cosines: 0.0,
            eclipse_s: None,
            sunlit: true,
        }
    }

    /// A wheel that answers its command (less friction) is never declared
    /// failed; a dead motor under the same command is, within a few
    /// confirmation times.
    #[test]
    fn a_dead_wheel_is_found_from_its_speed_response() {
        let j = [2e-4, 2e-4];
        let mut f = Fdir::new(FdirConfig::default(), 2, 0, 0);
        let mut w = [100.0, 100.0];
        let dt = 0.1;
        for k in 0..600 {
            let cmd = [5e-3 * (k as f64 * 0.05).sin(), 5e-3 * (k as f64 * 0.05).sin()];
            f.update(&input((k as f64 * dt * 1e9) as i64, &w, &cmd, &j));
            w[0] += (cmd[0] - 2e-4) * dt / j[0];
            // Wheel 1 dead: friction only.
            w[1] += -2e-4 * dt / j[1];
        }
        assert!(!f.state.wheel_failed[0]);
        assert!(f.state.wheel_failed[1]);
        let e = f.events.iter().find(|e| e.kind == EventKind::WheelFailed).unwrap();
        assert_eq!(e.unit, 1);
    }

    /// A command swinging +-20 mN m every second (a slew's feedback at work):
    /// its residual averages out, its gain does not. A working wheel whose
    /// motor answers with a lag (each cycle's response half the previous
    /// command, half the one before: residuals of 10 mN m at each swing) is
    /// never flagged; a dead one is within two confirmation times.
    #[test]
    fn a_dead_wheel_under_a_swinging_command_is_found_from_its_gain() {
        let j = [2e-4, 2e-4];
        let mut f = Fdir::new(FdirConfig::default(), 2, 0, 0);
        let (mut w, mut prev_cmd, mut last_cmd) = ([100.0, 100.0], 0.0, 0.0);
        let dt = 0.1;
        let mut flagged_at = None;
        for k in 0..600 {
            let t = k as f64 * dt;
            let cmd = if t.floor() as i64 % 2 == 0 { 2e-2 } else { -2e-2 };
            f.update(&input((t * 1e9) as i64, &w, &[cmd, cmd], &j));
            w[0] += (0.5 * (last_cmd + prev_cmd) - 2e-4) * dt / j[0];
            w[1] += -2e-4 * dt / j[1];
            (prev_cmd, last_cmd) = (last_cmd, cmd);
            if f.state.wheel_failed[1] && flagged_at.is_none() {
                flagged_at = Some(t);
            }
        }
        assert!(!f.state.wheel_failed[0], "a working wheel is never flagged");
        assert!(flagged_at.is_some_and(|t| t <= 2.0 * FdirConfig::default().wheel_confirm_s + 0.5), "{flagged_at:?}");
    }

    /// A test move (2 deg out and back, model at 1 deg/s^2): a healthy drive
    /// at half that acceleration (lagging, slow at the turnaround) or twice
    /// it (ahead, resting while the model catches up) is never flagged; a
    /// drive stuck at rest, or stopping part-way through the out leg, is
    /// flagged within the move; one that slipped 1.8 deg once the slip has
    /// lasted `ARRIVAL_S` at rest, even with a test move every 30 s.
    #[test]
    fn drives_are_judged_on_what_no_healthy_drive_does() {
        use crate::articulation::MoveProfile;
        let deg = DEG;
        let legs = |t0: f64, a: f64| (MoveProfile::new(t0, 0.0, 2.0 * deg, 2.0 * deg, a * deg), MoveProfile::new(t0 + 2.0 * (2.0 / a).sqrt(), 2.0 * deg, 0.0, 2.0 * deg, a * deg));
        let at = |(out, back): (MoveProfile, MoveProfile), t: f64| if t < back.start_s { out.at(t).0 } else { back.at(t).0 };
        // (truth acceleration [deg/s^2], where it stops [deg] or None, slip [deg]) -> flagged at [s]
        let fly = |accel: f64, stop_deg: Option<f64>, slip_deg: f64| -> Option<f64> {
            let mut f = Fdir::new(FdirConfig::default(), 0, 1, 0);
            let dt = 0.1;
            let mut stopped = None;
            for k in 0..1500 {
                let t = k as f64 * dt;
                let t0 = 10.0 + 30.0 * ((t - 10.0) / 30.0).floor().max(0.0);
                let model = legs(t0, 1.0);
                let pred = at(model, t);
                let moving = t >= t0 && t < model.1.end_s();
                let mut truth = at(legs(t0, accel), t) + if t >= 10.0 { slip_deg * deg } else { 0.0 };
                // A stuck drive stays where it stopped, whatever it is commanded.
                if stop_deg.is_some_and(|stop| t >= 10.0 && truth >= stop * deg) {
                    stopped.get_or_insert(truth);
                }
                truth = stopped.unwrap_or(truth);
                let mut inp = input((t * 1e9) as i64, &[], &[], &[]);
                let (enc, pr, mv) = ([Some(truth)], [pred], [moving]);
                (inp.encoder_rad, inp.drive_pred_rad, inp.drive_moving) = (&enc, &pr, &mv);
                f.update(&inp);
                if f.state.array_failed[0] {
                    return Some(t);
                }
            }
            None
        };
        assert_eq!(fly(0.5, None, 0.0), None, "slow healthy drive");
        assert_eq!(fly(2.0, None, 0.0), None, "fast healthy drive");
        let stuck = fly(1.0, Some(0.0), 0.0).expect("stuck at rest");
        assert!(stuck - 10.0 < 4.0, "{stuck}");
        let part = fly(1.0, Some(0.6), 0.0).expect("stuck part-way");
        assert!(part - 10.0 < 36.0, "by the next test move: {part}");
        let slip = fly(1.0, None, 1.8).expect("slipped");
        assert!(slip - 10.0 > ARRIVAL_S && slip - 10.0 < ARRIVAL_S + 15.0, "{slip}");
    }

    /// 200 Wh, 50 W load, one 70 W array: drained before a 35 min eclipse
    /// (net -50 W) from 10 % the DoD would end it at 10 + 2 + 15.4 %, above a
    /// 20 % limit: power-safe mode; charged (two arrays on the Sun, +90 W) it
    /// leaves once a whole eclipse fits from where the battery stands.
    #[test]
    fn power_safe_mode_enters_on_the_predicted_dod_and_leaves_recharged() {
        let cfg = FdirConfig { battery_capacity_wh: 200.0, load_w: 50.0, charge_efficiency: 0.95, discharge_efficiency: 0.95, array_power_w: 70.0, dod_limit: 0.2, ..FdirConfig::default() };
        let mut f = Fdir::new(cfg, 0, 0, 0);
        let (mut dod, dt) = (0.10, 1.0);
        let mut t = 0.0;
        let step = |f: &mut Fdir, dod: f64, cosines: f64, t: f64| {
            let mut inp = input((t * 1e9) as i64, &[], &[], &[]);
            (inp.dod, inp.array_cosines, inp.eclipse_s) = (Some(dod), cosines, Some((600.0, 2100.0)));
            f.update(&inp);
        };
        while t < 400.0 {
            step(&mut f, dod, 0.0, t);
            t += dt;
        }
        assert!(f.state.power_safe, "predicted {}", f.state.dod_predicted);
        assert!(!f.events.is_empty() && f.events[0].kind == EventKind::PowerSafeEntered);
        while t < 4000.0 && f.state.power_safe {
            dod = (dod - 90.0 * 0.95 * dt / 3600.0 / 200.0).max(0.0);
            step(&mut f, dod, 2.0, t);
            t += dt;
        }
        assert!(!f.state.power_safe);
        let left = f.events.iter().find(|e| e.kind == EventKind::PowerSafeLeft).unwrap();
        assert!(dod + 50.0 * 2100.0 / 3600.0 / 0.95 / 200.0 <= 0.19 + 1e-9, "left at DoD {dod} ({} s)", left.t_ns as f64 * 1e-9);
    }

    /// 525 km, Sun in the orbit plane: the eclipse is the arc behind the
    /// Earth, 2 asin(R/r) of the orbit (35.7 min), and starts when the
    /// position reaches it.
    #[test]
    fn eclipse_prediction_of_a_circular_orbit() {
        let r = crate::earth::R_EARTH_M + 525e3;
        let v = (3.986004418e14 / r).sqrt();
        let (rv, vv, sun) = (Vector3::new(r, 0.0, 0.0), Vector3::new(0.0, v, 0.0), Vector3::new(1.0, 0.0, 0.0));
        let (to, len) = next_eclipse_s(&rv, &vv, &sun).unwrap();
        let period = std::f64::consts::TAU * r / v;
        let half = (crate::earth::R_EARTH_M / r).asin();
        let expect_len = 2.0 * half / std::f64::consts::TAU * period;
        let expect_to = (std::f64::consts::PI - half) / std::f64::consts::TAU * period;
        let step = period / 720.0;
        assert!((len - expect_len).abs() < 2.0 * step, "{len} vs {expect_len}");
        assert!((to - expect_to).abs() < 1.5 * step, "{to} vs {expect_to}");
    }
}
