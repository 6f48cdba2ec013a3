//! The momentum-form RK4 with every joint prescribed (`prescribed::PrescribedRk4`)
//! against the acceleration-form RK4 (`integrate::Rk4::step_profiled`), and its
//! conservation of the momenta.

mod common;

use common::{load, random_loads, random_state, Rng};
use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::prescribed::PrescribedRk4;
use heliotrope_dynamics::substep::JointMotion;
use heliotrope_dynamics::{momentum, Loads, Multibody, State};
use heliotrope_model::Spacecraft;

const H_S: f64 = 0.1;

/// A slowly tumbling craft: the random state with rates of a small spacecraft in flight.
fn flying(sc: &Spacecraft, rng: &mut Rng) -> State {
    let mut s = random_state(sc, rng);
    s.omega_b = rng.vec3(0.03);
    s.theta_dot = rng.vec(sc.n_joints(), 0.05);
    s.wheel_speed = rng.vec(sc.n_wheels(), 300.0);
    s
}

fn packed(sc: &Spacecraft, s: &State) -> Vec<f64> {
    let mut y = vec![0.0; State::packed_len(sc)];
    s.pack(&mut y);
    y
}

/// `steps` steps of `h` of the acceleration-form RK4, the profile restarted from each step's start.
fn rk4(sc: &Spacecraft, loads: &Loads, profile: &[(f64, f64)], y0: &[f64], steps: usize, h: f64) -> Vec<f64> {
    let mut mb = Multibody::new(sc.clone());
    let mut rk = Rk4::new(&mb);
    let mut y = y0.to_vec();
    for i in 0..steps {
        let t = i as f64 * h;
        let shifted: Vec<Option<(f64, f64)>> = profile.iter().map(|&(a, b)| Some((a + b * t, b))).collect();
        rk.step_profiled(&mut mb, loads, &shifted, &mut y, h).unwrap();
    }
    y
}

fn momentum_form(sc: &Spacecraft, loads: &Loads, profile: &[(f64, f64)], y0: &[f64], steps: usize, h: f64) -> Vec<f64> {
    let mut mb = Multibody::new(sc.clone());
    let mut prk = PrescribedRk4::new(&mb);
    let mut y = y0.to_vec();
    let n = profile.len();
    for i in 0..steps {
        let t = i as f64 * h;
        // Each joint's motion over the step, its end state the exact one.
        let motions: Vec<JointMotion> = profile
            .iter()
            .enumerate()
            .map(|(j, &(a0, b))| {
                let (a, th, thd) = (a0 + b * t, y[13 + j], y[13 + n + j]);
                JointMotion { theta_rad: th + h * (thd + h * (0.5 * a + h * b / 6.0)), theta_dot_rad_s: thd + h * (a + 0.5 * b * h), a, b }
            })
            .collect();
        prk.step(&mut mb, loads, &motions, &mut y, h).unwrap();
    }
    y
}

/// Largest error of the attitude [-], bus rate [rad/s] and wheel speeds [rad/s] of `y` against `reference`.
fn errors(sc: &Spacecraft, y: &[f64], reference: &[f64]) -> (f64, f64, f64) {
    let (mut a, mut b) = (State::rest(sc), State::rest(sc));
    a.unpack_from(y);
    b.unpack_from(reference);
    let q = (a.q_bi - b.q_bi).amax().min((a.q_bi + b.q_bi).amax());
    let w = a.wheel_speed.iter().zip(&b.wheel_speed).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    (q, (a.omega_b - b.omega_b).amax(), w)
}

#[test]
fn momentum_form_is_the_rk4_motion() {
    // 3 s of prescribed joint motion under random loads and wheel torques, against RK4 at 1 ms. The
    // momentum form at 0.1 s is at least as close as the acceleration form at 0.1 s: seen, attitude
    // 3e-13-5e-12 against 3e-12-2e-11, bus rate 7e-14-4e-13 against 2e-12-2e-11 rad/s, wheels
    // 3e-13-2e-12 against 2e-12-2e-11 rad/s (of 300); bounds about 20x what was seen.
    for name in ["reference", "deep_tree"] {
        let sc = load(name);
        let mut rng = Rng(11);
        for case in 0..4 {
            let s0 = flying(&sc, &mut rng);
            let mut loads = random_loads(&sc, &mut rng);
            loads.prescribed_theta_ddot.clear();
            let profile: Vec<(f64, f64)> = (0..sc.n_joints()).map(|_| (rng.uniform(-0.02, 0.02), rng.uniform(-0.01, 0.01))).collect();
            let y0 = packed(&sc, &s0);
            let steps = 30;
            let fine = rk4(&sc, &loads, &profile, &y0, steps * 100, H_S / 100.0);
            let coarse = rk4(&sc, &loads, &profile, &y0, steps, H_S);
            let mom = momentum_form(&sc, &loads, &profile, &y0, steps, H_S);
            let (eq_r, ew_r, es_r) = errors(&sc, &coarse, &fine);
            let (eq_m, ew_m, es_m) = errors(&sc, &mom, &fine);
            assert!(eq_m < 1e-10 && ew_m < 1e-11 && es_m < 4e-11, "{name} {case}: momentum form {eq_m:e} {ew_m:e} {es_m:e}, rk4 {eq_r:e} {ew_r:e} {es_r:e}");
            assert!(eq_m < 2.0 * eq_r.max(1e-12) && ew_m < 2.0 * ew_r.max(1e-13), "{name} {case}: momentum form {eq_m:e} {ew_m:e}, rk4 {eq_r:e} {ew_r:e}");
            // The joints are exact in both.
            let n = sc.n_joints();
            for j in 13..13 + 2 * n {
                assert!((mom[j] - fine[j]).abs() <= 1e-12 * (1.0 + fine[j].abs()), "{name} {case}: joint entry {j}");
            }
        }
    }
}

#[test]
fn momenta_are_constant_without_external_loads() {
    // Joints moving and rotors torqued (both internal): the angular momentum about the system CoM
    // and the linear momentum keep their values to rounding over 60 s (the bus CoM nearly at rest
    // in the inertial frame: at orbital speed, `momentum`'s own sum of r x m v cancels 1e-11 of H).
    for name in ["reference", "deep_tree"] {
        let sc = load(name);
        let mut rng = Rng(5);
        let mut s0 = flying(&sc, &mut rng);
        s0.v_i = rng.vec3(0.1);
        let mut loads = Loads::zero(&sc);
        loads.wheel_torque = rng.vec(sc.n_wheels(), 0.02);
        let profile: Vec<(f64, f64)> = (0..sc.n_joints()).map(|_| (rng.uniform(-0.01, 0.01), 0.0)).collect();
        let mut mb = Multibody::new(sc.clone());
        let m0 = momentum(&mut mb, &s0);
        let y = momentum_form(&sc, &loads, &profile, &packed(&sc, &s0), 600, H_S);
        let mut s1 = State::rest(&sc);
        s1.unpack_from(&y);
        let m1 = momentum(&mut mb, &s1);
        let dh = (m1.h_sys_i - m0.h_sys_i).norm() / m0.h_sys_i.norm();
        let dp = (m1.p_sys_i - m0.p_sys_i).norm() / m0.p_sys_i.norm();
        let y_rk4 = rk4(&sc, &loads, &profile, &packed(&sc, &s0), 600, H_S);
        let mut s_rk4 = State::rest(&sc);
        s_rk4.unpack_from(&y_rk4);
        let dh_rk4 = (momentum(&mut mb, &s_rk4).h_sys_i - m0.h_sys_i).norm() / m0.h_sys_i.norm();
        // Seen: 1.1e-13 and 1.3e-13 (dP 2.0e-13, 2.5e-13), against 1.1e-8 and 1.4e-9 for the
        // acceleration form at the same step.
        assert!(dh < 1e-12 && dp < 1e-12 && dh < 1e-3 * dh_rk4, "{name}: |dH|/|H| = {dh:e}, |dP|/|P| = {dp:e}, acceleration form {dh_rk4:e}");
        // And the rotors did spin up: the test is not at rest.
        assert!((s1.wheel_speed[0] - s0.wheel_speed[0]).abs() > 1.0, "{name}");
    }
}
