//! The embedded sample mission loads; bad scenarios name every bad field.

use heliotrope_sim::scenario::{ArraysCase, OrbitSpec, Scenario, SAMPLE_MISSION_TOML};

#[test]
fn sample_mission_loads() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    assert_eq!(s.arrays, ArraysCase::SunTrack);
    assert_eq!(s.orbit, OrbitSpec::Sso { alt_m: 525e3, ltan_h: 15.0 });
    assert_eq!(s.duration_s, 86_400.0);
    assert_eq!(s.rates.dynamics_ns, 100_000_000);
    // Truth: bus, and per array its drive output and its panel on a flexible hinge; the FSW: rigid arrays.
    assert_eq!(s.spacecraft.bodies.len(), 5);
    assert_eq!(s.fsw_spacecraft.bodies.len(), 3);
    assert!(s.spacecraft.joint(2).is_flexible() && !s.spacecraft.joint(1).is_flexible());
    assert_eq!(s.spacecraft.bodies[0].plates.len(), 6);
    assert_eq!(s.hw.array_drives.len(), 2);
    assert!(s.targets.count >= 100);
}

fn problems(text: &str) -> Vec<String> {
    Scenario::from_toml_str(text).unwrap_err().problems.iter().map(|p| p.to_string()).collect()
}

#[test]
fn bad_scenarios_name_every_field() {
    let bad = SAMPLE_MISSION_TOML
        .replace("arrays = \"sun_track\"", "arrays = \"sideways\"")
        .replace("alt_km = 525.0", "alt_km = 50.0")
        .replace("fsw_hz = 10.0", "fsw_hz = 3.0")
        .replace("count = 120", "count = 0")
        .replace("capacity_wh = 200.0", "capacity_wh = \"lots\"")
        .replace("[orbit]", "[orbit]\ncolour = 1");
    let p = problems(&bad);
    for needle in [
        "mission.arrays: expected \"fixed\" or \"sun_track\"",
        "orbit.alt_km: a Sun-synchronous circular orbit needs",
        "rates.fsw_hz: 3 Hz is not a whole number of nanoseconds",
        "targets.count: must be a whole number",
        "power.battery.capacity_wh: expected a number, found a string",
        "orbit.colour: unknown field",
    ] {
        assert!(p.iter().any(|s| s.contains(needle)), "{needle} not in {p:#?}");
    }
    let p = problems(&SAMPLE_MISSION_TOML.replace("telemetry_hz = 1.0", "telemetry_hz = 4.0"));
    assert!(p.iter().any(|s| s.contains("rates.telemetry_hz: period 0.25 s is not a multiple of the base step 0.1 s")), "{p:?}");
    let p = problems(&SAMPLE_MISSION_TOML.replace("epoch = \"2025-06-21T00:00:00Z\"", "epoch = \"yesterday\""));
    assert!(p.iter().any(|s| s.starts_with("mission.epoch:")), "{p:?}");
    let p = problems(&SAMPLE_MISSION_TOML.replace("joint = \"array_my\"", "joint = \"array_mz\""));
    assert!(p.iter().any(|s| s.contains("array_mz")), "{p:?}");
}

#[test]
fn the_fsw_model_is_required_and_truth_is_an_explicit_ablation() {
    // [[dispersion]] tables are left to campaigns.
    let s = Scenario::from_toml_str(&format!("{SAMPLE_MISSION_TOML}\n[[dispersion]]\npath = \"x\"\nkind = \"normal\"\n")).unwrap();
    assert_ne!(s.fsw_spacecraft, s.spacecraft);
    let doc = SAMPLE_MISSION_TOML.to_string();
    let (start, end) = (doc.find("\n[fsw_spacecraft]\n").unwrap(), doc.find("\n[hw.gyro]").unwrap());
    let without = format!("{}{}", &doc[..start], &doc[end..]);
    let p = problems(&without);
    assert!(p.iter().any(|s| s.starts_with("fsw_spacecraft: missing field")), "{p:?}");
    // "truth": the truth's mass properties with the panels' hinges frozen.
    let s = Scenario::from_toml_str(&format!("fsw_spacecraft = \"truth\"\n{without}")).unwrap();
    assert_eq!(s.fsw_spacecraft, s.spacecraft.rigidized().unwrap());
    assert_eq!(s.fsw_spacecraft.bodies.len(), 3);
    assert!((s.fsw_spacecraft.total_mass_kg() - s.spacecraft.total_mass_kg()).abs() < 1e-12);
    // An FSW appendage the truth does not have, or other wheels, are named.
    let p = problems(&doc.replacen("name = \"array_my\"\nmass_kg = 4.0", "name = \"array_mz\"\nmass_kg = 4.0", 1));
    assert!(p.iter().any(|s| s.starts_with("fsw_spacecraft: appendage 'array_mz'")), "{p:?}");
}
