//! Reference frames and the rotations between them.
//!
//! - **GCRF** is the inertial frame of the whole crate ("ECI"). J2000 (EME2000)
//!   differs from it by the constant frame bias (about 23 mas: 0.8 m at LEO
//!   radius, 40 m at the Moon's distance); the bias is *included* in
//!   [`c_mod_gcrf`], so mean-of-J2000 inputs go through [`c_gcrf_j2000`].
//! - **Mean/true of date**: IAU 2006 precession (Fukushima-Williams angles) and
//!   IAU 2000B nutation (77 terms, 1 mas).
//! - **ITRF** (Earth-fixed): GCRF -> true of date -> rotation by the Greenwich
//!   apparent sidereal time (IAU 2006 GMST from the Earth rotation angle, plus
//!   the equation of the equinoxes) -> polar motion (optional, from
//!   [`EarthOrientation`]; zero by default). The TIO locator s' (< 0.1 mas) is left out.
//! - **TEME** (SGP4 output): true equator, mean equinox; it is the pseudo
//!   Earth-fixed frame turned back by the IAU-82 GMST, as SGP4 defines it.
//! - **LVLH**: x along-track (completes the triad), y = -orbit normal, z = nadir.
//!
//! Every `c_ab` maps components in frame B to components in frame A.

use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

use crate::nutation_table::TERMS;
use crate::time::{tt_centuries, ut1_days, EarthOrientation};

/// Arcseconds to radians.
pub const ARCSEC_RAD: f64 = std::f64::consts::PI / (180.0 * 3600.0);
/// Nominal Earth rotation rate [rad/s] (IERS Conventions).
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_146_706_979e-5;
const TAU: f64 = std::f64::consts::TAU;

/// Coordinate rotation about x by `a` [rad] (passive: components in the rotated frame).
pub fn rot1(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// Coordinate rotation about y by `a` [rad].
pub fn rot2(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// Coordinate rotation about z by `a` [rad].
pub fn rot3(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

fn poly(t: f64, c: &[f64]) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * t + k)
}

/// IAU 2006 Fukushima-Williams angles (gamma_bar, phi_bar, psi_bar, eps_A) [rad]
/// at `t` TT centuries since J2000 (IERS Conventions 2010, eq. 5.40 and 5.39).
fn fw_angles(t: f64) -> [f64; 4] {
    [
        poly(t, &[-0.052928, 10.556378, 0.4932044, -0.00031238, -0.000002788, 0.0000000260]),
        poly(t, &[84381.412819, -46.811016, 0.0511268, 0.00053289, -0.000000440, -0.0000000176]),
        poly(t, &[-0.041775, 5038.481484, 1.5584175, -0.00018522, -0.000026452, -0.0000000148]),
        poly(t, &[84381.406, -46.836769, -0.0001831, 0.00200340, -0.000000576, -0.0000000434]),
    ]
    .map(|a| a * ARCSEC_RAD)
}

/// Mean obliquity of the ecliptic of date (IAU 2006) [rad] at `t` TT centuries.
pub fn mean_obliquity_rad(t: f64) -> f64 {
    fw_angles(t)[3]
}

/// Nutation in longitude and obliquity (IAU 2000B) [rad] at `t` TT centuries.
pub fn nutation_rad(t: f64) -> (f64, f64) {
    let turn = 1_296_000.0;
    let args = [
        485868.249036 + 1717915923.2178 * t,
        1287104.79305 + 129596581.0481 * t,
        335779.526232 + 1739527262.8478 * t,
        1072260.70369 + 1602961601.2090 * t,
        450160.398036 - 6962890.5431 * t,
    ]
    .map(|a| (a % turn) * ARCSEC_RAD);
    let (mut dpsi, mut deps) = (0.0, 0.0);
    for (m, c) in TERMS.iter() {
        let arg: f64 = m.iter().zip(args.iter()).map(|(&k, &a)| f64::from(k) * a).sum();
        let (s, co) = arg.sin_cos();
        dpsi += (c[0] + c[1] * t) * s + c[2] * co;
        deps += (c[3] + c[4] * t) * co + c[5] * s;
    }
    let unit = ARCSEC_RAD * 1e-7;
    // Fixed offsets standing in for the planetary terms (IAU 2000B).
    (dpsi * unit - 0.135e-3 * ARCSEC_RAD, deps * unit + 0.388e-3 * ARCSEC_RAD)
}

/// Mean-of-date equator and equinox from GCRF (frame bias and IAU 2006 precession).
pub fn c_mod_gcrf(epoch: Epoch) -> Matrix3<f64> {
    let [g, p, s, e] = fw_angles(tt_centuries(epoch));
    rot1(-e) * rot3(-s) * rot1(p) * rot3(g)
}

/// GCRF from mean equator and equinox of J2000 (the frame-bias matrix, transposed).
pub fn c_gcrf_j2000() -> Matrix3<f64> {
    let [g, p, s, e] = fw_angles(0.0);
    (rot1(-e) * rot3(-s) * rot1(p) * rot3(g)).transpose()
}

/// True-of-date equator and equinox from GCRF (bias, precession, nutation).
pub fn c_tod_gcrf(epoch: Epoch) -> Matrix3<f64> {
    let t = tt_centuries(epoch);
    c_tod_gcrf_with(t, nutation_rad(t))
}

fn c_tod_gcrf_with(t: f64, (dpsi, deps): (f64, f64)) -> Matrix3<f64> {
    let [g, p, s, e] = fw_angles(t);
    rot1(-(e + deps)) * rot3(-(s + dpsi)) * rot1(p) * rot3(g)
}

/// Earth rotation angle [rad] at `ut1_days` since J2000.
pub fn earth_rotation_angle_rad(ut1_days: f64) -> f64 {
    let frac = ut1_days.rem_euclid(1.0);
    (TAU * (frac + 0.779_057_273_264_0 + 0.002_737_811_911_354_48 * ut1_days)).rem_euclid(TAU)
}

/// Greenwich apparent sidereal time [rad]: IAU 2006 GMST plus the equation of
/// the equinoxes (with its two largest complementary terms).
pub fn gast_rad(epoch: Epoch, eop: &EarthOrientation) -> f64 {
    let t = tt_centuries(epoch);
    gast_with(epoch, eop, t, nutation_rad(t).0)
}

fn gast_with(epoch: Epoch, eop: &EarthOrientation, t: f64, dpsi: f64) -> f64 {
    let era = earth_rotation_angle_rad(ut1_days(epoch, eop.ut1_minus_utc_s));
    let gmst = era + poly(t, &[0.014506, 4612.156534, 1.3915817, -0.00000044, -0.000029956, -0.0000000368]) * ARCSEC_RAD;
    let om = ((450160.398036 - 6962890.5431 * t) % 1_296_000.0) * ARCSEC_RAD;
    let ee = dpsi * mean_obliquity_rad(t).cos() + (2640.96e-6 * om.sin() + 63.52e-6 * (2.0 * om).sin()) * ARCSEC_RAD;
    (gmst + ee).rem_euclid(TAU)
}

/// The true-of-date rotation and GAST together (one nutation evaluation).
fn tod_and_gast(epoch: Epoch, eop: &EarthOrientation) -> (Matrix3<f64>, f64) {
    let t = tt_centuries(epoch);
    let nut = nutation_rad(t);
    (c_tod_gcrf_with(t, nut), gast_with(epoch, eop, t, nut.0))
}

/// IAU-82 Greenwich mean sidereal time [rad] (the angle SGP4's TEME is defined with).
pub fn gmst82_rad(epoch: Epoch, eop: &EarthOrientation) -> f64 {
    let tu = ut1_days(epoch, eop.ut1_minus_utc_s) / 36_525.0;
    let seconds = 67_310.548_41 + (876_600.0 * 3600.0 + 8_640_184.812_866) * tu + 0.093_104 * tu * tu - 6.2e-6 * tu * tu * tu;
    (seconds.rem_euclid(86_400.0) / 86_400.0) * TAU
}

fn c_itrf_tirs(eop: &EarthOrientation) -> Matrix3<f64> {
    rot1(-eop.yp_rad) * rot2(-eop.xp_rad)
}

/// ITRF (Earth-fixed) from GCRF.
pub fn c_itrf_gcrf(epoch: Epoch, eop: &EarthOrientation) -> Matrix3<f64> {
    let (tod, gast) = tod_and_gast(epoch, eop);
    c_itrf_tirs(eop) * rot3(gast) * tod
}

/// GCRF from TEME of `epoch` (the SGP4 output frame).
pub fn c_gcrf_teme(epoch: Epoch, eop: &EarthOrientation) -> Matrix3<f64> {
    // TEME -> pseudo Earth-fixed by GMST82, then back to GCRF by GAST and N P B.
    let (tod, gast) = tod_and_gast(epoch, eop);
    tod.transpose() * rot3(gmst82_rad(epoch, eop) - gast)
}

/// Position and velocity from GCRF to ITRF [m, m/s]; the velocity is relative
/// to the rotating Earth.
pub fn gcrf_to_itrf(epoch: Epoch, eop: &EarthOrientation, r_gcrf_m: &Vector3<f64>, v_gcrf_m_s: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let w = c_itrf_tirs(eop);
    let (tod, gast) = tod_and_gast(epoch, eop);
    let c_tirs_gcrf = rot3(gast) * tod;
    let r_tirs = c_tirs_gcrf * r_gcrf_m;
    let omega = Vector3::new(0.0, 0.0, EARTH_ROTATION_RAD_S);
    let v_tirs = c_tirs_gcrf * v_gcrf_m_s - omega.cross(&r_tirs);
    (w * r_tirs, w * v_tirs)
}

/// Position and velocity from ITRF (velocity relative to the Earth) to GCRF [m, m/s].
pub fn itrf_to_gcrf(epoch: Epoch, eop: &EarthOrientation, r_itrf_m: &Vector3<f64>, v_itrf_m_s: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let w = c_itrf_tirs(eop);
    let (tod, gast) = tod_and_gast(epoch, eop);
    let c_gcrf_tirs = (rot3(gast) * tod).transpose();
    let r_tirs = w.transpose() * r_itrf_m;
    let omega = Vector3::new(0.0, 0.0, EARTH_ROTATION_RAD_S);
    let v_tirs = w.transpose() * v_itrf_m_s + omega.cross(&r_tirs);
    (c_gcrf_tirs * r_tirs, c_gcrf_tirs * v_tirs)
}

/// LVLH from the inertial frame of `r`, `v`: z to nadir, y opposite the orbit
/// normal, x = y x z (along the velocity for a circular orbit). `None` when
/// `r` and `v` are parallel or zero.
pub fn c_lvlh_eci(r_eci: &Vector3<f64>, v_eci: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let h = r_eci.cross(v_eci);
    let (rn, hn) = (r_eci.norm(), h.norm());
    if rn == 0.0 || hn <= 1e-12 * rn * v_eci.norm() || !hn.is_finite() {
        return None;
    }
    let z = -r_eci / rn;
    let y = -h / hn;
    let x = y.cross(&z);
    Some(Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    fn orthonormal(c: &Matrix3<f64>) -> bool {
        (c * c.transpose() - Matrix3::identity()).norm() < 1e-14 && (c.determinant() - 1.0).abs() < 1e-14
    }

    #[test]
    fn rotations_are_proper() {
        let e = parse_epoch("2024-06-01T00:00:00").unwrap();
        let eop = EarthOrientation { ut1_minus_utc_s: 0.1, xp_rad: 1e-6, yp_rad: 2e-6 };
        for c in [c_mod_gcrf(e), c_tod_gcrf(e), c_itrf_gcrf(e, &eop), c_gcrf_teme(e, &eop), c_gcrf_j2000()] {
            assert!(orthonormal(&c));
        }
    }

    #[test]
    fn frame_bias_is_tens_of_mas() {
        let b = c_gcrf_j2000();
        let angle = ((b.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos() / ARCSEC_RAD;
        assert!(angle > 0.01 && angle < 0.05, "{angle} arcsec");
    }

    #[test]
    fn era_at_j2000_and_rate() {
        // ERA(J2000) = 0.7790572732640 turns; a sidereal day later it has turned once more.
        assert!((earth_rotation_angle_rad(0.0) - TAU * 0.779_057_273_264).abs() < 1e-12);
        let sidereal_day = 1.0 / 1.002_737_811_911_354_5;
        assert!((earth_rotation_angle_rad(sidereal_day) - earth_rotation_angle_rad(0.0)).abs() < 1e-9);
    }

    #[test]
    fn gmst82_and_gast_agree_to_the_equation_of_equinoxes() {
        let e = parse_epoch("2022-09-01T06:00:00").unwrap();
        let eop = EarthOrientation::default();
        let d = (gast_rad(e, &eop) - gmst82_rad(e, &eop) + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
        // |equation of equinoxes| < 1.2 s of time = 18 arcsec.
        assert!(d.abs() < 18.0 * ARCSEC_RAD, "{}", d / ARCSEC_RAD);
    }

    #[test]
    fn itrf_round_trip() {
        let e = parse_epoch("2026-02-03T04:05:06").unwrap();
        let eop = EarthOrientation { ut1_minus_utc_s: -0.2, xp_rad: 1e-6, yp_rad: 1.5e-6 };
        let r = Vector3::new(6.9e6, -1.0e5, 3.0e5);
        let v = Vector3::new(10.0, 1.0e3, 7.5e3);
        let (ri, vi) = gcrf_to_itrf(e, &eop, &r, &v);
        let (rb, vb) = itrf_to_gcrf(e, &eop, &ri, &vi);
        assert!((rb - r).norm() < 1e-6 && (vb - v).norm() < 1e-9);
    }

    #[test]
    fn lvlh_axes() {
        let r = Vector3::new(7.0e6, 0.0, 0.0);
        let v = Vector3::new(0.0, 7.5e3, 0.0);
        let c = c_lvlh_eci(&r, &v).unwrap();
        assert!((c * v.normalize() - Vector3::x()).norm() < 1e-15);
        assert!((c * (-r.normalize()) - Vector3::z()).norm() < 1e-15);
        assert!(c_lvlh_eci(&r, &(2.0 * r)).is_none());
    }
}
