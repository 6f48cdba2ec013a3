//! The fast sparse evaluation agrees with the dense NOC of Eqs. 6-21 (ERRATA
//! E1-E3) on random states of both example craft, to round-off.

mod common;

use common::{load, random_loads, random_state, Rng};
use heliotrope_dynamics::noc::noc_terms;
use heliotrope_dynamics::Multibody;
use nalgebra::DVector;

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-300)
}

#[test]
fn sparse_evaluation_matches_dense_noc() {
    for name in ["reference", "deep_tree"] {
        let sc = load(name);
        let mut mb = Multibody::new(sc.clone());
        let mut rng = Rng(7);
        for _ in 0..25 {
            let state = random_state(&sc, &mut rng);
            let loads = random_loads(&sc, &mut rng);
            let dense = noc_terms(&sc, &state, &loads);
            let h = mb.mass_matrix(&state.q_bi, &state.theta);
            let e_h = (&h - &dense.h).amax() / dense.h.amax();
            assert!(e_h < 1e-13, "{name}: H differs by {e_h:e}");
            let c_nu = mb.bias_forces(&state);
            // The dense form subtracts v_0 (7.5 km/s) from v_k to get rdot_k
            // (~1 m/s), losing ~4 digits; the sparse one never forms v_k.
            assert!(rel(&c_nu, &dense.c_nu) < 1e-10, "{name}: C nu differs by {:e}", rel(&c_nu, &dense.c_nu));
            let acc = mb.forward_dynamics(&state, &loads).unwrap();
            let nudot_dense = dense.h.clone().cholesky().unwrap().solve(&(&dense.t - &dense.c_nu));
            let mut nudot = DVector::zeros(sc.n_dof());
            nudot.fixed_rows_mut::<3>(0).copy_from(&acc.omega_dot_b);
            nudot.fixed_rows_mut::<3>(3).copy_from(&acc.a_i);
            for (i, x) in acc.theta_ddot.iter().chain(&acc.wheel_accel).enumerate() {
                nudot[6 + i] = *x;
            }
            // Compare block by block, each relative to its own largest entry.
            let nj = sc.n_joints();
            for (blk, lo, hi) in [("bus", 0, 6), ("joints", 6, 6 + nj), ("wheels", 6 + nj, sc.n_dof())] {
                let a = nudot.rows(lo, hi - lo).into_owned();
                let b = nudot_dense.rows(lo, hi - lo).into_owned();
                assert!(rel(&a, &b) < 1e-10, "{name}: nudot {blk} differs by {:e}", rel(&a, &b));
            }
        }
    }
}

#[test]
fn joint_wrench_axial_moment_is_the_motor_torque() {
    let sc = load("deep_tree");
    let mut mb = Multibody::new(sc.clone());
    let mut rng = Rng(11);
    for _ in 0..10 {
        let state = random_state(&sc, &mut rng);
        let loads = random_loads(&sc, &mut rng);
        let acc = mb.forward_dynamics(&state, &loads).unwrap();
        let wrenches = mb.joint_wrenches(&state, &loads, &acc);
        let poses = heliotrope_model::Poses::at(&sc, &state.theta);
        for (j, w) in wrenches.iter().enumerate() {
            let axial = poses.bodies[j + 1].axis_b.dot(&w.moment_b);
            assert!((axial - loads.joint_torque[j]).abs() < 1e-12 * (1.0 + w.moment_b.norm()), "joint {j}: {axial} vs {}", loads.joint_torque[j]);
        }
    }
}

#[test]
fn prescribed_joints_reproduce_the_free_solution() {
    // Prescribing each joint's free-motion acceleration must return the same
    // accelerations and, as the required drive torque, the applied one.
    let sc = load("deep_tree");
    let mut mb = Multibody::new(sc.clone());
    let mut rng = Rng(5);
    for _ in 0..10 {
        let state = random_state(&sc, &mut rng);
        let loads = random_loads(&sc, &mut rng);
        let free = mb.forward_dynamics(&state, &loads).unwrap();
        let mut pres = loads.clone();
        pres.prescribed_theta_ddot = free.theta_ddot.iter().enumerate().map(|(j, &a)| (j % 2 == 0).then_some(a)).collect();
        pres.joint_torque = loads.joint_torque.iter().enumerate().map(|(j, &t)| if j % 2 == 0 { 0.0 } else { t }).collect();
        let got = mb.forward_dynamics(&state, &pres).unwrap();
        let scale = free.omega_dot_b.amax().max(1e-12);
        assert!((got.omega_dot_b - free.omega_dot_b).amax() < 1e-10 * scale);
        for j in 0..sc.n_joints() {
            assert!((got.theta_ddot[j] - free.theta_ddot[j]).abs() < 1e-10 * (1.0 + free.theta_ddot[j].abs()));
            assert!((got.joint_torque[j] - loads.joint_torque[j]).abs() < 1e-10, "joint {j}: {} vs {}", got.joint_torque[j], loads.joint_torque[j]);
        }
        for w in 0..sc.n_wheels() {
            assert!((got.wheel_accel[w] - free.wheel_accel[w]).abs() < 1e-9 * (1.0 + free.wheel_accel[w].abs()));
        }
    }
}

#[test]
fn bus_only_solve_with_every_joint_prescribed_matches_the_general_one() {
    // The acceleration-form RK4's path: every joint prescribed, only the bus rows assembled
    // (after another evaluation at the same angles, whose poses and composite inertias it
    // shares, or at other angles); the same arithmetic as the general solve, so the same numbers
    // to the bit.
    for name in ["reference", "deep_tree"] {
        let sc = load(name);
        let (mut general, mut bus) = (Multibody::new(sc.clone()), Multibody::new(sc.clone()));
        let mut coupling = heliotrope_dynamics::JointCoupling::default();
        let mut rng = Rng(23);
        for k in 0..10 {
            let state = random_state(&sc, &mut rng);
            let mut loads = random_loads(&sc, &mut rng);
            loads.prescribed_theta_ddot = rng.vec(sc.n_joints(), 0.3).into_iter().map(Some).collect();
            let want = general.forward_dynamics(&state, &loads).unwrap();
            let mut got = heliotrope_dynamics::Accelerations::zeros(&sc);
            let shared = k % 2 == 0;
            if shared {
                bus.joint_coupling(&state, &loads, &mut coupling).unwrap();
            } else {
                bus.joint_coupling(&random_state(&sc, &mut rng), &loads, &mut coupling).unwrap();
                bus.bias_forces(&random_state(&sc, &mut rng));
            }
            bus.prescribed_dynamics_into(&state, &loads, &mut got).unwrap();
            assert_eq!((got.omega_dot_b, got.a_i, &got.theta_ddot, &got.wheel_accel), (want.omega_dot_b, want.a_i, &want.theta_ddot, &want.wheel_accel), "{name}, shared {shared}");
            assert_eq!(got.joint_torque, loads.joint_torque, "the applied torques, untouched");
        }
    }
}

#[test]
fn poses_shared_ahead_of_an_evaluation_give_it_the_same_numbers() {
    // Multibody::update_poses computes the poses of the angles asked (those of Poses::at), keeps
    // them for an evaluation at the same angles, and recomputes for others: the joint coupling and
    // the forward dynamics after it are those of a Multibody that shared nothing, to the bit.
    for name in ["reference", "deep_tree"] {
        let sc = load(name);
        let (mut shared, mut plain) = (Multibody::new(sc.clone()), Multibody::new(sc.clone()));
        let (mut c_shared, mut c_plain) = (heliotrope_dynamics::JointCoupling::default(), heliotrope_dynamics::JointCoupling::default());
        let mut rng = Rng(31);
        for k in 0..10 {
            let state = random_state(&sc, &mut rng);
            let loads = random_loads(&sc, &mut rng);
            let ahead = if k % 2 == 0 { state.theta.clone() } else { random_state(&sc, &mut rng).theta };
            assert_eq!(shared.update_poses(&ahead).bodies, heliotrope_model::Poses::at(&sc, &ahead).bodies, "{name}");
            shared.joint_coupling(&state, &loads, &mut c_shared).unwrap();
            plain.joint_coupling(&state, &loads, &mut c_plain).unwrap();
            assert_eq!(c_shared, c_plain, "{name}, {k}");
            assert_eq!(shared.poses().bodies, heliotrope_model::Poses::at(&sc, &state.theta).bodies, "{name}, {k}");
            assert_eq!(shared.forward_dynamics(&state, &loads).unwrap(), plain.forward_dynamics(&state, &loads).unwrap(), "{name}, {k}");
        }
    }
}
