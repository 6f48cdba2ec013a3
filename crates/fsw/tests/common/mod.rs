//! Shared helpers of the fsw integration tests.
#![allow(dead_code)]

use heliotrope_model::Spacecraft;

pub fn reference_craft() -> Spacecraft {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/reference.toml");
    Spacecraft::from_toml_str(&std::fs::read_to_string(path).expect("reference craft")).expect("valid reference craft")
}

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A seeded Gaussian stream.
pub struct Noise(Xoshiro256PlusPlus);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Noise(Xoshiro256PlusPlus::seed_from_u64(seed))
    }
    pub fn n(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }
    pub fn n3(&mut self) -> Vector3<f64> {
        Vector3::new(self.n(), self.n(), self.n())
    }
}

/// `p`-quantile of a sample (sorts a copy).
pub fn quantile(x: &[f64], p: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Per-sample (attitude error, 3-sigma bound) runs of a filter, pooled: the
/// fraction of samples with every axis inside 3 sigma, the fraction of
/// axis-samples inside 1 sigma (0.683 when honest), and the worst run's 3-sigma fraction.
pub fn pooled_containment(runs: impl IntoIterator<Item = Vec<(Vector3<f64>, Vector3<f64>)>>) -> (f64, f64, f64) {
    let (mut in3, mut in1, mut n, mut worst_run) = (0usize, 0usize, 0usize, 1.0_f64);
    for r in runs {
        let inside = r.iter().filter(|(e, s)| (0..3).all(|i| e[i].abs() <= s[i])).count();
        worst_run = worst_run.min(inside as f64 / r.len() as f64);
        in3 += inside;
        in1 += r.iter().map(|(e, s)| (0..3).filter(|&i| e[i].abs() <= s[i] / 3.0).count()).sum::<usize>();
        n += r.len();
    }
    (in3 as f64 / n as f64, in1 as f64 / (3 * n) as f64, worst_run)
}

/// The analytic ephemeris with the Sun held at a chosen direction.
pub struct FixedSun {
    pub sun: Vector3<f64>,
    pub inner: heliotrope_fsw::models::AnalyticEphemeris,
}

impl heliotrope_fsw::models::OnboardEphemeris for FixedSun {
    fn sun_dir_eci(&self, _t_ns: i64) -> Vector3<f64> {
        self.sun
    }
    fn b_field_eci_t(&self, t_ns: i64, r: &Vector3<f64>) -> Vector3<f64> {
        self.inner.b_field_eci_t(t_ns, r)
    }
    fn c_ecef_eci(&self, t_ns: i64) -> nalgebra::Matrix3<f64> {
        self.inner.c_ecef_eci(t_ns)
    }
}

pub mod sim;
