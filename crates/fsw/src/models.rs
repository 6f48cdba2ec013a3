//! Onboard models the flight software needs, as traits the simulation
//! implements with the environment crate's models (onboard IGRF, Sun
//! ephemeris, Earth orientation, SGP4 from a TLE), plus simple analytic
//! stand-ins for unit tests, benchmarks and Python use.
//!
//! Time is integer nanoseconds since the scenario epoch (the same clock as
//! the measurements). "ECI" is the inertial frame the FSW works in (the
//! simulation's inertial frame, GCRF/J2000 class).

use nalgebra::{Matrix3, Vector3};

use crate::earth::{c_ecef_eci_uniform, MU_EARTH_M3_S2, OMEGA_EARTH_RAD_S, R_EARTH_M};

/// Environment models carried on board.
pub trait OnboardEphemeris: Send {
    /// Unit vector from the Earth's centre to the Sun, ECI.
    fn sun_dir_eci(&self, t_ns: i64) -> Vector3<f64>;
    /// Geomagnetic field at `r_eci_m`, ECI components [T] (the onboard IGRF).
    fn b_field_eci_t(&self, t_ns: i64, r_eci_m: &Vector3<f64>) -> Vector3<f64>;
    /// DCM mapping ECI components to Earth-fixed (ECEF) components.
    fn c_ecef_eci(&self, t_ns: i64) -> Matrix3<f64>;
    /// Earth angular velocity relative to ECI, in ECEF components [rad/s].
    fn earth_rate_ecef_rad_s(&self, _t_ns: i64) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, OMEGA_EARTH_RAD_S)
    }
}

/// The onboard orbit fallback (SGP4 from a TLE in the simulation).
pub trait OnboardOrbitModel: Send {
    /// Position [m] and velocity [m/s] in ECI at `t_ns`, or `None` if unavailable.
    fn rv_eci(&self, t_ns: i64) -> Option<(Vector3<f64>, Vector3<f64>)>;
}

/// Analytic stand-in: Sun on a circular ecliptic (one turn per 365.25 d),
/// tilted dipole geomagnetic field fixed to the Earth, uniformly rotating Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticEphemeris {
    /// Sun ecliptic longitude at t = 0 [rad].
    pub sun_longitude0_rad: f64,
    /// Obliquity of the ecliptic [rad].
    pub obliquity_rad: f64,
    /// Earth rotation angle at t = 0 [rad].
    pub earth_angle0_rad: f64,
    /// Dipole strength: equatorial surface field [T].
    pub dipole_b0_t: f64,
    /// Dipole axis (unit, Earth-fixed; points to the geomagnetic north pole region of the field lines' source).
    pub dipole_axis_ecef: Vector3<f64>,
    /// Sun angular rate along the ecliptic [rad/s].
    pub sun_rate_rad_s: f64,
}

impl Default for AnalyticEphemeris {
    fn default() -> Self {
        let tilt = 9.6_f64.to_radians();
        let lon = (-72.6_f64).to_radians();
        AnalyticEphemeris {
            sun_longitude0_rad: 0.0,
            obliquity_rad: 23.439_f64.to_radians(),
            earth_angle0_rad: 0.0,
            dipole_b0_t: 3.0e-5,
            // The Earth's dipole moment points toward geographic south.
            dipole_axis_ecef: -Vector3::new(tilt.sin() * lon.cos(), tilt.sin() * lon.sin(), tilt.cos()),
            sun_rate_rad_s: std::f64::consts::TAU / (365.25 * 86400.0),
        }
    }
}

impl OnboardEphemeris for AnalyticEphemeris {
    fn sun_dir_eci(&self, t_ns: i64) -> Vector3<f64> {
        let l = self.sun_longitude0_rad + self.sun_rate_rad_s * t_ns as f64 * 1e-9;
        let (sl, cl) = l.sin_cos();
        let (se, ce) = self.obliquity_rad.sin_cos();
        Vector3::new(cl, sl * ce, sl * se)
    }

    fn b_field_eci_t(&self, t_ns: i64, r_eci_m: &Vector3<f64>) -> Vector3<f64> {
        let c = self.c_ecef_eci(t_ns);
        let m = c.transpose() * self.dipole_axis_ecef;
        let r = r_eci_m.norm();
        let u = r_eci_m / r;
        (u * (3.0 * m.dot(&u)) - m) * (self.dipole_b0_t * (R_EARTH_M / r).powi(3))
    }

    fn c_ecef_eci(&self, t_ns: i64) -> Matrix3<f64> {
        c_ecef_eci_uniform(self.earth_angle0_rad + OMEGA_EARTH_RAD_S * t_ns as f64 * 1e-9)
    }
}

/// Analytic stand-in orbit: a circular Keplerian orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularOrbit {
    pub radius_m: f64,
    pub inclination_rad: f64,
    pub raan_rad: f64,
    pub arg_lat0_rad: f64,
}

impl CircularOrbit {
    pub fn mean_motion_rad_s(&self) -> f64 {
        (MU_EARTH_M3_S2 / self.radius_m.powi(3)).sqrt()
    }

    /// Position, velocity and acceleration at `t_s`.
    pub fn rva(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let n = self.mean_motion_rad_s();
        let (so, co) = self.raan_rad.sin_cos();
        let (si, ci) = self.inclination_rad.sin_cos();
        let p = Vector3::new(co, so, 0.0);
        let q = Vector3::new(-so * ci, co * ci, si);
        let (s, c) = (self.arg_lat0_rad + n * t_s).sin_cos();
        let r = (p * c + q * s) * self.radius_m;
        let v = (-p * s + q * c) * (self.radius_m * n);
        (r, v, -r * (n * n))
    }
}

impl OnboardOrbitModel for CircularOrbit {
    fn rv_eci(&self, t_ns: i64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (r, v, _) = self.rva(t_ns as f64 * 1e-9);
        Some((r, v))
    }
}
