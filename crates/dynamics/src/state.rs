//! The multibody state and its flat packing for the integrators.

use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};

/// Full state of the craft. Angles are not wrapped.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Inertial-to-body quaternion, scalar last.
    pub q_bi: Vector4<f64>,
    /// Bus angular velocity relative to inertial, in B [rad/s].
    pub omega_b: Vector3<f64>,
    /// Bus CoM position, inertial [m].
    pub r_i: Vector3<f64>,
    /// Bus CoM velocity, inertial [m/s].
    pub v_i: Vector3<f64>,
    /// Joint angles, body order without the bus [rad].
    pub theta: Vec<f64>,
    /// Joint rates [rad/s].
    pub theta_dot: Vec<f64>,
    /// Rotor spin rates relative to the bus, wheel order [rad/s].
    pub wheel_speed: Vec<f64>,
}

impl State {
    /// Rest state: identity attitude, everything zero.
    pub fn rest(sc: &Spacecraft) -> Self {
        State {
            q_bi: Vector4::new(0.0, 0.0, 0.0, 1.0),
            omega_b: Vector3::zeros(),
            r_i: Vector3::zeros(),
            v_i: Vector3::zeros(),
            theta: vec![0.0; sc.n_joints()],
            theta_dot: vec![0.0; sc.n_joints()],
            wheel_speed: vec![0.0; sc.n_wheels()],
        }
    }

    /// Length of the packed vector: q(4) omega(3) r(3) v(3) theta(n) theta_dot(n) wheels(w).
    pub fn packed_len(sc: &Spacecraft) -> usize {
        13 + 2 * sc.n_joints() + sc.n_wheels()
    }

    pub fn pack(&self, out: &mut [f64]) {
        let n = self.theta.len();
        out[0..4].copy_from_slice(self.q_bi.as_slice());
        out[4..7].copy_from_slice(self.omega_b.as_slice());
        out[7..10].copy_from_slice(self.r_i.as_slice());
        out[10..13].copy_from_slice(self.v_i.as_slice());
        out[13..13 + n].copy_from_slice(&self.theta);
        out[13 + n..13 + 2 * n].copy_from_slice(&self.theta_dot);
        out[13 + 2 * n..].copy_from_slice(&self.wheel_speed);
    }

    /// Overwrites this state from a packed vector of the same shape.
    pub fn unpack_from(&mut self, y: &[f64]) {
        let n = self.theta.len();
        self.q_bi.copy_from_slice(&y[0..4]);
        self.omega_b.copy_from_slice(&y[4..7]);
        self.r_i.copy_from_slice(&y[7..10]);
        self.v_i.copy_from_slice(&y[10..13]);
        self.theta.copy_from_slice(&y[13..13 + n]);
        self.theta_dot.copy_from_slice(&y[13 + n..13 + 2 * n]);
        self.wheel_speed.copy_from_slice(&y[13 + 2 * n..]);
    }

    /// Checks that the vector lengths fit `sc`; names the first mismatch.
    pub fn check_shape(&self, sc: &Spacecraft) -> Result<(), String> {
        let (n, w) = (sc.n_joints(), sc.n_wheels());
        for (name, len, want) in [("theta", self.theta.len(), n), ("theta_dot", self.theta_dot.len(), n), ("wheel_speed", self.wheel_speed.len(), w)] {
            if len != want {
                return Err(format!("{name}: expected {want} values, found {len}"));
            }
        }
        Ok(())
    }
}
