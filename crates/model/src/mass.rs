//! Lumped mass properties of the articulated craft (paper Eq. 26).

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::Poses;
use crate::spacecraft::{Plate, Spacecraft};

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

impl Spacecraft {
    /// The same craft with every flexible hinge (a joint with a spring or a
    /// damper) frozen at its rest angle: each flexible body merged into its
    /// parent (mass, CoM, inertia by the parallel-axis theorem; plates carried
    /// over), outermost first. The model a flight software that ignores the
    /// panels' flexibility would carry. Errors if a flexible body with a
    /// non-zero rest angle has children of its own (their frames could not be
    /// re-expressed as joints of the parent).
    pub fn rigidized(&self) -> Result<Spacecraft, String> {
        let mut sc = self.clone();
        while let Some(k) = (1..sc.bodies.len()).rev().find(|&k| sc.joint(k).is_flexible()) {
            merge_into_parent(&mut sc, k)?;
        }
        Ok(sc)
    }
}

/// Merges body `k` (a child) into its parent, frozen at its rest angle.
fn merge_into_parent(sc: &mut Spacecraft, k: usize) -> Result<(), String> {
    let joint = sc.joint(k).clone();
    let p = joint.parent;
    let has_children = (k + 1..sc.bodies.len()).any(|c| sc.joint(c).parent == k);
    if has_children && joint.rest_angle_rad != 0.0 {
        return Err(format!("body '{}': a flexible body with children must rest at 0 to be frozen", sc.bodies[k].name));
    }
    // Child frame components to parent frame components at rest: C_PK = R(e, rest)^T.
    let c_pk = crate::attitude::frame_rotation(&joint.axis, joint.rest_angle_rad).transpose();
    let child = sc.bodies.remove(k);
    let com_child_p = joint.position_m + c_pk * joint.child_com_m;
    let parent_com_p = sc.bodies[p].joint.as_ref().map_or(Vector3::zeros(), |j| j.child_com_m);
    let (mp, mc) = (sc.bodies[p].mass_kg, child.mass_kg);
    let m = mp + mc;
    let com = (parent_com_p * mp + com_child_p * mc) / m;
    let shift = |i: &Matrix3<f64>, d: Vector3<f64>, mass: f64| i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass;
    let inertia = shift(&sc.bodies[p].inertia_kg_m2, parent_com_p - com, mp) + shift(&(c_pk * child.inertia_kg_m2 * c_pk.transpose()), com_child_p - com, mc);
    let plates: Vec<Plate> = child
        .plates
        .iter()
        .map(|pl| Plate { normal: nalgebra::Unit::new_normalize(c_pk * pl.normal.into_inner()), center_m: joint.position_m + c_pk * pl.center_m, ..pl.clone() })
        .collect();
    let parent = &mut sc.bodies[p];
    parent.mass_kg = m;
    parent.inertia_kg_m2 = inertia;
    parent.plates.extend(plates);
    match parent.joint.as_mut() {
        Some(j) => j.child_com_m = com,
        None => {
            // The bus frame's origin is the bus CoM: its children's joints move with it.
            for b in sc.bodies.iter_mut().skip(1) {
                if let Some(j) = b.joint.as_mut().filter(|j| j.parent == 0) {
                    j.position_m -= com;
                }
            }
            for pl in sc.bodies[0].plates.iter_mut() {
                pl.center_m -= com;
            }
        }
    }
    // Re-parent the merged body's children and renumber the later parents.
    for b in sc.bodies.iter_mut().skip(1) {
        let j = b.joint.as_mut().expect("appendages have joints");
        if j.parent == k {
            j.parent = p;
            j.position_m = joint.position_m + c_pk * j.position_m - if p == 0 { com } else { Vector3::zeros() };
            j.axis = nalgebra::Unit::new_normalize(c_pk * j.axis.into_inner());
        } else if j.parent > k {
            j.parent -= 1;
        }
    }
    Ok(())
}
