//! Guidance when the line of sight passes the Sun (issue 5: "handle the case
//! where line of sight and Sun are parallel"): the Sun-constrained roll
//! would spin far beyond the rate limit; the guidance freezes the roll,
//! keeps the payload exactly on the target, and returns to the Sun
//! constraint with a planned roll, all within the rate limit.

mod common;

use common::sim::{reference_orbit, targets_along_track};
use common::FixedSun;
use heliotrope_fsw::guidance::{Guidance, GuidanceInput, Mode, References, Roll, Rva, Sky, Source};
use heliotrope_fsw::models::{AnalyticEphemeris, OnboardEphemeris};
use heliotrope_fsw::nav::{GpsFix, OrbitEstimator};
use heliotrope_fsw::FswConfig;
use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::{Matrix3, Vector3};

#[test]
fn roll_freezes_near_the_sun_and_rates_stay_within_the_limit() {
    let orbit = reference_orbit();
    let inner = AnalyticEphemeris::default();
    let t_star = 600.0;
    let targets = targets_along_track(&orbit, &inner, &[t_star], &[20.0]);
    // Sun 1 deg off the line of sight at closest approach (offset along-track).
    let (r, v, _) = orbit.rva(t_star);
    let los = (inner.c_ecef_eci((t_star * 1e9) as i64).transpose() * targets[0].r_ecef_m - r).normalize();
    let sun = (los + v.normalize() * 1f64.to_radians().tan()).normalize();
    // (The Sun barely moves: the test's Sky extrapolates it slowly from here.)
    let eph = FixedSun { sun, inner };
    let cfg = FswConfig::default();
    let refs = References::new(targets, cfg.guidance).unwrap();
    let mut g = Guidance::new(refs.clone(), false);
    let mut orb = OrbitEstimator::new(60.0);
    let limit = cfg.guidance.slew_rate_max_rad_s;
    let (mut q, mut w) = (nalgebra::Vector4::new(0.0, 0.0, 0.0, 1.0), Vector3::zeros());
    let (mut max_ref, mut max_sun_ref, mut worst_los): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut frozen_cycles, mut sun_roll_cycles) = (0, 0);
    let dt_ns = 100_000_000i64;
    for k in 0..9000 {
        let t_ns = 300_000_000_000 + k * dt_ns;
        let t = t_ns as f64 * 1e-9;
        let (r, v, a) = orbit.rva(t);
        let c = eph.c_ecef_eci(t_ns);
        let re = c * r;
        orb.update(t_ns, Some(&GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, 7.2921151467e-5).cross(&re) }), &eph, None);
        let sky = Sky::new(t_ns, &eph);
        let pred = orb.predictor();
        let inp = GuidanceInput { t_ns, sky: &sky, orbit_now: Rva { r, v, a }, orbit: &pred, q_bi_est: q, omega_b_est: w, i_sys: Matrix3::identity() * 8.0, h_wheels_b: Vector3::zeros() };
        let out = g.update(&inp);
        q = out.reference.q_ri;
        w = out.reference.omega_r_rad_s;
        max_ref = max_ref.max(w.norm());
        if out.mode == Mode::Target {
            let sun_only = refs.eval(&Source::Target { index: 0, roll: Roll::Sun }, t_ns, &sky, &Rva { r, v, a });
            max_sun_ref = max_sun_ref.max(sun_only.omega_r_rad_s.norm());
            let l = (c.transpose() * refs.targets[0].r_ecef_m - r).normalize();
            worst_los = worst_los.max((dcm_from_quat(&q) * l - cfg.guidance.payload_axis_b).norm());
            if out.roll_frozen {
                frozen_cycles += 1;
            } else if !out.blending {
                // Tracking on the Sun roll: the reference flown is the one the
                // roll check evaluated, to the bit the source's own.
                assert_eq!(out.reference, sun_only, "at {t} s");
                sun_roll_cycles += 1;
            }
        }
    }
    println!(
        "Sun 1 deg from the line of sight: plain align-constrain would need {:.2} deg/s; guidance reference peaks at {:.3} deg/s (limit {:.2}); {} roll switches, {:.0} s frozen; payload off the LOS at most {:.1e} rad",
        max_sun_ref.to_degrees(),
        max_ref.to_degrees(),
        limit.to_degrees(),
        g.roll_switches,
        frozen_cycles as f64 * 0.1,
        worst_los
    );
    assert!(max_sun_ref > 3.0 * limit, "the geometry should be hard: {}", max_sun_ref.to_degrees());
    assert!(max_ref <= limit);
    assert!(g.roll_switches >= 2);
    assert!(worst_los < 1e-9);
    assert!(sun_roll_cycles > 100, "{sun_roll_cycles} cycles on the Sun roll");
}
