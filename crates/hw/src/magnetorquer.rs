//! Three body-aligned magnetorquer rods: dipole limit, quantisation,
//! residual dipole; torque `m x B`.

use heliotrope_model::config::{Fields, Problems};
use nalgebra::Vector3;

use crate::spec::{self, Range};

/// Magnetorquer parameters. Defaults are microsatellite torque-rod class:
/// 1 A m^2 per axis, 8-bit-class PWM resolution (0.005 A m^2), no residual dipole.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetorquerSpec {
    /// Dipole limit per axis (scalar or 3 values) [A m^2] (default 1.0).
    pub max_dipole_am2: Vector3<f64>,
    /// Dipole quantisation [A m^2]; 0 disables (default 0.005).
    pub quantization_am2: f64,
    /// Residual (uncommanded) spacecraft dipole, B [A m^2] (default zero).
    pub residual_dipole_am2: Vector3<f64>,
}

impl Default for MagnetorquerSpec {
    fn default() -> Self {
        MagnetorquerSpec { max_dipole_am2: Vector3::repeat(1.0), quantization_am2: 0.005, residual_dipole_am2: Vector3::zeros() }
    }
}

impl MagnetorquerSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = MagnetorquerSpec::default();
        MagnetorquerSpec {
            max_dipole_am2: spec::axes(t, "max_dipole_am2", d.max_dipole_am2, Range::Positive, errs),
            quantization_am2: spec::num(t, "quantization_am2", d.quantization_am2, Range::NonNegative, errs),
            residual_dipole_am2: spec::vec3(t, "residual_dipole_am2", d.residual_dipole_am2, errs),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Magnetorquers {
    spec: MagnetorquerSpec,
    dipole_am2: Vector3<f64>,
}

impl Magnetorquers {
    pub fn new(spec: MagnetorquerSpec) -> Self {
        Magnetorquers { spec, dipole_am2: Vector3::zeros() }
    }

    pub fn spec(&self) -> &MagnetorquerSpec {
        &self.spec
    }

    /// Applies a commanded dipole (clipped per axis, quantised); returns the
    /// commanded part of the actual dipole (without the residual).
    pub fn command(&mut self, m_cmd_b_am2: &Vector3<f64>) -> Vector3<f64> {
        let q = self.spec.quantization_am2;
        for i in 0..3 {
            let lim = self.spec.max_dipole_am2[i];
            let mut m = m_cmd_b_am2[i].clamp(-lim, lim);
            if q > 0.0 {
                m = ((m / q).round() * q).clamp(-lim, lim);
            }
            self.dipole_am2[i] = m;
        }
        self.dipole_am2
    }

    /// Commanded rod dipole now (what a magnetometer sees) [A m^2].
    pub fn rod_dipole_b_am2(&self) -> Vector3<f64> {
        self.dipole_am2
    }

    /// Whether any rod is driven.
    pub fn is_on(&self) -> bool {
        self.dipole_am2.iter().any(|m| *m != 0.0)
    }

    /// Total dipole, rods plus residual [A m^2].
    pub fn dipole_b_am2(&self) -> Vector3<f64> {
        self.dipole_am2 + self.spec.residual_dipole_am2
    }

    /// Torque on the bus `m x B` [N m] for the field `b_b_t` [T] in B.
    pub fn torque_b(&self, b_b_t: &Vector3<f64>) -> Vector3<f64> {
        self.dipole_b_am2().cross(b_b_t)
    }
}
