//! Align-constrain attitude and Sun tracking (issue 5, "Must show" bullets 2
//! and 4): payload axis on the line of sight, Y-to-Sun angle at the geometric
//! minimum, reference rate and acceleration against finite differences, and
//! the printed Eq. 24 shown wrong where the corrected one passes.

use heliotrope_fsw::align::{align_constrain, AlignConstrain, AttitudeReference};
use heliotrope_fsw::articulation::{array_sun_angle, face_normal_b, sun_tracking_angle, sun_tracking_angle_axis, sun_tracking_angle_face, sun_tracking_angle_printed_eq24, ArrayChannel, ArrayMode};
use heliotrope_fsw::jet::Jet3;
use heliotrope_model::attitude as quat;
use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::{Unit, Vector3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn random_unit(rng: &mut Xoshiro256PlusPlus) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.norm() > 0.1 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

#[test]
fn payload_on_los_and_secondary_at_geometric_minimum() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut worst_primary: f64 = 0.0;
    let mut worst_secondary: f64 = 0.0;
    for i in 0..20_000 {
        // The paper's axes half of the time, arbitrary body vectors otherwise.
        let (pb, sb) = if i % 2 == 0 { (Vector3::z(), Vector3::y()) } else { (random_unit(&mut rng), random_unit(&mut rng)) };
        let (pi, si) = (random_unit(&mut rng) * 7.0e6, random_unit(&mut rng) * 3.0);
        if angle(&pb, &sb) < 1e-3 || angle(&pb, &sb) > std::f64::consts::PI - 1e-3 {
            continue;
        }
        let q = align_constrain(&pb, &pi, &sb, &si).unwrap();
        let c = dcm_from_quat(&q);
        worst_primary = worst_primary.max(angle(&(c * pi.normalize()), &pb));
        let min = (angle(&pi, &si) - angle(&pb, &sb)).abs();
        worst_secondary = worst_secondary.max((angle(&(c * si.normalize()), &sb) - min).abs());
    }
    println!("align-constrain: worst payload-to-LOS {worst_primary:.2e} rad, worst |secondary angle - geometric minimum| {worst_secondary:.2e} rad");
    assert!(worst_primary <= 1e-12, "{worst_primary:e}");
    assert!(worst_secondary <= 1e-12, "{worst_secondary:e}");
}

#[test]
fn parallel_targets_give_a_valid_attitude() {
    let pi = Vector3::new(0.3, -0.2, 0.9).normalize();
    for s in [pi, -pi, pi + Vector3::new(1e-14, 0.0, 0.0)] {
        let q = align_constrain(&Vector3::z(), &pi, &Vector3::y(), &s).unwrap();
        assert!((q.norm() - 1.0).abs() < 1e-14 && q.iter().all(|x| x.is_finite()));
        assert!(angle(&(dcm_from_quat(&q) * pi), &Vector3::z()) < 1e-12);
    }
    assert!(align_constrain(&Vector3::z(), &pi, &Vector3::z(), &pi).is_err());
    assert!(align_constrain(&Vector3::zeros(), &pi, &Vector3::y(), &pi).is_err());
}

/// A spacecraft on a circular inclined orbit looking at a point on the
/// rotating Earth; the Sun moves (faster than in reality, to exercise the
/// derivatives). Everything analytic, with derivatives.
struct Geometry {
    los_to_sun_offset: f64,
}

impl Geometry {
    fn jets(&self, t: f64) -> (Jet3, Jet3, Jet3) {
        let (r, n, inc) = (6.903e6, 1.1e-3, 1.7_f64);
        let (u, w) = (Vector3::x(), Vector3::new(0.0, inc.cos(), inc.sin()));
        let (s, c) = (n * t).sin_cos();
        let rsc = Jet3::new((u * c + w * s) * r, (-u * s + w * c) * r * n, -(u * c + w * s) * r * n * n);
        let we = 7.292115e-5;
        let tgt0 = Vector3::new(0.7, 0.2, 0.5).normalize() * 6.371e6;
        let (se, ce) = (we * t).sin_cos();
        let rz = |x: &Vector3<f64>, se: f64, ce: f64| Vector3::new(ce * x.x - se * x.y, se * x.x + ce * x.y, x.z);
        let rt = rz(&tgt0, se, ce);
        let vt = Vector3::new(-rt.y, rt.x, 0.0) * we;
        let at = Vector3::new(-rt.x, -rt.y, 0.0) * (we * we);
        let los = Jet3::new(rt, vt, at) - rsc;
        // Sun: rotates about the ecliptic pole at 0.01 rad/s; optionally placed near the LOS at t = 0.
        let ws = 0.01;
        let (ss, cs) = (ws * t).sin_cos();
        let pole = Vector3::new(0.0, -0.3978, 0.9175);
        let s0 = if self.los_to_sun_offset > 0.0 {
            let l0 = self.jets_los0();
            (l0 + pole.cross(&l0).normalize() * self.los_to_sun_offset).normalize()
        } else {
            Vector3::new(1.0, 0.0, 0.0)
        };
        // Rodrigues about `pole` (unit) by ws t, with its derivatives.
        let rot = |x: &Vector3<f64>| x * cs + pole.cross(x) * ss + pole * pole.dot(x) * (1.0 - cs);
        let drot = |x: &Vector3<f64>| (-x * ss + pole.cross(x) * cs + pole * pole.dot(x) * ss) * ws;
        let ddrot = |x: &Vector3<f64>| (-x * cs - pole.cross(x) * ss + pole * pole.dot(x) * cs) * (ws * ws);
        let sun = Jet3::new(rot(&s0), drot(&s0), ddrot(&s0));
        let h = rsc.cross(&Jet3::new(rsc.d1, rsc.d2, -rsc.d1 * (n * n)));
        (los, sun, h)
    }

    fn jets_los0(&self) -> Vector3<f64> {
        Geometry { los_to_sun_offset: 0.0 }.jets(0.0).0.v.normalize()
    }
}

fn reference_at(ac: &AlignConstrain, g: &Geometry, t: f64) -> AttitudeReference {
    let (los, sun, h) = g.jets(t);
    ac.reference(&los, &sun, &h)
}

/// Checks the jet rate/acceleration against central differences of the
/// attitude itself over a window; returns the worst relative errors.
fn check_rates(g: &Geometry, t0: f64, t1: f64, degenerate_deg: f64) -> (f64, f64, f64) {
    let ac = AlignConstrain::new(&Vector3::z(), &Vector3::y(), degenerate_deg.to_radians()).unwrap();
    let h = 1e-3;
    let (mut ew, mut ea, mut wmax): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let n = 400;
    for i in 0..=n {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        let r = reference_at(&ac, g, t);
        let (rp, rm) = (reference_at(&ac, g, t + h), reference_at(&ac, g, t - h));
        // q(t+h) = exp(phi) q(t-h): phi / 2h is the rate in R (to O(h^2)).
        let w_fd = quat::error_rotation_vector(&rp.q_ri, &rm.q_ri) / (2.0 * h);
        let a_fd = (rp.omega_r_rad_s - rm.omega_r_rad_s) / (2.0 * h);
        // Differentiating a rate in the moving frame: d/dt(w in R) equals the inertial derivative in R for R's own rate.
        ew = ew.max((w_fd - r.omega_r_rad_s).norm());
        ea = ea.max((a_fd - r.omega_dot_r_rad_s2).norm());
        wmax = wmax.max(r.omega_r_rad_s.norm());
        // The jet's own rate must also match the FD of the angular velocity derived from q: check continuity of q.
        assert!(quat::angle_between(&rp.q_ri, &r.q_ri) < 0.1);
    }
    (ew, ea, wmax)
}

#[test]
fn reference_rate_and_acceleration_match_finite_differences() {
    // Nominal geometry.
    let (ew, ea, wmax) = check_rates(&Geometry { los_to_sun_offset: 0.0 }, 0.0, 600.0, 3.0);
    println!("nominal: max |w_jet - w_fd| {ew:.2e} rad/s, max |wdot_jet - wdot_fd| {ea:.2e} rad/s^2 (max rate {wmax:.3e} rad/s)");
    assert!(ew < 1e-9 && ea < 1e-8, "{ew:e} {ea:e}");
    // The Sun passes 1 deg from the line of sight: inside the 3 deg blend zone.
    // The Sun passes 1 deg from the line of sight, inside the 3 deg blend
    // zone: the construction stays finite and differentiable (the guidance,
    // not this function, keeps such passes flyable by freezing the roll).
    let (ew, ea, wmax) = check_rates(&Geometry { los_to_sun_offset: 1.0_f64.to_radians() }, -60.0, 60.0, 3.0);
    println!("LOS passing the Sun: max |w_jet - w_fd| {ew:.2e} rad/s, max |wdot_jet - wdot_fd| {ea:.2e} rad/s^2 (max rate {wmax:.3e} rad/s)");
    assert!(ew < 1e-6 * wmax.max(1.0) && ea < 1e-5 * wmax.max(1.0), "{ew:e} {ea:e}");
}

#[test]
fn corrected_eq24_always_minimises_the_array_sun_angle_printed_fails_half() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(24);
    let (axis, n0) = (Vector3::x_axis(), Vector3::z());
    let n = 100_000;
    let (mut printed_wrong, mut corrected_wrong) = (0, 0);
    for _ in 0..n {
        let s = random_unit(&mut rng);
        let th = rng.random_range(-10.0..10.0);
        // Best achievable: the out-of-plane angle asin(|s_x|).
        let best = s.x.abs().asin();
        let good = sun_tracking_angle(&s, th);
        let bad = sun_tracking_angle_printed_eq24(&s, th);
        assert!((good - th).abs() <= std::f64::consts::PI + 1e-12);
        if (array_sun_angle(&axis, &n0, &s, good) - best).abs() > 1e-9 {
            corrected_wrong += 1;
        }
        if (array_sun_angle(&axis, &n0, &s, bad) - best).abs() > 1e-6 {
            printed_wrong += 1;
        }
    }
    let frac = printed_wrong as f64 / n as f64;
    println!("Eq. 24: printed form wrong in {:.1}% of {n} geometries; corrected form wrong in {corrected_wrong}", 100.0 * frac);
    assert_eq!(corrected_wrong, 0);
    assert!((frac - 0.5).abs() < 0.01, "{frac}");
}

#[test]
fn sun_tracking_matches_errata_closed_form_and_holds_on_axis() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for _ in 0..1000 {
        let s = random_unit(&mut rng);
        let th: f64 = rng.random_range(-20.0..20.0);
        let (st, ct) = th.sin_cos();
        let delta = (-(ct * s.y + st * s.z)).atan2(ct * s.z - st * s.y);
        assert!((sun_tracking_angle(&s, th) - (th + delta)).abs() < 1e-12);
        // Equivalent absolute form atan2(-s2, s3) modulo 2 pi.
        let abs = (-s.y).atan2(s.z);
        assert!(heliotrope_fsw::articulation::wrap_pi(sun_tracking_angle(&s, th) - abs).abs() < 1e-12);
    }
    assert_eq!(sun_tracking_angle(&Vector3::new(1.0, 0.0, 0.0), 0.7), 0.7);
    assert_eq!(sun_tracking_angle(&Vector3::new(-2.0, 0.0, 0.0), -0.7), -0.7);
    // A general axis: the -X array of a craft with a Y-axis joint and +X face.
    let axis = Unit::new_normalize(Vector3::y());
    let th = sun_tracking_angle_axis(&axis, &Vector3::x(), &Vector3::new(0.0, 0.3, -1.0), 0.1).unwrap();
    assert!(array_sun_angle(&axis, &Vector3::x(), &Vector3::new(0.0, 0.3, -1.0), th) - (0.3f64 / 1.09f64.sqrt()).asin() < 1e-12);
}

/// A channel's kept power-face normal is the one of its axis, zero-angle
/// normal and angle as they are at each call, to the bit (the angle, the
/// axis and the normal changed in turn and changed back), and the Sun
/// tracking from a given normal is the tracking from the angle.
#[test]
fn kept_face_normal_follows_angle_axis_and_normal() {
    let mut ch = ArrayChannel::new(Unit::new_normalize(Vector3::x()), Vector3::z(), ArrayMode::SunTrack, 0.01, 0.02, 0.01);
    let fresh = |ch: &ArrayChannel, th: f64| face_normal_b(&ch.axis_b, &ch.normal0_b, th).map(f64::to_bits);
    for (k, th) in [0.3, 0.3, -1.2, -1.2, 0.3].into_iter().enumerate() {
        if k == 2 {
            ch.axis_b = Unit::new_normalize(Vector3::new(0.1, 1.0, 0.0));
        }
        if k == 3 {
            ch.normal0_b = Vector3::new(1.0, 0.0, 0.2);
        }
        assert_eq!(ch.face_b(th).map(f64::to_bits), fresh(&ch, th), "call {k}");
        assert_eq!(ch.face_b(th).map(f64::to_bits), fresh(&ch, th), "call {k}, again");
        let s = Vector3::new(0.2, -0.5, 0.8);
        assert_eq!(sun_tracking_angle_face(&ch.axis_b, &ch.face_b(th), &s, th), sun_tracking_angle_axis(&ch.axis_b, &ch.normal0_b, &s, th));
    }
}
