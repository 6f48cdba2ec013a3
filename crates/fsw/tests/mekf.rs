//! MEKF over 2 h of synthetic truth (issue 5, "Must show" bullet 1): a
//! tumbling-slewing body at up to ~1.2 deg/s, a gyro with angle and rate
//! random walk, a 2 Hz star tracker; error inside 3-sigma >= 99% per axis,
//! knowledge error against the star-tracker noise, bias convergence, and the
//! Sun-sensor + magnetometer fallback while the star tracker is blanked.

mod common;

use common::{quantile, Noise};
use heliotrope_fsw::earth;
use heliotrope_fsw::models::{AnalyticEphemeris, CircularOrbit, OnboardEphemeris};
use heliotrope_fsw::nav::{sensor_frame_b, Mekf, MekfSettings};
use heliotrope_model::attitude as quat;
use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::{Vector3, Vector4};

const DT_NS: i64 = 100_000_000; // 10 Hz gyro and filter

fn omega_true(t: f64) -> Vector3<f64> {
    let tau = std::f64::consts::TAU;
    Vector3::new(0.5 * (tau * t / 600.0).sin(), 0.3 * (tau * t / 900.0).cos(), 1.0 * (tau * t / 1200.0 + 1.0).sin()).map(|x| x.to_radians())
}

struct Run {
    err: Vec<Vector3<f64>>,
    sig3: Vec<Vector3<f64>>,
    t: Vec<f64>,
    bias_err_end: Vector3<f64>,
    bias_3sig_end: Vector3<f64>,
    bias_err_30min: Vector3<f64>,
    blank_max_err_deg: f64,
}

fn run(settings: MekfSettings, blank: Option<(f64, f64)>, seed: u64) -> Run {
    let mut noise = Noise::new(seed);
    let eph = AnalyticEphemeris::default();
    let orbit = CircularOrbit { radius_m: earth::R_EARTH_M + 525e3, inclination_rad: 97.5_f64.to_radians(), raan_rad: 45f64.to_radians(), arg_lat0_rad: 0.3 };
    let mut q_true = Vector4::new(0.2, -0.1, 0.4, 0.9).normalize();
    let mut bias = Vector3::new(3.0, -2.0, 5.0).map(|x: f64| (x / 3600.0).to_radians());
    let c_bs = sensor_frame_b(&settings.st_boresight_b);
    let mut f = Mekf::new(settings);
    let steps = (2.0 * 3600.0 * 1e9 / DT_NS as f64) as i64;
    let mut out = Run { err: vec![], sig3: vec![], t: vec![], bias_err_end: Vector3::zeros(), bias_3sig_end: Vector3::zeros(), bias_err_30min: Vector3::zeros(), blank_max_err_deg: 0.0 };
    let dt = DT_NS as f64 * 1e-9;
    for k in 0..=steps {
        let t_ns = k * DT_NS;
        let t = t_ns as f64 * 1e-9;
        if k > 0 {
            // Truth over [t - dt, t] with the midpoint rate; the gyro reports the interval mean.
            let w = omega_true(t - 0.5 * dt);
            q_true = quat::propagate(&q_true, &w, dt);
            bias += noise.n3() * (settings.rrw_rad_s_rt_s * dt.sqrt());
            let meas = w + bias + noise.n3() * (settings.arw_rad_rt_s / dt.sqrt());
            f.propagate_gyro(t_ns, &meas);
        }
        let blanked = blank.is_some_and(|(a, b)| t >= a && t < b);
        if k % 5 == 0 && !blanked {
            let e_s = Vector3::new(noise.n() * settings.st_cross_rad, noise.n() * settings.st_cross_rad, noise.n() * settings.st_about_rad);
            let q_m = quat::mul(&quat::from_rotation_vector(&(c_bs * e_s)), &q_true);
            f.update_star_tracker(t_ns, &q_m);
        }
        if blanked {
            let c = dcm_from_quat(&q_true);
            let (r, _, _) = orbit.rva(t);
            let sun = eph.sun_dir_eci(t_ns);
            if k % 5 == 0 && !earth::in_shadow(&r, &sun) {
                let m = c * sun + noise.n3() * settings.sun_sigma_rad * 0.5;
                f.update_vector(&m, &sun, settings.sun_sigma_rad);
            }
            if k % 5 == 2 {
                let b = eph.b_field_eci_t(t_ns, &r);
                let m = c * b + noise.n3() * (b.norm() * settings.mag_sigma_rad * 0.5);
                f.update_vector(&m, &b, settings.mag_sigma_rad);
            }
        }
        if !f.is_initialised() {
            continue;
        }
        let e = quat::error_rotation_vector(&q_true, &f.q_bi());
        out.err.push(e);
        out.sig3.push(f.attitude_3sigma_rad());
        out.t.push(t);
        if blanked {
            out.blank_max_err_deg = out.blank_max_err_deg.max(e.norm().to_degrees());
        }
        if (t - 1800.0).abs() < 1e-9 {
            out.bias_err_30min = f.bias_b_rad_s() - bias;
        }
    }
    out.bias_err_end = f.bias_b_rad_s() - bias;
    out.bias_3sig_end = f.bias_3sigma_rad_s();
    out
}

fn containment(r: &Run, window: Option<(f64, f64)>) -> [f64; 3] {
    let mut inside = [0usize; 3];
    let mut n = 0;
    for ((e, s), t) in r.err.iter().zip(&r.sig3).zip(&r.t) {
        if window.is_some_and(|(a, b)| *t < a || *t >= b) {
            continue;
        }
        n += 1;
        for i in 0..3 {
            if e[i].abs() <= s[i] {
                inside[i] += 1;
            }
        }
    }
    inside.map(|c| c as f64 / n as f64)
}

const DEG_H: f64 = 1.0 / 3600.0 * std::f64::consts::PI / 180.0;

#[test]
fn star_tracker_and_gyro_two_hours() {
    let s = MekfSettings::default();
    let r = run(s, None, 1);
    let c = containment(&r, None);
    let st_total = (2.0 * s.st_cross_rad.powi(2) + s.st_about_rad.powi(2)).sqrt();
    let mags: Vec<f64> = r.err.iter().map(|e| e.norm()).collect();
    let rms: Vector3<f64> = (r.err.iter().map(|e| e.component_mul(e)).sum::<Vector3<f64>>() / r.err.len() as f64).map(f64::sqrt);
    // Star-tracker 1-sigma per body axis (boresight on -Z: X, Y across, Z about).
    let st_axis = Vector3::new(s.st_cross_rad, s.st_cross_rad, s.st_about_rad);
    let p997 = quantile(&mags, 0.997);
    println!(
        "MEKF 2 h: 3-sigma containment per axis {:.4} {:.4} {:.4}; RMS error {:.2} {:.2} {:.2} arcsec (ST sigma {:.0} {:.0} {:.0}); 99.7% |error| {:.2} arcsec = {:.2}x ST total sigma {:.1} arcsec",
        c[0], c[1], c[2],
        rms.x.to_degrees() * 3600.0, rms.y.to_degrees() * 3600.0, rms.z.to_degrees() * 3600.0,
        st_axis.x.to_degrees() * 3600.0, st_axis.y.to_degrees() * 3600.0, st_axis.z.to_degrees() * 3600.0,
        p997.to_degrees() * 3600.0, p997 / st_total, st_total.to_degrees() * 3600.0
    );
    println!(
        "bias error at 30 min {:.3} {:.3} {:.3} deg/h, at 2 h {:.3} {:.3} {:.3} deg/h (3-sigma {:.3} {:.3} {:.3})",
        r.bias_err_30min.x / DEG_H, r.bias_err_30min.y / DEG_H, r.bias_err_30min.z / DEG_H,
        r.bias_err_end.x / DEG_H, r.bias_err_end.y / DEG_H, r.bias_err_end.z / DEG_H,
        r.bias_3sig_end.x / DEG_H, r.bias_3sig_end.y / DEG_H, r.bias_3sig_end.z / DEG_H
    );
    for i in 0..3 {
        assert!(c[i] >= 0.99, "axis {i}: {}", c[i]);
        assert!(rms[i] <= 3.0 * st_axis[i]);
        assert!(r.bias_err_end[i].abs() <= r.bias_3sig_end[i]);
        // Converged: from 60 deg/h (3 sigma) at start to under 1 deg/h, the
        // floor set by the rate random walk against the star-tracker noise.
        assert!(r.bias_3sig_end[i] < 1.0 * DEG_H);
        assert!(r.bias_err_30min[i].abs() < 1.0 * DEG_H, "{}", r.bias_err_30min[i] / DEG_H);
    }
    assert!(p997 <= 3.0 * st_total);
}

#[test]
fn sun_and_magnetometer_fallback_keeps_attitude_while_blanked() {
    let s = MekfSettings { sun_sigma_rad: 0.1_f64.to_radians(), mag_sigma_rad: 1.0_f64.to_radians(), ..MekfSettings::default() };
    // 30 min blank covering part of an eclipse (the orbit is 95 min).
    let blank = (3000.0, 4800.0);
    let r = run(s, Some(blank), 2);
    let c = containment(&r, Some(blank));
    let c_all = containment(&r, None);
    println!(
        "fallback (star tracker blanked {:.0}-{:.0} s): max error while blanked {:.3} deg; 3-sigma containment while blanked {:.4} {:.4} {:.4}, whole run {:.4} {:.4} {:.4}",
        blank.0, blank.1, r.blank_max_err_deg, c[0], c[1], c[2], c_all[0], c_all[1], c_all[2]
    );
    assert!(r.blank_max_err_deg < 1.0);
    for i in 0..3 {
        assert!(c[i] >= 0.99 && c_all[i] >= 0.99);
    }
}

/// The same 2 h with heliotrope-hw's gyro model (flicker bias instability,
/// scale factor, quantisation): the filter's rate random walk is inflated
/// to cover the unmodelled bias instability and scale-factor errors.
#[test]
fn star_tracker_and_hw_gyro_two_hours() {
    use heliotrope_hw::{Gyro, GyroSpec};
    let spec = GyroSpec::default();
    let s = MekfSettings { arw_rad_rt_s: (2.0 * spec.arw_deg_rt_h / 60.0).to_radians(), rrw_rad_s_rt_s: (3.0_f64 / 3600.0 / 60.0).to_radians(), ..MekfSettings::default() };
    let mut gyro = Gyro::new(spec, "gyro", 9);
    let mut noise = Noise::new(9);
    let c_bs = sensor_frame_b(&s.st_boresight_b);
    let mut q_true = Vector4::new(0.2, -0.1, 0.4, 0.9).normalize();
    let mut f = Mekf::new(s);
    let dt = DT_NS as f64 * 1e-9;
    let (mut inside, mut n) = ([0usize; 3], 0usize);
    let mut errs = vec![];
    for k in 0..=(7200.0 / dt) as i64 {
        let t_ns = k * DT_NS;
        let t = t_ns as f64 * 1e-9;
        let w = omega_true(t + 0.5 * dt);
        let m = gyro.sample(t_ns, &w);
        if k > 0 {
            f.propagate_gyro(t_ns, &m.omega_b);
        }
        if k % 5 == 0 {
            let e = Vector3::new(noise.n() * s.st_cross_rad, noise.n() * s.st_cross_rad, noise.n() * s.st_about_rad);
            f.update_star_tracker(t_ns, &quat::mul(&quat::from_rotation_vector(&(c_bs * e)), &q_true));
        }
        // The sample at t_ns holds the rate over the coming interval (ZOH in the filter).
        q_true = quat::propagate(&q_true, &w, dt);
        let e = quat::error_rotation_vector(&q_true, &f.q_bi());
        // Compare at the next time: the filter is propagated next iteration; use the current estimate propagated.
        let e_now = quat::error_rotation_vector(&q_true, &quat::propagate(&f.q_bi(), &(m.omega_b - f.bias_b_rad_s()), dt));
        let _ = e;
        let sig = f.attitude_3sigma_rad();
        n += 1;
        for i in 0..3 {
            if e_now[i].abs() <= sig[i] {
                inside[i] += 1;
            }
        }
        errs.push(e_now.norm());
    }
    let c = inside.map(|x| x as f64 / n as f64);
    let rms = (errs.iter().map(|x| x * x).sum::<f64>() / errs.len() as f64).sqrt();
    println!("MEKF with the hw gyro (filter ARW 2x the spec, RRW 3 deg/h/rt-h): 3-sigma containment {:.4} {:.4} {:.4}; RMS error {:.2} arcsec", c[0], c[1], c[2], rms.to_degrees() * 3600.0);
    for i in 0..3 {
        assert!(c[i] >= 0.99, "{c:?}");
    }
}

/// A filter started 90 deg off (the ltan_h = 0 case: a TRIAD from eclipse
/// noise) rejects every star-tracker attitude at the gate; after
/// `st_reset_after` in a row it restarts from the tracker. A single outlier
/// is rejected without a restart.
#[test]
fn a_run_of_gated_star_tracker_attitudes_restarts_the_filter() {
    let settings = MekfSettings::default();
    let q_true = Vector4::new(0.1, -0.2, 0.3, 0.9).normalize();
    let wrong = quat::mul(&quat::from_rotation_vector(&Vector3::new(0.0, 0.0, 90f64.to_radians())), &q_true);
    let mut f = Mekf::new(settings);
    f.initialise(0, &wrong);
    let err_deg = |f: &Mekf| quat::error_rotation_vector(&f.q_bi(), &q_true).norm().to_degrees();
    for k in 1..settings.st_reset_after as i64 {
        f.propagate_gyro(k * DT_NS, &Vector3::zeros());
        assert!(!f.update_star_tracker(k * DT_NS, &q_true), "gated at {k}");
        assert!(err_deg(&f) > 80.0);
    }
    let k = settings.st_reset_after as i64;
    f.propagate_gyro(k * DT_NS, &Vector3::zeros());
    assert!(f.update_star_tracker(k * DT_NS, &q_true));
    assert_eq!(f.st_resets, 1);
    assert!(err_deg(&f) < 1e-9, "{}", err_deg(&f));

    // Converged: one 90 deg outlier is gated, the next good attitude accepted, no restart.
    let outlier = quat::mul(&quat::from_rotation_vector(&Vector3::new(90f64.to_radians(), 0.0, 0.0)), &q_true);
    f.propagate_gyro((k + 1) * DT_NS, &Vector3::zeros());
    assert!(!f.update_star_tracker((k + 1) * DT_NS, &outlier));
    f.propagate_gyro((k + 2) * DT_NS, &Vector3::zeros());
    assert!(f.update_star_tracker((k + 2) * DT_NS, &q_true));
    assert_eq!(f.st_resets, 1);
    assert!(err_deg(&f) < 1e-6);
}
