//! The flight software's onboard models, implemented with the environment
//! crate: Sun ephemeris, IGRF-14, Earth orientation and SGP4 from the TLE the
//! spacecraft carries. They are models *on board*: the FSW reaches them only
//! through the traits of `heliotrope_fsw::models`.

use std::cell::Cell;

use heliotrope_env::frames::c_itrf_gcrf;
use heliotrope_env::igrf::{Igrf, IgrfField};
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::sun::sun_position_gcrf_m;
use heliotrope_env::time::{add_seconds, EarthOrientation};
use heliotrope_env::{EnvError, Epoch};
use heliotrope_fsw::models::{OnboardEphemeris, OnboardOrbitModel};
use nalgebra::{Matrix3, Vector3};

/// The Sun direction is evaluated at the multiples of this interval [ns] and
/// interpolated between the two around the time asked (the normalised chord).
/// It turns 2e-7 rad/s, nearly uniformly: over 60 s the chord's angle errs
/// by the cube of the 1.2e-5 rad turned (2e-15 rad), and the motion's
/// non-uniformity (the orbit's eccentricity, 1.3e-15 rad/s^2, and the
/// geocentre's monthly wobble about the Earth-Moon barycentre, 2e-16
/// rad/s^2) by `h^2 / 8` times that, 7e-13 rad.
const SUN_NODE_NS: i64 = 60_000_000_000;
/// The Earth orientation (precession, nutation, polar motion, rotation
/// angle) is evaluated at most this often [ns]; the rotation at the uniform
/// Earth rate is applied over the hold. What the hold leaves out over 10 s:
/// precession and nutation (below 1e-11 rad/s) and the tilt of the rotation
/// axis by polar motion (below 1e-6 rad, times the 7e-4 rad turned): below
/// 1e-9 rad, a millimetre at a target, against star-tracker noise of 3e-5 rad.
const EARTH_HOLD_NS: i64 = 10_000_000_000;

/// Sun, field and Earth orientation from the env crate's models.
pub struct EnvEphemeris {
    epoch0: Epoch,
    eop: EarthOrientation,
    igrf: IgrfField,
    /// The Sun direction (unit, GCRF) at the last two nodes asked about, with
    /// the first node [ns], and the last hold point's ECEF<-ECI with its hold
    /// start [ns]: kept apart, so that a Sun-only scan ahead (the sunrise
    /// search) neither evaluates nor evicts the Earth orientation.
    sun: Cell<Option<SunNodes>>,
    earth: Cell<Option<(i64, Matrix3<f64>)>>,
}

/// A node's time [ns] and the Sun direction (unit, GCRF) there and `SUN_NODE_NS` later.
type SunNodes = (i64, Vector3<f64>, Vector3<f64>);

impl EnvEphemeris {
    pub fn new(epoch0: Epoch) -> Result<Self, EnvError> {
        Ok(EnvEphemeris { epoch0, eop: EarthOrientation::default(), igrf: Igrf::igrf14().at(epoch0)?, sun: Cell::new(None), earth: Cell::new(None) })
    }

    /// `eval(epoch)` at the last hold point (a multiple of `hold_ns`) at or
    /// before `t_ns`, from `cache` or evaluated into it, and the hold point [ns].
    fn held<T: Copy>(&self, cache: &Cell<Option<(i64, T)>>, hold_ns: i64, t_ns: i64, eval: impl Fn(Epoch) -> T) -> (i64, T) {
        match cache.get() {
            Some(c) if t_ns >= c.0 && t_ns - c.0 < hold_ns => c,
            _ => {
                let t0 = t_ns - t_ns.rem_euclid(hold_ns);
                let c = (t0, eval(add_seconds(self.epoch0, t0 as f64 * 1e-9)));
                cache.set(Some(c));
                c
            }
        }
    }
}

impl OnboardEphemeris for EnvEphemeris {
    fn sun_dir_eci(&self, t_ns: i64) -> Vector3<f64> {
        let t0 = t_ns - t_ns.rem_euclid(SUN_NODE_NS);
        let eval = |t: i64| sun_position_gcrf_m(add_seconds(self.epoch0, t as f64 * 1e-9)).normalize();
        let (s0, s1) = match self.sun.get() {
            Some((c0, s0, s1)) if c0 == t0 => (s0, s1),
            // The next interval (a run forward): its first node is the last one's second.
            Some((c0, _, s1)) if c0 + SUN_NODE_NS == t0 => (s1, eval(t0 + SUN_NODE_NS)),
            _ => (eval(t0), eval(t0 + SUN_NODE_NS)),
        };
        self.sun.set(Some((t0, s0, s1)));
        let f = (t_ns - t0) as f64 / SUN_NODE_NS as f64;
        (s0 + (s1 - s0) * f).normalize()
    }

    fn b_field_eci_t(&self, t_ns: i64, r_eci_m: &Vector3<f64>) -> Vector3<f64> {
        let c = self.c_ecef_eci(t_ns);
        c.transpose() * self.igrf.b_itrf_t(&(c * r_eci_m))
    }

    fn c_ecef_eci(&self, t_ns: i64) -> Matrix3<f64> {
        let (t0, c0) = self.held(&self.earth, EARTH_HOLD_NS, t_ns, |e| c_itrf_gcrf(e, &self.eop));
        heliotrope_env::frames::rot3(heliotrope_fsw::earth::OMEGA_EARTH_RAD_S * (t_ns - t0) as f64 * 1e-9) * c0
    }
}

/// SGP4 from the onboard TLE, rotated from TEME with a held rotation.
pub struct TleOrbit {
    tle: Tle,
    epoch0: Epoch,
    c_gcrf_teme: Matrix3<f64>,
}

impl TleOrbit {
    pub fn new(tle: Tle, epoch0: Epoch) -> Self {
        let c = heliotrope_env::frames::c_gcrf_teme(epoch0, &EarthOrientation::default());
        TleOrbit { tle, epoch0, c_gcrf_teme: c }
    }
}

impl OnboardOrbitModel for TleOrbit {
    fn rv_eci(&self, t_ns: i64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let minutes = (add_seconds(self.epoch0, t_ns as f64 * 1e-9) - self.tle.epoch()).to_seconds() / 60.0;
        self.tle.state_teme_m(minutes).ok().map(|(r, v)| (self.c_gcrf_teme * r, self.c_gcrf_teme * v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Held and re-evaluated at a spread of instants over two minutes (hold
    /// points included), the Earth orientation stays within 1e-9 rad of the
    /// full model; the Sun, interpolated between its nodes, within 1e-12 rad
    /// of its position (asked forward, backward and far ahead).
    #[test]
    fn held_earth_orientation_and_sun_stay_on_the_full_models() {
        let epoch0 = heliotrope_env::time::parse_epoch("2025-06-21T00:00:00Z").unwrap();
        let eph = EnvEphemeris::new(epoch0).unwrap();
        let (mut worst_earth, mut worst_sun): (f64, f64) = (0.0, 0.0);
        for k in 0..=400 {
            let t_ns = k * 300_000_000 + (k % 7) * 13_000_000;
            let e = add_seconds(epoch0, t_ns as f64 * 1e-9);
            let d = eph.c_ecef_eci(t_ns) * c_itrf_gcrf(e, &EarthOrientation::default()).transpose();
            // The rotation angle from the skew part (the trace's acos has a 1e-8 floor).
            let skew = Vector3::new(d[(2, 1)] - d[(1, 2)], d[(0, 2)] - d[(2, 0)], d[(1, 0)] - d[(0, 1)]) * 0.5;
            worst_earth = worst_earth.max(skew.norm());
            // Now, then (every fifth instant) a scan an hour ahead, or back by 25 s.
            for t in [t_ns, t_ns + if k % 5 == 0 { 3_600_000_000_000 } else { -25_000_000_000 }] {
                let s = sun_position_gcrf_m(add_seconds(epoch0, t as f64 * 1e-9)).normalize();
                worst_sun = worst_sun.max(eph.sun_dir_eci(t).cross(&s).norm());
            }
        }
        println!("held Earth orientation within {worst_earth:.2e} rad, Sun within {worst_sun:.2e} rad");
        assert!(worst_earth < 1e-9, "{worst_earth:e}");
        assert!(worst_sun < 1e-12, "{worst_sun:e}");
    }
}
