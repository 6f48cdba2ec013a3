//! Circular Sun-synchronous orbit design: inclination from the J2
//! nodal-precession condition, right ascension of the ascending node from the
//! Sun's right ascension and the local time of the ascending node (LTAN,
//! apparent solar time), and a TLE for it.

use hifitime::Epoch;

use super::tle::with_checksum;
use super::{EARTH_J2, EARTH_MU_M3_S2, EARTH_RADIUS_M};
use crate::error::{finite, EnvError};
use crate::frames::c_gcrf_teme;
use crate::sun::sun_position_gcrf_m;
use crate::time::EarthOrientation;

/// Mean motion of the mean Sun [rad/s]: one turn per tropical year (365.2421897 d).
pub const SUN_MEAN_MOTION_RAD_S: f64 = std::f64::consts::TAU / (365.242_189_7 * 86_400.0);

/// WGS-72 constants of SGP4 (km, km^3/s^2), used to fit the TLE's Kozai mean motion.
const WGS72_MU_KM3_S2: f64 = 398_600.8;
const WGS72_RADIUS_KM: f64 = 6_378.135;
const WGS72_J2: f64 = 0.001_082_616;

fn check_alt(alt_m: f64) -> Result<f64, EnvError> {
    finite("alt_m", alt_m)?;
    if !(100e3..=5_000e3).contains(&alt_m) {
        return Err(EnvError::input("alt_m", format!("Sun-synchronous design needs 100-5000 km, found {} km", alt_m / 1e3)));
    }
    Ok(alt_m)
}

/// Inclination [rad] of the circular Sun-synchronous orbit at `alt_m` above
/// the equatorial radius: cos i = -dOmega/dt / (3/2 n J2 (R/a)^2).
pub fn sso_inclination_rad(alt_m: f64) -> Result<f64, EnvError> {
    let a = EARTH_RADIUS_M + check_alt(alt_m)?;
    let n = (EARTH_MU_M3_S2 / (a * a * a)).sqrt();
    let cos_i = -SUN_MEAN_MOTION_RAD_S / (1.5 * n * EARTH_J2 * (EARTH_RADIUS_M / a).powi(2));
    Ok(cos_i.acos())
}

/// RAAN in TEME of `epoch` [rad, 0..2pi] putting the ascending node at local
/// apparent solar time `ltan_h` (the Sun's TEME right ascension + 15 deg/h (LTAN - 12 h)).
pub fn sso_raan_teme_rad(epoch: Epoch, ltan_h: f64) -> Result<f64, EnvError> {
    finite("ltan_h", ltan_h)?;
    if !(0.0..24.0).contains(&ltan_h) {
        return Err(EnvError::input("ltan_h", format!("must be in [0, 24) hours, found {ltan_h}")));
    }
    let s = c_gcrf_teme(epoch, &EarthOrientation::default()).transpose() * sun_position_gcrf_m(epoch);
    Ok((s.y.atan2(s.x) + (ltan_h - 12.0) * std::f64::consts::PI / 12.0).rem_euclid(std::f64::consts::TAU))
}

/// Kozai mean motion [rad/min] whose SGP4 (WGS-72) Brouwer mean motion is
/// that of a circular orbit of radius `a_km` at inclination `inc_rad`.
fn kozai_mean_motion_rad_min(a_km: f64, inc_rad: f64) -> f64 {
    let xke = 60.0 / (WGS72_RADIUS_KM.powi(3) / WGS72_MU_KM3_S2).sqrt();
    let n_brouwer = xke * (WGS72_RADIUS_KM / a_km).powf(1.5);
    let d1 = 0.75 * WGS72_J2 * (3.0 * inc_rad.cos().powi(2) - 1.0);
    let mut n = n_brouwer;
    for _ in 0..20 {
        // SGP4's recovery of the Brouwer mean motion from the Kozai one, inverted by fixed point.
        let ak = (xke / n).powf(2.0 / 3.0);
        let del = d1 / (ak * ak);
        let adel = ak * (1.0 - del * del - del * (1.0 / 3.0 + 134.0 * del * del / 81.0));
        n = n_brouwer * (1.0 + d1 / (adel * adel));
    }
    n
}

/// A TLE (WGS-72 mean elements) for a circular Sun-synchronous orbit at
/// `alt_m` with the node at `ltan_h`, at `epoch`: eccentricity 0, argument of
/// perigee 0, spacecraft at the ascending node at epoch, no drag term.
/// Catalogue number 99999, designator 26001A.
pub fn sso_tle(alt_m: f64, ltan_h: f64, epoch: Epoch) -> Result<(String, String), EnvError> {
    let inc = sso_inclination_rad(alt_m)?;
    let raan = sso_raan_teme_rad(epoch, ltan_h)?;
    let n_rev_day = kozai_mean_motion_rad_min(EARTH_RADIUS_M / 1e3 + alt_m / 1e3, inc) * 1440.0 / std::f64::consts::TAU;
    let (y, _, _, _, _, _, _) = epoch.to_gregorian_utc();
    if !(1957..2057).contains(&y) {
        return Err(EnvError::input("epoch", format!("TLE epochs must lie in 1957-2056, found {y}")));
    }
    let jan1 = Epoch::from_gregorian_utc_at_midnight(y, 1, 1);
    let doy = 1.0 + (epoch - jan1).to_unit(hifitime::Unit::Day);
    let l1 = format!("1 99999U 26001A   {:02}{:012.8}  .00000000  00000-0  00000-0 0  999", y % 100, doy);
    let l2 = format!("2 99999 {:8.4} {:8.4} 0000000 {:8.4} {:8.4} {:11.8}{:5}", inc.to_degrees(), raan.to_degrees(), 0.0, 0.0, n_rev_day, 0);
    Ok((with_checksum(l1), with_checksum(l2)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orbit::tle::Tle;
    use crate::time::parse_epoch;

    #[test]
    fn inclination_at_525_km() {
        let i = sso_inclination_rad(525e3).unwrap().to_degrees();
        assert!((i - 97.497).abs() < 0.001, "{i}");
        assert!(sso_inclination_rad(50e3).is_err());
    }

    #[test]
    fn tle_round_trips_through_sgp4() {
        let epoch = parse_epoch("2025-03-20T00:00:00").unwrap();
        let (l1, l2) = sso_tle(525e3, 15.0, epoch).unwrap();
        assert_eq!((l1.len(), l2.len()), (69, 69));
        let tle = Tle::from_lines(&l1, &l2).unwrap();
        assert!((tle.epoch() - epoch).abs().to_seconds() < 1e-3);
        // Mean altitude over one orbit near 525 km (short-period J2 terms average out).
        let mut sum = 0.0;
        for k in 0..95 {
            sum += tle.state_teme_m(f64::from(k)).unwrap().0.norm();
        }
        let mean_alt_km = sum / 95.0 / 1e3 - 6_378.137;
        assert!((mean_alt_km - 525.0).abs() < 5.0, "{mean_alt_km}");
        // At the March equinox the Sun's RA is ~0, so a 15:00 node has RA ~ 45 deg.
        let raan_deg: f64 = l2[17..25].trim().parse().unwrap();
        assert!((raan_deg - 45.0).abs() < 1.0, "{raan_deg}");
    }
}
