//! Configuration-level kinematics: where every body is, in the bus frame B,
//! for given joint angles.

use nalgebra::{Matrix3, Vector3};

use crate::attitude::frame_rotation;
use crate::spacecraft::Spacecraft;

/// One body's placement, all components in the bus frame B, positions from the bus CoM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyPose {
    /// DCM mapping this body's frame components to B (`C_BK`).
    pub c_bk: Matrix3<f64>,
    /// Unit joint axis in B (zero for the bus) [-].
    pub axis_b: Vector3<f64>,
    /// Joint point (this body's frame origin) from the bus CoM, in B [m]; zero for the bus.
    pub joint_b_m: Vector3<f64>,
    /// Centre of mass from the bus CoM, in B [m].
    pub com_b_m: Vector3<f64>,
    /// Inertia about the body's own CoM, in B [kg m^2].
    pub inertia_b_kg_m2: Matrix3<f64>,
}

impl Default for BodyPose {
    fn default() -> Self {
        BodyPose {
            c_bk: Matrix3::identity(),
            axis_b: Vector3::zeros(),
            joint_b_m: Vector3::zeros(),
            com_b_m: Vector3::zeros(),
            inertia_b_kg_m2: Matrix3::zeros(),
        }
    }
}

/// Poses of all bodies, preallocated once per spacecraft and refreshed in place.
#[derive(Debug, Clone)]
pub struct Poses {
    pub bodies: Vec<BodyPose>,
}

impl Poses {
    pub fn new(sc: &Spacecraft) -> Self {
        let mut p = Poses { bodies: vec![BodyPose::default(); sc.bodies.len()] };
        p.bodies[0].inertia_b_kg_m2 = sc.bodies[0].inertia_kg_m2;
        p
    }

    /// Recomputes every pose for joint angles `theta_rad` (one per appendage, body order).
    /// Parents come before children, so one forward sweep suffices.
    pub fn update(&mut self, sc: &Spacecraft, theta_rad: &[f64]) {
        debug_assert_eq!(theta_rad.len(), sc.n_joints());
        for k in 1..sc.bodies.len() {
            let body = &sc.bodies[k];
            let j = sc.joint(k);
            let parent = self.bodies[j.parent];
            // Child frame = parent frame rotated by +theta: C_KP = R(e, theta), C_BK = C_BP C_KP^T.
            let c_bk = parent.c_bk * frame_rotation(&j.axis, theta_rad[k - 1]).transpose();
            let joint_b = parent.joint_b_m + parent.c_bk * j.position_m;
            self.bodies[k] = BodyPose {
                c_bk,
                axis_b: parent.c_bk * j.axis.into_inner(),
                joint_b_m: joint_b,
                com_b_m: joint_b + c_bk * j.child_com_m,
                inertia_b_kg_m2: c_bk * body.inertia_kg_m2 * c_bk.transpose(),
            };
        }
    }

    /// Convenience: poses for `theta_rad` in a fresh buffer.
    pub fn at(sc: &Spacecraft, theta_rad: &[f64]) -> Self {
        let mut p = Poses::new(sc);
        p.update(sc, theta_rad);
        p
    }
}
