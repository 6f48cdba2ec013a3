//! The MEKF's covariance against star-tracker heads whose mounting errors it
//! does not know (issue 11): two heads, each a constant misalignment drawn
//! from N(0, sigma^2) per axis, each blinded for 10 min of the hour in turn.
//! Taken as white noise (the filter without the consider term) the bias is
//! averaged below its true size and the 3-sigma bounds stop containing the
//! error; with the mounting uncertainty considered (Schmidt-Kalman) the
//! bounds contain it at the Gaussian rate and are not inflated beyond it.

mod common;

use common::Noise;
use heliotrope_fsw::nav::{sensor_frame_b, HeadModel, Mekf, MekfSettings};
use heliotrope_model::attitude as quat;
use nalgebra::{Vector3, Vector4};

const DT_NS: i64 = 100_000_000; // 10 Hz gyro and filter
const ARCSEC: f64 = std::f64::consts::PI / 180.0 / 3600.0;

fn omega_true(t: f64) -> Vector3<f64> {
    let tau = std::f64::consts::TAU;
    Vector3::new(0.5 * (tau * t / 600.0).sin(), 0.3 * (tau * t / 900.0).cos(), 1.0 * (tau * t / 1200.0 + 1.0).sin()).map(|x| x.to_radians())
}

/// Per-sample (error, 3-sigma) of one 1 h run, its mounting errors drawn from `seed`.
fn run(seed: u64, true_sigma_rad: f64, stated_sigma_rad: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let s = MekfSettings::default();
    let mut noise = Noise::new(seed);
    let boresights = [Vector3::new(0.433, -0.5, -0.75), Vector3::new(-0.433, -0.5, -0.75)];
    let mounts = [noise.n3() * true_sigma_rad, noise.n3() * true_sigma_rad];
    let blind = [(600.0, 1200.0), (1800.0, 2400.0)];
    let heads = boresights.iter().map(|b| HeadModel::new(b, s.st_cross_rad, s.st_about_rad, stated_sigma_rad)).collect();
    let mut f = Mekf::with_heads(s, heads);
    let mut q_true = Vector4::new(0.2, -0.1, 0.4, 0.9).normalize();
    let bias = Vector3::new(3.0, -2.0, 5.0) * (1.0_f64 / 3600.0).to_radians(); // deg/h, the filter starts at zero
    let dt = DT_NS as f64 * 1e-9;
    let mut out = vec![];
    for k in 0..=(3600.0 / dt) as i64 {
        let t_ns = k * DT_NS;
        let t = t_ns as f64 * 1e-9;
        if k > 0 {
            let w = omega_true(t - 0.5 * dt);
            q_true = quat::propagate(&q_true, &w, dt);
            f.propagate_gyro(t_ns, &(w + bias + noise.n3() * (s.arw_rad_rt_s / dt.sqrt())));
        }
        for (h, b) in boresights.iter().enumerate() {
            let (a, z) = blind[h];
            if k % 2 == 0 && !(t >= a && t < z) {
                let e_s = Vector3::new(noise.n() * s.st_cross_rad, noise.n() * s.st_cross_rad, noise.n() * s.st_about_rad);
                let q_m = quat::mul(&quat::from_rotation_vector(&(mounts[h] + sensor_frame_b(b) * e_s)), &q_true);
                f.update_star_tracker_head(t_ns, &q_m, h);
            }
        }
        // Past the initial transient (the filter starts at the first head's attitude).
        if t >= 120.0 {
            out.push((quat::error_rotation_vector(&q_true, &f.q_bi()), f.attitude_3sigma_rad()));
        }
    }
    out
}

/// Over `runs` seeds: [`common::pooled_containment`].
fn pooled(runs: u64, true_sigma_rad: f64, stated_sigma_rad: f64) -> (f64, f64, f64) {
    common::pooled_containment((0..runs).map(|seed| run(seed + 100, true_sigma_rad, stated_sigma_rad)))
}

#[test]
fn considering_the_head_alignment_keeps_the_covariance_honest() {
    let sigma = 20.0 * ARCSEC;
    let (blind3, blind1, blind_worst) = pooled(30, sigma, 0.0);
    let (c3, c1, worst) = pooled(30, sigma, sigma);
    println!(
        "2 heads misaligned N(0, 20 arcsec) per axis, 30 runs of 1 h: 3-sigma containment (all axes) {blind3:.4} taken as unknown-to-the-filter (worst run {blind_worst:.3}), \
         {c3:.4} with the alignment considered (worst run {worst:.3}); 1-sigma per axis {blind1:.3} / {c1:.3} (Gaussian 0.683)"
    );
    assert!(blind3 < 0.7, "the test must be able to fail: without the consider term {blind3}");
    assert!(c3 >= 0.98, "{c3}");
    // Honest, not inflated: the 1-sigma containment near the Gaussian 0.683.
    assert!((0.55..=0.85).contains(&c1), "{c1}");
}

#[test]
fn perfectly_known_heads_give_the_plain_filter() {
    let (with, without) = (run(7, 0.0, 0.0), run(7, 0.0, 1e-12));
    for ((e0, s0), (e1, s1)) in with.iter().zip(&without) {
        assert!((e0 - e1).norm() < 1e-12 && (s0 - s1).norm() < 1e-9);
    }
}
