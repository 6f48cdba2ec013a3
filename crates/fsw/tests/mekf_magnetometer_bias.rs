//! The Sun + magnetometer fallback's covariance against a magnetometer bias
//! it does not know (issue 11): each run draws a constant bias from
//! N(0, sigma^2) per axis, and the filter flies on the fine Sun sensor and the
//! magnetometer alone (the star tracker blind) for 40 min while the field
//! turns through an orbit's worth of directions. Taken as noise only (the
//! bias not stated) the filter averages the bias's direction error below its
//! true size and the 3-sigma bounds stop containing the error; with the bias
//! considered (Schmidt-Kalman) they contain it at the Gaussian rate.

mod common;

use common::Noise;
use heliotrope_fsw::nav::{Mekf, MekfSettings};
use heliotrope_model::attitude::{self as quat, dcm_from_quat};
use nalgebra::{Vector3, Vector4};

const DT_NS: i64 = 100_000_000; // 10 Hz gyro and filter
const NT: f64 = 1e-9;
/// The field model's direction error as the flight software states it: 0.25 deg
/// correlated over 300 s, one 1 Hz update weighed as sqrt(300) of that (flight.rs).
const MAG_SIGMA_RAD: f64 = 0.25 * std::f64::consts::PI / 180.0 * 17.320508075688775;

fn omega_true(t: f64) -> Vector3<f64> {
    let tau = std::f64::consts::TAU;
    Vector3::new(0.5 * (tau * t / 600.0).sin(), 0.3 * (tau * t / 900.0).cos(), 0.2 * (tau * t / 1200.0 + 1.0).sin()).map(|x| x.to_radians())
}

/// The field in ECI along a 95 min orbit [T]: a 25 uT vector turning twice per orbit about an inclined axis (the dipole's 2:1).
fn field_eci_t(t: f64) -> Vector3<f64> {
    let a = std::f64::consts::TAU * 2.0 * t / 5700.0;
    Vector3::new(a.cos(), 0.6 * a.sin(), 0.8 * a.sin()).normalize() * 25e3 * NT
}

/// Per-sample (error, 3-sigma) of one 40 min run, the bias drawn from `seed`.
fn run(seed: u64, true_bias_t: f64, stated_bias_t: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let s = MekfSettings { mag_bias_t: stated_bias_t, sun_sigma_rad: 0.05_f64.to_radians(), ..MekfSettings::default() };
    let mut noise = Noise::new(seed);
    let bias_t = noise.n3() * true_bias_t;
    let sun_i = Vector3::new(0.3, -0.9, 0.3).normalize();
    let mut q_true = Vector4::new(0.2, -0.1, 0.4, 0.9).normalize();
    let mut f = Mekf::new(s);
    let q0 = quat::mul(&quat::from_rotation_vector(&(noise.n3() * 0.5_f64.to_radians())), &q_true);
    f.initialise_with_sigma(0, &q0, 0.5_f64.to_radians());
    let dt = DT_NS as f64 * 1e-9;
    let mut out = vec![];
    for k in 1..=(2400.0 / dt) as i64 {
        let t_ns = k * DT_NS;
        let t = t_ns as f64 * 1e-9;
        let w = omega_true(t - 0.5 * dt);
        q_true = quat::propagate(&q_true, &w, dt);
        f.propagate_gyro(t_ns, &(w + noise.n3() * (s.arw_rad_rt_s / dt.sqrt())));
        let c_bi = dcm_from_quat(&q_true);
        let sun_b = c_bi * sun_i + noise.n3() * s.sun_sigma_rad; // the hw fine Sun sensor's 0.05 deg
        f.update_vector(&sun_b, &sun_i, s.sun_sigma_rad);
        if k % 10 == 0 {
            let b_i = field_eci_t(t);
            f.update_magnetometer(&(c_bi * b_i + bias_t + noise.n3() * 20.0 * NT), &b_i, MAG_SIGMA_RAD);
        }
        if t >= 300.0 {
            out.push((quat::error_rotation_vector(&q_true, &f.q_bi()), f.attitude_3sigma_rad()));
        }
    }
    out
}

/// Over `runs` seeds: [`common::pooled_containment`].
fn pooled(runs: u64, true_bias_t: f64, stated_bias_t: f64) -> (f64, f64, f64) {
    common::pooled_containment((0..runs).map(|seed| run(seed + 300, true_bias_t, stated_bias_t)))
}

#[test]
fn considering_the_magnetometer_bias_keeps_the_fallback_honest() {
    let sigma = 150.0 * NT;
    let (blind3, blind1, blind_worst) = pooled(30, sigma, 0.0);
    let (c3, c1, worst) = pooled(30, sigma, sigma);
    println!(
        "magnetometer bias N(0, 150 nT) per axis on 25 uT, Sun + magnetometer, 30 runs of 40 min: 3-sigma containment (all axes) {blind3:.4} \
         with the bias unknown to the filter (worst run {blind_worst:.3}), {c3:.4} with it considered (worst run {worst:.3}); \
         1-sigma per axis {blind1:.3} / {c1:.3} (Gaussian 0.683)"
    );
    assert!(blind_worst < 0.95, "the test must be able to fail: without the consider term {blind_worst}");
    assert!(c3 >= 0.99 && worst >= 0.98, "{c3} {worst}");
    assert!((0.55..=0.9).contains(&c1), "{c1}");
}

#[test]
fn a_bias_stated_zero_gives_the_plain_filter() {
    let (with, without) = (run(7, 0.0, 0.0), run(7, 0.0, 1e-18));
    for ((e0, s0), (e1, s1)) in with.iter().zip(&without) {
        assert!((e0 - e1).norm() < 1e-12 && (s0 - s1).norm() < 1e-9);
    }
}
