//! Issue 4 must-show: the Allan deviation of 24 h of simulated gyro output at
//! rest, pooled over the three axes, recovers the specified ARW and bias
//! instability within 10 %, and the flicker floor is flat from 10 s to
//! beyond 1000 s. Tolerances are explained in validation/hw/README.md.

use heliotrope_hw::allan::{fit_noise, log_spaced_m, overlapping_adev, FLICKER_FLOOR};
use heliotrope_hw::spec::DEG;
use heliotrope_hw::{Gyro, GyroSpec};
use nalgebra::Vector3;

const DAY_S: f64 = 86_400.0;

/// Simulates `duration_s` at rest; returns one series per axis.
fn simulate(spec: &GyroSpec, seed: u64, duration_s: f64) -> [Vec<f64>; 3] {
    let mut g = Gyro::new(spec.clone(), "gyro", seed);
    let n = (duration_s * spec.rate_hz).round() as usize;
    let period = g.period_ns();
    let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    for k in 0..n {
        let m = g.sample(k as i64 * period, &Vector3::zeros());
        for (axis, series) in out.iter_mut().enumerate() {
            series.push(m.omega_b[axis]);
        }
    }
    out
}

/// Pooled Allan deviation: root of the mean of the three axes' Allan variances.
fn pooled_adev(series: &[Vec<f64>; 3], dt: f64, ms: &[usize]) -> Vec<f64> {
    let per_axis: Vec<Vec<f64>> = series.iter().map(|s| overlapping_adev(s, dt, ms)).collect();
    (0..ms.len()).map(|i| (per_axis.iter().map(|a| a[i] * a[i]).sum::<f64>() / 3.0).sqrt()).collect()
}

const DEG_H: f64 = DEG / 3600.0;

#[test]
fn allan_deviation_recovers_arw_and_bias_instability() {
    // The default spec (STIM210 class) but without the constant errors,
    // which do not affect the Allan deviation at rest anyway.
    let spec = GyroSpec { quantization_rad_s: 0.0, ..GyroSpec::default() };
    let series = simulate(&spec, 2024, DAY_S);
    let dt = 1.0 / spec.rate_hz;
    let ms = log_spaced_m(series[0].len(), 10);
    let taus: Vec<f64> = ms.iter().map(|&m| m as f64 * dt).collect();
    let adev = pooled_adev(&series, dt, &ms);
    let fit = fit_noise(&taus, &adev);
    let arw = fit.arw / (DEG / 60.0);
    let bi = fit.bias_instability / DEG_H;
    let rrw = fit.rrw / (DEG_H / 60.0);
    println!("fit: ARW {arw:.4} deg/rt(h) (spec {}), BI {bi:.4} deg/h (spec {}), RRW {rrw:.4} deg/h/rt(h) (spec {})", spec.arw_deg_rt_h, spec.bias_instability_deg_h, spec.rrw_deg_h_rt_h);
    // The classical read-out of ARW: sigma(1 s) in deg/s times 60.
    let i1 = taus.iter().position(|t| (*t - 1.0).abs() < 1e-9).unwrap();
    let arw_1s = adev[i1] / (DEG / 60.0);
    println!("sigma(1 s) read-out: ARW {arw_1s:.4} deg/rt(h)");
    assert!((arw / spec.arw_deg_rt_h - 1.0).abs() < 0.10, "ARW {arw}");
    assert!((arw_1s / spec.arw_deg_rt_h - 1.0).abs() < 0.10, "ARW at 1 s {arw_1s}");
    assert!((bi / spec.bias_instability_deg_h - 1.0).abs() < 0.10, "BI {bi}");
    // The fitted model describes the data: within 5 % from 0.1 s to 1000 s
    // (beyond, fewer than ~90 clusters make single estimates scatter more).
    let (n2, b2, k2) = (fit.arw.powi(2), (FLICKER_FLOOR * fit.bias_instability).powi(2), fit.rrw.powi(2));
    let mut worst: f64 = 0.0;
    for (t, a) in taus.iter().zip(&adev) {
        if *t <= 1000.0 {
            let r = a / (n2 / t + b2 + k2 * t / 3.0).sqrt();
            worst = worst.max((r - 1.0).abs());
        }
    }
    println!("data vs fitted model, 0.1 s to 1000 s: worst {:.1} %", 100.0 * worst);
    assert!(worst < 0.05);
}

#[test]
fn flicker_floor_is_flat_from_10_s_past_1000_s() {
    // Bias instability alone: the raw pooled Allan deviation must sit on
    // 0.664 B from 10 s to 3000 s.
    let spec = GyroSpec { arw_deg_rt_h: 0.0, rrw_deg_h_rt_h: 0.0, quantization_rad_s: 0.0, ..GyroSpec::default() };
    let series = simulate(&spec, 7, DAY_S);
    let dt = 1.0 / spec.rate_hz;
    let ms = log_spaced_m(series[0].len(), 10);
    let adev = pooled_adev(&series, dt, &ms);
    let floor = FLICKER_FLOOR * spec.bias_instability_deg_h * DEG_H;
    let mut worst: f64 = 0.0;
    for (m, a) in ms.iter().zip(&adev) {
        let t = *m as f64 * dt;
        if (10.0..=3000.0).contains(&t) {
            let r = a / floor;
            println!("tau {t:8.1} s  adev/floor {r:.3}");
            worst = worst.max((r - 1.0).abs());
        }
    }
    println!("worst deviation from 0.664 B over 10..3000 s: {:.1} %", worst * 100.0);
    assert!(worst < 0.10, "worst {worst}");
}

#[test]
fn analytic_flicker_sum_is_flat() {
    // The Allan variance of the Gauss-Markov sum in closed form (no
    // sampling noise): within 1.5 % of 0.664 B from 10 s to 3000 s.
    let spec = GyroSpec::default();
    let (taus, var) = spec.flicker_poles();
    let floor = FLICKER_FLOOR * spec.bias_instability_deg_h * DEG_H;
    let mut t = 10.0;
    while t <= 3000.0 {
        let av: f64 = taus
            .iter()
            .map(|&tc| {
                let x = t / tc;
                2.0 * var * tc / t * (1.0 - tc / (2.0 * t) * (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()))
            })
            .sum();
        let r = av.sqrt() / floor;
        assert!((r - 1.0).abs() < 0.015, "tau {t}: {r}");
        t *= 1.25;
    }
}
