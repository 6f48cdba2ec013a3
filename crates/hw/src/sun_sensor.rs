//! Sun sensors: a set of coarse cosine photodiodes and a fine two-axis head.
//!
//! Both scale with the illumination fraction (1 in sunlight, 0 in umbra,
//! between in penumbra), so nothing is seen in eclipse. Earth albedo is not
//! modelled.

use heliotrope_model::config::{Fields, Problems};
use nalgebra::{Matrix3, Unit, Vector3};
use toml::Value;

use crate::rng::Stream;
use crate::spec::{self, angle_between, Range, DEG};

/// Most photodiodes in one coarse set (fixed so a sample never allocates).
pub const MAX_CSS: usize = 16;

/// Coarse Sun sensors: photodiode i outputs
/// `clip(illum * max(0, cos a_i) [a_i < fov] + sigma n_i, 0, 1)`, quantised,
/// in units of its normal-incidence full-sunlight output. Defaults: one
/// diode on each of the six faces, 80 deg field of view, 1 % noise, 12-bit ADC.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseSunSpec {
    /// Output rate [Hz] (default 10).
    pub rate_hz: f64,
    /// Photodiode normals in the bus frame (default +-X, +-Y, +-Z); at most 16.
    pub normals_b: Vec<Vector3<f64>>,
    /// Half-angle beyond which a diode sees nothing [deg] (default 80).
    pub fov_half_angle_deg: f64,
    /// Noise, 1-sigma, fraction of full scale (default 0.01).
    pub noise: f64,
    /// Quantisation step, fraction of full scale; 0 disables (default 1/4096).
    pub quantization: f64,
}

impl Default for CoarseSunSpec {
    fn default() -> Self {
        CoarseSunSpec {
            rate_hz: 10.0,
            normals_b: vec![Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()],
            fov_half_angle_deg: 80.0,
            noise: 0.01,
            quantization: 1.0 / 4096.0,
        }
    }
}

impl CoarseSunSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = CoarseSunSpec::default();
        let normals_b = match t.raw("normals_b") {
            None => d.normals_b.clone(),
            Some(v) => read_normals(v, &t.key_path("normals_b"), errs).unwrap_or(d.normals_b.clone()),
        };
        CoarseSunSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            normals_b,
            fov_half_angle_deg: spec::num(t, "fov_half_angle_deg", d.fov_half_angle_deg, Range::Within(0.0, 90.0), errs),
            noise: spec::num(t, "noise", d.noise, Range::NonNegative, errs),
            quantization: spec::num(t, "quantization", d.quantization, Range::NonNegative, errs),
        }
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

fn read_normals(v: &Value, path: &str, errs: &mut Problems) -> Option<Vec<Vector3<f64>>> {
    let Some(items) = v.as_array() else {
        errs.push(path, "expected a list of 3-vectors");
        return None;
    };
    if items.is_empty() || items.len() > MAX_CSS {
        errs.push(path, format!("expected 1 to {MAX_CSS} normals, found {}", items.len()));
        return None;
    }
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let p = format!("{path}[{i}]");
        match heliotrope_model::config::read_vec3(item, &p, errs) {
            Some(n) if n.norm() > 1e-12 => out.push(n.normalize()),
            Some(_) => errs.push(p, "must be a non-zero vector"),
            None => {}
        }
    }
    (out.len() == items.len()).then_some(out)
}

/// One coarse-set output: `currents[..n]` are the diode outputs in spec order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseSunMeasurement {
    pub t_ns: i64,
    pub n: usize,
    pub currents: [f64; MAX_CSS],
}

impl CoarseSunMeasurement {
    pub fn currents(&self) -> &[f64] {
        &self.currents[..self.n]
    }
}

#[derive(Debug, Clone)]
pub struct CoarseSunSensors {
    spec: CoarseSunSpec,
    stream: Stream,
    cos_fov: f64,
}

impl CoarseSunSensors {
    pub fn new(spec: CoarseSunSpec, name: &str, master_seed: u64) -> Self {
        assert!(!spec.normals_b.is_empty() && spec.normals_b.len() <= MAX_CSS, "1 to {MAX_CSS} normals");
        CoarseSunSensors { stream: Stream::new(master_seed, name), cos_fov: (spec.fov_half_angle_deg * DEG).cos(), spec }
    }

    pub fn spec(&self) -> &CoarseSunSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.spec.period_ns()
    }

    /// `sun_b`: direction to the Sun in B (need not be unit); `illumination`: 0..1.
    pub fn sample(&mut self, t_ns: i64, sun_b: &Vector3<f64>, illumination: f64) -> CoarseSunMeasurement {
        let s = sun_b.try_normalize(1e-300).unwrap_or_else(Vector3::zeros);
        let illum = illumination.clamp(0.0, 1.0);
        let mut out = CoarseSunMeasurement { t_ns, n: self.spec.normals_b.len(), currents: [0.0; MAX_CSS] };
        let q = self.spec.quantization;
        for (i, n) in self.spec.normals_b.iter().enumerate() {
            let c = n.dot(&s);
            let signal = if c > self.cos_fov { illum * c } else { 0.0 };
            let mut v = (signal + self.spec.noise * self.stream.normal()).clamp(0.0, 1.0);
            if q > 0.0 {
                v = (v / q).round() * q;
            }
            out.currents[i] = v;
        }
        out
    }
}

/// Fine two-axis Sun sensor head: measures the tangent-plane angles
/// `alpha = atan2(s_x, s_z)`, `beta = atan2(s_y, s_z)` of the Sun in its own
/// frame (+Z boresight), each with white noise; valid when the Sun is within
/// the field of view and the illumination fraction is at least
/// `min_illumination`. Defaults are MEMS fine-Sun-sensor class (60 deg
/// half-angle field of view, 0.05 deg 1-sigma).
#[derive(Debug, Clone, PartialEq)]
pub struct FineSunSpec {
    /// Output rate [Hz] (default 10).
    pub rate_hz: f64,
    /// Boresight in B (default +Y, the Sun side under the align-constrain attitude).
    pub boresight_b: Vector3<f64>,
    /// Optional sensor +X reference in B.
    pub x_axis_b: Option<Vector3<f64>>,
    /// Field of view half-angle from the boresight [deg] (default 60).
    pub fov_half_angle_deg: f64,
    /// Noise per angle, 1-sigma [deg] (default 0.05).
    pub noise_deg: f64,
    /// Lowest illumination fraction with a valid output (default 0.5).
    pub min_illumination: f64,
}

impl Default for FineSunSpec {
    fn default() -> Self {
        FineSunSpec { rate_hz: 10.0, boresight_b: Vector3::y(), x_axis_b: None, fov_half_angle_deg: 60.0, noise_deg: 0.05, min_illumination: 0.5 }
    }
}

impl FineSunSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = FineSunSpec::default();
        let s = FineSunSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            boresight_b: spec::direction(t, "boresight_b", d.boresight_b, errs).into_inner(),
            x_axis_b: t.opt_vec3("x_axis_b", errs),
            fov_half_angle_deg: spec::num(t, "fov_half_angle_deg", d.fov_half_angle_deg, Range::Within(0.0, 89.0), errs),
            noise_deg: spec::num(t, "noise_deg", d.noise_deg, Range::NonNegative, errs),
            min_illumination: spec::num(t, "min_illumination", d.min_illumination, Range::Within(0.0, 1.0), errs),
        };
        if s.sensor_frame().is_none() {
            errs.push(t.key_path("x_axis_b"), "must not be parallel to boresight_b");
        }
        s
    }

    pub fn sensor_frame(&self) -> Option<Matrix3<f64>> {
        heliotrope_model::attitude::sensor_frame_b(&Unit::new_normalize(self.boresight_b), self.x_axis_b)
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FineSunMeasurement {
    pub t_ns: i64,
    /// Tangent-plane angles [rad].
    pub alpha_rad: f64,
    pub beta_rad: f64,
    /// Measured Sun unit vector in B through the nominal mounting.
    pub sun_b: Vector3<f64>,
    pub valid: bool,
}

#[derive(Debug, Clone)]
pub struct FineSunSensor {
    spec: FineSunSpec,
    stream: Stream,
    c_bs: Matrix3<f64>,
}

impl FineSunSensor {
    pub fn new(spec: FineSunSpec, name: &str, master_seed: u64) -> Self {
        let c_bs = spec.sensor_frame().expect("x_axis_b not parallel to boresight_b (checked by FineSunSpec::read)");
        FineSunSensor { stream: Stream::new(master_seed, name), c_bs, spec }
    }

    pub fn spec(&self) -> &FineSunSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.spec.period_ns()
    }

    pub fn sample(&mut self, t_ns: i64, sun_b: &Vector3<f64>, illumination: f64) -> FineSunMeasurement {
        let n1 = self.stream.normal();
        let n2 = self.stream.normal();
        let s = self.c_bs.transpose() * sun_b;
        let in_fov = s.norm() > 0.0 && angle_between(&Vector3::z(), &s) < self.spec.fov_half_angle_deg * DEG;
        let valid = in_fov && illumination >= self.spec.min_illumination && illumination > 0.0;
        if !valid {
            return FineSunMeasurement { t_ns, alpha_rad: 0.0, beta_rad: 0.0, sun_b: Vector3::zeros(), valid: false };
        }
        let sigma = self.spec.noise_deg * DEG;
        let alpha = s.x.atan2(s.z) + sigma * n1;
        let beta = s.y.atan2(s.z) + sigma * n2;
        let v = Vector3::new(alpha.tan(), beta.tan(), 1.0).normalize();
        FineSunMeasurement { t_ns, alpha_rad: alpha, beta_rad: beta, sun_b: self.c_bs * v, valid }
    }
}
