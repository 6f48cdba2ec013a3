//! Attitude control: quaternion-error PID with rate and trajectory-
//! acceleration feedforward and gyroscopic compensation, gains re-scheduled
//! from I_sys(theta_est), its feedback limited in body rate and authority
//! (`AttitudeController::rate_command`); wheel torque distribution with null-space momentum
//! management and saturation; magnetorquer momentum dumping; B-dot detumble.

use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_model::Spacecraft;
use nalgebra::{DMatrix, Matrix3, Vector3, Vector4};

use crate::align::AttitudeReference;
use heliotrope_model::attitude as quat;

/// Closed-loop design per axis: `(s^2 + 2 zeta wn s + wn^2)(s + wi)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub natural_frequency_rad_s: f64,
    pub damping: f64,
    /// Integral pole `wi` [rad/s]; 0 gives a PD law.
    pub integral_rad_s: f64,
}

impl Gains {
    /// Normalised gains `(kp, kd, ki)` [1/s^2, 1/s, 1/s^3]; the torque is
    /// `I_eff (kp phi + kd dw + ki int phi)`, so the closed-loop poles do not move as I_sys(theta) changes.
    pub fn normalised(&self) -> (f64, f64, f64) {
        let (wn, z, wi) = (self.natural_frequency_rad_s, self.damping, self.integral_rad_s);
        (wn * wn + 2.0 * z * wn * wi, 2.0 * z * wn + wi, wn * wn * wi)
    }
}

/// Switches of the control law (for comparisons; all on by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlFlags {
    pub feedforward: bool,
    pub gyroscopic: bool,
    pub coupling_compensation: bool,
}

impl Default for ControlFlags {
    fn default() -> Self {
        ControlFlags { feedforward: true, gyroscopic: true, coupling_compensation: true }
    }
}

/// What the attitude law produced this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeControlOutput {
    /// Commanded bus angular acceleration [rad/s^2] (feedforward plus feedback).
    pub omega_dot_cmd_b: Vector3<f64>,
    /// Attitude error, rotation vector from reference to estimate, in B [rad].
    pub error_b_rad: Vector3<f64>,
    /// Rate error `omega - C_BR omega_r` in B [rad/s].
    pub rate_error_b_rad_s: Vector3<f64>,
    /// Reference rate in B [rad/s].
    pub omega_ref_b_rad_s: Vector3<f64>,
}

/// Quaternion-error PID.
#[derive(Debug, Clone)]
pub struct AttitudeController {
    pub gains: Gains,
    pub flags: ControlFlags,
    integral_b: Vector3<f64>,
    /// The integral runs only while the error is below this [rad].
    pub integral_window_rad: f64,
    /// Clamp on each component of the integral of the error [rad s].
    pub integral_limit_rad_s: f64,
    /// Body-rate limit [rad/s]: the feedback's rate correction is at most what
    /// it leaves beside the reference rate (infinite: no limit).
    pub rate_limit_rad_s: f64,
    /// Hard cap on the commanded rate, reference plus correction [rad/s]
    /// (below the star trackers' tracking limit; infinite: none).
    pub rate_cap_rad_s: f64,
    /// Authority limit of the feedback angular acceleration [rad/s^2]
    /// (the wheels' worst-direction torque over the largest inertia; infinite: no limit).
    pub accel_limit_rad_s2: f64,
}

/// The feedback may always correct at this fraction of the rate limit, even
/// when the reference alone moves at the limit (a slew's cruise).
const RATE_FLOOR_FRACTION: f64 = 0.05;
/// Fraction of the authority the rate command is shaped to decelerate with
/// (the rest is left for the rate loop's own transients).
const DECEL_FRACTION: f64 = 0.5;

impl AttitudeController {
    pub fn new(gains: Gains, flags: ControlFlags) -> Self {
        AttitudeController {
            gains,
            flags,
            integral_b: Vector3::zeros(),
            integral_window_rad: 1f64.to_radians(),
            integral_limit_rad_s: 0.05,
            rate_limit_rad_s: f64::INFINITY,
            rate_cap_rad_s: f64::INFINITY,
            accel_limit_rad_s2: f64::INFINITY,
        }
    }

    pub fn reset_integral(&mut self) {
        self.integral_b = Vector3::zeros();
    }

    /// Commanded angular acceleration for the estimate against the reference.
    pub fn update(&mut self, dt_s: f64, q_bi: &Vector4<f64>, omega_b: &Vector3<f64>, r: &AttitudeReference) -> AttitudeControlOutput {
        let q_br = quat::mul(q_bi, &quat::conj(&r.q_ri));
        let phi = quat::to_rotation_vector(&q_br);
        let c_br = dcm_from_quat(&q_br);
        let w_r = c_br * r.omega_r_rad_s;
        let dw = omega_b - w_r;
        if phi.norm() < self.integral_window_rad && self.gains.integral_rad_s > 0.0 {
            self.integral_b += phi * dt_s;
            let l = self.integral_limit_rad_s;
            self.integral_b = self.integral_b.map(|x| x.clamp(-l, l));
        }
        let (kp, kd, ki) = self.gains.normalised();
        // The rate to fly: the reference's plus the correction, never beyond
        // the cap, even when the reference itself is faster (an unflyable
        // reference is then lagged, not followed into a spin the star trackers
        // cannot track, and its acceleration is not fed forward).
        let mut w_cmd = w_r + self.rate_command(&phi, kp / kd, w_r.norm());
        let following = w_cmd.norm() <= self.rate_cap_rad_s;
        if !following {
            w_cmd *= self.rate_cap_rad_s / w_cmd.norm();
        }
        let a_fb = -(omega_b - w_cmd) * kd - self.integral_b * ki;
        let mut a = match a_fb.norm() {
            n if n > self.accel_limit_rad_s2 => a_fb * (self.accel_limit_rad_s2 / n),
            _ => a_fb,
        };
        if self.flags.feedforward && following {
            // d/dt (C_BR w_r) = C_BR wdot_r + w_r(B) x omega, within the same
            // authority (a reference with a corner asks an impulse the wheels cannot give).
            let ff = c_br * r.omega_dot_r_rad_s2 + w_r.cross(omega_b);
            a += match ff.norm() {
                n if n > self.accel_limit_rad_s2 => ff * (self.accel_limit_rad_s2 / n),
                _ => ff,
            };
        }
        AttitudeControlOutput { omega_dot_cmd_b: a, error_b_rad: phi, rate_error_b_rad_s: dw, omega_ref_b_rad_s: w_r }
    }

    /// The rate correction the attitude error asks for, B [rad/s]: `-(kp/kd) phi`
    /// (so that `-kd (dw - w_fb)` is the plain PD law), limited in magnitude to
    /// the rate from which `DECEL_FRACTION` of the authority stops the
    /// correction at zero error (`sqrt(2 a phi)`), and to what the rate limit
    /// leaves beside the reference rate `w_ref` (at least `RATE_FLOOR_FRACTION` of it).
    /// An estimate jump of degrees is so flown out at the rate limit, not as
    /// a swing the saturated wheels cannot stop.
    fn rate_command(&self, phi: &Vector3<f64>, k_per_s: f64, w_ref: f64) -> Vector3<f64> {
        let n = phi.norm();
        if n == 0.0 {
            return Vector3::zeros();
        }
        let decel = (2.0 * DECEL_FRACTION * self.accel_limit_rad_s2 * n).sqrt();
        let room = (self.rate_limit_rad_s - w_ref).max(RATE_FLOOR_FRACTION * self.rate_limit_rad_s);
        let mag = (k_per_s * n).min(decel).min(room);
        -phi * (mag / n)
    }
}

/// Wheel torque distribution: `tau = -A^+ u + null-space momentum management`,
/// with `A = [e_1 .. e_n]` (the bus feels `-A tau`), then uniform scaling
/// into the torque limit so the direction of the bus torque is kept.
#[derive(Debug, Clone)]
pub struct WheelAllocator {
    axes: Vec<Vector3<f64>>,
    /// Rows of the pseudo-inverse `A^+` (one per wheel).
    pinv: Vec<Vector3<f64>>,
    /// Null-space projector `I - A^+ A`, row-major n x n.
    null_proj: Vec<f64>,
    /// First null-space direction (unit; the spin-bias direction).
    null_dir: Vec<f64>,
    spin_inertia: Vec<f64>,
    /// Wheels taking part (a failed one is left out).
    active: Vec<bool>,
    pub max_torque_nm: f64,
    pub max_speed_rad_s: f64,
    /// Null-space gain [1/s].
    pub null_gain_per_s: f64,
    /// Bias of the wheel momenta along the null direction [N m s] (keeps rotors away from zero speed).
    pub null_bias_nms: f64,
    /// Guaranteed 3-axis torque and momentum capability (worst direction) with the pseudo-inverse [N m], [N m s].
    pub torque_envelope_nm: f64,
    pub momentum_envelope_nms: f64,
    target: Vec<f64>,
}

/// Result of one allocation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Allocation {
    /// Scale applied to fit the torque limit (1 = unsaturated).
    pub scale: f64,
    /// A wheel is at its speed limit and the command would push it further.
    pub speed_saturated: bool,
}

impl WheelAllocator {
    /// For the spacecraft's wheels. Needs at least 3 wheels spanning 3 axes.
    pub fn new(sc: &Spacecraft, max_torque_nm: f64, max_speed_rad_s: f64, null_gain_per_s: f64, null_bias_nms: f64) -> Result<Self, String> {
        let n = sc.n_wheels();
        let mut alloc = WheelAllocator {
            axes: sc.wheels.iter().map(|w| w.axis_b.into_inner()).collect(),
            pinv: vec![Vector3::zeros(); n],
            null_proj: vec![0.0; n * n],
            null_dir: vec![0.0; n],
            spin_inertia: sc.wheels.iter().map(|w| w.spin_inertia_kg_m2).collect(),
            active: vec![true; n],
            max_torque_nm,
            max_speed_rad_s,
            null_gain_per_s,
            null_bias_nms,
            torque_envelope_nm: 0.0,
            momentum_envelope_nms: 0.0,
            target: vec![0.0; n],
        };
        alloc.derive()?;
        Ok(alloc)
    }

    /// Takes wheel `w` out of the allocation (FDIR: its motor failed) and
    /// re-derives the distribution over the others; errors (and keeps the
    /// previous distribution) if they no longer span three axes.
    pub fn disable_wheel(&mut self, w: usize) -> Result<(), String> {
        let before = self.active.clone();
        self.active[w] = false;
        let out = self.derive();
        if out.is_err() {
            self.active = before;
            self.derive()?;
        }
        out
    }

    /// Whether each wheel takes part in the allocation.
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    /// Rotor spin inertias [kg m^2], wheel order.
    pub fn spin_inertia_kg_m2(&self) -> &[f64] {
        &self.spin_inertia
    }

    /// The pseudo-inverse, null space and envelopes of the active wheels
    /// (an inactive wheel's column is zero: it gets no torque).
    fn derive(&mut self) -> Result<(), String> {
        let n = self.n();
        let m = self.active.iter().filter(|a| **a).count();
        if m < 3 {
            let have = if m == n { format!("the spacecraft has {n}") } else { format!("{m} of {n} are usable") };
            return Err(format!("attitude control needs at least 3 reaction wheels, {have}"));
        }
        let a = DMatrix::from_fn(3, n, |r, c| if self.active[c] { self.axes[c][r] } else { 0.0 });
        let aat = &a * a.transpose();
        let Some(inv) = aat.clone().try_inverse().filter(|_| aat.determinant().abs() > 1e-9) else {
            return Err("the reaction-wheel axes do not span three dimensions".into());
        };
        let pinv = a.transpose() * inv; // n x 3
        // The projector on the active wheels' null space (inactive rows and columns zero).
        let mask = DMatrix::from_fn(n, n, |r, c| if r == c && self.active[r] { 1.0 } else { 0.0 });
        let proj = &mask - &pinv * &a;
        // Null direction: the column of the projector with the largest norm, normalised.
        self.null_dir.iter_mut().for_each(|x| *x = 0.0);
        if m > 3 {
            let (best, _) = (0..n).map(|c| (c, proj.column(c).norm())).fold((0, 0.0), |b, x| if x.1 > b.1 { x } else { b });
            let col = proj.column(best).normalize();
            let sign = if col.iter().find(|x| x.abs() > 1e-12).copied().unwrap_or(1.0) < 0.0 { -1.0 } else { 1.0 };
            for i in 0..n {
                self.null_dir[i] = col[i] * sign;
            }
        }
        self.pinv = (0..n).map(|i| Vector3::new(pinv[(i, 0)], pinv[(i, 1)], pinv[(i, 2)])).collect();
        self.null_proj = (0..n * n).map(|k| proj[(k / n, k % n)]).collect();
        // Worst-direction envelope: min over directions d of 1 / max_i |pinv_i . d|.
        let mut worst: f64 = f64::INFINITY;
        let samples = 2000;
        for k in 0..samples {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / samples as f64;
            let phi = k as f64 * 2.399_963_229_728_653;
            let rxy = (1.0 - z * z).sqrt();
            let d = Vector3::new(rxy * phi.cos(), rxy * phi.sin(), z);
            let peak = self.pinv.iter().map(|p| p.dot(&d).abs()).fold(0.0, f64::max);
            worst = worst.min(1.0 / peak);
        }
        let jmin = self.spin_inertia.iter().zip(&self.active).filter(|(_, a)| **a).map(|(j, _)| *j).fold(f64::INFINITY, f64::min);
        self.torque_envelope_nm = worst * self.max_torque_nm;
        self.momentum_envelope_nms = worst * self.max_speed_rad_s * jmin;
        Ok(())
    }

    pub fn n(&self) -> usize {
        self.axes.len()
    }

    /// Total rotor relative momentum in B from wheel speeds [N m s].
    pub fn momentum_b_nms(&self, wheel_speed_rad_s: &[f64]) -> Vector3<f64> {
        self.axes.iter().zip(&self.spin_inertia).zip(wheel_speed_rad_s).map(|((e, j), s)| e * (j * s)).sum()
    }

    #[allow(clippy::needless_range_loop)]
    /// Wheel torques (on the rotors) making the wheels apply `u_b` to the
    /// bus, plus null-space management toward `A^+ h_set_b + bias n`.
    pub fn allocate(&mut self, u_b: &Vector3<f64>, wheel_speed_rad_s: &[f64], h_set_b_nms: &Vector3<f64>, out: &mut [f64]) -> Allocation {
        let n = self.n();
        for i in 0..n {
            self.target[i] = self.pinv[i].dot(h_set_b_nms) + self.null_bias_nms * self.null_dir[i];
        }
        for i in 0..n {
            let mut t = -self.pinv[i].dot(u_b);
            if self.null_gain_per_s > 0.0 {
                let mut dh = 0.0;
                for k in 0..n {
                    dh += self.null_proj[i * n + k] * (self.spin_inertia[k] * wheel_speed_rad_s[k] - self.target[k]);
                }
                t -= self.null_gain_per_s * dh;
            }
            out[i] = t;
        }
        let peak = out.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        let scale = if peak > self.max_torque_nm { self.max_torque_nm / peak } else { 1.0 };
        let mut speed_saturated = false;
        for i in 0..n {
            out[i] *= scale;
            if wheel_speed_rad_s[i].abs() >= self.max_speed_rad_s && out[i] * wheel_speed_rad_s[i] > 0.0 {
                speed_saturated = true;
            }
        }
        Allocation { scale, speed_saturated }
    }

    /// The torque the wheels apply to the bus for rotor torques `tau` [N m].
    pub fn bus_torque_b(&self, tau: &[f64]) -> Vector3<f64> {
        -self.axes.iter().zip(tau).map(|(e, t)| e * *t).sum::<Vector3<f64>>()
    }
}

/// Magnetorquer cross-product momentum management:
/// `m = k (dh x B) / |B|^2` with `dh = h_wheels - h_set`, giving the torque
/// `m x B = -k dh_perp` that bleeds the wheel momentum toward the set point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumManager {
    pub gain_per_s: f64,
    pub set_point_b_nms: Vector3<f64>,
    pub max_dipole_am2: Vector3<f64>,
}

/// Scales `m` uniformly so every component fits `max`.
pub fn fit_dipole(m: Vector3<f64>, max: &Vector3<f64>) -> Vector3<f64> {
    let s = (0..3).map(|i| if m[i].abs() > max[i] && max[i] >= 0.0 { max[i] / m[i].abs() } else { 1.0 }).fold(1.0, f64::min);
    m * s
}

impl MomentumManager {
    pub fn dipole_b_am2(&self, h_wheels_b_nms: &Vector3<f64>, b_b_t: &Vector3<f64>) -> Vector3<f64> {
        let b2 = b_b_t.norm_squared();
        if b2 < 1e-18 || self.gain_per_s <= 0.0 {
            return Vector3::zeros();
        }
        let dh = h_wheels_b_nms - self.set_point_b_nms;
        fit_dipole(dh.cross(b_b_t) * (self.gain_per_s / b2), &self.max_dipole_am2)
    }
}

/// B-dot detumbling: `m = -k Bdot_b / |B|^2` (torque `-k omega_perp` for a
/// fast tumble), with `Bdot` from successive magnetometer samples through a
/// first-order filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bdot {
    pub gain_nms: f64,
    pub max_dipole_am2: Vector3<f64>,
    pub filter_time_s: f64,
    prev: Option<(i64, Vector3<f64>)>,
    bdot: Vector3<f64>,
}

impl Bdot {
    pub fn new(gain_nms: f64, max_dipole_am2: Vector3<f64>, filter_time_s: f64) -> Self {
        Bdot { gain_nms, max_dipole_am2, filter_time_s, prev: None, bdot: Vector3::zeros() }
    }

    pub fn reset(&mut self) {
        self.prev = None;
        self.bdot = Vector3::zeros();
    }

    /// Filtered field rate in B [T/s].
    pub fn bdot_b_t_s(&self) -> Vector3<f64> {
        self.bdot
    }

    /// Feeds one magnetometer sample; returns the dipole command.
    pub fn update(&mut self, t_ns: i64, b_b_t: &Vector3<f64>) -> Vector3<f64> {
        if let Some((t0, b0)) = self.prev {
            let dt = (t_ns - t0) as f64 * 1e-9;
            if dt > 0.0 {
                let raw = (b_b_t - b0) / dt;
                let a = if self.filter_time_s > 0.0 { dt / (self.filter_time_s + dt) } else { 1.0 };
                self.bdot += (raw - self.bdot) * a;
            }
        }
        self.prev = Some((t_ns, *b_b_t));
        let b2 = b_b_t.norm_squared();
        if b2 < 1e-18 {
            return Vector3::zeros();
        }
        fit_dipole(-self.bdot * (self.gain_nms / b2), &self.max_dipole_am2)
    }
}

/// Rotation of the inertia tensor check helper: `I` must be symmetric positive definite.
pub fn is_spd(i: &Matrix3<f64>) -> bool {
    (i - i.transpose()).abs().max() < 1e-9 * i.abs().max() && i.cholesky().is_some()
}
