//! J2 propagation vs scipy DOP853 at rtol 1e-13 (validation/env/j2_scipy.csv).
mod common;

use heliotrope_env::orbit::j2::J2Orbit;

#[test]
fn j2_within_1_m_after_24_h() {
    let t = common::read("j2_scipy.csv");
    let orbit = J2Orbit::new(t.epoch(0, "epoch_utc"), t.vec3(0, "", "_m"), t.vec3(0, "v", "_m_s")).unwrap();
    // Same J2 axis as the reference (skyfield's true pole of date), to 1e-8 rad.
    assert!((orbit.gravity.pole - t.vec3(0, "pole_", "")).norm() < 1e-8);
    let dts: Vec<f64> = (0..t.rows.len()).map(|i| t.get(i, "dt_s")).collect();
    let states = orbit.states_gcrf_m(&dts).unwrap();
    let mut worst: f64 = 0.0;
    for (i, (r, _)) in states.iter().enumerate() {
        worst = worst.max((r - t.vec3(i, "", "_m")).norm());
    }
    let (r_end, _) = orbit.state_gcrf_m(86_400.0).unwrap();
    let end_err = (r_end - t.vec3(t.rows.len() - 1, "", "_m")).norm();
    println!("J2: worst position difference {worst:.2e} m over 24 h (hourly), single call at 24 h {end_err:.2e} m");
    assert!(worst <= 1.0 && end_err <= 1.0);
}
