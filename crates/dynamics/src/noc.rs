//! The Natural Orthogonal Complement written out densely, exactly as in the
//! paper's Eqs. 6-21 with the ERRATA corrections (E1 velocities, E2 the N
//! matrix, E3 its derivative), for any tree of revolute appendages plus
//! wheel rotors. This is the readable reference; [`crate::Multibody`] computes
//! the same H, C nu and T without forming N, and tests hold the two together.
//!
//! Operational-space twists are in inertial components, one per body, bus
//! first, then appendages, then rotors: `t_k = [omega_k; v_k]`. For the
//! inertial speeds `nu^I = [omega_0^I; v_0; theta_dot; Omega]` the block row
//! of body k is `[1, 0, e_j..., 0]` (angular) and `[-r_k^x, 1, e_j x (c_k - J_j)...]`
//! (linear) over the joints j on k's path to the bus (E2; for a joint on the
//! bus, `c_k - J_j = rho_j`). A rotor is a body at the bus CoM with inertia
//! `J e e^T` and angular velocity `omega_0 + e Omega`; the bus carries
//! `I_0 - sum J e e^T` since its configured inertia includes the rotors.
//! For `nu = [omega_0^B; v_0; ...]`, `N = N^I blockdiag(C_IB, 1)`.

use heliotrope_model::attitude::{dcm_from_quat, skew};
use heliotrope_model::{Poses, Spacecraft};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::loads::Loads;
use crate::state::State;

/// Dense NOC quantities at one state, all in nu order (`v_i` inertial).
#[derive(Debug, Clone)]
pub struct NocTerms {
    /// N (6 x n_bodies_with_rotors) x n_dof.
    pub n: DMatrix<f64>,
    /// dN/dt.
    pub n_dot: DMatrix<f64>,
    /// H = N^T M N.
    pub h: DMatrix<f64>,
    /// C nu = N^T (M Ndot + W M N) nu.
    pub c_nu: DVector<f64>,
    /// T = N^T w_A.
    pub t: DVector<f64>,
}

/// Builds N, Ndot, M, W and the applied wrenches w_A explicitly and forms
/// H, C nu and T (Eq. 21).
pub fn noc_terms(sc: &Spacecraft, state: &State, loads: &Loads) -> NocTerms {
    let nb = sc.bodies.len();
    let (nj, nw) = (sc.n_joints(), sc.n_wheels());
    let ndof = 6 + nj + nw;
    let nrow = 6 * (nb + nw);
    let poses = Poses::at(sc, &state.theta);
    let c_ib = dcm_from_quat(&state.q_bi).transpose();
    let w0 = c_ib * state.omega_b;
    let v0 = state.v_i;

    // Inertial geometry of every appendage, and its angular velocity.
    let e: Vec<Vector3<f64>> = poses.bodies.iter().map(|p| c_ib * p.axis_b).collect();
    let jp: Vec<Vector3<f64>> = poses.bodies.iter().map(|p| c_ib * p.joint_b_m).collect();
    let c: Vec<Vector3<f64>> = poses.bodies.iter().map(|p| c_ib * p.com_b_m).collect();
    let path = |k: usize| -> Vec<usize> {
        let mut out = Vec::new();
        let mut cur = k;
        while cur != 0 {
            out.push(cur);
            cur = sc.joint(cur).parent;
        }
        out
    };
    let mut omega = vec![w0; nb];
    for k in 1..nb {
        omega[k] = omega[sc.joint(k).parent] + e[k] * state.theta_dot[k - 1];
    }

    // N^I (inertial speeds) and its time derivative.
    let mut n_i = DMatrix::zeros(nrow, ndof);
    let mut n_i_dot = DMatrix::zeros(nrow, ndof);
    for k in 0..nb {
        let r = 6 * k;
        n_i.fixed_view_mut::<3, 3>(r, 0).copy_from(&Matrix3::identity());
        n_i.fixed_view_mut::<3, 3>(r + 3, 0).copy_from(&(-skew(&c[k])));
        n_i.fixed_view_mut::<3, 3>(r + 3, 3).copy_from(&Matrix3::identity());
        for j in path(k) {
            n_i.fixed_view_mut::<3, 1>(r, 5 + j).copy_from(&e[j]);
            n_i.fixed_view_mut::<3, 1>(r + 3, 5 + j).copy_from(&e[j].cross(&(c[k] - jp[j])));
        }
    }
    for (iw, wheel) in sc.wheels.iter().enumerate() {
        let r = 6 * (nb + iw);
        n_i.fixed_view_mut::<3, 3>(r, 0).copy_from(&Matrix3::identity());
        n_i.fixed_view_mut::<3, 3>(r + 3, 3).copy_from(&Matrix3::identity());
        n_i.fixed_view_mut::<3, 1>(r, 6 + nj + iw).copy_from(&(c_ib * wheel.axis_b.into_inner()));
    }
    // Speeds nu^I for the derivative terms.
    let mut nu_i = DVector::zeros(ndof);
    nu_i.fixed_rows_mut::<3>(0).copy_from(&w0);
    nu_i.fixed_rows_mut::<3>(3).copy_from(&v0);
    for j in 0..nj {
        nu_i[6 + j] = state.theta_dot[j];
    }
    for w in 0..nw {
        nu_i[6 + nj + w] = state.wheel_speed[w];
    }
    let t_i = &n_i * &nu_i;
    let vel = |k: usize| Vector3::new(t_i[6 * k + 3], t_i[6 * k + 4], t_i[6 * k + 5]);
    for k in 1..nb {
        let r = 6 * k;
        // E3: -(rdot_k)^x in the omega_0 column, rdot_k = v_k - v_0.
        n_i_dot.fixed_view_mut::<3, 3>(r + 3, 0).copy_from(&(-skew(&(vel(k) - v0))));
        for j in path(k) {
            let e_dot = omega[sc.joint(j).parent].cross(&e[j]);
            // Velocity of the joint point J_j, a point fixed in body j.
            let v_joint = vel(j) - omega[j].cross(&(c[j] - jp[j]));
            n_i_dot.fixed_view_mut::<3, 1>(r, 5 + j).copy_from(&e_dot);
            let lin = e_dot.cross(&(c[k] - jp[j])) + e[j].cross(&(vel(k) - v_joint));
            n_i_dot.fixed_view_mut::<3, 1>(r + 3, 5 + j).copy_from(&lin);
        }
    }
    for (iw, wheel) in sc.wheels.iter().enumerate() {
        let r = 6 * (nb + iw);
        n_i_dot.fixed_view_mut::<3, 1>(r, 6 + nj + iw).copy_from(&w0.cross(&(c_ib * wheel.axis_b.into_inner())));
    }

    // N = N^I D with D = blockdiag(C_IB, 1, ...); Ndot = N^I_dot D + N^I D_dot,
    // D_dot = blockdiag(C_IB omega_b^x, 0, ...).
    let mut d = DMatrix::identity(ndof, ndof);
    d.fixed_view_mut::<3, 3>(0, 0).copy_from(&c_ib);
    let mut d_dot = DMatrix::zeros(ndof, ndof);
    d_dot.fixed_view_mut::<3, 3>(0, 0).copy_from(&(c_ib * skew(&state.omega_b)));
    let n = &n_i * &d;
    let n_dot = &n_i_dot * &d + &n_i * &d_dot;

    // M and W (Eqs. 4-5), inertial components.
    let mut m = DMatrix::zeros(nrow, nrow);
    let mut w = DMatrix::zeros(nrow, nrow);
    let mut bus_inertia = sc.bodies[0].inertia_kg_m2;
    for wheel in &sc.wheels {
        let a = wheel.axis_b.into_inner();
        bus_inertia -= a * a.transpose() * wheel.spin_inertia_kg_m2;
    }
    for k in 0..nb + nw {
        let r = 6 * k;
        let (inertia_b, mass, om) = if k < nb {
            let i_b = if k == 0 { bus_inertia } else { poses.bodies[k].inertia_b_kg_m2 };
            (i_b, sc.bodies[k].mass_kg, omega[k])
        } else {
            let wheel = &sc.wheels[k - nb];
            let a = wheel.axis_b.into_inner();
            (a * a.transpose() * wheel.spin_inertia_kg_m2, 0.0, w0 + c_ib * a * state.wheel_speed[k - nb])
        };
        m.fixed_view_mut::<3, 3>(r, r).copy_from(&(c_ib * inertia_b * c_ib.transpose()));
        m.fixed_view_mut::<3, 3>(r + 3, r + 3).copy_from(&(Matrix3::identity() * mass));
        w.fixed_view_mut::<3, 3>(r, r).copy_from(&skew(&om));
    }

    // Applied wrenches w_A (torque about each CoM; force), inertial.
    let mut w_a = DVector::zeros(nrow);
    let mut add = |k: usize, tau: Vector3<f64>, f: Vector3<f64>| {
        let mut t = w_a.fixed_rows_mut::<3>(6 * k);
        t += tau;
        let mut ff = w_a.fixed_rows_mut::<3>(6 * k + 3);
        ff += f;
    };
    add(0, c_ib * loads.torque_b, c_ib * loads.force_b);
    for k in 1..nb {
        // Motor torque plus the joint's own spring-damper (a flexible hinge).
        let tau = e[k] * (loads.joint_torque[k - 1] + sc.joint(k).spring_torque_nm(state.theta[k - 1], state.theta_dot[k - 1]));
        add(k, tau, Vector3::zeros());
        // The reaction on the parent is a pure couple, the same about any point.
        add(sc.joint(k).parent, -tau, Vector3::zeros());
        if let Some(t) = loads.body_torque_b.get(k - 1) {
            add(k, c_ib * t, Vector3::zeros());
        }
        if let Some(f) = loads.body_force_b.get(k - 1) {
            add(k, Vector3::zeros(), c_ib * f);
        }
    }
    for (iw, wheel) in sc.wheels.iter().enumerate() {
        let tau = c_ib * wheel.axis_b.into_inner() * loads.wheel_torque[iw];
        add(nb + iw, tau, Vector3::zeros());
        add(0, -tau, Vector3::zeros());
    }

    let nu = {
        let mut nu = nu_i.clone();
        nu.fixed_rows_mut::<3>(0).copy_from(&state.omega_b);
        nu
    };
    let nt = n.transpose();
    let h = &nt * &m * &n;
    let c_nu = &nt * (&m * (&n_dot * &nu) + &w * &m * (&n * &nu));
    let t = &nt * w_a;
    NocTerms { n, n_dot, h, c_nu, t }
}
