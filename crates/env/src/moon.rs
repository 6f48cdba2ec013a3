//! Analytic geocentric Moon position, GCRF: the truncated lunar theory of
//! Montenbruck & Gill (Satellite Orbits, 2000, sec. 3.3.2), referred to the
//! ecliptic and equinox of J2000. About 0.1 deg; enough for star-tracker keep-out.

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::frames::{c_gcrf_j2000, mean_obliquity_rad, rot1};
use crate::time::tt_centuries;

/// Geocentric Moon position in GCRF [m].
pub fn moon_position_gcrf_m(epoch: Epoch) -> Vector3<f64> {
    let t = tt_centuries(epoch);
    let deg = std::f64::consts::PI / 180.0;
    let arcsec = deg / 3600.0;
    let l0 = 218.316_17 + 481_267.880_88 * t - 1.3972 * t;
    let l = (134.962_92 + 477_198.867_53 * t) * deg;
    let lp = (357.525_43 + 35_999.049_44 * t) * deg;
    let f = (93.272_83 + 483_202.018_73 * t) * deg;
    let d = (297.850_27 + 445_267.111_35 * t) * deg;
    let dlon = 22_640.0 * l.sin() + 769.0 * (2.0 * l).sin() - 4_586.0 * (l - 2.0 * d).sin() + 2_370.0 * (2.0 * d).sin()
        - 668.0 * lp.sin()
        - 412.0 * (2.0 * f).sin()
        - 212.0 * (2.0 * l - 2.0 * d).sin()
        - 206.0 * (l + lp - 2.0 * d).sin()
        + 192.0 * (l + 2.0 * d).sin()
        - 165.0 * (lp - 2.0 * d).sin()
        + 148.0 * (l - lp).sin()
        - 125.0 * d.sin()
        - 110.0 * (l + lp).sin()
        - 55.0 * (2.0 * f - 2.0 * d).sin();
    let lon = l0 * deg + dlon * arcsec;
    let lat = 18_520.0 * arcsec * (f + (dlon + 412.0 * (2.0 * f).sin() + 541.0 * lp.sin()) * arcsec).sin()
        + (-526.0 * (f - 2.0 * d).sin() + 44.0 * (l + f - 2.0 * d).sin() - 31.0 * (-l + f - 2.0 * d).sin() - 25.0 * (-2.0 * l + f).sin()
            - 23.0 * (lp + f - 2.0 * d).sin()
            + 21.0 * (-l + f).sin()
            + 11.0 * (-lp + f - 2.0 * d).sin())
            * arcsec;
    let r_m = (385_000.0 - 20_905.0 * l.cos() - 3_699.0 * (2.0 * d - l).cos() - 2_956.0 * (2.0 * d).cos() - 570.0 * (2.0 * l).cos()
        + 246.0 * (2.0 * l - 2.0 * d).cos()
        - 205.0 * (lp - 2.0 * d).cos()
        - 171.0 * (l + 2.0 * d).cos()
        - 152.0 * (l + lp - 2.0 * d).cos())
        * 1e3;
    let r_ecl = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()) * r_m;
    c_gcrf_j2000() * rot1(-mean_obliquity_rad(0.0)) * r_ecl
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    #[test]
    fn distance_in_range() {
        for day in 0..30 {
            let e = parse_epoch("2025-01-01T00:00:00").unwrap() + hifitime::Unit::Day * f64::from(day);
            let r = moon_position_gcrf_m(e).norm();
            assert!(r > 356e6 && r < 407e6, "{r}");
        }
    }
}
