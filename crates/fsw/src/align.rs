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
use std::ops::{Add, Sub};

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::jet::{rate_from_dcm_dual, rates_from_dcm_jet, Dual1, Dual3, Jet1, Jet3};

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
        self.solve(primary_i, secondary_i, fallback_i)
    }

    /// The reference attitude alone (inertial-to-reference quaternion, scalar
    /// last) for inertial directions given as plain vectors (need not be
    /// unit): bit for bit the `q_ri` of [`Self::reference`] for jets with
    /// these values, without their derivatives.
    pub fn attitude(&self, primary_i: &Vector3<f64>, secondary_i: &Vector3<f64>, fallback_i: &Vector3<f64>) -> Vector4<f64> {
        self.solve(primary_i, secondary_i, fallback_i)
    }

    /// The construction for inertial directions as plain vectors (the
    /// attitude) or as jets (the attitude with its rate and acceleration).
    pub fn solve<V: AlignVector>(&self, primary_i: &V, secondary_i: &V, fallback_i: &V) -> V::Attitude {
        let p = primary_i.normalize();
        let s = secondary_i.normalize();
        let mut n = p.cross(&s);
        let x = n.dot(&n).div(self.sin_degenerate * self.sin_degenerate);
        if x.value() < 1.0 {
            let (w, dw, ddw) = blend_weight(x.value());
            let w = x.compose(w, dw, ddw);
            let mut f = p.cross(&fallback_i.normalize());
            if f.value().norm() < 0.1 {
                // The fallback is itself near the primary: use a fixed axis.
                f = p.cross(&V::constant(least_aligned_axis(p.value())));
            }
            n = n + f.normalize().scale(w.mul(self.sin_degenerate));
        }
        // Re-project on the plane normal to p: near the parallel case the cross
        // products carry rounding errors comparable to their size.
        let n = (n - p.scale(p.dot(&n))).normalize();
        let t3 = p.cross(&n);
        V::attitude(&self.b, [p, n, t3])
    }
}

/// A scalar of the align-constrain construction: a plain value (`f64`), a
/// value with its first time derivative ([`Dual1`]) or with its first two ([`Jet1`]).
pub trait AlignScalar: Copy {
    fn value(&self) -> f64;
    /// `f(self)` for a scalar function with value `f0` and derivatives `f1`, `f2` at `self.value()`.
    fn compose(self, f0: f64, f1: f64, f2: f64) -> Self;
    /// `self * k` for a constant `k`.
    fn mul(self, k: f64) -> Self;
    /// `self / d` for a constant `d`.
    fn div(self, d: f64) -> Self;
}

impl AlignScalar for f64 {
    fn value(&self) -> f64 {
        *self
    }
    fn compose(self, f0: f64, _f1: f64, _f2: f64) -> f64 {
        f0
    }
    fn mul(self, k: f64) -> f64 {
        self * k
    }
    fn div(self, d: f64) -> f64 {
        self / d
    }
}

impl AlignScalar for Dual1 {
    fn value(&self) -> f64 {
        self.v
    }
    fn compose(self, f0: f64, f1: f64, _f2: f64) -> Dual1 {
        Dual1::compose(self, f0, f1)
    }
    fn mul(self, k: f64) -> Dual1 {
        Dual1 { v: self.v * k, d1: self.d1 * k }
    }
    fn div(self, d: f64) -> Dual1 {
        Dual1 { v: self.v / d, d1: self.d1 / d }
    }
}

impl AlignScalar for Jet1 {
    fn value(&self) -> f64 {
        self.v
    }
    fn compose(self, f0: f64, f1: f64, f2: f64) -> Jet1 {
        Jet1::compose(self, f0, f1, f2)
    }
    fn mul(self, k: f64) -> Jet1 {
        Jet1 { v: self.v * k, d1: self.d1 * k, d2: self.d2 * k }
    }
    fn div(self, d: f64) -> Jet1 {
        Jet1 { v: self.v / d, d1: self.d1 / d, d2: self.d2 / d }
    }
}

/// An inertial direction fed to [`AlignConstrain::solve`]: its value alone
/// (`Vector3`, which gives the attitude), with its first time derivative
/// ([`Dual3`], the attitude and its exact rate) or with its first two
/// ([`Jet3`], the attitude with its exact rate and acceleration). The value
/// operations of all three are the same floating-point operations, and the
/// first derivative's those of a `Jet3`, so the attitude of a `Vector3` is
/// bit for bit the `q_ri` of a `Jet3` with that value, and a `Dual3`'s
/// attitude and rate are bit for bit the `Jet3`'s.
pub trait AlignVector: Copy + Add<Output = Self> + Sub<Output = Self> {
    type Scalar: AlignScalar;
    /// What the construction yields: [`Vector4`] (`q_ri`) or [`AttitudeReference`].
    type Attitude;
    /// A jet as this kind of direction (its value, or itself).
    fn from_jet(j: Jet3) -> Self;
    /// A constant direction.
    fn constant(v: Vector3<f64>) -> Self;
    fn value(&self) -> &Vector3<f64>;
    fn dot(&self, o: &Self) -> Self::Scalar;
    fn cross(&self, o: &Self) -> Self;
    fn scale(&self, s: Self::Scalar) -> Self;
    /// `self * (1 / sqrt(self . self))`.
    fn normalize(&self) -> Self;
    /// The attitude `C_RI = B T^T` for body triad `b` and inertial triad `t` (columns).
    fn attitude(b: &Matrix3<f64>, t: [Self; 3]) -> Self::Attitude;
    /// A reference given outright, as this kind's result.
    fn from_reference(r: AttitudeReference) -> Self::Attitude;
}

impl AlignVector for Vector3<f64> {
    type Scalar = f64;
    type Attitude = Vector4<f64>;
    fn from_jet(j: Jet3) -> Self {
        j.v
    }
    fn constant(v: Vector3<f64>) -> Self {
        v
    }
    fn value(&self) -> &Vector3<f64> {
        self
    }
    fn dot(&self, o: &Self) -> f64 {
        Vector3::dot(self, o)
    }
    fn cross(&self, o: &Self) -> Self {
        Vector3::cross(self, o)
    }
    fn scale(&self, s: f64) -> Self {
        self * s
    }
    fn normalize(&self) -> Self {
        // As Jet3::normalize's value: scaled by the reciprocal norm (nalgebra's normalize divides).
        self * (1.0 / Vector3::dot(self, self).sqrt())
    }
    fn attitude(b: &Matrix3<f64>, t: [Self; 3]) -> Vector4<f64> {
        quat_from_dcm(&(b * Matrix3::from_columns(&t).transpose()))
    }
    fn from_reference(r: AttitudeReference) -> Vector4<f64> {
        r.q_ri
    }
}

/// An attitude with its rate: what [`AlignConstrain::solve`] gives for [`Dual3`] directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeRate {
    /// Inertial-to-reference quaternion (scalar last).
    pub q_ri: Vector4<f64>,
    /// Angular velocity of R relative to inertial, in R [rad/s].
    pub omega_r_rad_s: Vector3<f64>,
}

impl AlignVector for Dual3 {
    type Scalar = Dual1;
    type Attitude = AttitudeRate;
    fn from_jet(j: Jet3) -> Self {
        Dual3::from_jet(&j)
    }
    fn constant(v: Vector3<f64>) -> Self {
        Dual3::constant(v)
    }
    fn value(&self) -> &Vector3<f64> {
        &self.v
    }
    fn dot(&self, o: &Self) -> Dual1 {
        Dual3::dot(self, o)
    }
    fn cross(&self, o: &Self) -> Self {
        Dual3::cross(self, o)
    }
    fn scale(&self, s: Dual1) -> Self {
        Dual3::scale(self, s)
    }
    fn normalize(&self) -> Self {
        Dual3::normalize(self)
    }
    fn attitude(b: &Matrix3<f64>, [p, n, t3]: [Self; 3]) -> AttitudeRate {
        let t = Matrix3::from_columns(&[p.v, n.v, t3.v]);
        let t1 = Matrix3::from_columns(&[p.d1, n.d1, t3.d1]);
        let c = b * t.transpose();
        AttitudeRate { q_ri: quat_from_dcm(&c), omega_r_rad_s: rate_from_dcm_dual(&c, &(b * t1.transpose())) }
    }
    fn from_reference(r: AttitudeReference) -> AttitudeRate {
        AttitudeRate { q_ri: r.q_ri, omega_r_rad_s: r.omega_r_rad_s }
    }
}

impl AlignVector for Jet3 {
    type Scalar = Jet1;
    type Attitude = AttitudeReference;
    fn from_jet(j: Jet3) -> Self {
        j
    }
    fn constant(v: Vector3<f64>) -> Self {
        Jet3::constant(v)
    }
    fn value(&self) -> &Vector3<f64> {
        &self.v
    }
    fn dot(&self, o: &Self) -> Jet1 {
        Jet3::dot(self, o)
    }
    fn cross(&self, o: &Self) -> Self {
        Jet3::cross(self, o)
    }
    fn scale(&self, s: Jet1) -> Self {
        Jet3::scale(self, s)
    }
    fn normalize(&self) -> Self {
        Jet3::normalize(self)
    }
    fn attitude(b: &Matrix3<f64>, [p, n, t3]: [Self; 3]) -> AttitudeReference {
        let t = Matrix3::from_columns(&[p.v, n.v, t3.v]);
        let t1 = Matrix3::from_columns(&[p.d1, n.d1, t3.d1]);
        let t2 = Matrix3::from_columns(&[p.d2, n.d2, t3.d2]);
        let c = b * t.transpose();
        let (w, wd) = rates_from_dcm_jet(&c, &(b * t1.transpose()), &(b * t2.transpose()));
        AttitudeReference { q_ri: quat_from_dcm(&c), omega_r_rad_s: w, omega_dot_r_rad_s2: wd }
    }
    fn from_reference(r: AttitudeReference) -> AttitudeReference {
        r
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
    Ok(ac.attitude(&p, &s, &f))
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

    /// The value-only attitude is bit for bit the jets' `q_ri`, and the
    /// first-order attitude and rate the jets' `q_ri` and rate: generic
    /// directions, the secondary inside the fallback blend zone (down to
    /// exactly parallel and anti-parallel), and a fallback near the primary.
    #[test]
    fn attitude_is_the_reference_quaternion_bit_for_bit() {
        let ac = AlignConstrain::new(&Vector3::new(0.1, -0.2, 1.0), &Vector3::new(0.0, 1.0, 0.3), 1e-2).unwrap();
        // A deterministic spread of directions (a rotated lattice).
        let dir = |k: usize| {
            let a = k as f64 * 2.399_963;
            let z = 1.0 - 2.0 * ((k as f64 * 0.618_034) % 1.0);
            let r = (1.0 - z * z).sqrt();
            Vector3::new(r * a.cos(), r * a.sin(), z)
        };
        let mut cases = 0;
        for k in 0..200 {
            let p = dir(k) * (1.0 + k as f64 * 7.3e4);
            let u = p.normalize();
            let side = u.cross(&dir(k + 500)).normalize();
            // The secondary at angles from generic to inside the blend zone (1e-2 rad) and parallel.
            for ang in [1.2, 0.3, 2e-2, 9e-3, 5e-3, 1e-3, 1e-6, 0.0, std::f64::consts::PI - 4e-3] {
                let s = u * ang.cos() + side * ang.sin();
                for f in [dir(k + 900), u + side * 0.05] {
                    let (pj, sj, fj) = (Jet3::new(p, dir(k + 1) * 7e3, dir(k + 2)), Jet3::new(s, dir(k + 3) * 1e-3, dir(k + 4) * 1e-6), Jet3::new(f, dir(k + 5) * 1e-3, Vector3::zeros()));
                    let r = ac.reference(&pj, &sj, &fj);
                    assert_eq!(ac.attitude(&p, &s, &f).map(f64::to_bits), r.q_ri.map(f64::to_bits), "k {k}, angle {ang}");
                    let d = ac.solve(&Dual3::from_jet(&pj), &Dual3::from_jet(&sj), &Dual3::from_jet(&fj));
                    assert_eq!(d.q_ri.map(f64::to_bits), r.q_ri.map(f64::to_bits), "k {k}, angle {ang}");
                    assert_eq!(d.omega_r_rad_s.map(f64::to_bits), r.omega_r_rad_s.map(f64::to_bits), "k {k}, angle {ang}");
                    cases += 1;
                }
            }
        }
        assert_eq!(cases, 3600);
    }
}
