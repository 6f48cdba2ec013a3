//! Small onboard Earth models: WGS-84 geodetic conversion, two-body + J2
//! gravity, cylindrical Earth shadow, and a uniform-rotation Earth frame.

use nalgebra::{Matrix3, Vector3};

/// Earth gravitational parameter [m^3/s^2] (EGM96/WGS-84).
pub const MU_EARTH_M3_S2: f64 = 3.986_004_418e14;
/// WGS-84 equatorial radius [m].
pub const R_EARTH_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const FLATTENING: f64 = 1.0 / 298.257_223_563;
/// Second zonal harmonic.
pub const J2: f64 = 1.082_626_68e-3;
/// Earth rotation rate [rad/s].
pub const OMEGA_EARTH_RAD_S: f64 = 7.292_115_146_7e-5;

/// WGS-84 geodetic latitude/longitude [rad] and height [m] to Earth-fixed position [m].
pub fn geodetic_to_ecef_m(lat_rad: f64, lon_rad: f64, alt_m: f64) -> Vector3<f64> {
    let e2 = FLATTENING * (2.0 - FLATTENING);
    let (sl, cl) = lat_rad.sin_cos();
    let n = R_EARTH_M / (1.0 - e2 * sl * sl).sqrt();
    let (so, co) = lon_rad.sin_cos();
    Vector3::new((n + alt_m) * cl * co, (n + alt_m) * cl * so, (n * (1.0 - e2) + alt_m) * sl)
}

/// Geodetic up (ellipsoid normal) in Earth-fixed components.
pub fn geodetic_up_ecef(lat_rad: f64, lon_rad: f64) -> Vector3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    Vector3::new(cl * co, cl * so, sl)
}

/// Two-body plus J2 acceleration [m/s^2] at `r_m` (inertial frame with z on the pole).
pub fn gravity_j2_m_s2(r_m: &Vector3<f64>) -> Vector3<f64> {
    let r2 = r_m.norm_squared();
    let r = r2.sqrt();
    let mu_r3 = MU_EARTH_M3_S2 / (r2 * r);
    let k = 1.5 * J2 * (R_EARTH_M * R_EARTH_M) / r2;
    let z2 = r_m.z * r_m.z / r2;
    Vector3::new(
        -mu_r3 * r_m.x * (1.0 + k * (1.0 - 5.0 * z2)),
        -mu_r3 * r_m.y * (1.0 + k * (1.0 - 5.0 * z2)),
        -mu_r3 * r_m.z * (1.0 + k * (3.0 - 5.0 * z2)),
    )
}

/// One RK4 step of two-body + J2 motion.
pub fn rk4_step(r: &mut Vector3<f64>, v: &mut Vector3<f64>, h: f64) {
    let (r0, v0) = (*r, *v);
    let a1 = gravity_j2_m_s2(&r0);
    let (r2, v2) = (r0 + v0 * (0.5 * h), v0 + a1 * (0.5 * h));
    let a2 = gravity_j2_m_s2(&r2);
    let (r3, v3) = (r0 + v2 * (0.5 * h), v0 + a2 * (0.5 * h));
    let a3 = gravity_j2_m_s2(&r3);
    let (r4, v4) = (r0 + v3 * h, v0 + a3 * h);
    let a4 = gravity_j2_m_s2(&r4);
    *r = r0 + (v0 + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
    *v = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
}

/// Propagates `(r, v)` by `dt_s` (either sign) in RK4 steps of at most `max_step_s`.
pub fn propagate(r: &mut Vector3<f64>, v: &mut Vector3<f64>, dt_s: f64, max_step_s: f64) {
    if dt_s == 0.0 {
        return;
    }
    let n = (dt_s.abs() / max_step_s).ceil().max(1.0);
    let h = dt_s / n;
    for _ in 0..n as usize {
        rk4_step(r, v, h);
    }
}

/// Cylindrical Earth shadow: true when `r_m` is behind the Earth as seen from the Sun.
pub fn in_shadow(r_m: &Vector3<f64>, sun_dir: &Vector3<f64>) -> bool {
    let along = r_m.dot(sun_dir);
    along < 0.0 && (r_m - sun_dir * along).norm() < R_EARTH_M
}

/// DCM ECI -> Earth-fixed for a uniformly rotating Earth: a frame rotation by
/// `angle_rad` about z (the Earth rotation angle).
pub fn c_ecef_eci_uniform(angle_rad: f64) -> Matrix3<f64> {
    let (s, c) = angle_rad.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geodetic_and_j2_sanity() {
        let r = geodetic_to_ecef_m(0.0, 0.0, 0.0);
        assert!((r - Vector3::new(R_EARTH_M, 0.0, 0.0)).norm() < 1e-6);
        let p = geodetic_to_ecef_m(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert!((p.z - R_EARTH_M * (1.0 - FLATTENING)).abs() < 1e-6);
        // Energy of a J2 orbit is conserved by the integrator over one orbit (to ~1e-9 relative).
        let (mut r, mut v) = (Vector3::new(6.9e6, 0.0, 0.0), Vector3::new(0.0, 1000.0, 7500.0));
        let energy = |r: &Vector3<f64>, v: &Vector3<f64>| {
            let rn = r.norm();
            0.5 * v.norm_squared() - MU_EARTH_M3_S2 / rn * (1.0 - J2 * 0.5 * (R_EARTH_M / rn).powi(2) * (3.0 * (r.z / rn).powi(2) - 1.0))
        };
        let e0 = energy(&r, &v);
        propagate(&mut r, &mut v, 5700.0, 10.0);
        assert!(((energy(&r, &v) - e0) / e0).abs() < 1e-9);
    }
}
