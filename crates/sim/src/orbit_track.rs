//! The truth orbit between SGP4 evaluations: SGP4 on a grid every
//! [`GRID_NS`] of run time, and in between the cubic through the four grid
//! points around (two before, two after), on position and velocity each.
//!
//! Position and velocity are interpolated separately because SGP4's
//! velocity is not the derivative of its position: they differ by a few
//! cm/s (its velocity leaves out the rates of some secular terms), so a
//! Hermite fit of the position with SGP4's velocity as its slope is off by
//! millimetres. Error of the cubic on `[t0, t0 + T]` with nodes
//! `t0 - T .. t0 + 2T`: at most `max|w(u)| / 4! T^4 max|f''''| = 0.0234 T^4
//! max|f''''|`. In a low orbit the fourth derivative of the position is
//! about `n^4 r` (`n` the mean motion; J2 and drag add under a percent),
//! that of the velocity about `n^4 |v|`: at 200 km altitude 1.3e-5 m/s^4 and
//! 1.5e-8 m/s^5, so with `T = 1 s` the error is below 3.1e-7 m and
//! 4e-10 m/s, against SGP4's own kilometre-level accuracy and the 5 m GPS
//! noise. SGP4 itself jitters by up to `1e-12 r` (under 8 um): its Kepler
//! iteration stops once the correction is below 1e-12 rad, without applying
//! it. The test below checks 1e-5 m (that jitter) and 1e-8 m/s over a day at
//! three altitudes. At the grid points the state is SGP4's exactly.

use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::EnvError;
use nalgebra::Vector3;

/// Spacing of the SGP4 evaluations [ns of run time].
pub const GRID_NS: i64 = 1_000_000_000;

type PosVel = (Vector3<f64>, Vector3<f64>);

/// SGP4 on the grid, interpolated in between (see the module notes).
#[derive(Debug, Clone, Default)]
pub struct OrbitTrack {
    /// The grid interval `[t0, t0 + T]` in use and the SGP4 states at
    /// `t0 - T, t0, t0 + T, t0 + 2T`, TEME [m, m/s].
    window: Option<(i64, [PosVel; 4])>,
}

impl OrbitTrack {
    /// TEME position [m] and velocity [m/s] at `t_ns` of run time, where
    /// `minutes(t_ns)` gives the minutes since the TLE epoch. Where SGP4
    /// fails on a grid point nearby, SGP4 at `t_ns` itself (and its error).
    pub fn state_teme_m(&mut self, tle: &Tle, t_ns: i64, minutes: impl Fn(i64) -> f64) -> Result<PosVel, EnvError> {
        let t0_ns = t_ns.div_euclid(GRID_NS) * GRID_NS;
        if t_ns == t0_ns {
            return match self.window {
                Some((t, w)) if t == t0_ns => Ok(w[1]),
                _ => tle.state_teme_m(minutes(t_ns)),
            };
        }
        let w = match self.window {
            Some((t, w)) if t == t0_ns => w,
            held => {
                let node = |k: i64| tle.state_teme_m(minutes(t0_ns + k * GRID_NS));
                let w = match held {
                    Some((t, w)) if t + GRID_NS == t0_ns => node(2).map(|last| [w[1], w[2], w[3], last]),
                    _ => (|| Ok([node(-1)?, node(0)?, node(1)?, node(2)?]))(),
                };
                match w {
                    Ok(w) => {
                        self.window = Some((t0_ns, w));
                        w
                    }
                    Err(_) => {
                        self.window = None;
                        return tle.state_teme_m(minutes(t_ns));
                    }
                }
            }
        };
        let u = (t_ns - t0_ns) as f64 / GRID_NS as f64;
        let l = [-u * (u - 1.0) * (u - 2.0) / 6.0, (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0, -(u + 1.0) * u * (u - 2.0) / 2.0, (u + 1.0) * u * (u - 1.0) / 6.0];
        let r = w[0].0 * l[0] + w[1].0 * l[1] + w[2].0 * l[2] + w[3].0 * l[3];
        let v = w[0].1 * l[0] + w[1].1 * l[1] + w[2].1 * l[2] + w[3].1 * l[3];
        Ok((r, v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heliotrope_env::orbit::sso::sso_tle;
    use heliotrope_env::time::parse_epoch;

    #[test]
    fn interpolation_stays_within_sgp4s_own_jitter() {
        let epoch = parse_epoch("2025-06-21T00:00:00").unwrap();
        for alt_m in [200e3, 525e3, 1200e3] {
            let (l1, l2) = sso_tle(alt_m, 15.0, epoch).unwrap();
            let tle = Tle::from_lines(&l1, &l2).unwrap();
            let minutes = |t_ns: i64| (epoch - tle.epoch()).to_seconds() / 60.0 + t_ns as f64 * 1e-9 / 60.0;
            let mut track = OrbitTrack::default();
            let (mut worst_r, mut worst_v) = (0.0_f64, 0.0_f64);
            // A day at 0.1 s, then a few times back and across (the window is rebuilt).
            let times = (0..864_000).map(|k| k * 100_000_000).chain([5_000_000_000, 4_950_000_000, 86_400_000_000, 1_300_000_000]);
            for t_ns in times {
                let (r, v) = track.state_teme_m(&tle, t_ns, minutes).unwrap();
                let (r_ref, v_ref) = tle.state_teme_m(minutes(t_ns)).unwrap();
                worst_r = worst_r.max((r - r_ref).norm());
                worst_v = worst_v.max((v - v_ref).norm());
                if t_ns % GRID_NS == 0 {
                    assert_eq!((r, v), (r_ref, v_ref), "grid point {t_ns} ns");
                }
            }
            assert!(worst_r < 1e-5 && worst_v < 1e-8, "{alt_m} m: worst {worst_r:e} m, {worst_v:e} m/s");
        }
    }
}
