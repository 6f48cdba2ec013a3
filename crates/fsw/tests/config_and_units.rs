//! Configuration reading (every problem with its path), the no-truth rule
//! on the crate's dependencies, and the articulation step logic.

use heliotrope_fsw::articulation::{ArrayChannel, ArrayMode, Light};
use heliotrope_fsw::config::{CouplingRates, InitialMode};
use heliotrope_fsw::FswConfig;
use nalgebra::Vector3;

#[test]
fn defaults_and_units() {
    let c = FswConfig::from_toml_str("").unwrap();
    assert_eq!(c, FswConfig::default());
    assert!((c.guidance.slew_rate_max_rad_s - 1.5f64.to_radians()).abs() < 1e-15);
    assert!((c.articulation.step_threshold_rad - 4f64.to_radians()).abs() < 1e-15);
    // Empty (or partly filled) tables keep every default in SI: a key left
    // out must not come back in its user unit (2 deg read as 2 rad).
    let c = FswConfig::from_toml_str("[nav]\n[control]\n[guidance]\n[articulation]\n").unwrap();
    assert_eq!(c, FswConfig::default());
    let c = FswConfig::from_toml_str("[nav]\ngyro_arw_deg_rt_h = 0.15\n[control]\ndamping = 0.9\n").unwrap();
    assert!((c.nav.mekf.st_cross_rad - 6f64.to_radians() / 3600.0).abs() < 1e-18);
    assert!((c.nav.mekf.init_att_sigma_rad - 2f64.to_radians()).abs() < 1e-15);
    assert!((c.control.gains.natural_frequency_rad_s - 0.08 * std::f64::consts::TAU).abs() < 1e-15);
    let c = FswConfig::from_toml_str(
        r#"
        cycle_hz = 5
        initial_mode = "detumble"
        [nav]
        star_tracker_cross_arcsec = 3.6
        gyro_arw_deg_rt_h = 0.06
        [control]
        natural_frequency_hz = 0.1
        coupling_rates = "encoder"
        wheel_max_speed_rpm = 3000
        [guidance]
        slew_rate_max_deg_s = 2.0
        sun_aware_slew = false
        [[guidance.target]]
        name = "a"
        lat_deg = 10.0
        lon_deg = -20.0
        [[guidance.target]]
        lat_deg = -33.9
        lon_deg = 151.2
        alt_m = 50
        [articulation]
        mode = "fixed"
        fixed_angle_deg = 30
        "#,
    )
    .unwrap();
    assert_eq!(c.cycle_hz, 5.0);
    assert_eq!(c.initial_mode, InitialMode::Detumble);
    assert!((c.nav.mekf.st_cross_rad - 1e-3f64.to_radians()).abs() < 1e-15);
    assert!((c.nav.mekf.arw_rad_rt_s - 0.001f64.to_radians()).abs() < 1e-15);
    assert!((c.control.gains.natural_frequency_rad_s - 0.2 * std::f64::consts::PI).abs() < 1e-15);
    assert_eq!(c.control.coupling_rates, CouplingRates::Encoder);
    assert!((c.control.wheel_max_speed_rad_s - 100.0 * std::f64::consts::PI).abs() < 1e-12);
    assert!(!c.guidance.sun_aware_slew);
    assert_eq!(c.targets.len(), 2);
    assert_eq!(c.targets[1].name, "target[1]");
    assert!(!c.articulation.sun_track && (c.articulation.fixed_angle_rad - 30f64.to_radians()).abs() < 1e-15);
}

#[test]
fn every_problem_is_reported_with_its_path() {
    let e = FswConfig::from_toml_str(
        r#"
        cycle_hz = 0
        bogus = 1
        initial_mode = "panic"
        [nav]
        gyro_arw_deg_rt_h = "small"
        encoder_alpha = 2.0
        css_normals_b = [[1, 0, 0], [0, 0, 0]]
        star_tracker_max_rate_deg_s = 1.0
        [control]
        damping = -1
        mtq_max_dipole_am2 = [1, -1, 1]
        [guidance]
        payload_axis_b = [0, 1, 0]
        [[guidance.target]]
        lat_deg = 100
        [articulation]
        mode = "wobble"
        step_threshold_deg = 0
        step_lead_fraction = 1.0
        travel_limit_deg = [300.0, -5.0]
        [fdir]
        drive_error_deg = 1.0
        drive_check_deg = 1.5
        drive_check_interval_s = -1
        "#,
    )
    .unwrap_err();
    let paths: Vec<&str> = e.problems.iter().map(|p| p.path.as_str()).collect();
    for want in [
        "fsw.cycle_hz",
        "fsw.bogus",
        "fsw.initial_mode",
        "fsw.nav.gyro_arw_deg_rt_h",
        "fsw.nav.encoder_alpha",
        "fsw.nav.css_normals_b[1]",
        "fsw.control.damping",
        "fsw.control.mtq_max_dipole_am2",
        "fsw.guidance.payload_axis_b",
        "fsw.guidance.target[0].lat_deg",
        "fsw.guidance.target[0].lon_deg",
        "fsw.articulation.mode",
        "fsw.articulation.step_threshold_deg",
        "fsw.articulation.step_lead_fraction",
        "fsw.articulation.travel_limit_deg[1]",
        "fsw.guidance.slew_rate_max_deg_s",
        "fsw.fdir.drive_check_deg",
        "fsw.fdir.drive_check_interval_s",
    ] {
        assert!(paths.contains(&want), "missing {want} in {paths:?}");
    }
    println!("{e}");
}

#[test]
fn fsw_does_not_depend_on_the_truth_crates() {
    let toml: toml::Table = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml")).unwrap().parse().unwrap();
    let deps = toml["dependencies"].as_table().unwrap();
    for truth in ["heliotrope-dynamics", "heliotrope-env", "heliotrope-hw", "heliotrope-sim"] {
        assert!(!deps.contains_key(truth), "{truth} must stay a dev-dependency");
    }
}

#[test]
fn steps_at_the_threshold_holds_in_eclipse_and_fixed_mode() {
    let thr = 4f64.to_radians();
    let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::SunTrack, thr, 1f64.to_radians(), 2f64.to_radians());
    // Sun at angle a from +Z in the YZ plane: desired theta = -a (normal (0, -sin th, cos th)).
    let sun = |a: f64| Vector3::new(0.0, a.sin(), a.cos());
    let mut issued = vec![];
    let mut theta = 0.0;
    for k in 0..200 {
        let t = k as f64;
        let a = (0.1 * t).to_radians(); // 0.1 deg/s
        let c = ch.update(t, Some(&sun(a)), Light::Sunlit, theta);
        if c.issued {
            issued.push((t, c.target_rad.to_degrees()));
        }
        theta = c.theta_pred_rad; // a perfect drive
        assert!(c.error_rad.abs() <= thr + 6f64.to_radians() * 1e-3 + 1e-9 || c.theta_dot_pred_rad_s != 0.0);
    }
    // Desired reaches -4 deg at t = 40 s, then every 40 s.
    assert_eq!(issued.len(), 4, "{issued:?}");
    assert!((issued[0].0 - 40.0).abs() <= 1.0 && (issued[0].1 + 4.0).abs() < 0.11);
    // Eclipse with no sunrise predicted: no commands whatever the Sun estimate says.
    let n = ch.steps_commanded;
    for k in 0..50 {
        let c = ch.update(300.0 + k as f64, Some(&sun(1.0 + k as f64 * 0.1)), Light::Eclipse { sunrise_in_s: None }, theta);
        assert!(!c.issued && c.holding);
    }
    assert_eq!(ch.steps_commanded, n);
    // Sun along the joint axis: hold.
    let c = ch.update(400.0, Some(&Vector3::x()), Light::Sunlit, theta);
    assert!(!c.issued && c.holding);
    // Fixed mode: one command to the fixed angle, then none.
    let mut fx = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::Fixed(0.5), thr, 0.0175, 0.035);
    let c = fx.update(0.0, Some(&sun(1.0)), Light::Sunlit, 0.0);
    assert!(c.issued && c.target_rad == 0.5);
    assert!(!fx.update(1.0, Some(&sun(2.0)), Light::Sunlit, 0.1).issued);
}

/// The drive health check: on by default every 30 s, 2 deg out and back; 0 switches it off.
#[test]
fn drive_check_defaults_and_off() {
    let c = FswConfig::from_toml_str("").unwrap();
    assert_eq!(c.fdir.drive_check_interval_s, 30.0);
    assert!((c.fdir.drive_check_rad - 2f64.to_radians()).abs() < 1e-15);
    let off = FswConfig::from_toml_str("[fdir]\ndrive_check_interval_s = 0\ndrive_check_deg = 3.0").unwrap();
    assert!(off.fdir.drive_check_interval_s.is_infinite() && (off.fdir.drive_check_rad - 3f64.to_radians()).abs() < 1e-15);
}
