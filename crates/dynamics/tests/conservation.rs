//! Physics invariants: torque-free motion conserves the system angular
//! momentum about the system CoM and the kinetic energy.

mod common;

use common::load;
use heliotrope_dynamics::{momentum, propagate, Loads, Method, Multibody, PropagateOptions, State};
use nalgebra::{Vector3, Vector4};

const DAY_S: f64 = 86_400.0;

/// The reference craft tumbling slowly with free joints swinging and the
/// wheels spinning near 300 rad/s.
fn tumbling(sc: &heliotrope_model::Spacecraft) -> State {
    State {
        q_bi: Vector4::new(0.1, -0.3, 0.2, 0.9).normalize(),
        omega_b: Vector3::new(0.02, -0.015, 0.03),
        r_i: Vector3::new(6.9e6, 0.0, 0.0),
        v_i: Vector3::new(0.0, 7.6e3, 0.0),
        theta: vec![0.3, -0.7],
        theta_dot: vec![0.01, -0.02],
        wheel_speed: vec![300.0, -280.0, 310.0, -295.0],
    }
    .clone_checked(sc)
}

trait Checked {
    fn clone_checked(self, sc: &heliotrope_model::Spacecraft) -> Self;
}
impl Checked for State {
    fn clone_checked(self, sc: &heliotrope_model::Spacecraft) -> Self {
        self.check_shape(sc).unwrap();
        self
    }
}

/// Relative drifts of |h| (vector difference over |h|) and of the kinetic energy.
fn drift(sc: &heliotrope_model::Spacecraft, method: Method) -> (f64, f64) {
    let mut mb = Multibody::new(sc.clone());
    let s0 = tumbling(sc);
    let m0 = momentum(&mut mb, &s0);
    let (s1, _) = propagate(&mut mb, &s0, &Loads::zero(sc), DAY_S, PropagateOptions { method, samples: 0 }).unwrap();
    let m1 = momentum(&mut mb, &s1);
    ((m1.h_sys_i - m0.h_sys_i).norm() / m0.h_sys_i.norm(), (m1.kinetic_energy - m0.kinetic_energy).abs() / m0.kinetic_energy)
}

#[test]
fn dop853_conserves_momentum_and_energy_over_24_h() {
    let sc = load("reference");
    let (dh, de) = drift(&sc, Method::Dop853 { rtol: 1e-13, atol: 1e-13 });
    println!("dop853 24 h: momentum drift {dh:.3e}, energy drift {de:.3e}");
    assert!(dh <= 1e-9 && de <= 1e-9, "dop853: dh {dh:e}, de {de:e}");
}

#[test]
fn rk4_drift_at_0p1_s_over_24_h() {
    let sc = load("reference");
    let (dh, de) = drift(&sc, Method::Rk4 { dt_s: 0.1 });
    println!("rk4 0.1 s 24 h: momentum drift {dh:.3e}, energy drift {de:.3e}");
    // RK4's local error is O(dt^5) per step: with the fastest mode the wheels
    // (300 rad/s relative, but they only couple through slow bus motion) the
    // drift stays far below 1e-9; see the README for the measured figure.
    assert!(dh <= 1e-9 && de <= 1e-9, "rk4: dh {dh:e}, de {de:e}");
}

#[test]
fn momentum_is_conserved_under_internal_torques() {
    // Joint and wheel motor torques are internal: h and p stay constant while energy changes.
    let sc = load("deep_tree");
    let mut mb = Multibody::new(sc.clone());
    let mut rng = common::Rng(3);
    let mut s0 = common::random_state(&sc, &mut rng);
    s0.v_i = Vector3::new(0.3, -0.2, 0.1); // keep translation from dominating the energy
    let mut loads = Loads::zero(&sc);
    loads.joint_torque = rng.vec(sc.n_joints(), 0.02);
    loads.wheel_torque = rng.vec(sc.n_wheels(), 0.005);
    let m0 = momentum(&mut mb, &s0);
    let (s1, _) = propagate(&mut mb, &s0, &loads, 60.0, PropagateOptions { method: Method::Dop853 { rtol: 1e-12, atol: 1e-12 }, samples: 0 }).unwrap();
    let m1 = momentum(&mut mb, &s1);
    let dh = (m1.h_sys_i - m0.h_sys_i).norm() / m0.h_sys_i.norm();
    let dp = (m1.p_sys_i - m0.p_sys_i).norm() / m0.p_sys_i.norm();
    assert!(dh < 1e-10 && dp < 1e-10, "dh {dh:e} dp {dp:e}");
    assert!((m1.kinetic_energy - m0.kinetic_energy).abs() > 1e-6 * m0.kinetic_energy, "motors should do work");
}

#[test]
fn external_torque_changes_momentum_at_the_applied_rate() {
    // dh/dt = C_IB tau for a constant body torque: check the first second against the integral.
    let sc = load("reference");
    let mut mb = Multibody::new(sc.clone());
    let mut s0 = State::rest(&sc);
    s0.wheel_speed = vec![100.0; 4];
    let mut loads = Loads::zero(&sc);
    loads.torque_b = Vector3::new(1e-3, -2e-3, 5e-4);
    let m0 = momentum(&mut mb, &s0);
    let (s1, _) = propagate(&mut mb, &s0, &loads, 0.01, PropagateOptions { method: Method::Rk4 { dt_s: 1e-4 }, samples: 0 }).unwrap();
    let m1 = momentum(&mut mb, &s1);
    // Over 0.01 s the attitude barely moves, so h1 - h0 ~ tau * dt in inertial = body axes.
    let dh = (m1.h_sys_i - m0.h_sys_i) / 0.01;
    assert!((dh - loads.torque_b).norm() < 1e-3 * loads.torque_b.norm(), "{dh:?}");
}
