//! Issue 4 must-show: reaction-wheel torque and speed saturation and
//! friction behave as specified; magnetorquer torque equals m x B.

use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::{momentum, Loads, Multibody, State};
use heliotrope_hw::spec::s_to_ns;
use heliotrope_hw::{MagnetorquerSpec, Magnetorquers, ReactionWheel, Stream, WheelSpec};
use heliotrope_model::Spacecraft;
use nalgebra::Vector3;

const REFERENCE: &str = include_str!("../../../examples/spacecraft/reference.toml");
const J: f64 = 2.0e-4;

#[test]
fn torque_limit_quantisation_and_lag() {
    let spec = WheelSpec { name: "rw1".into(), ..WheelSpec::default() };
    let mut w = ReactionWheel::new(WheelSpec { motor_time_constant_s: 0.0, ..spec.clone() }, J);
    assert_eq!(w.update(0, 1.0, 0.0).motor_nm, spec.max_torque_nm);
    assert_eq!(w.update(1, -1.0, 0.0).motor_nm, -spec.max_torque_nm);
    let q = w.update(2, 0.012_345_6, 0.0).motor_nm;
    assert!((q - 0.012_35).abs() < 1e-15, "quantised to 1e-5 N m: {q}");
    // First-order lag: one time constant after a step, 1 - 1/e of the command.
    let mut w = ReactionWheel::new(spec.clone(), J);
    w.update(0, 0.01, 0.0);
    let tau = spec.motor_time_constant_s;
    let out = w.update(s_to_ns(tau), 0.01, 0.0);
    let m = out.motor_state_nm;
    assert!((m - 0.01 * (1.0 - (-1.0f64).exp())).abs() < 1e-15, "{m}");
    // Held over the next interval (as long as the last, tau): the mean of the lag.
    let mean = 0.01 + (m - 0.01) * (1.0 - (-1.0f64).exp());
    assert!((out.motor_nm - mean).abs() < 1e-15, "{} vs {mean}", out.motor_nm);
}

#[test]
fn held_wheel_torque_delivers_the_lagged_impulse() {
    // Integrating the held torques at 10 Hz must give the impulse of the
    // continuous first-order lag (not one call period late).
    let spec = WheelSpec { name: "rw1".into(), ..WheelSpec::default() };
    let tau = spec.motor_time_constant_s;
    let mut w = ReactionWheel::new(spec, J);
    let h_ns = 100_000_000;
    let mut impulse = 0.0;
    w.update(0, 0.0, 0.0);
    for k in 1..=20 {
        impulse += w.update(k * h_ns, 0.01, 0.0).motor_nm * 0.1;
    }
    // Command 0.01 N m from t = 0.1 s to 2.1 s: impulse 0.01 (2.0 - tau (1 - e^{-2/tau})).
    let want = 0.01 * (2.0 - tau * (1.0 - (-2.0 / tau).exp()));
    assert!((impulse - want).abs() < 1e-12, "{impulse} vs {want}");
}

#[test]
fn friction_is_viscous_plus_coulomb() {
    let spec = WheelSpec { name: "rw1".into(), ..WheelSpec::default() };
    let w = ReactionWheel::new(spec.clone(), J);
    for omega in [-500.0, -3.0, 0.01, 2.0, 600.0] {
        let f = w.friction_nm(omega);
        let want = -(spec.viscous_friction_nm_s_rad * omega + spec.coulomb_friction_nm * (omega / spec.coulomb_smoothing_rad_s).tanh());
        assert_eq!(f, want);
    }
    assert_eq!(w.friction_nm(0.0), 0.0);
    // Spin-down of a rotor on a fixed base: J wdot = -c w - T_c, from 600
    // rad/s, against the closed form (w + T_c/c) e^{-ct/J} - T_c/c.
    let mut wheel = ReactionWheel::new(spec.clone(), J);
    let (c, tc) = (spec.viscous_friction_nm_s_rad, spec.coulomb_friction_nm);
    let (mut omega, dt) = (600.0f64, 0.01);
    let mut t_ns = 0i64;
    for _ in 0..50_000 {
        let total = wheel.update(t_ns, 0.0, omega).total_nm;
        omega += total / J * dt; // the friction slope is tiny: Euler is enough
        t_ns += s_to_ns(dt);
    }
    let t = t_ns as f64 * 1e-9;
    let exact = (600.0 + tc / c) * (-c * t / J).exp() - tc / c;
    println!("spin-down after {t} s: {omega:.6} rad/s, closed form {exact:.6}");
    assert!((omega - exact).abs() < 1e-3 * 600.0);
}

#[test]
fn speed_limit_in_the_multibody() {
    // Full torque on rw1 of the reference craft: the wheel (relative to the
    // bus) stops accelerating at the speed limit, and the bus takes the reaction.
    let sc = Spacecraft::from_toml_str(REFERENCE).unwrap();
    let spec = WheelSpec { name: "rw1".into(), ..WheelSpec::default() };
    let mut w = ReactionWheel::new(spec.clone(), J);
    let w_max = w.max_speed_rad_s();
    let mut mb = Multibody::new(sc.clone());
    let mut rk = Rk4::new(&mb);
    let mut state = State::rest(&sc);
    let mut y = vec![0.0; State::packed_len(&sc)];
    state.pack(&mut y);
    let mut loads = Loads::zero(&sc);
    let dt = 0.01;
    let mut top: f64 = 0.0;
    let mut t_ns = 0;
    while t_ns < s_to_ns(30.0) {
        let out = w.update(t_ns, spec.max_torque_nm, state.wheel_speed[0]);
        assert!(out.motor_nm.abs() <= spec.max_torque_nm);
        loads.wheel_torque[0] = out.total_nm;
        rk.step(&mut mb, &loads, &mut y, dt).unwrap();
        state.unpack_from(&y);
        top = top.max(state.wheel_speed[0]);
        t_ns += s_to_ns(dt);
    }
    let h = momentum(&mut mb, &state).h_sys_i;
    println!("limit {w_max:.3} rad/s; top {top:.3}; final {:.3}; |h_sys| {:.2e}", state.wheel_speed[0], h.norm());
    // One step of full torque past the limit at most (J_eff < J for a free bus).
    assert!(top <= w_max + 1.1 * spec.max_torque_nm * dt / J * 1.01, "{top}");
    assert!(state.wheel_speed[0] > w_max - 1.0 && state.wheel_speed[0] <= top);
    assert!(h.norm() < 1e-9, "internal torques only");
}

#[test]
fn magnetorquer_torque_is_m_cross_b() {
    let spec = MagnetorquerSpec { residual_dipole_am2: Vector3::new(0.001, -0.002, 0.0005), ..MagnetorquerSpec::default() };
    let mut mtq = Magnetorquers::new(spec.clone());
    let mut s = Stream::new(3, "test");
    for _ in 0..1000 {
        let cmd = s.normal3() * 0.8;
        let b = s.normal3() * 3e-5;
        let m = mtq.command(&cmd);
        for i in 0..3 {
            assert!(m[i].abs() <= spec.max_dipole_am2[i]);
            let k = m[i] / spec.quantization_am2;
            assert!((k - k.round()).abs() < 1e-9, "quantised");
            assert!((m[i] - cmd[i].clamp(-1.0, 1.0)).abs() <= 0.5 * spec.quantization_am2 + 1e-15);
        }
        let total = m + spec.residual_dipole_am2;
        assert_eq!(mtq.torque_b(&b), total.cross(&b));
        let t = mtq.torque_b(&b);
        let expect = Vector3::new(total.y * b.z - total.z * b.y, total.z * b.x - total.x * b.z, total.x * b.y - total.y * b.x);
        assert!((t - expect).norm() <= 1e-18);
    }
    mtq.command(&Vector3::zeros());
    assert!(!mtq.is_on());
}
