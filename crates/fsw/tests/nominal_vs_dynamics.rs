//! The FSW's nominal inverse dynamics (articulation coupling compensation)
//! against the truth-side multibody dynamics (dev-dependency only): joint
//! wrenches equal `Multibody::joint_wrenches`, the bus torque it asks of the
//! wheels equals the wheel torques that produced the motion, and with the
//! joints at rest it reduces to the lumped I_sys(theta) body (Eq. 26).

mod common;

use heliotrope_dynamics::{Loads, Multibody, State};
use heliotrope_fsw::nominal::{JointWrench, Nominal};
use nalgebra::{Vector3, Vector4};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn v3(rng: &mut Xoshiro256PlusPlus, s: f64) -> Vector3<f64> {
    Vector3::new(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s))
}

#[test]
fn inverse_dynamics_agrees_with_truth_dynamics() {
    let sc = common::reference_craft();
    let mut mb = Multibody::new(sc.clone());
    let mut nom = Nominal::new(sc.clone());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let (mut ew, mut eu, mut ea): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut jw = vec![JointWrench::default(); sc.n_joints()];
    for _ in 0..500 {
        let mut s = State::rest(&sc);
        s.q_bi = Vector4::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize();
        s.omega_b = v3(&mut rng, 0.05);
        for j in 0..sc.n_joints() {
            s.theta[j] = rng.random_range(-3.0..3.0);
            s.theta_dot[j] = rng.random_range(-0.05..0.05);
        }
        for w in s.wheel_speed.iter_mut() {
            *w = rng.random_range(-600.0..600.0);
        }
        let mut loads = Loads::zero(&sc);
        loads.torque_b = v3(&mut rng, 1e-3);
        for t in loads.joint_torque.iter_mut() {
            *t = rng.random_range(-0.1..0.1);
        }
        for t in loads.wheel_torque.iter_mut() {
            *t = rng.random_range(-0.02..0.02);
        }
        let acc = mb.forward_dynamics(&s, &loads).unwrap();
        let truth = mb.joint_wrenches(&s, &loads, &acc);

        nom.set_angles(&s.theta);
        nom.joint_wrenches_into(&s.omega_b, &acc.omega_dot_b, &s.theta_dot, &acc.theta_ddot, &Vector3::zeros(), &mut jw);
        for (j, (a, b)) in jw.iter().zip(&truth).enumerate() {
            ew = ew.max((a.force_b - b.force_b).norm() / b.force_b.norm().max(1e-3)).max((a.moment_b - b.moment_b).norm() / b.moment_b.norm().max(1e-3));
            let axis = nom.poses().bodies[j + 1].axis_b;
            ea = ea.max((a.moment_b.dot(&axis) - loads.joint_torque[j]).abs());
        }
        let u = nom.bus_torque_required_b(&s.omega_b, &acc.omega_dot_b, &s.theta_dot, &acc.theta_ddot, &s.wheel_speed, &loads.torque_b);
        let u_wheels: Vector3<f64> = -sc.wheels.iter().zip(&loads.wheel_torque).map(|(w, t)| w.axis_b.into_inner() * *t).sum::<Vector3<f64>>();
        eu = eu.max((u - u_wheels).norm() / u_wheels.norm());
    }
    println!("nominal vs truth: joint wrench rel. err {ew:.2e}, drive torque err {ea:.2e} N m, bus torque rel. err {eu:.2e}");
    assert!(ew < 1e-10 && ea < 1e-12 && eu < 1e-10, "{ew:e} {ea:e} {eu:e}");
}

#[test]
fn joints_at_rest_reduce_to_lumped_isys() {
    let sc = common::reference_craft();
    let mut nom = Nominal::new(sc.clone());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    for _ in 0..200 {
        let theta = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        nom.set_angles(&theta);
        let (w, wd) = (v3(&mut rng, 0.1), v3(&mut rng, 0.01));
        let ws = [100.0, -200.0, 300.0, 50.0];
        let a = nom.bus_torque_required_b(&w, &wd, &[0.0, 0.0], &[0.0, 0.0], &ws, &Vector3::zeros());
        let b = nom.lumped_torque_b(&w, &wd, &ws);
        assert!((a - b).norm() < 1e-13 * (1.0 + b.norm()), "{a} {b}");
        assert!(nom.coupling_torque_b(&w, &wd, &[0.0, 0.0], &[0.0, 0.0]).norm() < 1e-15);
    }
}

/// The per-joint scaled coupling torque: exactly zero with every joint at
/// rest (the early return), and with one joint moving that joint's coupling
/// torque times its gain.
#[test]
fn scaled_coupling_is_zero_at_rest_and_each_moving_joints_share() {
    let sc = common::reference_craft();
    let mut nom = Nominal::new(sc.clone());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    for _ in 0..200 {
        let theta = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        nom.set_angles(&theta);
        let (w, wd) = (v3(&mut rng, 0.1), v3(&mut rng, 0.01));
        let gain = [rng.random_range(0.5..1.5), rng.random_range(0.5..1.5)];
        assert_eq!(nom.coupling_torque_scaled_b(&w, &wd, &[0.0, 0.0], &[0.0, 0.0], &gain), Vector3::zeros());
        let (rate, acc) = (rng.random_range(-0.02..0.02), rng.random_range(-0.05..0.05));
        for (k, r, a) in [(0, [rate, 0.0], [acc, 0.0]), (1, [0.0, rate], [0.0, 0.0]), (1, [0.0, 0.0], [0.0, acc])] {
            let one = nom.coupling_torque_b(&w, &wd, &r, &a);
            assert!(one.norm() > 0.0);
            assert_eq!(nom.coupling_torque_scaled_b(&w, &wd, &r, &a, &gain), one * gain[k]);
        }
    }
}
