//! Orbits: numerical two-body + J2 in GCRF, SGP4 from two-line elements, and
//! the design of circular Sun-synchronous orbits.

pub mod j2;
pub mod sso;
pub mod tle;

use nalgebra::Vector3;

/// Position [m] and velocity [m/s] in one frame.
pub type PosVel = (Vector3<f64>, Vector3<f64>);

/// Earth's gravitational parameter [m^3/s^2] (EGM2008 / WGS-84).
pub const EARTH_MU_M3_S2: f64 = 3.986_004_418e14;
/// Earth's second zonal harmonic J2 (EGM2008, unnormalised).
pub const EARTH_J2: f64 = 1.082_626_68e-3;
/// Reference radius of the J2 term [m] (WGS-84 equatorial radius).
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;
