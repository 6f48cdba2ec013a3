//! Orbit and space environment (truth side): time and frames, orbits (J2,
//! SGP4, Sun-synchronous design), Sun and Moon, eclipse, IGRF-14, exponential
//! atmosphere, disturbance loads and Earth-fixed targets.
//!
//! SI units inside (m, m/s, rad, T, N m); the inertial frame is GCRF and every
//! public name states its frame. Frame conventions are in [`frames`]; the
//! validation against independent libraries is in `validation/env/`.

pub mod atmosphere;
pub mod disturbance;
pub mod eclipse;
pub mod error;
pub mod frames;
pub mod geodetic;
pub mod igrf;
pub mod moon;
mod nutation_table;
pub mod orbit;
pub mod sun;
pub mod targets;
pub mod time;

pub use error::EnvError;
pub use hifitime::Epoch;
