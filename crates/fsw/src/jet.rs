//! Second-order jets: a value with its first and second time derivatives,
//! carried through the guidance constructions so that reference angular
//! rates and accelerations are exact derivatives of the reference attitude;
//! and first-order ones (dual numbers, [`Dual1`], [`Dual3`]) where the rate
//! alone is wanted. A dual's value and first derivative are the same
//! floating-point operations as a jet's (a jet's first derivative never reads
//! its second), so they are bit for bit the jet's.

use std::ops::{Add, Mul, Neg, Sub};

use nalgebra::{Matrix3, Vector3};

use heliotrope_model::attitude::skew;

/// A scalar with its first and second derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet1 {
    pub v: f64,
    pub d1: f64,
    pub d2: f64,
}

impl Jet1 {
    pub const fn constant(v: f64) -> Self {
        Jet1 { v, d1: 0.0, d2: 0.0 }
    }

    pub fn recip(self) -> Self {
        let r = 1.0 / self.v;
        Jet1 { v: r, d1: -self.d1 * r * r, d2: (2.0 * self.d1 * self.d1 * r - self.d2) * r * r }
    }

    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        let d1 = 0.5 * self.d1 / s;
        Jet1 { v: s, d1, d2: (0.5 * self.d2 - d1 * d1) / s }
    }

    /// `f(self)` for a scalar function with value `f0` and derivatives `f1`, `f2` at `self.v`.
    pub fn compose(self, f0: f64, f1: f64, f2: f64) -> Self {
        Jet1 { v: f0, d1: f1 * self.d1, d2: f2 * self.d1 * self.d1 + f1 * self.d2 }
    }
}

impl Add for Jet1 {
    type Output = Jet1;
    fn add(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v + o.v, d1: self.d1 + o.d1, d2: self.d2 + o.d2 }
    }
}

impl Sub for Jet1 {
    type Output = Jet1;
    fn sub(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v - o.v, d1: self.d1 - o.d1, d2: self.d2 - o.d2 }
    }
}

impl Mul for Jet1 {
    type Output = Jet1;
    fn mul(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v * o.v, d1: self.d1 * o.v + self.v * o.d1, d2: self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2 }
    }
}

/// A 3-vector with its first and second derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet3 {
    pub v: Vector3<f64>,
    pub d1: Vector3<f64>,
    pub d2: Vector3<f64>,
}

impl Jet3 {
    pub fn new(v: Vector3<f64>, d1: Vector3<f64>, d2: Vector3<f64>) -> Self {
        Jet3 { v, d1, d2 }
    }

    pub fn constant(v: Vector3<f64>) -> Self {
        Jet3 { v, d1: Vector3::zeros(), d2: Vector3::zeros() }
    }

    pub fn dot(&self, o: &Jet3) -> Jet1 {
        Jet1 { v: self.v.dot(&o.v), d1: self.d1.dot(&o.v) + self.v.dot(&o.d1), d2: self.d2.dot(&o.v) + 2.0 * self.d1.dot(&o.d1) + self.v.dot(&o.d2) }
    }

    pub fn cross(&self, o: &Jet3) -> Jet3 {
        Jet3 {
            v: self.v.cross(&o.v),
            d1: self.d1.cross(&o.v) + self.v.cross(&o.d1),
            d2: self.d2.cross(&o.v) + 2.0 * self.d1.cross(&o.d1) + self.v.cross(&o.d2),
        }
    }

    pub fn scale(&self, s: Jet1) -> Jet3 {
        Jet3 { v: self.v * s.v, d1: self.d1 * s.v + self.v * s.d1, d2: self.d2 * s.v + self.d1 * (2.0 * s.d1) + self.v * s.d2 }
    }

    pub fn norm_squared(&self) -> Jet1 {
        self.dot(self)
    }

    pub fn norm(&self) -> Jet1 {
        self.norm_squared().sqrt()
    }

    /// The unit vector; the caller guarantees a non-zero value.
    pub fn normalize(&self) -> Jet3 {
        self.scale(self.norm().recip())
    }
}

impl Add for Jet3 {
    type Output = Jet3;
    fn add(self, o: Jet3) -> Jet3 {
        Jet3 { v: self.v + o.v, d1: self.d1 + o.d1, d2: self.d2 + o.d2 }
    }
}

impl Sub for Jet3 {
    type Output = Jet3;
    fn sub(self, o: Jet3) -> Jet3 {
        Jet3 { v: self.v - o.v, d1: self.d1 - o.d1, d2: self.d2 - o.d2 }
    }
}

impl Neg for Jet3 {
    type Output = Jet3;
    fn neg(self) -> Jet3 {
        Jet3 { v: -self.v, d1: -self.d1, d2: -self.d2 }
    }
}

/// A scalar with its first derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual1 {
    pub v: f64,
    pub d1: f64,
}

impl Dual1 {
    /// As [`Jet1::recip`] without the second derivative.
    pub fn recip(self) -> Self {
        let r = 1.0 / self.v;
        Dual1 { v: r, d1: -self.d1 * r * r }
    }

    /// As [`Jet1::sqrt`] without the second derivative.
    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        Dual1 { v: s, d1: 0.5 * self.d1 / s }
    }

    /// `f(self)` for a scalar function with value `f0` and derivative `f1` at `self.v`.
    pub fn compose(self, f0: f64, f1: f64) -> Self {
        Dual1 { v: f0, d1: f1 * self.d1 }
    }
}

/// A 3-vector with its first derivative (the same operations as [`Jet3`]'s first two parts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual3 {
    pub v: Vector3<f64>,
    pub d1: Vector3<f64>,
}

impl Dual3 {
    /// A jet's value and first derivative.
    pub fn from_jet(j: &Jet3) -> Self {
        Dual3 { v: j.v, d1: j.d1 }
    }

    pub fn constant(v: Vector3<f64>) -> Self {
        Dual3 { v, d1: Vector3::zeros() }
    }

    pub fn dot(&self, o: &Dual3) -> Dual1 {
        Dual1 { v: self.v.dot(&o.v), d1: self.d1.dot(&o.v) + self.v.dot(&o.d1) }
    }

    pub fn cross(&self, o: &Dual3) -> Dual3 {
        Dual3 { v: self.v.cross(&o.v), d1: self.d1.cross(&o.v) + self.v.cross(&o.d1) }
    }

    pub fn scale(&self, s: Dual1) -> Dual3 {
        Dual3 { v: self.v * s.v, d1: self.d1 * s.v + self.v * s.d1 }
    }

    /// The unit vector; the caller guarantees a non-zero value.
    pub fn normalize(&self) -> Dual3 {
        self.scale(self.dot(self).sqrt().recip())
    }
}

impl Add for Dual3 {
    type Output = Dual3;
    fn add(self, o: Dual3) -> Dual3 {
        Dual3 { v: self.v + o.v, d1: self.d1 + o.d1 }
    }
}

impl Sub for Dual3 {
    type Output = Dual3;
    fn sub(self, o: Dual3) -> Dual3 {
        Dual3 { v: self.v - o.v, d1: self.d1 - o.d1 }
    }
}

/// Angular velocity (in the moving frame R) of a DCM `C_RI` moving at
/// `C_RI'`: from `C' = -w^x C`.
pub fn rate_from_dcm_dual(c: &Matrix3<f64>, c1: &Matrix3<f64>) -> Vector3<f64> {
    vee(&(-c1 * c.transpose()))
}

/// Angular velocity and acceleration (in the moving frame R) of a DCM jet
/// `C_RI`, `C_RI'`, `C_RI''`: from `C' = -w^x C` and `C'' = -w'^x C - w^x C'`.
pub fn rates_from_dcm_jet(c: &Matrix3<f64>, c1: &Matrix3<f64>, c2: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let w = rate_from_dcm_dual(c, c1);
    let ax = -(c2 + skew(&w) * c1) * c.transpose();
    (w, vee(&ax))
}

/// The vector of the skew-symmetric part of `m`.
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(t: f64) -> Vector3<f64> {
        Vector3::new((0.3 * t).sin() + 2.0, (0.7 * t).cos(), t * t * 0.1 - 0.5)
    }

    fn jet_at(t: f64) -> Jet3 {
        Jet3::new(curve(t), Vector3::new(0.3 * (0.3 * t).cos(), -0.7 * (0.7 * t).sin(), 0.2 * t), Vector3::new(-0.09 * (0.3 * t).sin(), -0.49 * (0.7 * t).cos(), 0.2))
    }

    #[test]
    fn normalize_and_cross_derivatives_match_finite_differences() {
        let t = 0.8;
        let h = 1e-4;
        let f = |t: f64| {
            let a = curve(t);
            let b = curve(t + 1.3);
            a.normalize().cross(&b) * a.dot(&b)
        };
        let ja = jet_at(t);
        let jb = jet_at(t + 1.3);
        let j = ja.normalize().cross(&jb).scale(ja.dot(&jb));
        let d1 = (f(t + h) - f(t - h)) / (2.0 * h);
        let d2 = (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h);
        assert!((j.v - f(t)).norm() < 1e-14);
        assert!((j.d1 - d1).norm() < 1e-7, "{}", (j.d1 - d1).norm());
        assert!((j.d2 - d2).norm() < 1e-5, "{}", (j.d2 - d2).norm());
    }
}
