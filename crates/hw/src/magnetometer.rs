//! Three-axis magnetometer.
//!
//! `B_meas = Q( sat( (1 + diag(s) + M) B_true + b + K m_mtq + sigma n ) )` in
//! tesla, body axes. `K` couples the magnetorquer dipole into the reading
//! (the corruption seen while the torquers are on); optionally the output
//! is flagged invalid whenever any torquer is on, as flight software that
//! duty-cycles the torquers expects.

use heliotrope_model::config::{Fields, Problems};
use nalgebra::{Matrix3, Vector3};

use crate::rng::Stream;
use crate::spec::{self, Range};

/// Magnetometer parameters (config in nT, the habit). Defaults are
/// RM3100-class figures: 30 nT noise, 13 nT resolution, +-800 uT range,
/// a calibrated residual bias of tens of nT.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetometerSpec {
    /// Output rate [Hz] (default 10).
    pub rate_hz: f64,
    /// White noise, 1-sigma per axis [nT] (default 30).
    pub noise_nt: f64,
    /// Constant bias per axis [nT] (default [50, -30, 40]).
    pub bias_nt: Vector3<f64>,
    /// Scale-factor error per axis [ppm] (default [500, -300, 200]).
    pub scale_factor_ppm: Vector3<f64>,
    /// Misalignment matrix (zero diagonal) [rad]; key `misalignment_rad` (default zero).
    pub misalignment: Matrix3<f64>,
    /// Quantisation step [nT]; 0 disables (default 13).
    pub quantization_nt: f64,
    /// Range per axis [nT] (default 800000).
    pub range_nt: f64,
    /// Field error per unit torquer dipole, B components [nT / (A m^2)];
    /// key `mtq_coupling_nt_per_am2`, 3 rows (default zero).
    pub mtq_coupling_nt_per_am2: Matrix3<f64>,
    /// Flag the output invalid while any torquer is on (default false).
    pub invalid_while_mtq_on: bool,
}

impl Default for MagnetometerSpec {
    fn default() -> Self {
        MagnetometerSpec {
            rate_hz: 10.0,
            noise_nt: 30.0,
            bias_nt: Vector3::new(50.0, -30.0, 40.0),
            scale_factor_ppm: Vector3::new(500.0, -300.0, 200.0),
            misalignment: Matrix3::zeros(),
            quantization_nt: 13.0,
            range_nt: 800_000.0,
            mtq_coupling_nt_per_am2: Matrix3::zeros(),
            invalid_while_mtq_on: false,
        }
    }
}

impl MagnetometerSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = MagnetometerSpec::default();
        MagnetometerSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            noise_nt: spec::num(t, "noise_nt", d.noise_nt, Range::NonNegative, errs),
            bias_nt: spec::axes(t, "bias_nt", d.bias_nt, Range::Any, errs),
            scale_factor_ppm: spec::axes(t, "scale_factor_ppm", d.scale_factor_ppm, Range::Within(-1e5, 1e5), errs),
            misalignment: spec::misalignment(t, "misalignment_rad", errs),
            quantization_nt: spec::num(t, "quantization_nt", d.quantization_nt, Range::NonNegative, errs),
            range_nt: spec::num(t, "range_nt", d.range_nt, Range::Positive, errs),
            mtq_coupling_nt_per_am2: if t.raw("mtq_coupling_nt_per_am2").is_some() {
                t.mat3("mtq_coupling_nt_per_am2", errs).unwrap_or(d.mtq_coupling_nt_per_am2)
            } else {
                d.mtq_coupling_nt_per_am2
            },
            invalid_while_mtq_on: spec::flag(t, "invalid_while_mtq_on", d.invalid_while_mtq_on, errs),
        }
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetometerMeasurement {
    pub t_ns: i64,
    /// Measured field, body axes [T].
    pub b_b_t: Vector3<f64>,
    pub valid: bool,
}

#[derive(Debug, Clone)]
pub struct Magnetometer {
    spec: MagnetometerSpec,
    stream: Stream,
    gain: Matrix3<f64>,
}

const NT: f64 = 1e-9;

impl Magnetometer {
    pub fn new(spec: MagnetometerSpec, name: &str, master_seed: u64) -> Self {
        let gain = Matrix3::identity() + Matrix3::from_diagonal(&(spec.scale_factor_ppm * 1e-6)) + spec.misalignment;
        Magnetometer { stream: Stream::new(master_seed, name), gain, spec }
    }

    pub fn spec(&self) -> &MagnetometerSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.spec.period_ns()
    }

    /// `b_b_true_t`: true field in B [T]; `mtq_dipole_b_am2`: the torquers' actual dipole.
    pub fn sample(&mut self, t_ns: i64, b_b_true_t: &Vector3<f64>, mtq_dipole_b_am2: &Vector3<f64>) -> MagnetometerMeasurement {
        let n = self.stream.normal3();
        let s = &self.spec;
        let mut b = self.gain * b_b_true_t + (s.bias_nt + s.mtq_coupling_nt_per_am2 * mtq_dipole_b_am2 + n * s.noise_nt) * NT;
        let (range, q) = (s.range_nt * NT, s.quantization_nt * NT);
        for i in 0..3 {
            b[i] = b[i].clamp(-range, range);
            if q > 0.0 {
                b[i] = (b[i] / q).round() * q;
            }
        }
        let mtq_on = mtq_dipole_b_am2.iter().any(|m| *m != 0.0);
        MagnetometerMeasurement { t_ns, b_b_t: b, valid: !(s.invalid_while_mtq_on && mtq_on) }
    }
}
