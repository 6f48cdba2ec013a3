//! Earth shadow: conical umbra/penumbra illumination fraction (spherical Earth
//! of radius 6378.137 km, Sun of radius 696 000 km), a cylindrical option, and
//! the entry/exit times along a trajectory.

use nalgebra::Vector3;

use crate::error::EnvError;
use crate::sun::SUN_RADIUS_M;

/// Earth radius of the shadow model [m] (WGS-84 equatorial radius).
pub const EARTH_SHADOW_RADIUS_M: f64 = 6_378_137.0;

/// Apparent angular radii of the Sun and the Earth and their separation, seen
/// from the spacecraft [rad].
#[derive(Debug, Clone, Copy)]
struct Disks {
    sun: f64,
    earth: f64,
    separation: f64,
}

fn disks(r_sat_m: &Vector3<f64>, r_sun_m: &Vector3<f64>) -> Disks {
    let to_sun = r_sun_m - r_sat_m;
    let (d_sun, d_earth) = (to_sun.norm(), r_sat_m.norm());
    let sun = (SUN_RADIUS_M / d_sun).min(1.0).asin();
    let earth = (EARTH_SHADOW_RADIUS_M / d_earth).min(1.0).asin();
    let cos_sep = (-r_sat_m.dot(&to_sun) / (d_sun * d_earth)).clamp(-1.0, 1.0);
    Disks { sun, earth, separation: cos_sep.acos() }
}

/// Fraction of the solar disk visible from `r_sat_m` (conical model), in [0, 1];
/// both positions geocentric in one inertial frame [m].
pub fn illumination(r_sat_m: &Vector3<f64>, r_sun_m: &Vector3<f64>) -> f64 {
    let Disks { sun: a, earth: b, separation: c } = disks(r_sat_m, r_sun_m);
    if c >= a + b {
        1.0
    } else if c <= b - a {
        0.0
    } else if c <= a - b {
        // Annular: the Earth's disk lies inside the Sun's.
        1.0 - (b * b) / (a * a)
    } else {
        // Partial overlap of two disks (small-angle plane geometry).
        let x = (c * c + a * a - b * b) / (2.0 * c);
        let y = (a * a - x * x).max(0.0).sqrt();
        let area = a * a * (x / a).clamp(-1.0, 1.0).acos() + b * b * ((c - x) / b).clamp(-1.0, 1.0).acos() - c * y;
        (1.0 - area / (std::f64::consts::PI * a * a)).clamp(0.0, 1.0)
    }
}

/// Illumination of the cylindrical model: 0 inside the Earth's shadow cylinder, else 1.
pub fn illumination_cylindrical(r_sat_m: &Vector3<f64>, r_sun_m: &Vector3<f64>) -> f64 {
    let s = r_sun_m.normalize();
    let along = r_sat_m.dot(&s);
    if along < 0.0 && (r_sat_m - along * s).norm() < EARTH_SHADOW_RADIUS_M {
        0.0
    } else {
        1.0
    }
}

/// A shadow boundary crossing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EclipseEventKind {
    PenumbraEntry,
    UmbraEntry,
    UmbraExit,
    PenumbraExit,
}

/// A shadow boundary crossing at `t_s` seconds after the start of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EclipseEvent {
    pub kind: EclipseEventKind,
    pub t_s: f64,
}

/// Signed distances to the penumbra and umbra cones [rad], negative inside.
fn boundaries(r_sat_m: &Vector3<f64>, r_sun_m: &Vector3<f64>) -> [f64; 2] {
    let d = disks(r_sat_m, r_sun_m);
    [d.separation - (d.sun + d.earth), d.separation - (d.earth - d.sun)]
}

/// Finds every penumbra and umbra entry and exit in `[0, duration_s]`.
/// `geometry(t_s)` returns the spacecraft and Sun positions (geocentric,
/// inertial) [m]. The scan step `step_s` must be shorter than the briefest
/// shadow phase (penumbra crossings in LEO last about 8 s: 5 s is safe); each
/// crossing is refined by bisection to 1 microsecond.
pub fn eclipse_events<F>(mut geometry: F, duration_s: f64, step_s: f64) -> Result<Vec<EclipseEvent>, EnvError>
where
    F: FnMut(f64) -> Result<(Vector3<f64>, Vector3<f64>), EnvError>,
{
    if !(step_s > 0.0 && step_s.is_finite()) {
        return Err(EnvError::input("step_s", format!("must be positive, found {step_s}")));
    }
    if !(duration_s >= 0.0 && duration_s.is_finite()) {
        return Err(EnvError::input("duration_s", format!("must be non-negative, found {duration_s}")));
    }
    let mut g = |t: f64| -> Result<[f64; 2], EnvError> {
        let (r, s) = geometry(t)?;
        Ok(boundaries(&r, &s))
    };
    let mut events = Vec::new();
    let n = (duration_s / step_s).ceil() as usize;
    let (mut t0, mut g0) = (0.0, g(0.0)?);
    for i in 1..=n {
        let t1 = (i as f64 * step_s).min(duration_s);
        let g1 = g(t1)?;
        for k in 0..2 {
            if (g0[k] < 0.0) != (g1[k] < 0.0) {
                let (mut lo, mut hi) = (t0, t1);
                let entering = g1[k] < 0.0;
                while hi - lo > 1e-6 {
                    let mid = 0.5 * (lo + hi);
                    if (g(mid)?[k] < 0.0) == entering {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let kind = match (k, entering) {
                    (0, true) => EclipseEventKind::PenumbraEntry,
                    (0, false) => EclipseEventKind::PenumbraExit,
                    (_, true) => EclipseEventKind::UmbraEntry,
                    (_, false) => EclipseEventKind::UmbraExit,
                };
                events.push(EclipseEvent { kind, t_s: 0.5 * (lo + hi) });
            }
        }
        (t0, g0) = (t1, g1);
    }
    events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sun::AU_M;

    fn sun() -> Vector3<f64> {
        Vector3::new(AU_M, 0.0, 0.0)
    }

    #[test]
    fn sunlit_shadow_and_monotonic_penumbra() {
        let r = 6_903_137.0;
        assert_eq!(illumination(&Vector3::new(r, 0.0, 0.0), &sun()), 1.0);
        assert_eq!(illumination(&Vector3::new(-r, 0.0, 0.0), &sun()), 0.0);
        assert_eq!(illumination_cylindrical(&Vector3::new(-r, 0.0, 0.0), &sun()), 0.0);
        assert_eq!(illumination_cylindrical(&Vector3::new(-r, 6.4e6, 0.0), &sun()), 1.0);
        // Walking out of the shadow (edge ~67.5 deg from anti-Sun) the fraction rises monotonically.
        let mut last = 0.0;
        for i in 0..2000 {
            let ang = std::f64::consts::PI - 1.0 - 2e-4 * f64::from(i);
            let f = illumination(&Vector3::new(r * ang.cos(), r * ang.sin(), 0.0), &sun());
            assert!((0.0..=1.0).contains(&f) && f >= last - 1e-12);
            last = f;
        }
        assert_eq!(last, 1.0);
    }

    #[test]
    fn finds_entry_and_exit_of_a_circular_orbit() {
        let (r, n) = (6_903_137.0_f64, 2.0 * std::f64::consts::PI / 5_700.0);
        let geom = |t: f64| Ok((Vector3::new(r * (n * t).cos(), r * (n * t).sin(), 0.0), sun()));
        let ev = eclipse_events(geom, 5_700.0, 5.0).unwrap();
        let kinds: Vec<_> = ev.iter().map(|e| e.kind).collect();
        use EclipseEventKind::*;
        assert_eq!(kinds, vec![PenumbraEntry, UmbraEntry, UmbraExit, PenumbraExit]);
        // Symmetric about anti-Sun (t = 2850 s).
        assert!((ev[0].t_s + ev[3].t_s - 5_700.0).abs() < 1e-3);
        assert!((ev[1].t_s + ev[2].t_s - 5_700.0).abs() < 1e-3);
        // Umbra half-angle ~ asin(Re/r) less the cone's taper: cylinder bound.
        let half = (EARTH_SHADOW_RADIUS_M / r).asin() / n;
        assert!(2_850.0 - ev[1].t_s < half && 2_850.0 - ev[0].t_s > half);
    }
}
