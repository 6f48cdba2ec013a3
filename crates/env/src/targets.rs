//! Earth-fixed targets (ground stations, imaging sites): look angles to a
//! spacecraft and the windows when it is above an elevation mask.

use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

use crate::error::{finite, finite3, EnvError};
use crate::frames::c_itrf_gcrf;
use crate::geodetic::Geodetic;
use crate::time::{add_seconds, EarthOrientation};

/// Elevation, azimuth (from north through east) and range of a spacecraft seen from a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    pub elevation_rad: f64,
    pub azimuth_rad: f64,
    pub range_m: f64,
}

/// A point fixed on the Earth, with its ITRF position and local axes precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub site: Geodetic,
    r_itrf_m: Vector3<f64>,
    c_ned_itrf: Matrix3<f64>,
}

impl Target {
    /// A target at geodetic `site`; latitude within +-90 deg, height above -12 km.
    pub fn new(site: Geodetic) -> Result<Self, EnvError> {
        finite("lat", site.lat_rad)?;
        finite("lon", site.lon_rad)?;
        finite("alt", site.alt_m)?;
        if site.lat_rad.abs() > std::f64::consts::FRAC_PI_2 {
            return Err(EnvError::input("lat", format!("must be within +-90 deg, found {} deg", site.lat_rad.to_degrees())));
        }
        if site.alt_m < -12e3 {
            return Err(EnvError::input("alt", format!("must be above -12 km, found {} m", site.alt_m)));
        }
        Ok(Target { site, r_itrf_m: site.to_itrf_m(), c_ned_itrf: site.c_ned_itrf() })
    }

    /// Look angles to a spacecraft at `r_gcrf_m` at `epoch` (the station-to-spacecraft
    /// vector is rotated to the local horizon; refraction is not modelled).
    pub fn look(&self, epoch: Epoch, r_gcrf_m: &Vector3<f64>, eop: &EarthOrientation) -> Result<Look, EnvError> {
        finite3("r_gcrf_m", r_gcrf_m)?;
        self.look_itrf(&(c_itrf_gcrf(epoch, eop) * r_gcrf_m))
    }

    /// Look angles to a spacecraft at the Earth-fixed position `r_itrf_m`.
    pub fn look_itrf(&self, r_itrf_m: &Vector3<f64>) -> Result<Look, EnvError> {
        let (rho_ned, range_m, elevation_rad) = self.elevation_itrf(r_itrf_m)?;
        Ok(Look { elevation_rad, azimuth_rad: rho_ned.y.atan2(rho_ned.x).rem_euclid(std::f64::consts::TAU), range_m })
    }

    /// The line of sight to `r_itrf_m` in the local NED axes, its length [m]
    /// and its elevation [rad] (what the window search needs, without the azimuth).
    fn elevation_itrf(&self, r_itrf_m: &Vector3<f64>) -> Result<(Vector3<f64>, f64, f64), EnvError> {
        let rho_ned = self.c_ned_itrf * (r_itrf_m - self.r_itrf_m);
        let range_m = rho_ned.norm();
        if range_m == 0.0 {
            return Err(EnvError::input("r_gcrf_m", "coincides with the target"));
        }
        Ok((rho_ned, range_m, (-rho_ned.z / range_m).asin()))
    }

    /// Intervals `(rise, set)` in `[start, start + duration_s]` when the
    /// spacecraft is above `mask_rad`. `r_gcrf_m(t)` gives its position at
    /// `epoch`. The scan step must be shorter than the briefest pass to be
    /// found (30 s finds every LEO pass above a few degrees); edges are refined
    /// by bisection to 1 ms. A window open at either end is clipped to it.
    pub fn visibility_windows<F>(&self, start: Epoch, duration_s: f64, step_s: f64, mask_rad: f64, eop: &EarthOrientation, mut r_gcrf_m: F) -> Result<Vec<(Epoch, Epoch)>, EnvError>
    where
        F: FnMut(Epoch) -> Result<Vector3<f64>, EnvError>,
    {
        self.visibility_windows_itrf(start, duration_s, step_s, mask_rad, |e| Ok(c_itrf_gcrf(e, eop) * r_gcrf_m(e)?))
    }

    /// As [`Self::visibility_windows`], with `r_itrf_m(t)` giving the
    /// spacecraft's Earth-fixed position (for callers that already have it or
    /// can rotate it more cheaply).
    pub fn visibility_windows_itrf<F>(&self, start: Epoch, duration_s: f64, step_s: f64, mask_rad: f64, mut r_itrf_m: F) -> Result<Vec<(Epoch, Epoch)>, EnvError>
    where
        F: FnMut(Epoch) -> Result<Vector3<f64>, EnvError>,
    {
        if !(step_s > 0.0 && step_s.is_finite()) {
            return Err(EnvError::input("step_s", format!("must be positive, found {step_s}")));
        }
        if !(duration_s >= 0.0 && duration_s.is_finite()) {
            return Err(EnvError::input("duration_s", format!("must be non-negative, found {duration_s}")));
        }
        finite("mask", mask_rad)?;
        let mut above = |t: f64| -> Result<bool, EnvError> {
            let e = add_seconds(start, t);
            Ok(self.elevation_itrf(&r_itrf_m(e)?)?.2 > mask_rad)
        };
        let mut windows = Vec::new();
        let mut rise = if above(0.0)? { Some(0.0) } else { None };
        let n = (duration_s / step_s).ceil() as usize;
        let mut t0 = 0.0;
        for i in 1..=n {
            let t1 = (i as f64 * step_s).min(duration_s);
            let up = above(t1)?;
            if up != rise.is_some() {
                let (mut lo, mut hi) = (t0, t1);
                while hi - lo > 1e-3 {
                    let mid = 0.5 * (lo + hi);
                    if above(mid)? == up {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let edge = 0.5 * (lo + hi);
                match rise.take() {
                    Some(r) => windows.push((add_seconds(start, r), add_seconds(start, edge))),
                    None => rise = Some(edge),
                }
            }
            t0 = t1;
        }
        if let Some(r) = rise {
            windows.push((add_seconds(start, r), add_seconds(start, duration_s)));
        }
        Ok(windows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::c_itrf_gcrf;
    use crate::time::parse_epoch;

    #[test]
    fn overhead_spacecraft_is_at_zenith() {
        let e = parse_epoch("2025-05-05T05:05:05").unwrap();
        let eop = EarthOrientation::default();
        let site = Geodetic { lat_rad: 0.7, lon_rad: -1.3, alt_m: 200.0 };
        let t = Target::new(site).unwrap();
        let above = Geodetic { alt_m: 525e3, ..site }.to_itrf_m();
        let r_gcrf = c_itrf_gcrf(e, &eop).transpose() * above;
        let look = t.look(e, &r_gcrf, &eop).unwrap();
        assert!((look.elevation_rad.to_degrees() - 90.0).abs() < 1e-7);
        assert!((look.range_m - 524_800.0).abs() < 1e-3);
        assert!(Target::new(Geodetic { lat_rad: 2.0, ..site }).is_err());
    }

    #[test]
    fn windows_of_a_spacecraft_fixed_over_a_rotating_earth() {
        // A spacecraft fixed in GCRF sweeps over the target once per sidereal day.
        let e = parse_epoch("2025-01-01T00:00:00").unwrap();
        let eop = EarthOrientation::default();
        let t = Target::new(Geodetic { lat_rad: 0.0, lon_rad: 0.0, alt_m: 0.0 }).unwrap();
        let r = c_itrf_gcrf(e, &eop).transpose() * Vector3::new(7.0e6, 0.0, 0.0);
        let w = t.visibility_windows(e, 86_400.0, 60.0, 0.0, &eop, |_| Ok(r)).unwrap();
        // Open at the start (overhead), one more pass a sidereal day later is just cut by the end.
        assert_eq!(w.len(), 2);
        assert_eq!(w[0].0, e);
        let half_width_s = (6_378_137.0_f64 / 7.0e6).acos() / crate::frames::EARTH_ROTATION_RAD_S;
        assert!(((w[0].1 - e).to_seconds() - half_width_s).abs() < 1.0);
    }
}
