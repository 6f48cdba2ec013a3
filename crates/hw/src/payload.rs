//! The payload's true line of sight: its design boresight turned by the
//! mounting error left after alignment. Pointing is judged on this axis;
//! the flight software points its own nominal axis (`[fsw.guidance]
//! payload_axis_b`).

use heliotrope_model::config::{Fields, Problems};
use nalgebra::Vector3;

use crate::spec;

/// `[hw.payload]`. Defaults: boresight +Z, no misalignment.
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadSpec {
    /// Design boresight in the bus frame (unit).
    pub boresight_b: Vector3<f64>,
    /// Mounting error as a small rotation in the bus frame [rad].
    pub misalignment_rad: Vector3<f64>,
}

impl Default for PayloadSpec {
    fn default() -> Self {
        PayloadSpec { boresight_b: Vector3::z(), misalignment_rad: Vector3::zeros() }
    }
}

impl PayloadSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = PayloadSpec::default();
        PayloadSpec {
            boresight_b: spec::direction(t, "boresight_b", d.boresight_b, errs).into_inner(),
            misalignment_rad: spec::vec3(t, "misalignment_rad", d.misalignment_rad, errs),
        }
    }

    /// The true line of sight in B (unit): the boresight turned by the misalignment (`v + phi x v` to first order).
    pub fn axis_b(&self) -> Vector3<f64> {
        let r = heliotrope_model::attitude::from_rotation_vector(&self.misalignment_rad);
        (heliotrope_model::attitude::dcm_from_quat(&r).transpose() * self.boresight_b).normalize()
    }
}
