//! Limits the flight software never breaks (issue 11): the attitude
//! feedback flies an estimate jump out within the rate limit and the
//! wheels' authority; Sun tracking keeps every array within its cable-wrap
//! travel, unwinding in eclipse, and pre-positions the arrays for sunrise.

use heliotrope_fsw::align::AttitudeReference;
use heliotrope_fsw::articulation::{array_sun_angle, ArrayChannel, ArrayMode, Light};
use heliotrope_fsw::control::{AttitudeController, ControlFlags};
use heliotrope_fsw::models::AnalyticEphemeris;
use heliotrope_fsw::{Fsw, FswConfig};
use heliotrope_model::attitude as quat;
use nalgebra::{Matrix3, Vector3, Vector4};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// One step of a rigid body of inertia `i` commanded `a_cmd`: the torque
/// `I a + w x I w` scaled into `tau_max` per axis (wheel saturation), then
/// semi-implicit Euler (rate, then attitude with the new rate).
fn step_body(i: &Matrix3<f64>, tau_max: f64, a_cmd: &Vector3<f64>, dt: f64, q: &mut Vector4<f64>, w: &mut Vector3<f64>) {
    let mut tau = i * a_cmd + w.cross(&(i * *w));
    let s = tau.amax() / tau_max;
    if s > 1.0 {
        tau /= s;
    }
    *w += i.try_inverse().unwrap() * (tau - w.cross(&(i * *w))) * dt;
    *q = quat::propagate(q, w, dt);
}

/// A rigid body under the controller with wheel torque saturation (uniform
/// scaling into `tau_max` per axis), starting at rest `step_rad` about
/// `axis` from a fixed reference: the estimate jumped by that much. Returns
/// the peak body rate [rad/s] and the error left after 10 min [rad].
fn fly_out(step_rad: f64, axis: Vector3<f64>, limited: bool) -> (f64, f64) {
    let cfg = FswConfig::default();
    let i = Matrix3::from_diagonal(&Vector3::new(6.0, 7.0, 5.0));
    let tau_max = 0.03;
    let mut c = AttitudeController::new(cfg.control.gains, ControlFlags::default());
    if limited {
        c.rate_limit_rad_s = 1.5 * DEG;
        c.rate_cap_rad_s = 1.8 * DEG;
        c.accel_limit_rad_s2 = tau_max / 7.0;
    }
    let r = AttitudeReference::fixed(Vector4::new(0.0, 0.0, 0.0, 1.0));
    let mut q = quat::from_rotation_vector(&(axis.normalize() * step_rad));
    let mut w = Vector3::zeros();
    let dt = 0.1;
    let mut peak: f64 = 0.0;
    for _ in 0..6000 {
        let out = c.update(dt, &q, &w, &r);
        step_body(&i, tau_max, &out.omega_dot_cmd_b, dt, &mut q, &mut w);
        peak = peak.max(w.norm());
    }
    let err = quat::to_rotation_vector(&quat::mul(&q, &quat::conj(&r.q_ri))).norm();
    (peak, err)
}

#[test]
fn an_estimate_jump_is_flown_out_within_the_rate_limit() {
    let axes = [Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.3, -1.0, 0.5), Vector3::new(-0.2, 0.4, 1.0)];
    for step_deg in [2.0, 7.0, 20.0, 60.0, 150.0] {
        for axis in &axes {
            let (peak, err) = fly_out(step_deg * DEG, *axis, true);
            println!("step {step_deg:5.1} deg about {axis:?}: peak rate {:.3} deg/s, final error {:.2e} deg", peak / DEG, err / DEG);
            // The rate loop overshoots its command by a few percent at most.
            assert!(peak <= 1.5 * DEG * 1.03, "step {step_deg}: peak {} deg/s", peak / DEG);
            assert!(err < 1e-3 * DEG, "step {step_deg}: not flown out, {} deg left", err / DEG);
        }
    }
    // Without the limits the same law swings far past the rate limit.
    let (peak, _) = fly_out(60.0 * DEG, axes[1], false);
    println!("unlimited, 60 deg: peak rate {:.3} deg/s", peak / DEG);
    assert!(peak > 2.0 * 1.5 * DEG);
}

/// A reference spinning faster than the cap (an unflyable Sun-constrained
/// roll near the Sun line) is lagged at the cap, then caught up with.
#[test]
fn a_reference_faster_than_the_limit_is_lagged_not_followed() {
    let cfg = FswConfig::default();
    let i = Matrix3::from_diagonal(&Vector3::new(6.0, 7.0, 5.0));
    let tau_max = 0.03;
    let mut c = AttitudeController::new(cfg.control.gains, ControlFlags::default());
    c.rate_limit_rad_s = 1.5 * DEG;
    c.rate_cap_rad_s = 1.8 * DEG;
    c.accel_limit_rad_s2 = tau_max / 7.0;
    let (mut q, mut w) = (Vector4::new(0.0, 0.0, 0.0, 1.0), Vector3::zeros());
    let dt = 0.1;
    let (mut peak, mut last_err): (f64, f64) = (0.0, 0.0);
    // The reference turns 90 deg about z at 5 deg/s (18 s), then holds.
    let spin = 5.0 * DEG;
    for k in 0..3000 {
        let t = k as f64 * dt;
        let (angle, rate) = if t < 18.0 { (spin * t, spin) } else { (90.0 * DEG, 0.0) };
        let r = AttitudeReference { q_ri: quat::from_rotation_vector(&Vector3::new(0.0, 0.0, angle)), omega_r_rad_s: Vector3::new(0.0, 0.0, rate), omega_dot_r_rad_s2: Vector3::zeros() };
        let out = c.update(dt, &q, &w, &r);
        step_body(&i, tau_max, &out.omega_dot_cmd_b, dt, &mut q, &mut w);
        peak = peak.max(w.norm());
        last_err = out.error_b_rad.norm();
    }
    println!("reference at 5 deg/s: body peak {:.3} deg/s (cap 1.8), error after 300 s {:.1e} deg", peak / DEG, last_err / DEG);
    assert!(peak <= 1.8 * DEG * 1.03);
    assert!(last_err < 1e-3 * DEG);
}

#[test]
fn small_errors_see_the_plain_pid() {
    // Inside the limits the law is the linear PD: same command either way.
    let cfg = FswConfig::default();
    let mut a = AttitudeController::new(cfg.control.gains, ControlFlags::default());
    let mut b = a.clone();
    b.rate_limit_rad_s = 1.5 * DEG;
    b.accel_limit_rad_s2 = 0.005;
    let r = AttitudeReference { q_ri: Vector4::new(0.0, 0.0, 0.0, 1.0), omega_r_rad_s: Vector3::new(0.0, 0.01, 0.0), omega_dot_r_rad_s2: Vector3::zeros() };
    let q = quat::from_rotation_vector(&Vector3::new(0.05, -0.02, 0.03).scale(DEG));
    let w = Vector3::new(1e-4, 0.0101, -2e-4);
    let (ca, cb) = (a.update(0.1, &q, &w, &r), b.update(0.1, &q, &w, &r));
    assert!((ca.omega_dot_cmd_b - cb.omega_dot_cmd_b).norm() < 1e-15, "{:?} vs {:?}", ca.omega_dot_cmd_b, cb.omega_dot_cmd_b);
}

/// Several days of Sun geometry for one array on an X-axis joint: the Sun's
/// angle about the joint axis winds by `wind_deg_per_orbit` each orbit with
/// a swing of `swing_deg` during each pass, 35 of every 95 minutes in
/// eclipse; the body turns during eclipse too (the Sun moves in B while dark).
struct Geometry {
    period_s: f64,
    eclipse_s: f64,
    wind_deg_per_orbit: f64,
    swing_deg: f64,
}

impl Geometry {
    /// The Sun in B at `t_s` (tilted out of the array's plane by 20 deg).
    fn sun_b(&self, t_s: f64) -> Vector3<f64> {
        let phase = t_s / self.period_s;
        let a = (self.wind_deg_per_orbit * phase + self.swing_deg * (std::f64::consts::TAU * phase).sin()) * DEG;
        let (s, c) = (20.0 * DEG).sin_cos();
        Vector3::new(s, c * a.sin(), c * a.cos())
    }

    /// Eclipse is the last `eclipse_s` of each orbit; `None` when sunlit, else the time to sunrise.
    fn sunrise_in_s(&self, t_s: f64) -> Option<f64> {
        let into = t_s.rem_euclid(self.period_s);
        (into >= self.period_s - self.eclipse_s).then(|| self.period_s - into)
    }
}

struct Flown {
    max_abs_theta_deg: f64,
    /// Array-Sun angle beyond the out-of-plane floor, sunlit, worst [deg].
    worst_sunlit_deg: f64,
    /// Same within 120 s of each sunrise, worst [deg].
    worst_after_sunrise_deg: f64,
}

/// Flies the channel over `days` at 1 s cycles, the drive following the nominal profile.
fn fly(g: &Geometry, days: f64, limit_rad: f64, preposition: bool) -> Flown {
    let thr = 4.0 * DEG;
    let mut ch = ArrayChannel::new(Vector3::x_axis(), Vector3::z(), ArrayMode::SunTrack, thr, 2.0 * DEG, 1.0 * DEG);
    ch.travel_limit_rad = limit_rad;
    ch.step_lead_fraction = 0.5;
    let (mut theta, mut max_abs, mut worst, mut worst_rise): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let mut last_dark = f64::NEG_INFINITY;
    let n = (days * 86400.0) as usize;
    for k in 0..n {
        let t = k as f64;
        let sun = g.sun_b(t);
        let light = match g.sunrise_in_s(t) {
            None => Light::Sunlit,
            Some(dt) => Light::Eclipse { sunrise_in_s: preposition.then_some(dt) },
        };
        let c = ch.update(t, Some(&sun), light, theta);
        theta = c.theta_pred_rad;
        max_abs = max_abs.max(theta.abs());
        if light == Light::Sunlit {
            // The best angle leaves the out-of-plane tilt (20 deg); count what is beyond it.
            let excess = (array_sun_angle(&Vector3::x_axis(), &Vector3::z(), &sun, theta) - 20.0 * DEG).max(0.0) / DEG;
            worst = worst.max(excess);
            if t - last_dark <= 120.0 {
                worst_rise = worst_rise.max(excess);
            }
        } else {
            last_dark = t;
        }
    }
    Flown { max_abs_theta_deg: max_abs / DEG, worst_sunlit_deg: worst, worst_after_sunrise_deg: worst_rise }
}

#[test]
fn sun_tracking_stays_within_the_travel_limit_over_days() {
    // Winding per orbit and swing per pass; each pass's excursion from its
    // sunrise angle fits inside the limit from some Sun-facing angle.
    // The last: arcs winding ~210 deg one way, as the sample mission's do
    // (a two-turn wrap, unwound to the side the arcs wind away from).
    for (wind, swing, limit_deg) in [(-40.0, 40.0, 270.0), (55.0, 30.0, 270.0), (-120.0, 20.0, 270.0), (-330.0, 10.0, 360.0)] {
        let g = Geometry { period_s: 5700.0, eclipse_s: 2100.0, wind_deg_per_orbit: wind, swing_deg: swing };
        let limit = limit_deg * DEG;
        let free = fly(&g, 3.0, f64::INFINITY, false);
        let lim = fly(&g, 3.0, limit, true);
        println!(
            "wind {wind} deg/orbit, swing {swing}: no limit |theta| max {:.0} deg; limit {limit_deg}: |theta| max {:.1} deg, worst sunlit excess {:.2} deg, after sunrise {:.2} deg",
            free.max_abs_theta_deg, lim.max_abs_theta_deg, lim.worst_sunlit_deg, lim.worst_after_sunrise_deg
        );
        assert!(free.max_abs_theta_deg > 360.0, "the geometry must wind arrays that hold in eclipse with no limit");
        assert!(lim.max_abs_theta_deg <= limit_deg + 1e-9);
        // Unwound in the dark: in sunlight the arrays stay within the step threshold (4 deg, lead 2).
        assert!(lim.worst_sunlit_deg < 4.0 + 0.1, "{}", lim.worst_sunlit_deg);
    }
}

#[test]
fn arrays_face_the_sun_at_sunrise_after_prepositioning() {
    // The body turns about 110 deg about the joint axis during eclipse (slews
    // between targets in the dark): holding leaves the arrays far off the
    // Sun when it rises; pre-positioning brings them onto it beforehand.
    let g = Geometry { period_s: 5700.0, eclipse_s: 2100.0, wind_deg_per_orbit: 0.0, swing_deg: 150.0 };
    let held = fly(&g, 1.0, 270.0 * DEG, false);
    let pre = fly(&g, 1.0, 270.0 * DEG, true);
    println!("after sunrise (120 s): held worst excess {:.1} deg, pre-positioned {:.2} deg", held.worst_after_sunrise_deg, pre.worst_after_sunrise_deg);
    assert!(held.worst_after_sunrise_deg > 30.0);
    assert!(pre.worst_after_sunrise_deg < 4.0 + 0.1);
}

#[test]
fn travel_limits_are_one_for_all_or_one_per_array() {
    let c = FswConfig::from_toml_str("[articulation]\ntravel_limit_deg = [300.0, 0.0]\n").unwrap();
    assert!((c.articulation.travel_limit_of(0) - 300.0 * DEG).abs() < 1e-15 && c.articulation.travel_limit_of(1).is_infinite());
    let c = FswConfig::from_toml_str("[articulation]\ntravel_limit_deg = 200\n").unwrap();
    assert_eq!(c.articulation.travel_limit_of(0), c.articulation.travel_limit_of(5));
    // Three limits for a craft with two arrays: an error naming the key, not a panic.
    let c = FswConfig::from_toml_str("[articulation]\ntravel_limit_deg = [300.0, 300.0, 300.0]\n").unwrap();
    let sc = heliotrope_model::Spacecraft::from_toml_str(&std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/spacecraft/reference.toml")).unwrap()).unwrap();
    let e = Fsw::new(sc, c, Box::new(AnalyticEphemeris::default()), None).err().expect("three limits for two arrays");
    assert!(e.to_string().contains("fsw.articulation.travel_limit_deg"), "{e}");
}

/// Detumble is entered on a rate above the entry limit held for
/// `detumble_entry_hold_s`, not on a transient above it.
#[test]
fn detumble_only_when_truly_tumbling() {
    use heliotrope_fsw::guidance::{Guidance, GuidanceInput, References, Rva, Sky};
    use heliotrope_fsw::models::OnboardEphemeris;
    use heliotrope_fsw::nav::{GpsFix, OrbitEstimator};
    let eph = AnalyticEphemeris::default();
    let cfg = FswConfig::default();
    let hold = cfg.guidance.detumble_entry_hold_s;
    let fast = cfg.guidance.detumble_entry_rate_rad_s * 1.5;
    let r = Vector3::new(6.9e6, 0.0, 0.0);
    let v = Vector3::new(0.0, 1000.0, 7500.0);
    // The rate `fast` for `burst_s`, then at rest; true when detumble was entered.
    let run = |burst_s: f64| {
        let mut g = Guidance::new(References::new(Vec::new(), cfg.guidance).unwrap(), false);
        let mut orb = OrbitEstimator::new(60.0);
        for k in 0..600 {
            let t_ns = k * 100_000_000i64;
            let c = eph.c_ecef_eci(t_ns);
            orb.update(t_ns, Some(&GpsFix { t_ns, r_ecef_m: c * r, v_ecef_m_s: c * v - Vector3::new(0.0, 0.0, 7.2921151467e-5).cross(&(c * r)) }), &eph, None);
            let sky = Sky::new(t_ns, &eph);
            let pred = orb.predictor();
            let w = if (k as f64) * 0.1 < burst_s { Vector3::new(0.0, fast, 0.0) } else { Vector3::zeros() };
            let inp = GuidanceInput { t_ns, sky: &sky, orbit_now: Rva { r, v, a: Vector3::zeros() }, orbit: &pred, q_bi_est: Vector4::new(0.0, 0.0, 0.0, 1.0), omega_b_est: w, i_sys: Matrix3::identity() * 8.0, h_wheels_b: Vector3::zeros() };
            g.update(&inp);
            if g.is_detumbling() {
                return true;
            }
        }
        false
    };
    assert!(!run(0.5 * hold), "a transient of half the hold time must not start detumble");
    assert!(run(1.5 * hold), "a rate held beyond the hold time is a tumble");
}
