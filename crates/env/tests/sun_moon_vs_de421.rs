//! Sun and Moon directions vs skyfield + DE421 (validation/env/sun_moon_de421.csv).
mod common;

use heliotrope_env::moon::moon_position_gcrf_m;
use heliotrope_env::sun::sun_position_gcrf_m;

#[test]
fn sun_direction_within_0_01_deg_of_de421() {
    let t = common::read("sun_moon_de421.csv");
    assert!(t.rows.len() >= 30);
    let mut worst: f64 = 0.0;
    let mut worst_range: f64 = 0.0;
    for i in 0..t.rows.len() {
        let r = sun_position_gcrf_m(t.epoch(i, "epoch_utc"));
        let reference = t.vec3(i, "sun_", "_km") * 1e3;
        worst = worst.max(common::angle_deg(&r, &reference));
        worst_range = worst_range.max((r.norm() / reference.norm() - 1.0).abs());
    }
    println!("sun: worst direction error {worst:.5} deg, worst range error {worst_range:.2e} (relative) over {} epochs", t.rows.len());
    assert!(worst <= 0.01, "{worst}");
    assert!(worst_range < 1e-4);
}

#[test]
fn sun_direction_every_61_hours_2020_2029() {
    let t = common::read("sun_de421_dense.csv");
    let worst = (0..t.rows.len())
        .map(|i| common::angle_deg(&sun_position_gcrf_m(t.epoch(i, "epoch_utc")), &t.vec3(i, "sun_", "_km")))
        .fold(0.0, f64::max);
    println!("sun (dense): worst direction error {worst:.5} deg over {} epochs", t.rows.len());
    assert!(worst <= 0.01, "{worst}");
}

#[test]
fn moon_direction_within_0_1_deg_of_de421() {
    let t = common::read("sun_moon_de421.csv");
    let mut worst: f64 = 0.0;
    let mut worst_range: f64 = 0.0;
    for i in 0..t.rows.len() {
        let r = moon_position_gcrf_m(t.epoch(i, "epoch_utc"));
        let reference = t.vec3(i, "moon_", "_km") * 1e3;
        worst = worst.max(common::angle_deg(&r, &reference));
        worst_range = worst_range.max((r.norm() - reference.norm()).abs());
    }
    println!("moon: worst direction error {worst:.4} deg, worst range error {:.0} km over {} epochs", worst_range / 1e3, t.rows.len());
    assert!(worst <= 0.1, "{worst}");
}
