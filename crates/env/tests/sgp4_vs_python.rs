//! SGP4 vs the Python `sgp4` package (AFSPC mode, WGS-72) over 24 h, in TEME,
//! and the TEME->GCRF conversion vs skyfield (validation/env/sgp4_reference.csv).
mod common;

use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::time::EarthOrientation;

fn tles() -> Vec<Tle> {
    let text = std::fs::read_to_string(format!("{}/../../validation/env/tle_inputs.txt", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).collect();
    lines.chunks(2).map(|p| Tle::from_lines(p[0], p[1]).unwrap()).collect()
}

#[test]
fn teme_within_1_m_and_gcrf_within_1_m_over_24_h() {
    let t = common::read("sgp4_reference.csv");
    let tles = tles();
    let (mut worst_r, mut worst_v, mut worst_gcrf): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for i in 0..t.rows.len() {
        let tle = &tles[t.get(i, "tle") as usize];
        let minutes = t.get(i, "minutes");
        let (r, v) = tle.state_teme_m(minutes).unwrap();
        worst_r = worst_r.max((r - t.vec3(i, "teme_", "_km") * 1e3).norm());
        worst_v = worst_v.max((v - t.vec3(i, "teme_v", "_km_s") * 1e3).norm());
        let eop = EarthOrientation { ut1_minus_utc_s: t.get(i, "dut1_s"), ..Default::default() };
        let (rg, _) = tle.state_gcrf_m(minutes, &eop).unwrap();
        worst_gcrf = worst_gcrf.max((rg - t.vec3(i, "gcrs_", "_km") * 1e3).norm());
    }
    println!("SGP4 TEME: worst {worst_r:.2e} m, {worst_v:.2e} m/s; GCRF vs skyfield: worst {worst_gcrf:.3} m over {} states", t.rows.len());
    assert!(worst_r <= 1.0 && worst_v <= 1e-3);
    assert!(worst_gcrf <= 1.0, "{worst_gcrf}");
}
