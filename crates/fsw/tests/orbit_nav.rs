//! Orbit knowledge: GPS fixes (Earth-fixed) propagated on board, and the
//! onboard TLE model taking over after the GPS timeout.

use heliotrope_fsw::earth;
use heliotrope_fsw::models::{AnalyticEphemeris, CircularOrbit, OnboardEphemeris, OnboardOrbitModel};
use heliotrope_fsw::nav::{GpsFix, OrbitEstimator, OrbitSource};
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
