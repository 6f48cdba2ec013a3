//! Applied loads for one dynamics evaluation.

use heliotrope_model::Spacecraft;
use nalgebra::Vector3;

/// Applied (non-constraint) loads. Joint torque `tau_j > 0` acts on appendage
/// j about +e_j with the reaction on its parent; wheel torque acts on the rotor
/// about its spin axis with the reaction on the bus.
#[derive(Debug, PartialEq)]
pub struct Loads {
    /// External torque on the bus about the bus CoM, in B [N m].
    pub torque_b: Vector3<f64>,
    /// External force on the bus at its CoM, in B [N].
    pub force_b: Vector3<f64>,
    /// Joint motor torques, body order without the bus [N m].
    pub joint_torque: Vec<f64>,
    /// Wheel motor torques, wheel order [N m].
    pub wheel_torque: Vec<f64>,
    /// External torque on each appendage about its own CoM, in B, body order
    /// without the bus [N m]. Empty means none.
    pub body_torque_b: Vec<Vector3<f64>>,
    /// External force on each appendage at its own CoM, in B [N]. Empty means none.
    pub body_force_b: Vec<Vector3<f64>>,
    /// Joints whose acceleration is prescribed (a drive stiff enough to
    /// follow its profile exactly), body order without the bus [rad/s^2];
    /// `None` leaves the joint free under `joint_torque`. Empty means all
    /// free. A prescribed joint's `joint_torque` is ignored: the drive torque
    /// it takes is returned in [`crate::Accelerations::joint_torque`].
    pub prescribed_theta_ddot: Vec<Option<f64>>,
}

impl Clone for Loads {
    fn clone(&self) -> Self {
        Loads {
            torque_b: self.torque_b,
            force_b: self.force_b,
            joint_torque: self.joint_torque.clone(),
            wheel_torque: self.wheel_torque.clone(),
            body_torque_b: self.body_torque_b.clone(),
            body_force_b: self.body_force_b.clone(),
            prescribed_theta_ddot: self.prescribed_theta_ddot.clone(),
        }
    }

    /// Reuses `self`'s vectors (the integrator copies the loads every step).
    fn clone_from(&mut self, source: &Self) {
        self.torque_b = source.torque_b;
        self.force_b = source.force_b;
        self.joint_torque.clone_from(&source.joint_torque);
        self.wheel_torque.clone_from(&source.wheel_torque);
        self.body_torque_b.clone_from(&source.body_torque_b);
        self.body_force_b.clone_from(&source.body_force_b);
        self.prescribed_theta_ddot.clone_from(&source.prescribed_theta_ddot);
    }
}

impl Loads {
    /// No loads at all.
    pub fn zero(sc: &Spacecraft) -> Self {
        Loads {
            torque_b: Vector3::zeros(),
            force_b: Vector3::zeros(),
            joint_torque: vec![0.0; sc.n_joints()],
            wheel_torque: vec![0.0; sc.n_wheels()],
            body_torque_b: Vec::new(),
            body_force_b: Vec::new(),
            prescribed_theta_ddot: Vec::new(),
        }
    }

    /// Checks the vector lengths against `sc`; names the first mismatch.
    pub fn check_shape(&self, sc: &Spacecraft) -> Result<(), String> {
        let (n, w) = (sc.n_joints(), sc.n_wheels());
        if self.joint_torque.len() != n {
            return Err(format!("joint_torque: expected {n} values, found {}", self.joint_torque.len()));
        }
        if self.wheel_torque.len() != w {
            return Err(format!("wheel_torque: expected {w} values, found {}", self.wheel_torque.len()));
        }
        for (name, len) in [("body_torque_b", self.body_torque_b.len()), ("body_force_b", self.body_force_b.len()), ("prescribed_theta_ddot", self.prescribed_theta_ddot.len())] {
            if len != 0 && len != n {
                return Err(format!("{name}: expected 0 or {n} entries, found {len}"));
            }
        }
        Ok(())
    }
}
