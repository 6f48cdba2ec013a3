//! Orbit and space environment (truth side): time and frames, orbits (J2,
//! SGP4, Sun-synchronous design), Sun and Moon, eclipse, IGRF-14, exponential
//! atmosphere, disturbance loads and Earth-fixed targets.
//!
//! SI units inside (m, m/s, rad, T, N m); the inertial frame is GCRF and every
//! public name states its frame. Frame conventions are in [`frames`]; the
//! validation against independent libraries is in `validation/env/`.
//!
//! ```
//! use heliotrope_env::orbit::{sso::sso_tle, tle::Tle};
//! use heliotrope_env::{eclipse::illumination, sun::sun_position_gcrf_m, time::{parse_epoch, EarthOrientation}};
//!
//! let epoch = parse_epoch("2025-03-20T00:00:00").unwrap();
//! let (line1, line2) = sso_tle(525e3, 15.0, epoch).unwrap(); // 525 km, 15:00 LTAN
//! let tle = Tle::from_lines(&line1, &line2).unwrap();
//! let (r_gcrf_m, _v) = tle.state_gcrf_m(30.0, &EarthOrientation::default()).unwrap();
//! let lit = illumination(&r_gcrf_m, &sun_position_gcrf_m(tle.epoch()));
//! assert!((0.0..=1.0).contains(&lit));
//! ```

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
