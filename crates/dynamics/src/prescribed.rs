//! RK4 of the craft over a step in which every joint's motion is given
//! (`theta_ddot = a + b t` and the end state: a [`JointMotion`], as
//! [`crate::substep`] summarises it), in momentum form.
//!
//! With the joints prescribed, the free speeds are the bus rate, the bus CoM
//! velocity and the rotor spins, and each follows from a momentum that only
//! the external loads change (joint and wheel torques are internal):
//! * the angular momentum about the system CoM, inertial: `H_I' = C_IB tau`,
//!   `tau` the loads' moment about the system CoM;
//! * each rotor's axial momentum: `h_w' = tau_w`, its motor torque (so `h_w`
//!   is linear in time over the step);
//! * the linear momentum: `P_I' = C_IB F`, `F` the loads' resultant.
//!
//! RK4 integrates `(q_bi, H_I, r_i, P_I)`, the joints and `h_w` taken exactly
//! at each stage time, and the speeds come from the [`MomentumMap`] of the
//! joint angles there: `omega_b = K^-1 (C_BI H_I - sum_j c_j theta_dot_j -
//! sum_w e_w h_w)`, `v_b = (C_BI P_I + s x omega_b - sum_j l_j theta_dot_j) / M`.
//! It is the motion [`crate::integrate::Rk4::step_profiled`] integrates from
//! the accelerations, with less work per step: the map depends on the joint
//! angles alone, so the two mid-step stages share one (three maps a step and
//! no velocity-product or wrench sweeps), and with no external load the
//! momenta stay constant to rounding whatever the joints and rotors do.

use heliotrope_model::attitude::{dcm_from_quat, quat_rate};
use nalgebra::{Matrix3, Vector3, Vector4};

use crate::forward::{DynamicsError, MomentumMap, Multibody};
use crate::loads::Loads;
use crate::substep::JointMotion;

/// The integrated variables: attitude, angular momentum about the system CoM
/// (inertial) [N m s], bus CoM position (inertial) [m], linear momentum (inertial) [kg m/s].
#[derive(Debug, Clone, Copy)]
struct Momenta {
    q_bi: Vector4<f64>,
    h_i: Vector3<f64>,
    r_i: Vector3<f64>,
    p_i: Vector3<f64>,
}

impl Momenta {
    fn add(&self, d: &Momenta, h: f64) -> Momenta {
        Momenta { q_bi: self.q_bi + d.q_bi * h, h_i: self.h_i + d.h_i * h, r_i: self.r_i + d.r_i * h, p_i: self.p_i + d.p_i * h }
    }
}

/// The craft at one stage time: its momentum map, joint rates, rotor momenta,
/// the momenta of the joints' and rotors' own motion (`sum_j c_j theta_dot_j +
/// sum_w e_w h_w`, `sum_j l_j theta_dot_j`) and the loads' moment about the
/// system CoM and resultant, in B.
#[derive(Debug, Clone)]
struct Stage {
    map: MomentumMap,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    h_w: Vec<f64>,
    own_angular_b: Vector3<f64>,
    own_linear_b: Vector3<f64>,
    torque_b: Vector3<f64>,
    force_b: Vector3<f64>,
}

/// Fixed-step RK4 in momentum form with every joint prescribed, with
/// preallocated stages.
#[derive(Debug, Clone)]
pub struct PrescribedRk4 {
    /// The step's start, middle and end.
    stages: [Stage; 3],
    wheel_axis_b: Vec<Vector3<f64>>,
    wheel_inertia_kg_m2: Vec<f64>,
    /// Rotor axial momenta at the step's start [N m s].
    h_w0: Vec<f64>,
}

impl PrescribedRk4 {
    pub fn new(mb: &Multibody) -> Self {
        let sc = mb.spacecraft();
        let (n, nw) = (sc.n_joints(), sc.n_wheels());
        let stage = Stage { map: MomentumMap::new(sc), theta: vec![0.0; n], theta_dot: vec![0.0; n], h_w: vec![0.0; nw], own_angular_b: Vector3::zeros(), own_linear_b: Vector3::zeros(), torque_b: Vector3::zeros(), force_b: Vector3::zeros() };
        PrescribedRk4 {
            stages: [stage.clone(), stage.clone(), stage],
            wheel_axis_b: sc.wheels.iter().map(|w| w.axis_b.into_inner()).collect(),
            wheel_inertia_kg_m2: sc.wheels.iter().map(|w| w.spin_inertia_kg_m2).collect(),
            h_w0: vec![0.0; nw],
        }
    }

    /// Advances the packed state `y` ([`crate::State::pack`]) by `dt_s` under
    /// constant `loads`, joint `j` on `motions[j]` (from `y`'s angle and rate,
    /// `theta_ddot = a + b t` with t from the step's start, to its end state,
    /// which the step takes as given); `loads.joint_torque` and
    /// `loads.prescribed_theta_ddot` are not used. Renormalises the quaternion.
    pub fn step(&mut self, mb: &mut Multibody, loads: &Loads, motions: &[JointMotion], y: &mut [f64], dt_s: f64) -> Result<(), DynamicsError> {
        let n = motions.len();
        let nw = self.wheel_axis_b.len();
        let q0 = Vector4::new(y[0], y[1], y[2], y[3]);
        let omega0 = Vector3::new(y[4], y[5], y[6]);
        let r0 = Vector3::new(y[7], y[8], y[9]);
        let v0 = Vector3::new(y[10], y[11], y[12]);
        let (theta0, rest) = y[13..].split_at(n);
        let (theta_dot0, spin0) = rest.split_at(n);
        // Rotor axial momenta at the start, then linear in time under the motor torques.
        for (h, ((j, e), spin)) in self.h_w0.iter_mut().zip(self.wheel_inertia_kg_m2.iter().zip(&self.wheel_axis_b).zip(spin0)) {
            *h = j * (e.dot(&omega0) + spin);
        }
        for (i, (stage, t)) in self.stages.iter_mut().zip([0.0, 0.5 * dt_s, dt_s]).enumerate() {
            for (j, m) in motions.iter().enumerate() {
                (stage.theta[j], stage.theta_dot[j]) = match i {
                    0 => (theta0[j], theta_dot0[j]),
                    1 => (theta0[j] + t * (theta_dot0[j] + t * (0.5 * m.a + t * m.b / 6.0)), theta_dot0[j] + t * (m.a + 0.5 * m.b * t)),
                    _ => (m.theta_rad, m.theta_dot_rad_s),
                };
            }
            for w in 0..nw {
                stage.h_w[w] = self.h_w0[w] + loads.wheel_torque[w] * t;
            }
            mb.momentum_map_into(&stage.theta, &mut stage.map)?;
            let joints: Vector3<f64> = stage.map.angular.iter().zip(&stage.theta_dot).map(|(c, td)| c * *td).sum();
            stage.own_angular_b = joints + self.wheel_axis_b.iter().zip(&stage.h_w).map(|(e, h)| e * *h).sum::<Vector3<f64>>();
            stage.own_linear_b = stage.map.linear.iter().zip(&stage.theta_dot).map(|(l, td)| l * *td).sum();
            (stage.torque_b, stage.force_b) = resultant_about_com(&stage.map, loads);
        }
        let c_bi0 = dcm_from_quat(&(q0 / q0.norm()));
        let s = &self.stages[0];
        let h_b0 = s.map.k_b() * omega0 + s.own_angular_b;
        let p_b0 = c_bi0 * v0 * s.map.mass_kg - s.map.first_moment_b.cross(&omega0) + s.own_linear_b;
        let z0 = Momenta { q_bi: q0, h_i: c_bi0.transpose() * h_b0, r_i: r0, p_i: c_bi0.transpose() * p_b0 };
        let k1 = self.derivative(&z0, 0);
        let k2 = self.derivative(&z0.add(&k1, 0.5 * dt_s), 1);
        let k3 = self.derivative(&z0.add(&k2, 0.5 * dt_s), 1);
        let k4 = self.derivative(&z0.add(&k3, dt_s), 2);
        let sum = Momenta { q_bi: k1.q_bi + (k2.q_bi + k3.q_bi) * 2.0 + k4.q_bi, h_i: k1.h_i + (k2.h_i + k3.h_i) * 2.0 + k4.h_i, r_i: k1.r_i + (k2.r_i + k3.r_i) * 2.0 + k4.r_i, p_i: k1.p_i + (k2.p_i + k3.p_i) * 2.0 + k4.p_i };
        let mut z1 = z0.add(&sum, dt_s / 6.0);
        z1.q_bi /= z1.q_bi.norm();
        let end = &self.stages[2];
        let c_bi1 = dcm_from_quat(&z1.q_bi);
        let (omega1, v_b1) = self.speeds(end, &c_bi1, &z1);
        y[0..4].copy_from_slice(z1.q_bi.as_slice());
        y[4..7].copy_from_slice(omega1.as_slice());
        y[7..10].copy_from_slice(z1.r_i.as_slice());
        y[10..13].copy_from_slice((c_bi1.transpose() * v_b1).as_slice());
        y[13..13 + n].copy_from_slice(&end.theta);
        y[13 + n..13 + 2 * n].copy_from_slice(&end.theta_dot);
        for w in 0..nw {
            y[13 + 2 * n + w] = end.h_w[w] / self.wheel_inertia_kg_m2[w] - self.wheel_axis_b[w].dot(&omega1);
        }
        Ok(())
    }

    /// Bus rate and bus CoM velocity in B for the momenta `z` at stage `s`.
    fn speeds(&self, s: &Stage, c_bi: &Matrix3<f64>, z: &Momenta) -> (Vector3<f64>, Vector3<f64>) {
        let omega = s.map.solve_k(&(c_bi * z.h_i - s.own_angular_b));
        let v_b = (c_bi * z.p_i + s.map.first_moment_b.cross(&omega) - s.own_linear_b) / s.map.mass_kg;
        (omega, v_b)
    }

    fn derivative(&self, z: &Momenta, stage: usize) -> Momenta {
        let s = &self.stages[stage];
        let c_bi = dcm_from_quat(&(z.q_bi / z.q_bi.norm()));
        let (omega, v_b) = self.speeds(s, &c_bi, z);
        let c_ib = c_bi.transpose();
        // The kinematics use the raw quaternion, for a smooth vector field (as `integrate::derivative`).
        Momenta { q_bi: quat_rate(&z.q_bi, &omega), h_i: c_ib * s.torque_b, r_i: c_ib * v_b, p_i: c_ib * s.force_b }
    }
}

/// The loads' moment about the system CoM and their resultant, B [N m, N]:
/// each body's torque, and its force applied at its CoM.
fn resultant_about_com(map: &MomentumMap, loads: &Loads) -> (Vector3<f64>, Vector3<f64>) {
    let com = map.first_moment_b / map.mass_kg;
    let mut torque = loads.torque_b + (map.com_b_m[0] - com).cross(&loads.force_b);
    let mut force = loads.force_b;
    for (k, r) in map.com_b_m.iter().enumerate().skip(1) {
        if let Some(t) = loads.body_torque_b.get(k - 1) {
            torque += t;
        }
        if let Some(f) = loads.body_force_b.get(k - 1) {
            torque += (r - com).cross(f);
            force += f;
        }
    }
    (torque, force)
}
