//! Determinism (same seed, bit-identical; adding a component leaves every
//! other stream unchanged), configuration errors with paths, and the
//! smaller sensor behaviours (eclipse, field of view, torquer corruption,
//! GPS outages, encoder resolution).

use heliotrope_hw::spec::DEG;
use heliotrope_hw::*;
use heliotrope_model::config::Problems;
use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};

const REFERENCE: &str = include_str!("../../../examples/spacecraft/reference.toml");

const SUITE: &str = r#"
[hw.gyro]
rate_hz = 10.0
[hw.star_tracker]
[hw.coarse_sun_sensors]
[hw.fine_sun_sensor]
[hw.magnetometer]
mtq_coupling_nt_per_am2 = [[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 100.0]]
[hw.gps]
correlation_time_s = 300.0
mean_time_between_outages_s = 600.0
[[hw.encoder]]
joint = "array_py"
[[hw.encoder]]
joint = "array_my"
[[hw.reaction_wheel]]
name = "rw1"
max_torque_nm = 0.01
[hw.magnetorquers]
[[hw.array_drive]]
joint = "array_py"
"#;

/// Every sensor output for `n` samples, as bit patterns.
fn run(hw: &mut Hw, n: usize) -> Vec<Vec<u64>> {
    let mut out = vec![Vec::new(); 8];
    let q = Vector4::new(0.1, 0.2, -0.3, 0.9).normalize();
    for k in 0..n {
        let t = k as i64 * 100_000_000;
        let w = Vector3::new(0.001, -0.002, 0.003);
        let sun = Vector3::new(0.2, 0.9, 0.1);
        let mut push = |i: usize, v: &[f64]| out[i].extend(v.iter().map(|x| x.to_bits()));
        for g in &mut hw.gyros {
            push(0, g.sample(t, &w).omega_b.as_slice());
        }
        for s in &mut hw.star_trackers {
            let truth = StarTrackerTruth { q_bi: q, omega_b: w, sun_b: Vector3::x(), nadir_b: Vector3::z(), earth_angular_radius_rad: 1.1, moon_b: None };
            push(1, s.sample(t, &truth).q_bi.as_slice());
        }
        for c in &mut hw.coarse_sun_sensors {
            push(2, c.sample(t, &sun, 1.0).currents());
        }
        for f in &mut hw.fine_sun_sensors {
            let m = f.sample(t, &sun, 1.0);
            push(3, &[m.alpha_rad, m.beta_rad]);
        }
        for m in &mut hw.magnetometers {
            push(4, m.sample(t, &Vector3::new(2e-5, -1e-5, 3e-5), &Vector3::zeros()).b_b_t.as_slice());
        }
        for g in &mut hw.gps {
            let m = g.sample(t, &Vector3::new(7e6, 0.0, 0.0), &Vector3::new(0.0, 7.5e3, 0.0));
            push(5, m.r_m.as_slice());
        }
        for (j, e) in &mut hw.encoders {
            push(6, &[e.sample(t, 0.1 * *j as f64 + 1e-4 * k as f64).angle_rad]);
        }
    }
    out
}

fn build(text: &str, seed: u64) -> Hw {
    let sc = Spacecraft::from_toml_str(REFERENCE).unwrap();
    let spec = HwSpec::from_toml_str(text).unwrap();
    let mut errs = Problems::default();
    spec.check_against(&sc, &mut errs);
    assert!(errs.is_empty());
    Hw::new(&spec, &sc, seed, &[0.0, 0.0])
}

#[test]
fn same_seed_is_bit_identical_and_seeds_differ() {
    let a = run(&mut build(SUITE, 42), 500);
    let b = run(&mut build(SUITE, 42), 500);
    let c = run(&mut build(SUITE, 43), 500);
    assert_eq!(a, b);
    for i in 0..6 {
        assert_ne!(a[i], c[i], "kind {i}");
    }
}

#[test]
fn adding_a_component_leaves_other_streams_unchanged() {
    let base = run(&mut build(SUITE, 42), 300);
    // A second gyro and a second star tracker, listed *before* the originals.
    let more = SUITE
        .replace("[hw.gyro]\nrate_hz = 10.0", "[[hw.gyro]]\nname = \"gyro_b\"\n[[hw.gyro]]\nname = \"gyro\"\nrate_hz = 10.0")
        .replace("[hw.star_tracker]", "[[hw.star_tracker]]\nname = \"st_b\"\n[[hw.star_tracker]]\nname = \"star_tracker\"");
    let mut hw = build(&more, 42);
    assert_eq!(hw.gyros.len(), 2);
    let extra = run(&mut hw, 300);
    // The originals are the second of each kind now: compare their halves.
    let second_half = |v: &Vec<u64>, per: usize| -> Vec<u64> { v.chunks(2 * per).flat_map(|c| c[per..].to_vec()).collect() };
    assert_eq!(second_half(&extra[0], 3), base[0]);
    assert_eq!(second_half(&extra[1], 4), base[1]);
    for i in 2..7 {
        assert_eq!(extra[i], base[i], "kind {i}");
    }
}

#[test]
fn config_errors_name_every_bad_field() {
    let text = r#"
[hw.gyro]
rate_hz = -1.0
arw_deg_rt_h = "big"
bias_deg_h = [1.0, 2.0]
colour = "red"
[hw.star_tracker]
boresight_b = [0.0, 0.0, 0.0]
sun_keepout_deg = 200.0
[[hw.array_drive]]
mode = "sideways"
microsteps = 0
[[hw.encoder]]
joint = "array_py"
name = "gyro"
"#;
    let err = HwSpec::from_toml_str(text).unwrap_err();
    let paths: Vec<&str> = err.problems.iter().map(|p| p.path.as_str()).collect();
    println!("{err}");
    for want in [
        "hw.gyro.rate_hz",
        "hw.gyro.arw_deg_rt_h",
        "hw.gyro.bias_deg_h",
        "hw.gyro.colour",
        "hw.star_tracker.boresight_b",
        "hw.star_tracker.sun_keepout_deg",
        "hw.array_drive[0].joint",
        "hw.array_drive[0].mode",
        "hw.array_drive[0].microsteps",
    ] {
        assert!(paths.contains(&want), "missing {want} in {paths:?}");
    }
    assert!(err.problems.iter().any(|p| p.message.contains("duplicate component name 'gyro'")));
    let sc = Spacecraft::from_toml_str(REFERENCE).unwrap();
    let spec = HwSpec::from_toml_str("[[hw.reaction_wheel]]\nname = \"rw9\"\n[[hw.encoder]]\njoint = \"boom\"").unwrap();
    let mut errs = Problems::default();
    spec.check_against(&sc, &mut errs);
    let e = errs.into_result(|| ()).unwrap_err();
    assert_eq!(e.problems.len(), 2, "{e}");
}

#[test]
fn sun_sensors_see_nothing_in_eclipse_and_respect_fov() {
    let mut css = CoarseSunSensors::new(CoarseSunSpec { noise: 0.0, ..CoarseSunSpec::default() }, "css", 1);
    let sun = Vector3::new(1.0, 1.0, 0.0);
    let lit = css.sample(0, &sun, 1.0);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    assert!((lit.currents()[0] - c).abs() < 1.0 / 4096.0 && (lit.currents()[2] - c).abs() < 1.0 / 4096.0);
    assert_eq!(lit.currents()[1], 0.0);
    let half = css.sample(1, &sun, 0.5);
    assert!((half.currents()[0] - 0.5 * c).abs() < 1.0 / 4096.0, "penumbra scales the output");
    assert!(css.sample(2, &sun, 0.0).currents().iter().all(|x| *x == 0.0));
    // With noise, eclipse gives noise only (clipped at zero).
    let mut noisy = CoarseSunSensors::new(CoarseSunSpec::default(), "css", 1);
    assert!(noisy.sample(0, &sun, 0.0).currents().iter().all(|x| *x < 0.05));

    let mut fss = FineSunSensor::new(FineSunSpec { noise_deg: 0.0, ..FineSunSpec::default() }, "fss", 1);
    let s = Vector3::new(0.1, 1.0, 0.2);
    let m = fss.sample(0, &s, 1.0);
    assert!(m.valid && (m.sun_b - s.normalize()).norm() < 1e-12);
    assert!(!fss.sample(1, &s, 0.0).valid, "eclipse");
    assert!(!fss.sample(2, &s, 0.4).valid, "below min illumination");
    let a = 61.0 * DEG;
    assert!(!fss.sample(3, &Vector3::new(a.sin(), a.cos(), 0.0), 1.0).valid, "outside fov");
}

#[test]
fn magnetometer_torquer_corruption() {
    let spec = MagnetometerSpec { noise_nt: 0.0, bias_nt: Vector3::zeros(), scale_factor_ppm: Vector3::zeros(), quantization_nt: 0.0, mtq_coupling_nt_per_am2: nalgebra::Matrix3::identity() * 200.0, ..MagnetometerSpec::default() };
    let mut mag = Magnetometer::new(spec.clone(), "mag", 1);
    let b = Vector3::new(2e-5, -1e-5, 3e-5);
    assert!((mag.sample(0, &b, &Vector3::zeros()).b_b_t - b).norm() < 1e-18);
    let m = mag.sample(1, &b, &Vector3::new(0.5, 0.0, 0.0));
    assert!((m.b_b_t - b - Vector3::new(100e-9, 0.0, 0.0)).norm() < 1e-18 && m.valid);
    let mut flagged = Magnetometer::new(MagnetometerSpec { invalid_while_mtq_on: true, ..spec }, "mag", 1);
    assert!(!flagged.sample(0, &b, &Vector3::new(0.5, 0.0, 0.0)).valid);
    assert!(flagged.sample(1, &b, &Vector3::zeros()).valid);
}

#[test]
fn gps_outages_and_noise() {
    let spec = GpsSpec { outages_s: vec![(100.0, 200.0)], ..GpsSpec::default() };
    let mut gps = Gps::new(spec.clone(), "gps", 1);
    let (r, v) = (Vector3::new(7e6, 0.0, 0.0), Vector3::new(0.0, 7.5e3, 0.0));
    let mut sum2 = 0.0;
    let mut n = 0;
    for k in 0..1000 {
        let m = gps.sample(k * 1_000_000_000, &r, &v);
        assert_eq!(m.valid, !(100..200).contains(&k), "t = {k} s");
        if m.valid {
            sum2 += (m.r_m - r).norm_squared();
            n += 1;
        }
    }
    let sigma = (sum2 / (3.0 * n as f64)).sqrt();
    assert!((sigma / spec.position_sigma_m - 1.0).abs() < 0.1, "{sigma}");
    // Random outages: about the specified duty cycle.
    let spec = GpsSpec { mean_time_between_outages_s: 600.0, mean_outage_duration_s: 60.0, ..GpsSpec::default() };
    let mut gps = Gps::new(spec, "gps", 2);
    let out = (0..200_000).filter(|k| !gps.sample(k * 1_000_000_000, &r, &v).valid).count() as f64 / 200_000.0;
    assert!((out - 60.0 / 660.0).abs() < 0.03, "outage fraction {out}");
}

#[test]
fn encoder_counts() {
    let spec = EncoderSpec { joint: "array_py".into(), noise_counts: 0.0, ..EncoderSpec::default() };
    let res = spec.resolution_rad();
    let mut enc = Encoder::new(spec, "enc", 1);
    for k in 0..1000 {
        let th = -3.0 + 0.00731 * k as f64;
        let m = enc.sample(k, th);
        assert!((m.angle_rad - th).abs() <= 0.5 * res + 1e-15);
        assert_eq!(m.angle_rad, m.counts as f64 * res);
    }
}

#[test]
fn references_name_their_entry_and_empty_names_are_refused() {
    let sc = Spacecraft::from_toml_str(REFERENCE).unwrap();
    let err = HwSpec::from_toml_str("[[hw.encoder]]\njoint = \"\"\n[hw.reaction_wheel]\nname = \" \"").unwrap_err();
    let paths: Vec<&str> = err.problems.iter().map(|p| p.path.as_str()).collect();
    assert_eq!(paths, ["hw.encoder[0].joint", "hw.reaction_wheel.name"], "{err}");
    let spec = HwSpec::from_toml_str("[[hw.encoder]]\njoint = \"array_py\"\n[[hw.encoder]]\njoint = \"boom\"\n[[hw.array_drive]]\njoint = \"array_py\"\n[[hw.array_drive]]\njoint = \"array_py\"").unwrap();
    let mut errs = Problems::default();
    spec.check_against(&sc, &mut errs);
    let e = errs.into_result(|| ()).unwrap_err();
    let got: Vec<(&str, &str)> = e.problems.iter().map(|p| (p.path.as_str(), p.message.as_str())).collect();
    assert_eq!(got.len(), 2, "{e}");
    assert_eq!(got[0].0, "hw.encoder[1].joint");
    assert!(got[0].1.contains("no appendage named 'boom'") && got[0].1.contains("'array_py'"), "{}", got[0].1);
    assert_eq!(got[1], ("hw.array_drive[1].joint", "'array_py' is already driven by hw.array_drive[0]"));
}
