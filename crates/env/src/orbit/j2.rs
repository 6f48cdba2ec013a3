//! Two-body + J2 orbit propagation in GCRF, integrated with DOP853 (the
//! `ode_solvers` implementation the dynamics crate uses). The J2 symmetry axis
//! is the Earth's true pole (CIP) at the initial epoch, held fixed over the
//! arc (it moves 20 arcsec per year).

use hifitime::Epoch;
use nalgebra::Vector3;
use ode_solvers::{Dop853, OutputType, System, Vector6};

use super::{PosVel, EARTH_J2, EARTH_MU_M3_S2, EARTH_RADIUS_M};
use crate::error::{finite, finite3, EnvError};
use crate::frames::c_tod_gcrf;

/// Point-mass + J2 gravity of the Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct J2Gravity {
    pub mu_m3_s2: f64,
    pub j2: f64,
    pub radius_m: f64,
    /// Unit symmetry axis in the integration frame.
    pub pole: Vector3<f64>,
}

impl J2Gravity {
    /// Earth values with the pole along `pole`.
    pub fn earth(pole: Vector3<f64>) -> Self {
        J2Gravity { mu_m3_s2: EARTH_MU_M3_S2, j2: EARTH_J2, radius_m: EARTH_RADIUS_M, pole: pole.normalize() }
    }

    /// Gravitational acceleration at `r` [m/s^2].
    pub fn acceleration(&self, r: &Vector3<f64>) -> Vector3<f64> {
        let r2 = r.norm_squared();
        let rn = r2.sqrt();
        let z = r.dot(&self.pole);
        let k = 1.5 * self.j2 * self.mu_m3_s2 * self.radius_m * self.radius_m / (r2 * r2 * rn);
        -self.mu_m3_s2 / (r2 * rn) * r - k * ((1.0 - 5.0 * z * z / r2) * r + 2.0 * z * self.pole)
    }
}

impl System<f64, Vector6<f64>> for J2Gravity {
    fn system(&self, _t: f64, y: &Vector6<f64>, dy: &mut Vector6<f64>) {
        let a = self.acceleration(&Vector3::new(y[0], y[1], y[2]));
        dy.copy_from_slice(&[y[3], y[4], y[5], a.x, a.y, a.z]);
    }
}

/// A J2 orbit from an initial GCRF state at `epoch`.
#[derive(Debug, Clone, PartialEq)]
pub struct J2Orbit {
    pub epoch: Epoch,
    pub r0_gcrf_m: Vector3<f64>,
    pub v0_gcrf_m_s: Vector3<f64>,
    pub gravity: J2Gravity,
    /// DOP853 relative and absolute (m, m/s) tolerances.
    pub rtol: f64,
    pub atol: f64,
}

impl J2Orbit {
    /// Earth J2 with the true pole of `epoch`; tolerances 1e-12 / 1e-6 (sub-mm after a day).
    pub fn new(epoch: Epoch, r0_gcrf_m: Vector3<f64>, v0_gcrf_m_s: Vector3<f64>) -> Result<Self, EnvError> {
        finite3("r0_gcrf_m", &r0_gcrf_m)?;
        finite3("v0_gcrf_m_s", &v0_gcrf_m_s)?;
        if r0_gcrf_m.norm() < 6.0e6 {
            return Err(EnvError::input("r0_gcrf_m", format!("radius {:.0} m is inside the Earth", r0_gcrf_m.norm())));
        }
        let pole = c_tod_gcrf(epoch).row(2).transpose();
        Ok(J2Orbit { epoch, r0_gcrf_m, v0_gcrf_m_s, gravity: J2Gravity::earth(pole), rtol: 1e-12, atol: 1e-6 })
    }

    fn step(&self, t0: f64, y0: Vector6<f64>, t1: f64) -> Result<Vector6<f64>, EnvError> {
        if t1 == t0 {
            return Ok(y0);
        }
        let mut solver = Dop853::from_param(self.gravity, t0, t1, t1 - t0, y0, self.rtol, self.atol, 0.9, 0.0, 0.333, 6.0, (t1 - t0).abs(), 0.0, 10_000_000, 1000, OutputType::Sparse);
        solver.integrate().map_err(|e| EnvError::Propagation(format!("DOP853: {e:?}")))?;
        solver.y_out().last().copied().ok_or_else(|| EnvError::Propagation("DOP853 returned no state".into()))
    }

    fn y0(&self) -> Vector6<f64> {
        let (r, v) = (self.r0_gcrf_m, self.v0_gcrf_m_s);
        Vector6::new(r.x, r.y, r.z, v.x, v.y, v.z)
    }

    /// GCRF position [m] and velocity [m/s] `dt_s` seconds after the epoch (either sign).
    pub fn state_gcrf_m(&self, dt_s: f64) -> Result<PosVel, EnvError> {
        finite("dt_s", dt_s)?;
        Ok(split(&self.step(0.0, self.y0(), dt_s)?))
    }

    /// States at many offsets [s] (any order), integrating once outward from the epoch.
    pub fn states_gcrf_m(&self, dt_s: &[f64]) -> Result<Vec<PosVel>, EnvError> {
        for (i, &t) in dt_s.iter().enumerate() {
            finite(&format!("dt_s[{i}]"), t)?;
        }
        let mut out = vec![(Vector3::zeros(), Vector3::zeros()); dt_s.len()];
        let mut order: Vec<usize> = (0..dt_s.len()).collect();
        order.sort_by(|&a, &b| dt_s[a].total_cmp(&dt_s[b]));
        let (neg, pos): (Vec<usize>, Vec<usize>) = order.into_iter().partition(|&i| dt_s[i] < 0.0);
        for branch in [pos, neg.into_iter().rev().collect()] {
            let (mut t, mut y) = (0.0, self.y0());
            for i in branch {
                y = self.step(t, y, dt_s[i])?;
                t = dt_s[i];
                out[i] = split(&y);
            }
        }
        Ok(out)
    }
}

fn split(y: &Vector6<f64>) -> PosVel {
    (Vector3::new(y[0], y[1], y[2]), Vector3::new(y[3], y[4], y[5]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    fn orbit() -> J2Orbit {
        let r = Vector3::new(6_903_137.0, 0.0, 0.0);
        let v = Vector3::new(0.0, -1_000.0, 7_530.0);
        J2Orbit::new(parse_epoch("2025-06-01T00:00:00").unwrap(), r, v).unwrap()
    }

    #[test]
    fn energy_and_polar_angular_momentum_are_conserved() {
        let o = orbit();
        let g = o.gravity;
        let energy = |r: &Vector3<f64>, v: &Vector3<f64>| {
            let z = r.dot(&g.pole) / r.norm();
            0.5 * v.norm_squared() - g.mu_m3_s2 / r.norm() * (1.0 - g.j2 * (g.radius_m / r.norm()).powi(2) * 0.5 * (3.0 * z * z - 1.0))
        };
        let (e0, hz0) = (energy(&o.r0_gcrf_m, &o.v0_gcrf_m_s), o.r0_gcrf_m.cross(&o.v0_gcrf_m_s).dot(&g.pole));
        let (r, v) = o.state_gcrf_m(86_400.0).unwrap();
        assert!(((energy(&r, &v) - e0) / e0).abs() < 1e-11);
        assert!(((r.cross(&v).dot(&g.pole) - hz0) / hz0).abs() < 1e-11);
    }

    #[test]
    fn batch_matches_single_calls_and_backward_returns() {
        let o = orbit();
        let times = [600.0, -300.0, 0.0, 5_000.0];
        let batch = o.states_gcrf_m(&times).unwrap();
        for (t, (r, _)) in times.iter().zip(&batch) {
            let (rs, _) = o.state_gcrf_m(*t).unwrap();
            assert!((rs - r).norm() < 1e-4, "{t}");
        }
        assert_eq!(batch[2].0, o.r0_gcrf_m);
        assert!(J2Orbit::new(o.epoch, Vector3::new(1.0, 0.0, 0.0), o.v0_gcrf_m_s).is_err());
    }
}
