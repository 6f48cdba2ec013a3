//! Three-axis rate gyro.
//!
//! Output at sample k (rad/s, body axes):
//!
//! ```text
//! omega_meas = Q( sat( (1 + diag(s) + M) omega_true + b0 + b_flicker(t) + b_rrw(t) + n_arw ) )
//! ```
//!
//! The gyro is rate-integrating (as MEMS units with delta-angle output):
//! `omega_true` is the **mean** body rate over the interval since the
//! previous sample, i.e. the rotation vector of the attitude increment
//! `q(t_k) (x) q(t_{k-1})^-1` (body axes) divided by the interval, so that
//! `q(t_k) = exp(omega_true T) (x) q(t_{k-1})` holds exactly and flight
//! software can propagate with the sample as a zero-order hold over the
//! interval ending at `t_k`. [`Gyro::sample_attitude`] forms it from the true
//! attitude; [`Gyro::sample`] takes it from the caller.
//!
//! * `n_arw`: angle random walk, white rate noise of two-sided PSD N^2; a
//!   sample is the mean rate over one sample period T, so its sigma is
//!   `N / sqrt(T)`. Allan deviation `N / sqrt(tau)`.
//! * `b_rrw`: rate random walk, `b += K sqrt(dt) w`. Allan deviation `K sqrt(tau / 3)`.
//! * `b_flicker`: bias instability B, flicker (1/f) noise of two-sided PSD
//!   `B^2 / (2 pi f)`, whose Allan deviation is flat at
//!   `sqrt(2 ln 2 / pi) B = 0.664 B` (IEEE Std 952 convention). It is
//!   produced as a **sum of first-order Gauss-Markov processes** with time
//!   constants spaced geometrically (ratio r) over
//!   `[flicker_tau_min_s, flicker_tau_max_s]`, each of variance
//!   `B^2 ln(r) / pi`: a sum of Lorentzians `2 s^2 T / (1 + (2 pi f T)^2)`
//!   with equal weight per log-interval integrates to `B^2 / (2 pi f)`
//!   between the band corners. With the defaults (0.3 s to 3e4 s, 1.5 poles
//!   per decade, 9 processes) the analytic Allan deviation of the sum is
//!   within 1.1 % of 0.664 B from 10 s to 3000 s (see validation/hw).
//!   Each process is updated exactly (`x <- phi x + s sqrt(1 - phi^2) w`,
//!   `phi = exp(-dt / T)`) and starts from its stationary distribution.
//! * `s`, `M`: scale factor (ppm) and misalignment (small rotation or
//!   non-orthogonality matrix) of this unit, `b0` its constant bias: the
//!   spec gives the unit's actual (truth) values; Monte Carlo dispersion is
//!   done by drawing specs, not here.
//! * `sat`: each axis clipped to the measurement range; `Q`: rounding to the
//!   quantisation step (0 disables).

use heliotrope_model::config::{Fields, Problems};
use heliotrope_model::attitude::error_rotation_vector;
use nalgebra::{Matrix3, Vector3, Vector4};

use crate::rng::Stream;
use crate::spec::{self, Range, DEG};

/// Gyro parameters. Defaults are STIM210-class tactical MEMS figures
/// (ARW 0.15 deg/sqrt(h), bias instability 0.5 deg/h, +-400 deg/s range,
/// 0.22 deg/h resolution); RRW is not on such datasheets and is an assumed
/// typical MEMS value.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroSpec {
    /// Output rate [Hz] (default 10).
    pub rate_hz: f64,
    /// Angle random walk N [deg/sqrt(h)] (default 0.15).
    pub arw_deg_rt_h: f64,
    /// Bias instability B [deg/h]; Allan floor 0.664 B (default 0.5).
    pub bias_instability_deg_h: f64,
    /// Rate random walk K [deg/h/sqrt(h)] (default 0.3).
    pub rrw_deg_h_rt_h: f64,
    /// Constant bias of this unit, per axis [deg/h] (default [1.0, -0.8, 0.5]).
    pub bias_deg_h: Vector3<f64>,
    /// Scale-factor error per axis [ppm] (default [200, -150, 100]).
    pub scale_factor_ppm: Vector3<f64>,
    /// Misalignment matrix M (zero diagonal) [rad] (default zero).
    pub misalignment: Matrix3<f64>,
    /// Quantisation step [rad/s]; 0 disables (default 1.0e-6, i.e. 0.2 deg/h).
    pub quantization_rad_s: f64,
    /// Measurement range per axis [deg/s] (default 400).
    pub range_deg_s: f64,
    /// Flicker band: shortest Gauss-Markov time constant [s] (default 0.3).
    pub flicker_tau_min_s: f64,
    /// Flicker band: longest Gauss-Markov time constant [s] (default 3e4).
    pub flicker_tau_max_s: f64,
    /// Gauss-Markov processes per decade of the band (default 1.5).
    pub flicker_poles_per_decade: f64,
}

impl Default for GyroSpec {
    fn default() -> Self {
        GyroSpec {
            rate_hz: 10.0,
            arw_deg_rt_h: 0.15,
            bias_instability_deg_h: 0.5,
            rrw_deg_h_rt_h: 0.3,
            bias_deg_h: Vector3::new(1.0, -0.8, 0.5),
            scale_factor_ppm: Vector3::new(200.0, -150.0, 100.0),
            misalignment: Matrix3::zeros(),
            quantization_rad_s: 1.0e-6,
            range_deg_s: 400.0,
            flicker_tau_min_s: 0.3,
            flicker_tau_max_s: 3.0e4,
            flicker_poles_per_decade: 1.5,
        }
    }
}

impl GyroSpec {
    /// Reads a `[[hw.gyro]]` table (keys as the field names; `misalignment_rad`
    /// for the misalignment), recording every problem in `errs`.
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = GyroSpec::default();
        let s = GyroSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            arw_deg_rt_h: spec::num(t, "arw_deg_rt_h", d.arw_deg_rt_h, Range::NonNegative, errs),
            bias_instability_deg_h: spec::num(t, "bias_instability_deg_h", d.bias_instability_deg_h, Range::NonNegative, errs),
            rrw_deg_h_rt_h: spec::num(t, "rrw_deg_h_rt_h", d.rrw_deg_h_rt_h, Range::NonNegative, errs),
            bias_deg_h: spec::axes(t, "bias_deg_h", d.bias_deg_h, Range::Any, errs),
            scale_factor_ppm: spec::axes(t, "scale_factor_ppm", d.scale_factor_ppm, Range::Within(-1e5, 1e5), errs),
            misalignment: spec::misalignment(t, "misalignment_rad", errs),
            quantization_rad_s: spec::num(t, "quantization_rad_s", d.quantization_rad_s, Range::NonNegative, errs),
            range_deg_s: spec::num(t, "range_deg_s", d.range_deg_s, Range::Positive, errs),
            flicker_tau_min_s: spec::num(t, "flicker_tau_min_s", d.flicker_tau_min_s, Range::Positive, errs),
            flicker_tau_max_s: spec::num(t, "flicker_tau_max_s", d.flicker_tau_max_s, Range::Positive, errs),
            flicker_poles_per_decade: spec::num(t, "flicker_poles_per_decade", d.flicker_poles_per_decade, Range::Within(0.25, 20.0), errs),
        };
        if s.flicker_tau_max_s < s.flicker_tau_min_s {
            errs.push(t.key_path("flicker_tau_max_s"), format!("must be >= flicker_tau_min_s ({})", s.flicker_tau_min_s));
        }
        s
    }

    /// Time constants [s] and common variance [(rad/s)^2] of the Gauss-Markov
    /// processes that make the flicker component.
    pub fn flicker_poles(&self) -> (Vec<f64>, f64) {
        let (lo, hi) = (self.flicker_tau_min_s, self.flicker_tau_max_s.max(self.flicker_tau_min_s));
        let decades = (hi / lo).log10();
        let n = (decades * self.flicker_poles_per_decade).round() as usize + 1;
        let (taus, ln_r) = if n <= 1 {
            (vec![(lo * hi).sqrt()], std::f64::consts::LN_10 / self.flicker_poles_per_decade)
        } else {
            let ln_r = (hi / lo).ln() / (n - 1) as f64;
            ((0..n).map(|k| lo * (ln_r * k as f64).exp()).collect(), ln_r)
        };
        let b = self.bias_instability_deg_h * DEG / 3600.0;
        (taus, b * b * ln_r / std::f64::consts::PI)
    }

    /// Sample period [ns].
    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }

    /// ARW as N [rad/sqrt(s)].
    pub fn arw_rad_rt_s(&self) -> f64 {
        self.arw_deg_rt_h * DEG / 60.0
    }

    /// RRW as K [rad/s/sqrt(s)].
    pub fn rrw_rad_s_rt_s(&self) -> f64 {
        self.rrw_deg_h_rt_h * DEG / 3600.0 / 60.0
    }
}

/// One gyro output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroMeasurement {
    pub t_ns: i64,
    /// Measured angular rate, body axes [rad/s].
    pub omega_b: Vector3<f64>,
    /// True when any axis hit the measurement range.
    pub saturated: bool,
}

/// A gyro: spec, state and its own random stream.
#[derive(Debug, Clone)]
pub struct Gyro {
    spec: GyroSpec,
    stream: Stream,
    gain: Matrix3<f64>,
    bias0: Vector3<f64>,
    period_ns: i64,
    arw_sigma: f64,
    rrw_k: f64,
    range: f64,
    taus: Vec<f64>,
    pole_sigma: f64,
    phi_nom: Vec<f64>,
    drive_nom: Vec<f64>,
    poles: Vec<Vector3<f64>>,
    rrw: Vector3<f64>,
    last_t_ns: Option<i64>,
    last_q_bi: Option<Vector4<f64>>,
}

impl Gyro {
    /// Builds the gyro; the stream is `(master_seed, name)`. The flicker
    /// processes start from their stationary distribution.
    pub fn new(spec: GyroSpec, name: &str, master_seed: u64) -> Self {
        let mut stream = Stream::new(master_seed, name);
        let (taus, var) = spec.flicker_poles();
        let pole_sigma = var.sqrt();
        let period_ns = spec.period_ns();
        let dt = spec::ns_to_s(period_ns);
        let phi_nom: Vec<f64> = taus.iter().map(|t| (-dt / t).exp()).collect();
        let drive_nom = phi_nom.iter().map(|p| pole_sigma * (1.0 - p * p).sqrt()).collect();
        let poles = taus.iter().map(|_| stream.normal3() * pole_sigma).collect();
        let gain = Matrix3::identity() + Matrix3::from_diagonal(&(spec.scale_factor_ppm * 1e-6)) + spec.misalignment;
        Gyro {
            gain,
            bias0: spec.bias_deg_h * (DEG / 3600.0),
            period_ns,
            arw_sigma: spec.arw_rad_rt_s() / dt.sqrt(),
            rrw_k: spec.rrw_rad_s_rt_s(),
            range: spec.range_deg_s * DEG,
            taus,
            pole_sigma,
            phi_nom,
            drive_nom,
            poles,
            rrw: Vector3::zeros(),
            last_t_ns: None,
            last_q_bi: None,
            stream,
            spec,
        }
    }

    pub fn spec(&self) -> &GyroSpec {
        &self.spec
    }

    /// Nominal sample period [ns].
    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// The current total bias (constant + flicker + rate random walk) [rad/s]: truth telemetry.
    pub fn bias_b(&self) -> Vector3<f64> {
        self.bias0 + self.rrw + self.poles.iter().sum::<Vector3<f64>>()
    }

    /// Samples the gyro at `t_ns` from the true attitude `q_bi` (inertial to
    /// body): the true rate is the mean over the interval since the previous
    /// sample, from the attitude increment (see the module doc). The first
    /// sample, with no previous attitude, uses the instantaneous `omega_b_true`.
    pub fn sample_attitude(&mut self, t_ns: i64, q_bi_true: &Vector4<f64>, omega_b_true: &Vector3<f64>) -> GyroMeasurement {
        let mean = match (self.last_q_bi, self.last_t_ns) {
            (Some(q0), Some(t0)) if t_ns > t0 => error_rotation_vector(q_bi_true, &q0) / spec::ns_to_s(t_ns - t0),
            _ => *omega_b_true,
        };
        self.last_q_bi = Some(*q_bi_true);
        self.sample(t_ns, &mean)
    }

    /// Samples the gyro at `t_ns` given the true body rate [rad/s], the mean
    /// over the interval since the previous sample (see the module doc). The
    /// bias processes are propagated over that interval.
    pub fn sample(&mut self, t_ns: i64, omega_b_true: &Vector3<f64>) -> GyroMeasurement {
        let dt_ns = self.last_t_ns.map_or(0, |l| t_ns - l);
        self.last_t_ns = Some(t_ns);
        if dt_ns > 0 {
            let nominal = dt_ns == self.period_ns;
            let dt = spec::ns_to_s(dt_ns);
            for k in 0..self.poles.len() {
                let (phi, drive) = if nominal {
                    (self.phi_nom[k], self.drive_nom[k])
                } else {
                    let p = (-dt / self.taus[k]).exp();
                    (p, self.pole_sigma * (1.0 - p * p).sqrt())
                };
                let w = self.stream.normal3();
                self.poles[k] = self.poles[k] * phi + w * drive;
            }
            let w = self.stream.normal3();
            self.rrw += w * (self.rrw_k * dt.sqrt());
        }
        let n = self.stream.normal3() * self.arw_sigma;
        let mut out = self.gain * omega_b_true + self.bias_b() + n;
        let mut saturated = false;
        let q = self.spec.quantization_rad_s;
        for i in 0..3 {
            if out[i].abs() > self.range {
                out[i] = out[i].clamp(-self.range, self.range);
                saturated = true;
            }
            if q > 0.0 {
                out[i] = (out[i] / q).round() * q;
            }
        }
        GyroMeasurement { t_ns, omega_b: out, saturated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heliotrope_model::attitude::{from_rotation_vector, mul};

    /// An error-free gyro sampled from the attitude reports the mean rate of
    /// each interval: propagating with the samples (zero-order hold over the
    /// interval ending at each sample) reproduces the true attitude, also
    /// while the rate changes, where the instantaneous rate would lag by half a period.
    #[test]
    fn attitude_samples_are_interval_means() {
        let ideal = GyroSpec {
            arw_deg_rt_h: 0.0,
            bias_instability_deg_h: 0.0,
            rrw_deg_h_rt_h: 0.0,
            bias_deg_h: Vector3::zeros(),
            scale_factor_ppm: Vector3::zeros(),
            quantization_rad_s: 0.0,
            ..GyroSpec::default()
        };
        let mut g = Gyro::new(ideal, "gyro", 1);
        let dt_ns = g.period_ns();
        let dt = spec::ns_to_s(dt_ns);
        // Fine truth integration of a spinning-up, precessing rate.
        let omega = |t: f64| Vector3::new(0.01 * t, 0.02 * (0.3 * t).sin(), -0.015);
        let sub = 100;
        let mut q_true = Vector4::new(0.1, 0.2, -0.3, 0.9).normalize();
        let mut q_est = q_true;
        let mut q_inst = q_true;
        g.sample_attitude(0, &q_true, &omega(0.0));
        for k in 1..=100 {
            for i in 0..sub {
                let t = (k - 1) as f64 * dt + (i as f64 + 0.5) * dt / sub as f64;
                q_true = mul(&from_rotation_vector(&(omega(t) * (dt / sub as f64))), &q_true).normalize();
            }
            let t = k as f64 * dt;
            let m = g.sample_attitude(k * dt_ns, &q_true, &omega(t));
            q_est = mul(&from_rotation_vector(&(m.omega_b * dt)), &q_est).normalize();
            q_inst = mul(&from_rotation_vector(&(omega(t) * dt)), &q_inst).normalize();
        }
        let e = error_rotation_vector(&q_est, &q_true).norm();
        let e_inst = error_rotation_vector(&q_inst, &q_true).norm();
        assert!(e < 1e-10, "mean-rate propagation error {e}");
        assert!(e_inst > 1e-3, "the instantaneous rate should lag: {e_inst}");
    }
}
