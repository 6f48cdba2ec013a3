//! Quaternion composition and rotation vectors in the project convention
//! (scalar last, `q_bi` inertial-to-body, DCMs from
//! [`heliotrope_model::attitude::dcm_from_quat`]). The model crate has the
//! DCM conversions and kinematics; only composition and the exponential /
//! logarithm maps live here.

use nalgebra::{Vector3, Vector4};

/// Composition matching DCM products: `dcm(mul(a, b)) == dcm(a) * dcm(b)`.
#[inline]
pub fn mul(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    let (ea, eb) = (a.xyz(), b.xyz());
    let e = eb * a[3] + ea * b[3] - ea.cross(&eb);
    Vector4::new(e.x, e.y, e.z, a[3] * b[3] - ea.dot(&eb))
}

/// Inverse of a unit quaternion.
#[inline]
pub fn conj(q: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(-q[0], -q[1], -q[2], q[3])
}

/// Quaternion of the frame rotation by the rotation vector `phi` (angle `|phi|` about `phi/|phi|`).
#[inline]
pub fn from_rotation_vector(phi: &Vector3<f64>) -> Vector4<f64> {
    let a = phi.norm();
    if a < 1e-12 {
        // Second-order series keeps the result unit to rounding.
        let e = phi * (0.5 - a * a / 48.0);
        let eta = 1.0 - a * a / 8.0;
        return Vector4::new(e.x, e.y, e.z, eta) / (e.norm_squared() + eta * eta).sqrt();
    }
    let (s, c) = (0.5 * a).sin_cos();
    let e = phi * (s / a);
    Vector4::new(e.x, e.y, e.z, c)
}

/// Rotation vector of a unit quaternion (angle in [0, pi]; the shorter way).
#[inline]
pub fn to_rotation_vector(q: &Vector4<f64>) -> Vector3<f64> {
    let q = if q[3] < 0.0 { -q } else { *q };
    let e = q.xyz();
    let s = e.norm();
    if s < 1e-300 {
        return Vector3::zeros();
    }
    e * (2.0 * s.atan2(q[3]) / s)
}

/// Attitude error `phi` in the frame of `q_a` with `q_a = exp(phi) (x) q_b`
/// (for `q_a = q_bi` estimate and `q_b = q_ri` reference: the error in body axes).
#[inline]
pub fn error_rotation_vector(q_a: &Vector4<f64>, q_b: &Vector4<f64>) -> Vector3<f64> {
    to_rotation_vector(&mul(q_a, &conj(q_b)))
}

/// Angle between two attitudes [rad], in [0, pi].
#[inline]
pub fn angle_between(q_a: &Vector4<f64>, q_b: &Vector4<f64>) -> f64 {
    error_rotation_vector(q_a, q_b).norm()
}

/// Advances `q_bi` by the body rate `omega_b` held constant over `dt_s` (exact).
#[inline]
pub fn propagate(q_bi: &Vector4<f64>, omega_b: &Vector3<f64>, dt_s: f64) -> Vector4<f64> {
    let q = mul(&from_rotation_vector(&(omega_b * dt_s)), q_bi);
    q / q.norm()
}

/// Same sign convention as `q_ref` (so quaternion interpolation takes the short way).
#[inline]
pub fn same_hemisphere(q: &Vector4<f64>, q_ref: &Vector4<f64>) -> Vector4<f64> {
    if q.dot(q_ref) < 0.0 {
        -q
    } else {
        *q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heliotrope_model::attitude::{dcm_from_quat, quat_rate};

    #[test]
    fn composition_matches_dcm_product_and_exp_log_round_trip() {
        let a = Vector4::new(0.1, -0.3, 0.2, 0.9).normalize();
        let b = Vector4::new(-0.4, 0.1, 0.5, 0.6).normalize();
        assert!((dcm_from_quat(&mul(&a, &b)) - dcm_from_quat(&a) * dcm_from_quat(&b)).abs().max() < 1e-15);
        let phi = Vector3::new(0.3, -1.1, 0.7);
        assert!((to_rotation_vector(&from_rotation_vector(&phi)) - phi).norm() < 1e-14);
        assert!((error_rotation_vector(&mul(&from_rotation_vector(&phi), &b), &b) - phi).norm() < 1e-14);
    }

    #[test]
    fn propagation_agrees_with_eq7() {
        let q = Vector4::new(0.1, -0.2, 0.3, 0.9).normalize();
        let w = Vector3::new(0.02, -0.05, 0.11);
        let h = 1e-5;
        let fd = (propagate(&q, &w, h) - propagate(&q, &w, -h)) / (2.0 * h);
        assert!((fd - quat_rate(&q, &w)).norm() < 1e-10);
    }
}
