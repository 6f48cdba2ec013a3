//! Star tracker: attitude quaternion with anisotropic noise, keep-outs,
//! rate limit and latency.
//!
//! The measured attitude is `q_meas = dq (x) q_bi`, where the error rotation
//! is `C_BS [s_c n1, s_c n2, s_r n3] + phi_mis` (sensor axes: +Z along the
//! boresight; `s_c` cross-boresight, `s_r` about-boresight 1-sigma, `n`
//! standard normals, `phi_mis` a fixed mounting error). Noise is drawn on
//! every sample, valid or not, so the stream never depends on geometry.
//!
//! The output is invalid exactly when (strict inequalities)
//! * the Sun direction is within `sun_keepout_deg` of the boresight,
//! * the Earth centre is within `earth angular radius + earth_limb_keepout_deg`,
//! * the Moon (if given) is within `moon_keepout_deg`,
//! * or the body rate exceeds `max_rate_deg_s`.
//!
//! Latency: a measurement describes the attitude at `t_ns` (the exposure)
//! and becomes available to flight software at `available_ns = t_ns +
//! latency`; the scheduler delivers it then. No truth history is kept.

use heliotrope_model::config::{Fields, Problems};
use nalgebra::{Matrix3, Vector3, Vector4};

use heliotrope_model::attitude as quat;
use crate::rng::Stream;
use crate::spec::{self, angle_between, Range, ARCSEC, DEG};

/// Star tracker parameters. Defaults are nanosatellite-tracker class (e.g.
/// 6 arcsec cross / 40 arcsec about boresight 1-sigma, 5 Hz, 40/20/12 deg
/// Sun/Earth-limb/Moon exclusion, 2 deg/s tracking rate).
#[derive(Debug, Clone, PartialEq)]
pub struct StarTrackerSpec {
    /// Update rate [Hz] (default 5).
    pub rate_hz: f64,
    /// Cross-boresight noise, 1-sigma per axis [arcsec] (default 6).
    pub cross_boresight_arcsec: f64,
    /// About-boresight (roll) noise, 1-sigma [arcsec] (default 40).
    pub about_boresight_arcsec: f64,
    /// Exposure-to-output latency [s] (default 0.1).
    pub latency_s: f64,
    /// Boresight in the bus frame (default -Z, i.e. zenith when the payload is at nadir).
    pub boresight_b: Vector3<f64>,
    /// Optional sensor +X reference in the bus frame (projected orthogonal to the boresight).
    pub x_axis_b: Option<Vector3<f64>>,
    /// Sun exclusion half-angle from the boresight [deg] (default 40).
    pub sun_keepout_deg: f64,
    /// Exclusion from the Earth limb [deg] (default 20).
    pub earth_limb_keepout_deg: f64,
    /// Moon exclusion half-angle [deg] (default 12).
    pub moon_keepout_deg: f64,
    /// Highest body rate with valid output [deg/s] (default 2).
    pub max_rate_deg_s: f64,
    /// Fixed mounting error as a small rotation in the bus frame [rad] (default zero).
    pub misalignment_rad: Vector3<f64>,
}

impl Default for StarTrackerSpec {
    fn default() -> Self {
        StarTrackerSpec {
            rate_hz: 5.0,
            cross_boresight_arcsec: 6.0,
            about_boresight_arcsec: 40.0,
            latency_s: 0.1,
            boresight_b: Vector3::new(0.0, 0.0, -1.0),
            x_axis_b: None,
            sun_keepout_deg: 40.0,
            earth_limb_keepout_deg: 20.0,
            moon_keepout_deg: 12.0,
            max_rate_deg_s: 2.0,
            misalignment_rad: Vector3::zeros(),
        }
    }
}

impl StarTrackerSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = StarTrackerSpec::default();
        let s = StarTrackerSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            cross_boresight_arcsec: spec::num(t, "cross_boresight_arcsec", d.cross_boresight_arcsec, Range::NonNegative, errs),
            about_boresight_arcsec: spec::num(t, "about_boresight_arcsec", d.about_boresight_arcsec, Range::NonNegative, errs),
            latency_s: spec::num(t, "latency_s", d.latency_s, Range::NonNegative, errs),
            boresight_b: spec::direction(t, "boresight_b", d.boresight_b, errs).into_inner(),
            x_axis_b: t.opt_vec3("x_axis_b", errs),
            sun_keepout_deg: spec::num(t, "sun_keepout_deg", d.sun_keepout_deg, Range::Within(0.0, 180.0), errs),
            earth_limb_keepout_deg: spec::num(t, "earth_limb_keepout_deg", d.earth_limb_keepout_deg, Range::Within(-90.0, 180.0), errs),
            moon_keepout_deg: spec::num(t, "moon_keepout_deg", d.moon_keepout_deg, Range::Within(0.0, 180.0), errs),
            max_rate_deg_s: spec::num(t, "max_rate_deg_s", d.max_rate_deg_s, Range::Positive, errs),
            misalignment_rad: spec::vec3(t, "misalignment_rad", d.misalignment_rad, errs),
        };
        if s.sensor_frame().is_none() {
            errs.push(t.key_path("x_axis_b"), "must not be parallel to boresight_b");
        }
        s
    }

    /// `C_BS`, sensor to bus components (sensor +Z = boresight).
    pub fn sensor_frame(&self) -> Option<Matrix3<f64>> {
        heliotrope_model::attitude::sensor_frame_b(&nalgebra::Unit::new_normalize(self.boresight_b), self.x_axis_b)
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

/// The truth a star tracker sees at one instant (all unit vectors in the bus frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarTrackerTruth {
    pub q_bi: Vector4<f64>,
    /// Bus angular rate [rad/s], B.
    pub omega_b: Vector3<f64>,
    /// Direction to the Sun (need not be unit).
    pub sun_b: Vector3<f64>,
    /// Direction to the Earth centre.
    pub nadir_b: Vector3<f64>,
    /// Angular radius of the Earth disc, asin(R_E / |r|) [rad].
    pub earth_angular_radius_rad: f64,
    /// Direction to the Moon, if modelled.
    pub moon_b: Option<Vector3<f64>>,
}

/// Why an output is invalid (first reason found, in this order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StarTrackerStatus {
    Valid,
    SunKeepout,
    EarthKeepout,
    MoonKeepout,
    RateTooHigh,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarTrackerMeasurement {
    /// Epoch of the attitude (exposure time).
    pub t_ns: i64,
    /// When flight software may see it.
    pub available_ns: i64,
    /// Measured inertial-to-body quaternion (scalar last, eta >= 0); noisy even when invalid.
    pub q_bi: Vector4<f64>,
    pub valid: bool,
    pub status: StarTrackerStatus,
}

#[derive(Debug, Clone)]
pub struct StarTracker {
    spec: StarTrackerSpec,
    stream: Stream,
    c_bs: Matrix3<f64>,
    boresight: Vector3<f64>,
    sigma_s: Vector3<f64>,
    latency_ns: i64,
    period_ns: i64,
}

impl StarTracker {
    /// Panics if the spec's sensor frame is degenerate (`read` reports that as a problem).
    pub fn new(spec: StarTrackerSpec, name: &str, master_seed: u64) -> Self {
        let c_bs = spec.sensor_frame().expect("x_axis_b not parallel to boresight_b (checked by StarTrackerSpec::read)");
        StarTracker {
            stream: Stream::new(master_seed, name),
            boresight: c_bs.column(2).into_owned(),
            c_bs,
            sigma_s: Vector3::new(spec.cross_boresight_arcsec, spec.cross_boresight_arcsec, spec.about_boresight_arcsec) * ARCSEC,
            latency_ns: spec::s_to_ns(spec.latency_s),
            period_ns: spec.period_ns(),
            spec,
        }
    }

    pub fn spec(&self) -> &StarTrackerSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// `C_BS`, sensor to bus.
    pub fn c_bs(&self) -> &Matrix3<f64> {
        &self.c_bs
    }

    /// The validity rule alone (no noise drawn).
    pub fn status(&self, truth: &StarTrackerTruth) -> StarTrackerStatus {
        let b = &self.boresight;
        if angle_between(b, &truth.sun_b) < self.spec.sun_keepout_deg * DEG {
            StarTrackerStatus::SunKeepout
        } else if angle_between(b, &truth.nadir_b) < truth.earth_angular_radius_rad + self.spec.earth_limb_keepout_deg * DEG {
            StarTrackerStatus::EarthKeepout
        } else if truth.moon_b.is_some_and(|m| angle_between(b, &m) < self.spec.moon_keepout_deg * DEG) {
            StarTrackerStatus::MoonKeepout
        } else if truth.omega_b.norm() > self.spec.max_rate_deg_s * DEG {
            StarTrackerStatus::RateTooHigh
        } else {
            StarTrackerStatus::Valid
        }
    }

    pub fn sample(&mut self, t_ns: i64, truth: &StarTrackerTruth) -> StarTrackerMeasurement {
        let n = self.stream.normal3();
        let phi_b = self.c_bs * n.component_mul(&self.sigma_s) + self.spec.misalignment_rad;
        let mut q = quat::mul(&quat::from_rotation_vector(&phi_b), &truth.q_bi);
        q /= q.norm();
        if q[3] < 0.0 {
            q = -q;
        }
        let status = self.status(truth);
        StarTrackerMeasurement { t_ns, available_ns: t_ns + self.latency_ns, q_bi: q, valid: status == StarTrackerStatus::Valid, status }
    }
}
