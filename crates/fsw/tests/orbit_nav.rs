//! Orbit knowledge: GPS fixes (Earth-fixed) propagated on board, and the
//! onboard TLE model taking over after the GPS timeout.

use heliotrope_fsw::earth;
use heliotrope_fsw::models::{AnalyticEphemeris, CircularOrbit, OnboardEphemeris, OnboardOrbitModel};
use heliotrope_fsw::nav::{GpsFix, OrbitEstimator, OrbitLookAhead, OrbitSource};
use nalgebra::Vector3;

#[test]
fn gps_then_propagation_then_tle_fallback() {
    let eph = AnalyticEphemeris::default();
    let orbit = CircularOrbit { radius_m: earth::R_EARTH_M + 525e3, inclination_rad: 97.5_f64.to_radians(), raan_rad: 0.7, arg_lat0_rad: 0.2 };
    // A "TLE" model that is off by a known 2 km along-track (its own error).
    let tle = CircularOrbit { arg_lat0_rad: 0.2 + 2e3 / orbit.radius_m, ..orbit };
    let mut est = OrbitEstimator::new(60.0);
    let fix = |t_ns: i64| {
        let (r, v) = orbit.rv_eci(t_ns).unwrap();
        let c = eph.c_ecef_eci(t_ns);
        let re = c * r;
        GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S).cross(&re) }
    };
    let mut worst_prop: f64 = 0.0;
    for k in 0..1200 {
        let t_ns = k * 100_000_000i64;
        let gps = (k < 100).then(|| fix(t_ns)); // GPS for 10 s, then lost
        est.update(t_ns, gps.as_ref(), &eph, Some(&tle as &dyn OnboardOrbitModel));
        let (r, _) = orbit.rv_eci(t_ns).unwrap();
        let err = (est.r_eci_m - r).norm();
        match k {
            0..100 => assert_eq!(est.source, OrbitSource::Gps),
            100..=690 => {
                assert_eq!(est.source, OrbitSource::Propagated);
                worst_prop = worst_prop.max(err);
            }
            691..=700 => {}
            _ => {
                assert_eq!(est.source, OrbitSource::Tle);
                assert!((err - 2e3).abs() < 1.0);
            }
        }
    }
    // The onboard model has J2, the truth here is Keplerian: 60 s apart they differ by metres.
    println!("orbit: 60 s of onboard two-body+J2 propagation after the last fix: worst {worst_prop:.2} m from the (Keplerian) truth");
    assert!(worst_prop < 30.0);
}

/// The look-ahead carried on from cycle to cycle stays on the predictor's
/// from-scratch integration 30 s ahead (below 1e-4 m, 1e-7 m/s), equals it
/// to the bit on the cycles that start a new arc (a GPS fix, 1 Hz, then the
/// TLE state each cycle), and carries on through the propagated cycles.
#[test]
fn look_ahead_carried_on_stays_on_the_predictor() {
    let eph = AnalyticEphemeris::default();
    let orbit = CircularOrbit { radius_m: earth::R_EARTH_M + 525e3, inclination_rad: 97.5_f64.to_radians(), raan_rad: 0.7, arg_lat0_rad: 0.2 };
    let tle = CircularOrbit { arg_lat0_rad: 0.2 + 2e3 / orbit.radius_m, ..orbit };
    let fix = |t_ns: i64| {
        let (r, v) = orbit.rv_eci(t_ns).unwrap();
        let c = eph.c_ecef_eci(t_ns);
        let re = c * r;
        // 3 m of GPS error, different at each fix, so that each fix starts a new arc.
        let e = Vector3::new((t_ns as f64 * 1e-9).sin(), 0.5, -1.0) * 3.0;
        GpsFix { t_ns, r_ecef_m: re + e, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S).cross(&re) }
    };
    let mut est = OrbitEstimator::new(60.0);
    let mut ahead = OrbitLookAhead::default();
    let (mut worst_r, mut worst_v, mut carried, mut fresh): (f64, f64, usize, usize) = (0.0, 0.0, 0, 0);
    for k in 0..1500 {
        let t_ns = k * 100_000_000i64;
        let gps = (k < 600 && k % 10 == 0).then(|| fix(t_ns)); // 1 Hz GPS for 60 s, then 60 s propagated, then the TLE
        est.update(t_ns, gps.as_ref(), &eph, Some(&tle as &dyn OnboardOrbitModel));
        let t_ahead = t_ns + 30_000_000_000;
        let (r, v, a) = ahead.at(&est.predictor(), t_ahead);
        let (r0, v0, a0) = est.predictor().at(t_ahead);
        if gps.is_some() || est.source == OrbitSource::Tle || k == 0 {
            assert_eq!((r, v, a), (r0, v0, a0), "cycle {k}: a new arc starts from the estimate");
            fresh += 1;
        } else {
            worst_r = worst_r.max((r - r0).norm());
            worst_v = worst_v.max((v - v0).norm());
            carried += 1;
        }
    }
    println!("look-ahead 30 s carried on over {carried} cycles ({fresh} fresh): worst {worst_r:.2e} m, {worst_v:.2e} m/s from the predictor");
    assert!(carried > 1000 && fresh > 60, "{carried} carried, {fresh} fresh");
    assert!(worst_r < 1e-4 && worst_v < 1e-7, "{worst_r:e} m, {worst_v:e} m/s");
}
