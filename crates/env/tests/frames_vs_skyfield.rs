//! GCRF->ITRF and GCRF->TEME rotations vs skyfield (validation/env/frames_skyfield.csv).
mod common;

use heliotrope_env::frames::{c_gcrf_teme, c_itrf_gcrf, ARCSEC_RAD};
use heliotrope_env::time::EarthOrientation;
use nalgebra::Matrix3;

fn matrix(t: &common::Table, row: usize, prefix: &str) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| t.get(row, &format!("{prefix}_{i}{j}")))
}

/// Rotation angle of `a^T b` [arcsec].
fn angle_arcsec(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let d = a.transpose() * b;
    let s = Vector::new(d[(2, 1)] - d[(1, 2)], d[(0, 2)] - d[(2, 0)], d[(1, 0)] - d[(0, 1)]).norm() / 2.0;
    s.atan2((d.trace() - 1.0) / 2.0) / ARCSEC_RAD
}
type Vector = nalgebra::Vector3<f64>;

#[test]
fn itrf_and_teme_rotations_match_skyfield() {
    let t = common::read("frames_skyfield.csv");
    let (mut worst_itrf, mut worst_teme): (f64, f64) = (0.0, 0.0);
    for i in 0..t.rows.len() {
        let e = t.epoch(i, "epoch_utc");
        let eop = EarthOrientation { ut1_minus_utc_s: t.get(i, "dut1_s"), ..Default::default() };
        worst_itrf = worst_itrf.max(angle_arcsec(&c_itrf_gcrf(e, &eop), &matrix(&t, i, "itrs")));
        worst_teme = worst_teme.max(angle_arcsec(&c_gcrf_teme(e, &eop).transpose(), &matrix(&t, i, "teme")));
    }
    println!("GCRF->ITRF worst {worst_itrf:.4} arcsec, GCRF->TEME worst {worst_teme:.4} arcsec over {} epochs", t.rows.len());
    // IAU 2000B vs 2000A nutation: ~1 mas; 0.01 arcsec is 0.3 m on the ground.
    assert!(worst_itrf < 0.01, "{worst_itrf}");
    assert!(worst_teme < 0.01, "{worst_teme}");
}
