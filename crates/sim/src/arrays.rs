//! Which truth bodies and joints make up each solar array the flight
//! software knows.
//!
//! The flight software's nominal craft (`[fsw_spacecraft]`) names its
//! appendages; each is a driven array whose drive joint is the truth
//! appendage of the same name. The truth may model the array in more
//! detail: a chain of flexible hinges (joints with a spring) outboard of the
//! drive joint carries the panel, whose +Z face holds the cells. Truth
//! joints without a counterpart (those hinges) are invisible to the flight
//! software: no encoder reads them, no command moves them.

use heliotrope_model::Spacecraft;

/// One array as the truth models it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayBodies {
    pub name: String,
    /// Truth joint index (appendage order) of the drive joint.
    pub drive_joint: usize,
    /// Truth joint indices of the flexible hinges from the drive outward.
    pub flex_joints: Vec<usize>,
    /// Truth body index carrying the power face (the outermost panel).
    pub panel_body: usize,
}

/// The arrays, in the flight software's appendage order.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrays {
    pub arrays: Vec<ArrayBodies>,
    /// For each truth joint, the flight-software appendage it is the drive joint of.
    pub fsw_joint_of: Vec<Option<usize>>,
}

impl Arrays {
    /// Matches `fsw` appendages to `truth` ones by name; `Err` names the first that has no match.
    pub fn new(truth: &Spacecraft, fsw: &Spacecraft) -> Result<Self, String> {
        let mut fsw_joint_of = vec![None; truth.n_joints()];
        let mut arrays = Vec::with_capacity(fsw.n_joints());
        for (j, body) in fsw.bodies.iter().skip(1).enumerate() {
            let k = truth.bodies.iter().position(|b| b.name == body.name && b.joint.is_some()).ok_or_else(|| format!("appendage '{}' is not an appendage of [spacecraft]", body.name))?;
            fsw_joint_of[k - 1] = Some(j);
            let (mut panel, mut flex) = (k, Vec::new());
            // Follow the single flexible child, if any, outward.
            loop {
                let mut children = (panel + 1..truth.bodies.len()).filter(|&c| truth.joint(c).parent == panel);
                match (children.next(), children.next()) {
                    (Some(c), None) if truth.joint(c).is_flexible() => {
                        flex.push(c - 1);
                        panel = c;
                    }
                    _ => break,
                }
            }
            arrays.push(ArrayBodies { name: body.name.clone(), drive_joint: k - 1, flex_joints: flex, panel_body: panel });
        }
        Ok(Arrays { arrays, fsw_joint_of })
    }

    pub fn len(&self) -> usize {
        self.arrays.len()
    }

    pub fn is_empty(&self) -> bool {
        self.arrays.is_empty()
    }

    /// Total flexible deflection of array `a` (sum of its hinge angles from rest) [rad].
    pub fn flex_deflection_rad(&self, a: usize, truth: &Spacecraft, theta: &[f64]) -> f64 {
        self.arrays[a].flex_joints.iter().map(|&j| theta[j] - truth.joint(j + 1).rest_angle_rad).sum()
    }
}
