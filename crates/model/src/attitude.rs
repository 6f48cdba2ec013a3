//! Attitude kinematics with the paper's conventions: quaternion `q_bi`
//! scalar LAST `[e1, e2, e3, eta]`, inertial-to-body, and
//! `C_BI = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x` (maps inertial components to body).

use nalgebra::{Matrix3, Unit, Vector3, Vector4};

/// Skew-symmetric cross-product matrix: `skew(a) * b == a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// DCM `C_BI` from the scalar-last quaternion `q_bi` (assumed unit).
#[inline]
pub fn dcm_from_quat(q: &Vector4<f64>) -> Matrix3<f64> {
    let e = Vector3::new(q[0], q[1], q[2]);
    let eta = q[3];
    Matrix3::identity() * (eta * eta - e.dot(&e)) + e * e.transpose() * 2.0 - skew(&e) * (2.0 * eta)
}

/// Scalar-last quaternion of a DCM `C_BI` (Shepperd's method), with eta >= 0.
pub fn quat_from_dcm(c: &Matrix3<f64>) -> Vector4<f64> {
    let tr = c.trace();
    // Pick the largest of 4 eta^2, 4 e_i^2 for conditioning.
    let cands = [1.0 + tr, 1.0 + 2.0 * c[(0, 0)] - tr, 1.0 + 2.0 * c[(1, 1)] - tr, 1.0 + 2.0 * c[(2, 2)] - tr];
    let (k, _) = cands.iter().enumerate().fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
    let s = (cands[k]).sqrt() * 2.0; // 4 * component
    // C_BI = ... - 2 eta e^x, so C[1,2] - C[2,1] = 4 eta e1, etc.
    let q = match k {
        0 => Vector4::new((c[(1, 2)] - c[(2, 1)]) / s, (c[(2, 0)] - c[(0, 2)]) / s, (c[(0, 1)] - c[(1, 0)]) / s, s / 4.0),
        1 => Vector4::new(s / 4.0, (c[(0, 1)] + c[(1, 0)]) / s, (c[(2, 0)] + c[(0, 2)]) / s, (c[(1, 2)] - c[(2, 1)]) / s),
        2 => Vector4::new((c[(0, 1)] + c[(1, 0)]) / s, s / 4.0, (c[(1, 2)] + c[(2, 1)]) / s, (c[(2, 0)] - c[(0, 2)]) / s),
        _ => Vector4::new((c[(2, 0)] + c[(0, 2)]) / s, (c[(1, 2)] + c[(2, 1)]) / s, s / 4.0, (c[(0, 1)] - c[(1, 0)]) / s),
    };
    if q[3] < 0.0 {
        -q
    } else {
        q
    }
}

/// Eq. 7: `qdot = 1/2 [eta w - w x e; -w.e]` with `w = omega_b` (body frame, rad/s).
#[inline]
pub fn quat_rate(q: &Vector4<f64>, omega_b: &Vector3<f64>) -> Vector4<f64> {
    let e = Vector3::new(q[0], q[1], q[2]);
    let de = (omega_b * q[3] - omega_b.cross(&e)) * 0.5;
    Vector4::new(de.x, de.y, de.z, -0.5 * omega_b.dot(&e))
}

/// Frame rotation about a unit axis: maps parent components to the components
/// in a frame rotated by +`angle_rad` about `axis` (`C_1(theta)` for the X axis).
#[inline]
pub fn frame_rotation(axis: &Unit<Vector3<f64>>, angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    let a = axis.as_ref();
    Matrix3::identity() * c + a * a.transpose() * (1.0 - c) - skew(a) * s
}

/// The coordinate axis least aligned with `v` (a deterministic, well-conditioned
/// helper for building a frame around `v`).
pub fn least_aligned_axis(v: &Vector3<f64>) -> Vector3<f64> {
    let a = v.abs();
    if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    }
}

/// A right-handed sensor frame with +Z along `boresight_b`; +X along the part
/// of `x_hint_b` (default: the body axis least aligned with the boresight)
/// normal to it. Returns `C_BS` (sensor components to body), or `None` if the
/// hint is parallel to the boresight.
pub fn sensor_frame_b(boresight_b: &Unit<Vector3<f64>>, x_hint_b: Option<Vector3<f64>>) -> Option<Matrix3<f64>> {
    let z = boresight_b.into_inner();
    let hint = x_hint_b.unwrap_or_else(|| least_aligned_axis(&z));
    let x = hint - z * z.dot(&hint);
    if x.norm() < 1e-9 {
        return None;
    }
    let x = x.normalize();
    Some(Matrix3::from_columns(&[x, z.cross(&x), z]))
}

// Composition and the exponential / logarithm maps.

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

    #[test]
    fn c1_matches_paper_eq22() {
        let th: f64 = 0.3;
        let c = frame_rotation(&Vector3::x_axis(), th);
        let expect = Matrix3::new(1.0, 0.0, 0.0, 0.0, th.cos(), th.sin(), 0.0, -th.sin(), th.cos());
        assert!((c - expect).abs().max() < 1e-15);
    }

    #[test]
    fn quaternion_dcm_round_trip_and_frame_rotation() {
        // q for a frame rotation by phi about a: e = a sin(phi/2), eta = cos(phi/2).
        let a = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        let phi: f64 = 2.1;
        let q = Vector4::new(a.x * (phi / 2.0).sin(), a.y * (phi / 2.0).sin(), a.z * (phi / 2.0).sin(), (phi / 2.0).cos());
        let c = dcm_from_quat(&q);
        assert!((c - frame_rotation(&a, phi)).abs().max() < 1e-14);
        assert!((quat_from_dcm(&c) - q).abs().max() < 1e-14);
    }

    #[test]
    fn composition_matches_dcm_product_and_exp_log_round_trip() {
        let a = Vector4::new(0.1, -0.3, 0.2, 0.9).normalize();
        let b = Vector4::new(-0.4, 0.1, 0.5, 0.6).normalize();
        assert!((dcm_from_quat(&mul(&a, &b)) - dcm_from_quat(&a) * dcm_from_quat(&b)).abs().max() < 1e-15);
        let phi = Vector3::new(0.3, -1.1, 0.7);
        let q = from_rotation_vector(&phi);
        assert!((dcm_from_quat(&q) - frame_rotation(&Unit::new_normalize(phi), phi.norm())).abs().max() < 1e-14);
        assert!((to_rotation_vector(&q) - phi).norm() < 1e-14);
        assert!((error_rotation_vector(&mul(&q, &a), &a) - phi).norm() < 1e-13);
        let tiny = Vector3::new(1e-13, -2e-13, 3e-13);
        assert!((to_rotation_vector(&from_rotation_vector(&tiny)) - tiny).norm() < 1e-25);
    }

    #[test]
    fn propagate_is_exact_for_constant_rate() {
        let q0 = Vector4::new(0.2, 0.1, -0.3, 0.9).normalize();
        let w = Vector3::new(0.01, -0.02, 0.03);
        let mut q = q0;
        for _ in 0..1000 {
            // RK4 on Eq. 7 with a small step is the reference.
            let k1 = quat_rate(&q, &w);
            let k2 = quat_rate(&(q + k1 * 0.005), &w);
            let k3 = quat_rate(&(q + k2 * 0.005), &w);
            let k4 = quat_rate(&(q + k3 * 0.01), &w);
            q += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (0.01 / 6.0);
        }
        assert!((propagate(&q0, &w, 10.0) - q).norm() < 1e-12);
    }

    #[test]
    fn quat_rate_matches_dcm_kinematics() {
        // Cdot_BI = -omega^x C_BI
        let q = Vector4::new(0.1, -0.2, 0.3, 0.9).normalize();
        let w = Vector3::new(0.02, -0.05, 0.11);
        let h = 1e-6;
        let qp = (q + quat_rate(&q, &w) * h).normalize();
        let qm = (q - quat_rate(&q, &w) * h).normalize();
        let cdot = (dcm_from_quat(&qp) - dcm_from_quat(&qm)) / (2.0 * h);
        assert!((cdot + skew(&w) * dcm_from_quat(&q)).abs().max() < 1e-8);
    }
}
