//! A short closed-loop run of the sample mission.

use heliotrope_sim::mission::run;
use heliotrope_sim::scenario::{Scenario, SAMPLE_MISSION_TOML};

#[test]
fn one_hour_of_the_sample_mission() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let t0 = std::time::Instant::now();
    let out = run(&s, Some(3600.0), &mut |_| true).unwrap();
    println!("wall {:.2} s, {} samples, {} passes", t0.elapsed().as_secs_f64(), out.telemetry.len(), out.passes.len());
    for (k, v) in &out.summary {
        println!("{k:40} {v:.5}");
    }
    assert_eq!(out.telemetry.len(), 3601);
}

#[test]
#[ignore]
fn dump_csv() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let hours: f64 = std::env::var("HOURS").ok().and_then(|h| h.parse().ok()).unwrap_or(1.0);
    let out = run(&s, Some(3600.0 * hours), &mut |_| true).unwrap();
    let t = &out.telemetry;
    let mut csv = t.names.join(",") + "\n";
    for i in 0..t.len() {
        csv += &t.columns.iter().map(|c| format!("{}", c[i])).collect::<Vec<_>>().join(",");
        csv += "\n";
    }
    std::fs::write("/tmp/mission.csv", csv).unwrap();
    for p in &out.passes {
        println!("pass target {} {:.0}..{:.0}", p.target, p.start_s, p.end_s);
    }
}
