//! Analytic geometric Sun position (no aberration), GCRF.
//!
//! The Astronomical Almanac low-precision series (mean ecliptic and equinox of
//! date) rotated to the mean equator of date by the IAU 2006 obliquity and
//! then precessed to GCRF. Without the precession step the direction would be
//! 0.3-0.4 deg off in 2020-2030. The series follows the Earth-Moon barycentre;
//! the geocentre's offset from it (the Moon's position / 82.3, up to 6.4 arcsec)
//! is added from [`crate::moon`]. Measured error vs DE421: see `validation/env/README.md`.

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::frames::{c_mod_gcrf, mean_obliquity_rad, rot1};
use crate::moon::moon_position_gcrf_m;
use crate::time::tt_centuries;

/// Astronomical unit [m] (IAU 2012).
pub const AU_M: f64 = 149_597_870_700.0;
/// Earth-Moon mass ratio (DE421): the barycentre is 1/(1 + ratio) of the way to the Moon.
pub const EARTH_MOON_MASS_RATIO: f64 = 81.300_57;
/// Nominal solar radius [m] (the eclipse model's value).
pub const SUN_RADIUS_M: f64 = 696_000e3;

/// Geocentric Sun position in GCRF [m].
pub fn sun_position_gcrf_m(epoch: Epoch) -> Vector3<f64> {
    let t = tt_centuries(epoch);
    let deg = std::f64::consts::PI / 180.0;
    let l0 = (280.46646 + 36_000.769_83 * t + 0.000_303_2 * t * t) * deg;
    let m = (357.52911 + 35_999.050_29 * t - 0.000_153_7 * t * t) * deg;
    let e = 0.016_708_634 - 0.000_042_037 * t - 0.000_000_126_7 * t * t;
    let c = ((1.914_602 - 0.004_817 * t - 0.000_014 * t * t) * m.sin() + (0.019_993 - 0.000_101 * t) * (2.0 * m).sin() + 0.000_289 * (3.0 * m).sin()) * deg;
    let lambda = l0 + c;
    let nu = m + c;
    let r_m = 1.000_001_018 * (1.0 - e * e) / (1.0 + e * nu.cos()) * AU_M;
    let r_ecl = Vector3::new(lambda.cos(), lambda.sin(), 0.0) * r_m;
    // Ecliptic of date -> mean equator of date -> GCRF; then from the barycentre to the geocentre.
    let r_mod = rot1(-mean_obliquity_rad(t)) * r_ecl;
    c_mod_gcrf(epoch).transpose() * r_mod + moon_position_gcrf_m(epoch) / (1.0 + EARTH_MOON_MASS_RATIO)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    #[test]
    fn distance_and_equinox() {
        // At the March 2025 equinox (09:01 UTC) the Sun crosses the equator of date;
        // in GCRF it is 0.14 deg south then (precession in declination since 2000).
        let e = parse_epoch("2025-03-20T09:01:00").unwrap();
        let r = sun_position_gcrf_m(e);
        assert!((r.norm() / AU_M - 0.996).abs() < 0.002);
        let dec_of_date = ((c_mod_gcrf(e) * r).z / r.norm()).asin().to_degrees();
        assert!(dec_of_date.abs() < 0.01, "{dec_of_date}");
        let dec_gcrf = (r.z / r.norm()).asin().to_degrees();
        assert!((dec_gcrf + 0.14).abs() < 0.01, "{dec_gcrf}");
    }
}
