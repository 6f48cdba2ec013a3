//! System momentum and kinetic energy: the invariants of torque-free motion.

use heliotrope_model::attitude::dcm_from_quat;
use nalgebra::Vector3;

use crate::forward::Multibody;
use crate::state::State;

/// Momentum and energy of the whole craft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Momentum {
    /// Angular momentum about the system CoM, inertial components [N m s].
    pub h_sys_i: Vector3<f64>,
    /// Linear momentum, inertial [kg m/s].
    pub p_sys_i: Vector3<f64>,
    /// Kinetic energy [J].
    pub kinetic_energy: f64,
}

/// Sums body and rotor contributions at `state`.
pub fn momentum(mb: &mut Multibody, state: &State) -> Momentum {
    let sc = mb.spacecraft().clone();
    let poses = heliotrope_model::Poses::at(&sc, &state.theta);
    let c_bi = dcm_from_quat(&state.q_bi);
    let v0_b = c_bi * state.v_i;
    let mass = sc.total_mass_kg();
    let com = sc.bodies.iter().zip(&poses.bodies).map(|(b, p)| p.com_b_m * b.mass_kg).sum::<Vector3<f64>>() / mass;
    let nb = sc.bodies.len();
    let mut omega = vec![state.omega_b; nb];
    let mut vel = vec![v0_b; nb];
    let (mut h, mut p, mut ke) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    for k in 0..nb {
        let pose = &poses.bodies[k];
        if k > 0 {
            let j = sc.joint(k).parent;
            let pp = &poses.bodies[j];
            omega[k] = omega[j] + pose.axis_b * state.theta_dot[k - 1];
            // Transport through the joint point, which is fixed in parent and child.
            let v_joint = vel[j] + omega[j].cross(&(pose.joint_b_m - pp.com_b_m));
            vel[k] = v_joint + omega[k].cross(&(pose.com_b_m - pose.joint_b_m));
        }
        let m = sc.bodies[k].mass_kg;
        let iw = pose.inertia_b_kg_m2 * omega[k];
        h += iw + (pose.com_b_m - com).cross(&vel[k]) * m;
        p += vel[k] * m;
        ke += 0.5 * (omega[k].dot(&iw) + m * vel[k].norm_squared());
    }
    for (iw, wheel) in sc.wheels.iter().enumerate() {
        // The rotor's transverse inertia is in the bus; its axial momentum is its own.
        let e = wheel.axis_b.into_inner();
        let spin = e.dot(&state.omega_b) + state.wheel_speed[iw];
        let j = wheel.spin_inertia_kg_m2;
        h += e * (j * (spin - e.dot(&state.omega_b)));
        ke += 0.5 * j * (spin * spin - e.dot(&state.omega_b).powi(2));
    }
    let c_ib = c_bi.transpose();
    Momentum { h_sys_i: c_ib * h, p_sys_i: c_ib * p, kinetic_energy: ke }
}
