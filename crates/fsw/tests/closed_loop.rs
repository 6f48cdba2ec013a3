//! Closed-loop runs of the whole FSW against the truth multibody dynamics
//! (issue 5 "Must show": slews within the rate limit with settle times,
//! array-to-Sun angle within the step threshold plus control error, the
//! coupling feedforward lowering the bus pointing error during array steps).

mod common;

use common::quantile;
use common::sim::{reference_orbit, run, targets_along_track, Drive, Options};
use heliotrope_fsw::control::ControlFlags;
use heliotrope_fsw::guidance::Mode;
use heliotrope_fsw::models::AnalyticEphemeris;
use heliotrope_fsw::FswConfig;
use nalgebra::{Vector3, Vector4};

fn config(times: &[f64], offsets: &[f64]) -> (FswConfig, AnalyticEphemeris) {
    let eph = AnalyticEphemeris::default();
    let mut cfg = FswConfig::default();
    cfg.guidance.elevation_mask_rad = 20f64.to_radians();
    // Wheels able to fly 1.5 deg/s slews (the reference craft's 0.126 N m s
    // rotors limit the planner to ~0.9 deg/s), and an array drive ramp the
    // wheels can cancel (2 deg/s^2 asks ~0.055 N m of a 0.02 N m wheel).
    cfg.control.wheel_max_torque_nm = 0.05;
    cfg.control.wheel_max_speed_rad_s = 12000.0 * std::f64::consts::TAU / 60.0;
    cfg.articulation.drive_accel_rad_s2 = 0.5f64.to_radians();
    cfg.targets = targets_along_track(&reference_orbit(), &eph, times, offsets);
    // The paper's stepping law (the error runs through [0, s)): no staggering of the arrays' starts.
    cfg.articulation.stagger_steps = false;
    (cfg, eph)
}

#[test]
fn one_orbit_of_target_tracking_slews_and_sun_tracking() {
    let (cfg, eph) = config(&[500.0, 1400.0, 2300.0, 3200.0, 4100.0, 5000.0], &[300.0, -300.0, 200.0, -400.0, 100.0, 350.0]);
    let o = Options { duration_s: 5800.0, dt_dyn_s: 0.02, drive: Drive::Servo, cfg: cfg.clone(), flags: ControlFlags::default(), seed: 3, orbit: reference_orbit(), eph, q0: Vector4::new(0.0, 0.0, 0.0, 1.0), omega0_b: Vector3::zeros() };
    let out = run(&o);
    let s = &out.samples;
    let mut prev = None;
    for x in s.iter() {
        let key = (x.mode, x.target, x.payload_operation, x.blending, x.roll_frozen);
        if prev != Some(key) {
            println!("  t={:7.1} mode {:?} target {:?} op {} blend {} frozen {} rate {:.3} ptrue {:.3} pref {:.3} know {:.4}", x.t_s, x.mode, x.target, x.payload_operation, x.blending, x.roll_frozen, x.rate_true_deg_s, x.pointing_true_deg, x.pointing_ref_deg, x.knowledge_deg);
            prev = Some(key);
        }
    }
    let limit = 1.5;
    let slew: Vec<_> = s.iter().filter(|x| x.mode == Mode::Slew).collect();
    let max_true = slew.iter().map(|x| x.rate_true_deg_s).fold(0.0, f64::max);
    let max_ref = slew.iter().map(|x| x.ref_rate_deg_s).fold(0.0, f64::max);
    let max_true_all = s.iter().map(|x| x.rate_true_deg_s).fold(0.0, f64::max);
    let ops: Vec<f64> = s.iter().filter(|x| x.payload_operation).map(|x| x.pointing_true_deg).collect();
    let ops_frac = ops.len() as f64 / s.len() as f64;
    let p2s = quantile(&ops, 0.9545);
    let pmax = ops.iter().cloned().fold(0.0, f64::max);
    let know: Vec<f64> = s.iter().map(|x| x.knowledge_deg).collect();
    // Settle times reported after each slew.
    let mut settles = vec![];
    let mut durations = vec![];
    for w in s.windows(2) {
        if w[1].last_settle_s.is_finite() && !w[0].last_settle_s.is_finite() {
            settles.push(w[1].last_settle_s);
            durations.push(w[1].last_slew_duration_s);
        }
    }
    println!("slews: {}; planned durations {:?} s; settle times {:?} s", s.last().unwrap().slew_count, durations.iter().map(|d| (d * 10.0).round() / 10.0).collect::<Vec<_>>(), settles.iter().map(|d| (d * 10.0).round() / 10.0).collect::<Vec<_>>());
    println!("max body rate in slews: true {max_true:.4} deg/s, reference {max_ref:.4} deg/s; overall {max_true_all:.4} deg/s (limit {limit})");
    let pr_mov: Vec<f64> = s.iter().filter(|x| x.payload_operation && x.drive_moving).map(|x| x.pointing_ref_deg).collect();
    let pr_still: Vec<f64> = s.iter().filter(|x| x.payload_operation && !x.drive_moving).map(|x| x.pointing_ref_deg).collect();
    println!("pointing vs reference during payload operations, 2-sigma: array drives moving {:.4} deg (n {}), still {:.4} deg (n {})", quantile(&pr_mov, 0.9545), pr_mov.len(), quantile(&pr_still, 0.9545), pr_still.len());
    let sat = s.iter().filter(|x| x.wheel_scale < 1.0).count();
    println!("wheel torque saturated in {} of {} cycles", sat, s.len());
    println!("payload operations: {:.1}% of samples; pointing error 2-sigma {p2s:.4} deg, max {pmax:.4} deg; knowledge 2-sigma {:.5} deg", 100.0 * ops_frac, quantile(&know, 0.9545));
    // Articulation: during target tracking (no transition), sunlit.
    let mut worst_excess: f64 = f64::NEG_INFINITY;
    let mut worst_angle: f64 = 0.0;
    let mut n_art = 0;
    let mut sun_angles = vec![];
    for x in s.iter().filter(|x| x.mode == Mode::Target && !x.blending && !x.roll_frozen && x.sunlit && x.t_s > 300.0) {
        for j in 0..2 {
            let bound = 4.0 + x.array_target_err_deg[j];
            worst_excess = worst_excess.max(x.array_sun_deg[j] - bound);
            worst_angle = worst_angle.max(x.array_sun_deg[j]);
            sun_angles.push(x.array_sun_deg[j]);
        }
        n_art += 1;
    }
    println!("articulation ({n_art} samples outside slews, sunlit): max array-to-Sun {worst_angle:.3} deg, mean {:.3} deg; max excess over (4 deg + drive error) {worst_excess:.4} deg", sun_angles.iter().sum::<f64>() / sun_angles.len().max(1) as f64);
    assert!(s.last().unwrap().slew_count >= 6);
    assert!(max_ref <= limit + 1e-9, "{max_ref}");
    assert!(max_true <= limit, "{max_true}");
    assert!(settles.len() >= 5 && settles.iter().all(|x| x.is_finite() && *x < 120.0));
    assert!(worst_excess <= 0.1, "{worst_excess}");
    assert!(sat == 0);
    assert!(p2s < 0.05, "{p2s}");
}

/// Pointing error against the reference while the array drives move, with and without the coupling feedforward.
fn stepper_run(coupling: bool) -> (f64, f64, f64, usize) {
    let (mut cfg, eph) = config(&[500.0], &[250.0]);
    cfg.articulation.drive_accel_rad_s2 = 2f64.to_radians(); // the hw drive's default ramps
    let flags = ControlFlags { coupling_compensation: coupling, ..ControlFlags::default() };
    let o = Options { duration_s: 640.0, dt_dyn_s: 0.001, drive: Drive::Stepper, cfg, flags, seed: 4, orbit: reference_orbit(), eph, q0: Vector4::new(0.0, 0.0, 0.0, 1.0), omega0_b: Vector3::zeros() };
    let out = run(&o);
    let moving: Vec<f64> = out.samples.iter().filter(|x| x.mode == Mode::Target && !x.blending && x.drive_moving && x.t_s > 200.0).map(|x| x.pointing_ref_deg).collect();
    let rms = (moving.iter().map(|x| x * x).sum::<f64>() / moving.len() as f64).sqrt();
    (quantile(&moving, 0.9545), moving.iter().cloned().fold(0.0, f64::max), rms, moving.len())
}

#[test]
fn coupling_feedforward_lowers_pointing_error_during_array_steps() {
    let (on2, onmax, onrms, n_on) = stepper_run(true);
    let (off2, offmax, offrms, n_off) = stepper_run(false);
    println!("bus pointing error (vs reference) while the stepper drives move: feedforward ON 2-sigma {on2:.4} deg, RMS {onrms:.4}, max {onmax:.4} ({n_on} samples); OFF 2-sigma {off2:.4} deg, RMS {offrms:.4}, max {offmax:.4} ({n_off} samples)");
    assert!(n_on > 100 && n_off > 100);
    assert!(on2 < 0.5 * off2 && onmax < offmax, "{on2} vs {off2}");
}

#[test]
fn detumble_then_sun_pointing_safe_mode() {
    let eph = AnalyticEphemeris::default();
    let mut cfg = FswConfig { initial_mode: heliotrope_fsw::config::InitialMode::Detumble, ..FswConfig::default() };
    // The servo here runs the nominal profile; identified during the tumble the drive model
    // drifted from it (21 deg behind a move at 1447 s) and FDIR rightly flagged the drive.
    cfg.articulation.identify_drive = false;
    let w0 = Vector3::new(0.8, -0.6, 0.5).map(|x: f64| x.to_radians());
    let o = Options { duration_s: 12000.0, dt_dyn_s: 0.1, drive: Drive::Servo, cfg, flags: ControlFlags::default(), seed: 5, orbit: reference_orbit(), eph, q0: Vector4::new(0.3, -0.2, 0.1, 0.9).normalize(), omega0_b: w0 };
    let out = run(&o);
    let s = &out.samples;
    let exit = s.iter().find(|x| x.mode != Mode::Detumble).map(|x| x.t_s);
    let safe: Vec<_> = s.iter().filter(|x| x.mode == Mode::SunSafe && x.sunlit).collect();
    let last: Vec<f64> = safe.iter().rev().take(3000).map(|x| x.safe_axis_sun_deg).collect();
    let arrays: Vec<f64> = safe.iter().rev().take(3000).flat_map(|x| x.array_sun_deg).collect();
    println!(
        "detumble: |w0| {:.2} deg/s, B-dot until t = {:?} s (rate below 0.3 deg/s for 30 s); safe mode, last 300 s sunlit: +Y to Sun max {:.3} deg, arrays to Sun max {:.3} deg",
        w0.norm().to_degrees(),
        exit,
        last.iter().cloned().fold(0.0, f64::max),
        arrays.iter().cloned().fold(0.0, f64::max)
    );
    assert!(exit.is_some_and(|t| t < 9000.0));
    assert!(!last.is_empty() && last.iter().all(|a| *a < 0.5));
    assert!(arrays.iter().all(|a| *a < 4.5));
}

#[test]
fn sun_aware_slews_keep_the_arrays_on_the_sun() {
    let mut res = vec![];
    for sun_aware in [false, true] {
        let (mut cfg, eph) = config(&[500.0, 1400.0, 2300.0, 3200.0], &[300.0, -300.0, 200.0, -400.0]);
        cfg.guidance.sun_aware_slew = sun_aware;
        let o = Options { duration_s: 3600.0, dt_dyn_s: 0.02, drive: Drive::Servo, cfg, flags: ControlFlags::default(), seed: 3, orbit: reference_orbit(), eph, q0: Vector4::new(0.0, 0.0, 0.0, 1.0), omega0_b: Vector3::zeros() };
        let out = run(&o);
        // Slews and the minute after each (the arrays' catch-up), sunlit.
        let mut last_slew = -1e9;
        let mut cosines = vec![];
        let mut max_rate: f64 = 0.0;
        for x in &out.samples {
            if x.mode == Mode::Slew {
                last_slew = x.t_s;
                max_rate = max_rate.max(x.rate_true_deg_s);
            }
            if x.sunlit && x.t_s - last_slew < 60.0 && x.t_s > 200.0 {
                cosines.extend(x.array_sun_deg.iter().map(|a| a.to_radians().cos().max(0.0)));
            }
        }
        let mean_cos = cosines.iter().sum::<f64>() / cosines.len() as f64;
        println!("sun_aware_slew = {sun_aware}: mean array cos(Sun angle) during slews + 60 s: {mean_cos:.4}; max body rate in slews {max_rate:.3} deg/s");
        res.push((mean_cos, max_rate));
    }
    assert!(res[1].0 > res[0].0, "{res:?}");
    assert!(res.iter().all(|r| r.1 <= 1.5));
}
