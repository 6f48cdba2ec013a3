//! Joint angle encoder: `counts = round((theta + offset) / res + sigma n)`,
//! `res = 2 pi / counts_per_rev`; multi-turn (the count is not wrapped).

use heliotrope_model::config::{Fields, Problems};

use crate::rng::Stream;
use crate::spec::{self, Range};

/// Encoder parameters. Defaults: a 14-bit absolute encoder on the drive
/// output (0.022 deg per count), 0.3 count 1-sigma electrical noise, 10 Hz.
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderSpec {
    /// Body name of the appendage whose joint angle is measured.
    pub joint: String,
    /// Sample rate [Hz] (default 10).
    pub rate_hz: f64,
    /// Counts per output revolution (default 16384).
    pub counts_per_rev: u64,
    /// Noise before rounding, 1-sigma [counts] (default 0.3).
    pub noise_counts: f64,
    /// Zero offset [rad] (default 0).
    pub offset_rad: f64,
}

impl Default for EncoderSpec {
    fn default() -> Self {
        EncoderSpec { joint: String::new(), rate_hz: 10.0, counts_per_rev: 16384, noise_counts: 0.3, offset_rad: 0.0 }
    }
}

impl EncoderSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = EncoderSpec::default();
        EncoderSpec {
            joint: t.name("joint", errs).unwrap_or_default().to_string(),
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            counts_per_rev: spec::count(t, "counts_per_rev", d.counts_per_rev, 1, errs),
            noise_counts: spec::num(t, "noise_counts", d.noise_counts, Range::NonNegative, errs),
            offset_rad: spec::num(t, "offset_rad", d.offset_rad, Range::Any, errs),
        }
    }

    pub fn resolution_rad(&self) -> f64 {
        std::f64::consts::TAU / self.counts_per_rev as f64
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderMeasurement {
    pub t_ns: i64,
    pub counts: i64,
    /// `counts * resolution` [rad].
    pub angle_rad: f64,
}

#[derive(Debug, Clone)]
pub struct Encoder {
    spec: EncoderSpec,
    stream: Stream,
    res: f64,
}

impl Encoder {
    pub fn new(spec: EncoderSpec, name: &str, master_seed: u64) -> Self {
        Encoder { stream: Stream::new(master_seed, name), res: spec.resolution_rad(), spec }
    }

    pub fn spec(&self) -> &EncoderSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.spec.period_ns()
    }

    pub fn sample(&mut self, t_ns: i64, theta_rad: f64) -> EncoderMeasurement {
        let n = self.stream.normal();
        let counts = ((theta_rad + self.spec.offset_rad) / self.res + self.spec.noise_counts * n).round() as i64;
        EncoderMeasurement { t_ns, counts, angle_rad: counts as f64 * self.res }
    }
}
