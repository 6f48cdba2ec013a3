//! Align-constrain attitude: a body vector exactly on an inertial direction
//! (the payload on the line of sight), a second body vector as close as
//! possible to a second inertial direction (body +Y towards the Sun, so the
//! Sun lies in the arrays' joint-normal YZ plane).
//!
//! The construction is a two-vector triad, `C_BI = B T^T`, with body triad
//! `B = [p_b, n_b, p_b x n_b]`, `n_b = unit(p_b x s_b)` and the same
//! construction `T` from the inertial directions. `C_BI p_i = p_b` exactly
//! and the angle between `C_BI s_i` and `s_b` is `|angle(p_i, s_i) -
//! angle(p_b, s_b)|`, the smallest any attitude with `p_b` on `p_i` can reach.
//!
//! [`AlignConstrain::reference`] carries second-order jets of the inertial
//! directions through the construction, so the reference angular rate and
//! acceleration are the exact derivatives of the reference attitude.
//!
//! **Line of sight parallel to the Sun.** When `sin angle(p_i, s_i)` drops
//! below `sin(degenerate_angle)`, the triad normal `p x s` is blended smoothly
//! (C^2, a quintic "smootherstep" in `|p x s|^2`) with `p x f` for a fallback
//! direction `f` (the guidance uses the orbit normal, which is nearly
//! perpendicular to any Earth line of sight). The attitude, rate and
//! acceleration stay finite and continuous through the parallel case; inside
//! the blend zone the secondary objective is relaxed. Outside it the
//! construction is the pure align-constrain attitude.

use heliotrope_model::attitude::quat_from_dcm;
use heliotrope_model::attitude::least_aligned_axis;
use nalgebra::{Matrix3, Vector3, Vector4};

use crate::jet::{rates_from_dcm_jet, Jet1, Jet3};

/// Degenerate-geometry problems of the inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("{0} must be a non-zero finite vector")]
    ZeroVector(&'static str),
    #[error("primary_b and secondary_b are parallel: the roll about the primary axis is undefined")]
    BodyVectorsParallel,
}

/// A reference attitude with its angular rate and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeReference {
    /// Inertial-to-reference quaternion (scalar last); the reference frame R is the desired body frame.
    pub q_ri: Vector4<f64>,
    /// Angular velocity of R relative to inertial, in R [rad/s].
    pub omega_r_rad_s: Vector3<f64>,
    /// Its time derivative, in R [rad/s^2].
    pub omega_dot_r_rad_s2: Vector3<f64>,
}

impl AttitudeReference {
    /// A reference at rest.
    pub fn fixed(q_ri: Vector4<f64>) -> Self {
        AttitudeReference { q_ri, omega_r_rad_s: Vector3::zeros(), omega_dot_r_rad_s2: Vector3::zeros() }
    }
}

fn unit(v: &Vector3<f64>, name: &'static str) -> Result<Vector3<f64>, AlignError> {
    let n = v.norm();
    if n.is_finite() && n > 1e-300 {
        Ok(v / n)
    } else {
        Err(AlignError::ZeroVector(name))
    }
}


/// `C^2` weight: 1 at `x <= 0`, 0 at `x >= 1`, quintic smootherstep between
/// (value and two derivatives with respect to `x`).
fn blend_weight(x: f64) -> (f64, f64, f64) {
    if x >= 1.0 {
        return (0.0, 0.0, 0.0);
    }
    let x = x.max(0.0);
    let s = x * x * x * (x * (6.0 * x - 15.0) + 10.0);
    let ds = 30.0 * x * x * (x - 1.0) * (x - 1.0);
    let dds = 60.0 * x * (2.0 * x * x - 3.0 * x + 1.0);
    (1.0 - s, -ds, -dds)
}

/// The align-constrain construction for fixed body vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignConstrain {
    /// Body triad `[p_b, n_b, p_b x n_b]` as columns.
    b: Matrix3<f64>,
    sin_degenerate: f64,
}

impl AlignConstrain {
    /// `primary_b` goes exactly on the primary direction; `secondary_b` as
    /// close as possible to the secondary direction. `degenerate_angle_rad`:
    /// below this angle between the two inertial directions the fallback blend begins.
    pub fn new(primary_b: &Vector3<f64>, secondary_b: &Vector3<f64>, degenerate_angle_rad: f64) -> Result<Self, AlignError> {
        let p = unit(primary_b, "primary_b")?;
        let s = unit(secondary_b, "secondary_b")?;
        let n = p.cross(&s);
        if n.norm() < 1e-9 {
            return Err(AlignError::BodyVectorsParallel);
        }
        let n = n.normalize();
        Ok(AlignConstrain { b: Matrix3::from_columns(&[p, n, p.cross(&n)]), sin_degenerate: degenerate_angle_rad.clamp(1e-6, 1.0).sin() })
    }

    /// The reference attitude for inertial directions given as jets (need not
    /// be unit; their derivatives are those of the given vectors). `fallback_i`
    /// is used only near the parallel case.
    pub fn reference(&self, primary_i: &Jet3, secondary_i: &Jet3, fallback_i: &Jet3) -> AttitudeReference {
        let p = primary_i.normalize();
        let s = secondary_i.normalize();
        let mut n = p.cross(&s);
        let x = n.norm_squared().scale_div(self.sin_degenerate * self.sin_degenerate);
        if x.v < 1.0 {
            let (w, dw, ddw) = blend_weight(x.v);
            let w = x.compose(w, dw, ddw);
            let mut f = p.cross(&fallback_i.normalize());
            if f.v.norm() < 0.1 {
                // The fallback is itself near the primary: use a fixed axis.
                f = p.cross(&Jet3::constant(least_aligned_axis(&p.v)));
            }
            n = n + f.normalize().scale(Jet1 { v: w.v * self.sin_degenerate, d1: w.d1 * self.sin_degenerate, d2: w.d2 * self.sin_degenerate });
        }
        // Re-project on the plane normal to p: near the parallel case the cross
        // products carry rounding errors comparable to their size.
        let n = (n - p.scale(p.dot(&n))).normalize();
        let t3 = p.cross(&n);
        let t = Matrix3::from_columns(&[p.v, n.v, t3.v]);
        let t1 = Matrix3::from_columns(&[p.d1, n.d1, t3.d1]);
        let t2 = Matrix3::from_columns(&[p.d2, n.d2, t3.d2]);
        let c = self.b * t.transpose();
        let (w, wd) = rates_from_dcm_jet(&c, &(self.b * t1.transpose()), &(self.b * t2.transpose()));
        AttitudeReference { q_ri: quat_from_dcm(&c), omega_r_rad_s: w, omega_dot_r_rad_s2: wd }
    }
}

impl Jet1 {
    fn scale_div(self, d: f64) -> Jet1 {
        Jet1 { v: self.v / d, d1: self.d1 / d, d2: self.d2 / d }
    }
}

/// The align-constrain attitude `q_bi` (Python contract): `primary_b` exactly
/// on `primary_target_i`, `secondary_b` as close as possible to
/// `secondary_target_i`. When the two targets are (nearly) parallel the roll
/// about the primary is taken from a fixed inertial axis (see the module notes).
pub fn align_constrain(primary_b: &Vector3<f64>, primary_target_i: &Vector3<f64>, secondary_b: &Vector3<f64>, secondary_target_i: &Vector3<f64>) -> Result<Vector4<f64>, AlignError> {
    let ac = AlignConstrain::new(primary_b, secondary_b, 1e-6)?;
    let p = unit(primary_target_i, "primary_target_i")?;
    let s = unit(secondary_target_i, "secondary_target_i")?;
    let f = least_aligned_axis(&p);
    Ok(ac.reference(&Jet3::constant(p), &Jet3::constant(s), &Jet3::constant(f)).q_ri)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blend_weight_derivatives() {
        for &x in &[0.1, 0.37, 0.8] {
            let h = 1e-5;
            let (w, dw, ddw) = blend_weight(x);
            let (wp, _, _) = blend_weight(x + h);
            let (wm, _, _) = blend_weight(x - h);
            assert!(((wp - wm) / (2.0 * h) - dw).abs() < 1e-8);
            assert!(((wp - 2.0 * w + wm) / (h * h) - ddw).abs() < 1e-4);
        }
        assert_eq!(blend_weight(1.0), (0.0, 0.0, 0.0));
        assert_eq!(blend_weight(-1.0).0, 1.0);
    }
}
