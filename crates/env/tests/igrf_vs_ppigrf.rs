//! IGRF-14 vs ppigrf at 40 points, 400-700 km, 2020-2030 (validation/env/igrf_ppigrf.csv).
mod common;

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::igrf::Igrf;

#[test]
fn igrf_within_1_nt_of_ppigrf() {
    let t = common::read("igrf_ppigrf.csv");
    assert!(t.rows.len() >= 30);
    let mut worst: f64 = 0.0;
    for i in 0..t.rows.len() {
        let site = Geodetic { lat_rad: t.get(i, "lat_deg").to_radians(), lon_rad: t.get(i, "lon_deg").to_radians(), alt_m: t.get(i, "alt_km") * 1e3 };
        let b = Igrf::igrf14().at(t.epoch(i, "epoch_utc")).unwrap().b_ned_t(&site) * 1e9;
        let reference = nalgebra::Vector3::new(t.get(i, "north_nt"), t.get(i, "east_nt"), t.get(i, "down_nt"));
        worst = worst.max((b - reference).amax());
    }
    println!("IGRF: worst component difference {worst:.2e} nT over {} points", t.rows.len());
    assert!(worst <= 1.0, "{worst}");
}
