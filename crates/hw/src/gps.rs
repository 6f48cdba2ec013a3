//! GPS receiver: position and velocity fixes with noise, latency and outages.
//!
//! Errors per axis are first-order Gauss-Markov with the given 1-sigma and
//! correlation time (0: white). Outages come from fixed windows and, if
//! `mean_time_between_outages_s > 0`, from a Poisson process of outages with
//! exponential durations drawn from a separate sub-stream (`<name>/outages`),
//! so outage timing never shifts the noise sequence. The frame is the input's
//! (e.g. ECEF or inertial): the model adds isotropic errors.

use heliotrope_model::config::{Fields, Problems};
use nalgebra::Vector3;

use crate::rng::Stream;
use crate::spec::{self, Range};

/// GPS parameters. Defaults are small-satellite receiver class (1 Hz,
/// 5 m / 0.05 m/s 1-sigma per axis, 0.1 s latency, no outages).
#[derive(Debug, Clone, PartialEq)]
pub struct GpsSpec {
    /// Fix rate [Hz] (default 1).
    pub rate_hz: f64,
    /// Position error, 1-sigma per axis [m] (default 5).
    pub position_sigma_m: f64,
    /// Velocity error, 1-sigma per axis [m/s] (default 0.05).
    pub velocity_sigma_m_s: f64,
    /// Error correlation time [s]; 0 gives white errors (default 0).
    pub correlation_time_s: f64,
    /// Fix latency [s] (default 0.1).
    pub latency_s: f64,
    /// Fixed outage windows `[[start_s, end_s], ...]` from t = 0 (default none).
    pub outages_s: Vec<(f64, f64)>,
    /// Mean time between random outages [s]; 0 disables (default 0).
    pub mean_time_between_outages_s: f64,
    /// Mean random-outage duration [s] (default 120).
    pub mean_outage_duration_s: f64,
}

impl Default for GpsSpec {
    fn default() -> Self {
        GpsSpec {
            rate_hz: 1.0,
            position_sigma_m: 5.0,
            velocity_sigma_m_s: 0.05,
            correlation_time_s: 0.0,
            latency_s: 0.1,
            outages_s: Vec::new(),
            mean_time_between_outages_s: 0.0,
            mean_outage_duration_s: 120.0,
        }
    }
}

impl GpsSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = GpsSpec::default();
        GpsSpec {
            rate_hz: spec::rate_hz(t, d.rate_hz, errs),
            position_sigma_m: spec::num(t, "position_sigma_m", d.position_sigma_m, Range::NonNegative, errs),
            velocity_sigma_m_s: spec::num(t, "velocity_sigma_m_s", d.velocity_sigma_m_s, Range::NonNegative, errs),
            correlation_time_s: spec::num(t, "correlation_time_s", d.correlation_time_s, Range::NonNegative, errs),
            latency_s: spec::num(t, "latency_s", d.latency_s, Range::NonNegative, errs),
            outages_s: spec::windows(t, "outages_s", errs),
            mean_time_between_outages_s: spec::num(t, "mean_time_between_outages_s", d.mean_time_between_outages_s, Range::NonNegative, errs),
            mean_outage_duration_s: spec::num(t, "mean_outage_duration_s", d.mean_outage_duration_s, Range::Positive, errs),
        }
    }

    pub fn period_ns(&self) -> i64 {
        spec::s_to_ns(1.0 / self.rate_hz)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsMeasurement {
    /// Epoch of the fix.
    pub t_ns: i64,
    pub available_ns: i64,
    pub r_m: Vector3<f64>,
    pub v_m_s: Vector3<f64>,
    /// False during an outage (position and velocity are then zero).
    pub valid: bool,
}

#[derive(Debug, Clone)]
pub struct Gps {
    spec: GpsSpec,
    stream: Stream,
    outage_stream: Stream,
    err_r: Vector3<f64>,
    err_v: Vector3<f64>,
    last_t_ns: Option<i64>,
    windows_ns: Vec<(i64, i64)>,
    /// Current or next random outage `[start, end)`.
    random_ns: Option<(i64, i64)>,
    latency_ns: i64,
}

impl Gps {
    pub fn new(spec: GpsSpec, name: &str, master_seed: u64) -> Self {
        let mut stream = Stream::new(master_seed, name);
        let mut outage_stream = Stream::new(master_seed, &format!("{name}/outages"));
        let correlated = spec.correlation_time_s > 0.0;
        let (err_r, err_v) = if correlated {
            (stream.normal3() * spec.position_sigma_m, stream.normal3() * spec.velocity_sigma_m_s)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let random_ns = (spec.mean_time_between_outages_s > 0.0).then(|| {
            let start = spec::s_to_ns(outage_stream.exponential(spec.mean_time_between_outages_s));
            (start, start + spec::s_to_ns(outage_stream.exponential(spec.mean_outage_duration_s)))
        });
        Gps {
            windows_ns: spec.outages_s.iter().map(|&(a, b)| (spec::s_to_ns(a), spec::s_to_ns(b))).collect(),
            latency_ns: spec::s_to_ns(spec.latency_s),
            stream,
            outage_stream,
            err_r,
            err_v,
            last_t_ns: None,
            random_ns,
            spec,
        }
    }

    pub fn spec(&self) -> &GpsSpec {
        &self.spec
    }

    pub fn period_ns(&self) -> i64 {
        self.spec.period_ns()
    }

    /// Whether `t_ns` is inside an outage; advances the random outage process
    /// (call with non-decreasing times).
    fn in_outage(&mut self, t_ns: i64) -> bool {
        let fixed = self.windows_ns.iter().any(|&(a, b)| t_ns >= a && t_ns < b);
        let mut random = false;
        while let Some((a, b)) = self.random_ns {
            if t_ns >= b {
                let start = b + spec::s_to_ns(self.outage_stream.exponential(self.spec.mean_time_between_outages_s));
                self.random_ns = Some((start, start + spec::s_to_ns(self.outage_stream.exponential(self.spec.mean_outage_duration_s))));
                continue;
            }
            random = t_ns >= a;
            break;
        }
        fixed || random
    }

    /// `r_m`, `v_m_s`: true position and velocity (any frame).
    pub fn sample(&mut self, t_ns: i64, r_m: &Vector3<f64>, v_m_s: &Vector3<f64>) -> GpsMeasurement {
        let (nr, nv) = (self.stream.normal3(), self.stream.normal3());
        let (sr, sv) = (self.spec.position_sigma_m, self.spec.velocity_sigma_m_s);
        let tau = self.spec.correlation_time_s;
        if tau > 0.0 {
            let dt = spec::ns_to_s(self.last_t_ns.map_or(0, |l| (t_ns - l).max(0)));
            let phi = (-dt / tau).exp();
            let g = (1.0 - phi * phi).sqrt();
            self.err_r = self.err_r * phi + nr * (sr * g);
            self.err_v = self.err_v * phi + nv * (sv * g);
        } else {
            self.err_r = nr * sr;
            self.err_v = nv * sv;
        }
        self.last_t_ns = Some(t_ns);
        let outage = self.in_outage(t_ns);
        let available_ns = t_ns + self.latency_ns;
        if outage {
            GpsMeasurement { t_ns, available_ns, r_m: Vector3::zeros(), v_m_s: Vector3::zeros(), valid: false }
        } else {
            GpsMeasurement { t_ns, available_ns, r_m: r_m + self.err_r, v_m_s: v_m_s + self.err_v, valid: true }
        }
    }
}
