//! WGS-84 ellipsoid: geodetic latitude, longitude and height to and from
//! Earth-fixed (ITRF) Cartesian coordinates, and the local NED/ENU axes.

use nalgebra::{Matrix3, Vector3};

/// WGS-84 equatorial radius [m].
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 polar radius [m] (6356.752 km), the surface's lowest point: a
/// geocentric radius below it is inside the Earth.
pub const WGS84_B_M: f64 = WGS84_A_M * (1.0 - WGS84_F);

/// A geodetic position on WGS-84.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Geodetic latitude [rad].
    pub lat_rad: f64,
    /// East longitude [rad].
    pub lon_rad: f64,
    /// Height above the ellipsoid [m].
    pub alt_m: f64,
}

impl Geodetic {
    /// Earth-fixed position [m].
    pub fn to_itrf_m(&self) -> Vector3<f64> {
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        let n = WGS84_A_M / (1.0 - WGS84_E2 * sl * sl).sqrt();
        Vector3::new((n + self.alt_m) * cl * co, (n + self.alt_m) * cl * so, (n * (1.0 - WGS84_E2) + self.alt_m) * sl)
    }

    /// Geodetic coordinates of an Earth-fixed position [m] (Bowring's
    /// iteration; converged to well under a millimetre for any point outside
    /// a 50 km sphere around the centre).
    pub fn from_itrf_m(r: &Vector3<f64>) -> Geodetic {
        let p = r.x.hypot(r.y);
        let lon = r.y.atan2(r.x);
        let b = WGS84_A_M * (1.0 - WGS84_F);
        let ep2 = WGS84_E2 / (1.0 - WGS84_E2);
        // Bowring's starting value, then Newton-like fixed point on the parametric latitude.
        let mut beta = (r.z * WGS84_A_M).atan2(p * b);
        let mut lat = 0.0;
        for _ in 0..5 {
            let (sb, cb) = beta.sin_cos();
            lat = (r.z + ep2 * b * sb * sb * sb).atan2(p - WGS84_E2 * WGS84_A_M * cb * cb * cb);
            let new_beta = ((1.0 - WGS84_F) * lat.sin()).atan2(lat.cos());
            if (new_beta - beta).abs() < 1e-15 {
                break;
            }
            beta = new_beta;
        }
        let (sl, cl) = lat.sin_cos();
        let n = WGS84_A_M / (1.0 - WGS84_E2 * sl * sl).sqrt();
        // Height from the projection on the normal (stable at all latitudes).
        let alt = p * cl + r.z * sl - WGS84_A_M * WGS84_A_M / n;
        Geodetic { lat_rad: lat, lon_rad: lon, alt_m: alt }
    }

    /// North-East-Down axes from ITRF: rows are north, east and down in ITRF.
    pub fn c_ned_itrf(&self) -> Matrix3<f64> {
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        Matrix3::new(-sl * co, -sl * so, cl, -so, co, 0.0, -cl * co, -cl * so, -sl)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_over_latitudes_and_heights() {
        for lat_deg in [-90.0, -89.9, -45.0, -0.3, 0.0, 12.0, 60.0, 89.99, 90.0] {
            for alt_m in [-100.0, 0.0, 400e3, 525e3, 36_000e3] {
                let g = Geodetic { lat_rad: f64::to_radians(lat_deg), lon_rad: 1.2, alt_m };
                let back = Geodetic::from_itrf_m(&g.to_itrf_m());
                assert!((back.lat_rad - g.lat_rad).abs() < 1e-12, "{lat_deg} {alt_m}");
                assert!((back.alt_m - alt_m).abs() < 1e-6, "{lat_deg} {alt_m}: {}", back.alt_m);
            }
        }
    }

    #[test]
    fn poles_and_equator() {
        let pole = Geodetic { lat_rad: std::f64::consts::FRAC_PI_2, lon_rad: 0.0, alt_m: 0.0 }.to_itrf_m();
        assert!((pole.z - 6_356_752.314_245).abs() < 1e-3);
        let eq = Geodetic { lat_rad: 0.0, lon_rad: 0.0, alt_m: 0.0 }.to_itrf_m();
        assert!((eq.x - WGS84_A_M).abs() < 1e-9);
        let ned = Geodetic { lat_rad: 0.0, lon_rad: 0.0, alt_m: 0.0 }.c_ned_itrf();
        assert!((ned * Vector3::z() - Vector3::x()).norm() < 1e-15); // +Z points north at (0, 0)
    }
}
