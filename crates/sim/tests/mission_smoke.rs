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

/// Regression guard for the sensor/FSW plumbing: with the star tracker in
/// use the attitude knowledge is at the tracker's arcsecond level (it was
/// tenths of a degree when the filter read its noise in the wrong unit), the
/// payload operates over visible targets, and its pointing error there is
/// a few hundredths of a degree.
#[test]
fn star_tracker_knowledge_and_payload_operations() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let out = run(&s, Some(3600.0), &mut |_| true).unwrap();
    let t = &out.telemetry;
    let (nav, know, op, point) = (t.column("nav_mode").unwrap(), t.column("knowledge_error_deg").unwrap(), t.column("payload_op").unwrap(), t.column("pointing_error_deg").unwrap());
    // nav_mode 3: propagating between star-tracker updates (telemetry is on whole seconds, updates on odd tenths).
    let mut st_know: Vec<f64> = (0..t.len()).filter(|&i| nav[i] == 3.0).map(|i| know[i]).collect();
    let mut st_point: Vec<f64> = (0..t.len()).filter(|&i| nav[i] == 3.0 && op[i] == 1.0).map(|i| point[i]).collect();
    assert!(st_know.len() > 1000 && st_point.len() > 500, "{} {}", st_know.len(), st_point.len());
    let k = heliotrope_sim::telemetry::percentile(&mut st_know, 95.45);
    let p = heliotrope_sim::telemetry::percentile(&mut st_point, 95.45);
    println!("star tracker in use: knowledge 2-sigma {k:.4} deg, pointing 2-sigma over payload operations {p:.4} deg");
    assert!(k < 0.02, "knowledge {k}");
    assert!(p < 0.05, "pointing {p}");
    let duty = out.summary.iter().find(|(n, _)| *n == "payload_duty_cycle").unwrap().1;
    assert!(duty > 0.3, "duty {duty}");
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

#[test]
#[ignore]
fn drive_chain_cost() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let minutes: f64 = std::env::var("MINUTES").ok().and_then(|h| h.parse().ok()).unwrap_or(10.0);
    let t0 = std::time::Instant::now();
    let out = run(&s, Some(60.0 * minutes), &mut |_| true).unwrap();
    println!("wall {:.2} s", t0.elapsed().as_secs_f64());
    for (k, v) in &out.summary {
        println!("{k:40} {v:.5}");
    }
}

/// A streamed run hands over, chunk by chunk, exactly the telemetry a plain
/// run holds, and computes the same summary; a sink returning false stops it.
#[test]
fn streamed_telemetry_is_the_whole_telemetry_in_chunks() {
    use heliotrope_sim::mission::{run_streamed, TelemetryStream};
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let whole = run(&s, Some(600.0), &mut |_| true).unwrap();
    let mut chunks: Vec<Vec<Vec<f64>>> = Vec::new();
    let mut sink = |t: &heliotrope_sim::telemetry::Telemetry| {
        assert_eq!(t.names, whole.telemetry.names);
        chunks.push(t.columns.clone());
        true
    };
    let streamed = run_streamed(&s, Some(600.0), &mut |_| true, Some(TelemetryStream { chunk_rows: 250, sink: &mut sink })).unwrap();
    assert_eq!(chunks.iter().map(|c| c[0].len()).collect::<Vec<_>>(), [250, 250, 101]);
    for (i, col) in whole.telemetry.columns.iter().enumerate() {
        let joined: Vec<f64> = chunks.iter().flat_map(|c| c[i].iter().copied()).collect();
        assert!(joined.iter().zip(col).all(|(a, b)| a.to_bits() == b.to_bits()), "channel {}", whole.telemetry.names[i]);
    }
    assert!(streamed.telemetry.is_empty() && streamed.telemetry.names == whole.telemetry.names);
    let bits = |o: &heliotrope_sim::mission::MissionOutput| o.summary.iter().map(|(k, v)| (*k, v.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&streamed), bits(&whole));
    let mut calls = 0;
    let mut stop = |_: &heliotrope_sim::telemetry::Telemetry| {
        calls += 1;
        false
    };
    let stopped = run_streamed(&s, Some(600.0), &mut |_| true, Some(TelemetryStream { chunk_rows: 100, sink: &mut stop })).unwrap();
    assert!(stopped.interrupted);
    assert_eq!(calls, 1);
}

/// The arrays start in the turn an eclipse's unwinding would have left them
/// in, with room for the sunlit arc ahead: the sample mission starts in
/// sunlight, and its first arc winds the arrays about 300 deg (the orbit's
/// turn plus the roll switches of its passes). Started at the Sun-facing
/// angle nearest zero (-112 deg) against the +-360 deg travel limit, the
/// arrays had to unwind a full turn in sunlight 32 min in (a jump of the
/// command by 348 deg, arrays off the Sun for a minute).
#[test]
fn the_first_sunlit_arc_needs_no_unwinding() {
    let s = Scenario::from_toml_str(SAMPLE_MISSION_TOML).unwrap();
    let out = run(&s, Some(3600.0), &mut |_| true).unwrap();
    let t = &out.telemetry;
    let cfg = heliotrope_fsw::FswConfig::from_value(&s.fsw, "fsw").unwrap();
    let sun = t.column("illumination").unwrap();
    for j in 0..2 {
        let limit_deg = cfg.articulation.travel_limit_of(j).to_degrees();
        let des = t.column(&format!("theta_des_deg_{j}")).unwrap();
        // In full Sun (the unwinding at eclipse entry is in the dark, by design).
        let jump = (1..t.len()).filter(|&i| sun[i - 1] == 1.0 && sun[i] == 1.0).map(|i| (des[i] - des[i - 1]).abs()).fold(0.0, f64::max);
        assert!(jump < 90.0, "array {j}: the command jumped {jump:.1} deg in sunlight");
        assert!(des.iter().all(|d| d.abs() <= limit_deg + 1e-9), "array {j} beyond its travel limit");
    }
}
