//! Quaternion algebra in the project convention: scalar last, `q_bi`
//! inertial-to-body, `C_BI = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x`.

use nalgebra::{Vector3, Vector4};

/// Composition matching DCM products: `q(C_a C_b) = mul(q_a, q_b)`.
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

/// Quaternion of a frame rotation by the rotation vector `phi` (angle |phi|
/// about phi/|phi|), i.e. of `frame_rotation(phi/|phi|, |phi|)`.
#[inline]
pub fn from_rotation_vector(phi: &Vector3<f64>) -> Vector4<f64> {
    let a = phi.norm();
    if a < 1e-300 {
        return Vector4::new(0.0, 0.0, 0.0, 1.0);
    }
    let (s, c) = (0.5 * a).sin_cos();
    let e = phi * (s / a);
    Vector4::new(e.x, e.y, e.z, c)
}

/// Rotation vector of a unit quaternion (angle in [0, pi]).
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

/// The small-rotation error `phi` (in body axes) with `q_meas = from_rotation_vector(phi) (x) q_true`.
#[inline]
pub fn attitude_error(q_meas: &Vector4<f64>, q_true: &Vector4<f64>) -> Vector3<f64> {
    to_rotation_vector(&mul(q_meas, &conj(q_true)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use heliotrope_model::attitude::{dcm_from_quat, frame_rotation};
    use nalgebra::Unit;

    #[test]
    fn composition_matches_dcm_product() {
        let a = Vector4::new(0.1, -0.3, 0.2, 0.9).normalize();
        let b = Vector4::new(-0.4, 0.1, 0.5, 0.6).normalize();
        let c = dcm_from_quat(&a) * dcm_from_quat(&b);
        assert!((dcm_from_quat(&mul(&a, &b)) - c).abs().max() < 1e-14);
    }

    #[test]
    fn rotation_vector_round_trip() {
        let phi = Vector3::new(0.3, -0.2, 0.5);
        let q = from_rotation_vector(&phi);
        let c = frame_rotation(&Unit::new_normalize(phi), phi.norm());
        assert!((dcm_from_quat(&q) - c).abs().max() < 1e-14);
        assert!((to_rotation_vector(&q) - phi).norm() < 1e-14);
    }
}
