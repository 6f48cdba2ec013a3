//! Sun-aware slews (issue 11): every planned slew, Sun-aware or plain,
//! starts and ends exactly on its end references (a frozen roll included)
//! and its reference stays within the rate limit sampled every 0.2 s, over
//! 40 random target pairs and Sun directions (a quarter with the Sun on the
//! path), each from a Sun-constrained and from a frozen roll.

mod common;

use common::sim::{reference_orbit, targets_along_track};
use common::{FixedSun, Noise};
use heliotrope_fsw::guidance::{References, Roll, Rva, Sky, Source, TransitionKind};
use heliotrope_fsw::models::{AnalyticEphemeris, OnboardEphemeris};
use heliotrope_fsw::nav::{GpsFix, OrbitEstimator};
use heliotrope_fsw::FswConfig;
use heliotrope_model::attitude as quat;
use nalgebra::{Matrix3, Vector3};

#[test]
fn sun_aware_slews_stay_within_the_rate_limit_and_join_their_references() {
    let orbit = reference_orbit();
    let inner = AnalyticEphemeris::default();
    let mut cfg = FswConfig::default();
    cfg.guidance.sun_aware_slew = true;
    let limit = cfg.guidance.slew_rate_max_rad_s;
    let mut noise = Noise::new(11);
    let (mut n_sun_aware, mut n_plain, mut skipped, mut worst_rate, mut worst_join): (usize, usize, usize, f64, f64) = (0, 0, 0, 0.0, 0.0);
    let n_cases = 40;
    for case in 0..5 * n_cases {
        if n_sun_aware + n_plain >= 2 * n_cases {
            break;
        }
        let t0 = 600.0 + 100.0 * case as f64;
        // Two targets ahead along the track, hundreds of km across it.
        let targets = targets_along_track(&orbit, &inner, &[t0 - 60.0, t0 + 200.0 + 40.0 * noise.n().abs()], &[300.0 * noise.n(), 300.0 * noise.n()]);
        let (r, v, a) = orbit.rva(t0);
        // Every fourth case puts the Sun on the way between the two lines of sight.
        let sun = if case % 4 == 0 {
            let c = inner.c_ecef_eci((t0 * 1e9) as i64).transpose();
            let mid = (c * targets[0].r_ecef_m - r).normalize() + (c * targets[1].r_ecef_m - r).normalize();
            (mid.normalize() + noise.n3() * 0.02).normalize()
        } else {
            noise.n3().normalize()
        };
        let eph = FixedSun { sun, inner: AnalyticEphemeris::default() };
        let refs = References::new(targets, cfg.guidance).unwrap();
        let t_ns = (t0 * 1e9) as i64;
        // The end references themselves must be flyable (near the Sun the
        // guidance freezes their roll before it plans a slew, see guidance_sun_near_los).
        let sky = Sky::new(t_ns, &eph);
        let end_rate = |k: usize, t: f64| {
            let (r, v, a) = orbit.rva(t);
            refs.eval(&Source::Target { index: k, roll: Roll::Sun }, (t * 1e9) as i64, &sky, &Rva { r, v, a }).omega_r_rad_s.norm()
        };
        if (0..=300).any(|i| end_rate(0, t0 + i as f64).max(end_rate(1, t0 + i as f64)) > cfg.guidance.roll_rate_fraction * limit) {
            skipped += 1;
            continue;
        }
        let mut est = OrbitEstimator::new(60.0);
        let c = eph.c_ecef_eci(t_ns);
        let re = c * r;
        est.update(t_ns, Some(&GpsFix { t_ns, r_ecef_m: re, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, 7.2921151467e-5).cross(&re) }), &eph, None);
        let o0 = Rva { r, v, a };
        // From the Sun-constrained roll, and from a frozen one (the body axis at its frozen direction now).
        let sun_roll = refs.eval(&Source::Target { index: 0, roll: Roll::Sun }, t_ns, &sky, &o0);
        let frozen_dir = quat::dcm_from_quat(&sun_roll.q_ri).transpose() * Vector3::x() + noise.n3() * 0.1;
        for from_roll in [Roll::Sun, Roll::Frozen(frozen_dir.normalize())] {
            let from = Source::Target { index: 0, roll: from_roll };
            let to = Source::Target { index: 1, roll: Roll::Sun };
            let pred = est.predictor();
            let tr = refs.plan(from, to, TransitionKind::Slew, t_ns, &sky, &pred, &(Matrix3::identity() * 8.0), &Vector3::zeros(), &Vector3::zeros());
            if tr.sun_aware {
                n_sun_aware += 1;
            } else {
                n_plain += 1;
            }
            let mut p = est.predictor();
            let mut at = |t: i64| {
                let (r, v, a) = p.at(t);
                Rva { r, v, a }
            };
            let (t_end, o_end) = (tr.end_ns(), at(tr.end_ns()));
            let join0 = quat::angle_between(&refs.eval_transition(&tr, t_ns, &sky, &o0).q_ri, &refs.eval(&from, t_ns, &sky, &o0).q_ri);
            let join1 = quat::angle_between(&refs.eval_transition(&tr, t_end, &sky, &o_end).q_ri, &refs.eval(&to, t_end, &sky, &o_end).q_ri);
            worst_join = worst_join.max(join0).max(join1);
            let mut p = est.predictor();
            // Rate from the central differences, and the turn between samples (a jump between two samples shows there).
            let (mut peak, mut jump): (f64, f64) = (0.0, 0.0);
            let mut prev: Option<nalgebra::Vector4<f64>> = None;
            let mut t = t_ns;
            while t <= t_end {
                let (r, v, a) = p.at(t);
                let x = refs.eval_transition(&tr, t, &sky, &Rva { r, v, a });
                peak = peak.max(x.omega_r_rad_s.norm());
                if let Some(q) = prev {
                    jump = jump.max(quat::angle_between(&x.q_ri, &q) / 0.2);
                }
                prev = Some(x.q_ri);
                t += 200_000_000;
            }
            assert!(jump <= 1.05 * limit, "case {case} ({from_roll:?}, Sun-aware {}): the reference turns {:.3} deg/s between samples", tr.sun_aware, jump.to_degrees());
            worst_rate = worst_rate.max(peak);
            assert!(tr.limits_met, "case {case} ({from_roll:?}, Sun-aware {}): limits not met, planned peak {:.3} deg/s, sampled {:.3}", tr.sun_aware, tr.peak_rate_rad_s.to_degrees(), peak.to_degrees());
            assert!(peak <= limit, "case {case} ({from_roll:?}, Sun-aware {}): reference reaches {:.3} deg/s", tr.sun_aware, peak.to_degrees());
            assert!(join0 < 1e-9 && join1 < 1e-9, "case {case}: joins {join0:e} {join1:e} rad");
        }
    }
    println!("{n_sun_aware} Sun-aware and {n_plain} plain slews ({skipped} geometries with unflyable end references skipped); reference rate at most {:.3} deg/s (limit {:.2}); ends joined to {:.1e} rad", worst_rate.to_degrees(), limit.to_degrees(), worst_join);
    assert_eq!(n_sun_aware + n_plain, 2 * n_cases);
    assert!(n_sun_aware >= n_cases / 2, "the Sun-aware path should be taken where it is clear: {n_sun_aware}");
    assert!(n_plain > 0, "the Sun on the path must fall back to the plain slew");
}
