//! Lumped mass properties of the articulated craft (paper Eq. 26).

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::Poses;
use crate::spacecraft::Spacecraft;

/// The craft lumped into one rigid body at its current joint angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumpedInertia {
    /// I_sys about the system CoM, in the bus frame [kg m^2].
    pub inertia_b_kg_m2: Matrix3<f64>,
    /// System CoM from the bus CoM, in the bus frame [m].
    pub com_b_m: Vector3<f64>,
    pub mass_kg: f64,
}

/// Eq. 26: each body's inertia rotated into B and shifted to the system CoM
/// with the parallel-axis theorem, then summed. Wheel rotors are part of the bus.
pub fn lumped_inertia(sc: &Spacecraft, poses: &Poses) -> LumpedInertia {
    let mass: f64 = sc.total_mass_kg();
    let com = sc.bodies.iter().zip(&poses.bodies).map(|(b, p)| p.com_b_m * b.mass_kg).sum::<Vector3<f64>>() / mass;
    let inertia = sc
        .bodies
        .iter()
        .zip(&poses.bodies)
        .map(|(b, p)| {
            let d = p.com_b_m - com;
            p.inertia_b_kg_m2 + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass_kg
        })
        .sum();
    LumpedInertia { inertia_b_kg_m2: inertia, com_b_m: com, mass_kg: mass }
}
