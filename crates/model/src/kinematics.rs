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
            // Child frame = parent frame rotated by +theta: C_KP = R(e, theta), C_BK = C_BP C_KP^T.
            let c_pk = frame_rotation(&j.axis, theta_rad[k - 1]).transpose();
            let (c_bk, axis_b, joint_b) = if j.parent == 0 {
                // The bus frame is B and its origin the bus CoM: C_BP = 1.
                (c_pk, j.axis.into_inner(), j.position_m)
            } else {
                let parent = &self.bodies[j.parent];
                (parent.c_bk * c_pk, parent.c_bk * j.axis.into_inner(), parent.joint_b_m + parent.c_bk * j.position_m)
            };
            self.bodies[k] = BodyPose { c_bk, axis_b, joint_b_m: joint_b, com_b_m: joint_b + c_bk * j.child_com_m, inertia_b_kg_m2: rotate_symmetric(&c_bk, &body.inertia_kg_m2) };
        }
    }

    /// Convenience: poses for `theta_rad` in a fresh buffer.
    pub fn at(sc: &Spacecraft, theta_rad: &[f64]) -> Self {
        let mut p = Poses::new(sc);
        p.update(sc, theta_rad);
        p
    }
}

/// `C A C^T` for a symmetric `A`: the upper triangle computed, the lower mirrored.
#[inline]
fn rotate_symmetric(c: &Matrix3<f64>, a: &Matrix3<f64>) -> Matrix3<f64> {
    let ca = c * a;
    let e = |r: usize, k: usize| ca[(r, 0)] * c[(k, 0)] + ca[(r, 1)] * c[(k, 1)] + ca[(r, 2)] * c[(k, 2)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The poses equal the plain chain `C_BK = C_BP R^T`, `I_B = C_BK I C_BK^T`
    /// (a three-level tree with tilted axes, at a spread of angles).
    #[test]
    fn poses_are_the_chained_rotations() {
        let path = format!("{}/../../examples/spacecraft/deep_tree.toml", env!("CARGO_MANIFEST_DIR"));
        let sc = Spacecraft::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let mut poses = Poses::new(&sc);
        for i in 0..50 {
            let theta: Vec<f64> = (0..sc.n_joints()).map(|j| 0.37 * i as f64 - 1.9 * j as f64).collect();
            poses.update(&sc, &theta);
            for k in 1..sc.bodies.len() {
                let j = sc.joint(k);
                let p = &poses.bodies[j.parent];
                let c_bk = p.c_bk * frame_rotation(&j.axis, theta[k - 1]).transpose();
                let b = &poses.bodies[k];
                assert!((b.c_bk - c_bk).amax() < 1e-15, "{k}");
                assert!((b.inertia_b_kg_m2 - c_bk * sc.bodies[k].inertia_kg_m2 * c_bk.transpose()).amax() < 1e-15 * sc.bodies[k].inertia_kg_m2.amax().max(1.0) * 4.0, "{k}");
                assert!((b.axis_b - p.c_bk * j.axis.into_inner()).amax() < 1e-15 && b.inertia_b_kg_m2 == b.inertia_b_kg_m2.transpose());
            }
        }
    }
}
