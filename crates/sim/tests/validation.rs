//! Validation finds what a run would meet (preflight, stiffness, resource
//! limits), each problem once with its full path; the state watch stops a
//! run that diverges anyway.

use heliotrope_sim::mission::{run, MissionError};
use heliotrope_sim::preflight::check_run_duration;
use heliotrope_sim::scenario::{Scenario, SAMPLE_MISSION_TOML};

fn problems(text: &str) -> Vec<(String, String)> {
    Scenario::from_toml_str(text).unwrap_err().problems.into_iter().map(|p| (p.path, p.message)).collect()
}

fn with(old: &str, new: &str) -> String {
    assert!(SAMPLE_MISSION_TOML.contains(old), "{old}");
    SAMPLE_MISSION_TOML.replacen(old, new, 1)
}

#[test]
fn stiff_wheel_friction_names_the_field_and_the_rate_it_needs() {
    let p = problems(&with("max_speed_rpm = 12000.0\n[[hw.reaction_wheel]]\nname = \"rw2\"", "max_speed_rpm = 12000.0\nviscous_friction_nm_s_rad = 0.01\n[[hw.reaction_wheel]]\nname = \"rw2\""));
    assert_eq!(p.len(), 1, "{p:#?}");
    assert_eq!(p[0].0, "hw.reaction_wheel[0].viscous_friction_nm_s_rad");
    assert!(p[0].1.contains("J / c") && p[0].1.contains("at least 50 Hz"), "{}", p[0].1);
    // At 100 Hz the same wheel is followed (every other rate is a multiple of 10 ms).
    let fast = with("max_speed_rpm = 12000.0\n[[hw.reaction_wheel]]\nname = \"rw2\"", "max_speed_rpm = 12000.0\nviscous_friction_nm_s_rad = 0.01\n[[hw.reaction_wheel]]\nname = \"rw2\"")
        .replace("dynamics_hz = 10.0", "dynamics_hz = 100.0");
    Scenario::from_toml_str(&fast).unwrap();
}

#[test]
fn the_sample_mission_has_no_stiff_mode() {
    Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
}

#[test]
fn schedules_must_fit_the_dynamics_step_and_the_gyro_the_fsw_cycle() {
    let p = problems(&with("[hw.gyro]\nrate_hz = 10.0", "[hw.gyro]\nrate_hz = 1000.0"));
    assert_eq!(p, vec![("hw.gyro.rate_hz".to_string(), "period 0.001 s is not a multiple of the base step 0.1 s".to_string())]);
    let p = problems(&with("name = \"st_b\"\nrate_hz = 5.0", "name = \"st_b\"\nrate_hz = 3.0"));
    assert_eq!(p[0].0, "hw.star_tracker[1].rate_hz", "{p:?}");
}

#[test]
fn resources_are_bounded_with_the_limit_stated() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let e = check_run_duration(&s, 1e9 * 3600.0, "hours", false).unwrap_err();
    assert_eq!(e.problems[0].path, "hours");
    assert!(e.problems[0].message.contains("at most 8784 h"), "{e}");
    // 30 days of 1 Hz telemetry (1.6 GiB) is too much to hold, not to stream.
    let e = check_run_duration(&s, 720.0 * 3600.0, "hours", true).unwrap_err();
    assert!(e.problems[0].message.contains("limit of 1 GiB"), "{e}");
    assert!(check_run_duration(&s, 720.0 * 3600.0, "hours", false).is_ok());
    let e = check_run_duration(&s, f64::NAN, "hours", true).unwrap_err();
    assert!(e.problems[0].message.contains("positive and finite"), "{e}");
    let p = problems(&with("count = 120", "count = 120000000"));
    assert_eq!(p[0].0, "targets.count");
    let p = problems(&with("dynamics_hz = 10.0", "dynamics_hz = 1e7"));
    assert!(p.iter().any(|(k, m)| k == "rates.dynamics_hz" && m.contains("at most 1000 Hz")), "{p:?}");
}

#[test]
fn one_bad_field_gives_one_problem() {
    assert_eq!(problems(&with("mass_kg = 60.0", "mass_kg = \"heavy\"")), vec![("spacecraft.body[0].mass_kg".into(), "expected a number, found a string".into())]);
    assert_eq!(problems(&with("dynamics_hz = 10.0", "dynamics_hz = \"x\"")), vec![("rates.dynamics_hz".into(), "expected a number, found a string".into())]);
    let p = problems(&with("name = \"array_my\"", "name = \"array_py\""));
    assert!(p.iter().any(|(k, m)| k.starts_with("spacecraft.body[") && k.ends_with("].name") && m == "duplicate name 'array_py'"), "{p:?}");
}

#[test]
fn the_epoch_is_checked_against_the_orbit_and_field_models() {
    let p = problems(&with("epoch = \"2025-06-21T00:00:00Z\"", "epoch = \"3000-01-01T00:00:00Z\""));
    assert!(p.iter().all(|(k, _)| k == "mission.epoch") && p.iter().any(|(_, m)| m.contains("1957-2056")), "{p:?}");
    // A TOML date-time is an epoch too.
    let s = Scenario::from_toml_str(&with("epoch = \"2025-06-21T00:00:00Z\"", "epoch = 2025-06-21T02:00:00+02:00")).unwrap();
    assert_eq!(s.epoch, Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap().epoch);
}

#[test]
fn a_diverging_run_stops_with_what_it_recorded() {
    // A 1e4 m^2 sail 1.4 km off the bus centre: a real spin-up the wheels cannot hold.
    let sail = with("area_m2 = 0.48\nnormal = [0.0, 1.0, 0.0]\ncenter_m = [0.0, 0.3, 0.0]", "area_m2 = 1e4\nnormal = [0.0, 1.0, 0.0]\ncenter_m = [1000.0, 1000.0, 0.0]");
    let s = Scenario::from_toml_str(&sail).unwrap();
    match run(&s, Some(180.0), &mut |_| true) {
        Err(MissionError::Diverged(d)) => {
            assert_eq!(d.divergence.state, "body rate [deg/s]");
            assert!(d.divergence.value > 1000.0 && d.divergence.t_s > 0.0 && d.divergence.t_s < 180.0, "{}", d.divergence);
            let t = d.output.telemetry.column("t_s").unwrap();
            assert!(!t.is_empty() && *t.last().unwrap() <= d.divergence.t_s);
            assert!(d.output.telemetry.column("body_rate_deg_s").unwrap().iter().all(|r| *r <= 1000.0));
        }
        other => panic!("expected a divergence, got {:?}", other.map(|o| o.summary)),
    }
}
