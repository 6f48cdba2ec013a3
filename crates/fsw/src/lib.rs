//! Flight software of heliotrope: navigation, guidance, control and
//! articulation for an agile small spacecraft with articulating arrays (the
//! paper's Sec. III, with ERRATA E4 for the Sun-tracking law).
//!
//! The crate cannot see truth: it depends only on the plain spacecraft
//! description (`heliotrope-model`). Onboard models of the environment (Sun
//! direction, geomagnetic field, Earth rotation, a TLE propagator) reach it
//! through the small traits of [`models`], which the simulation implements
//! with the environment crate.
//!
//! Conventions (DESIGN.md): SI units; frames in names; `q_bi` scalar-last
//! inertial-to-body; integer-nanosecond time; configuration from TOML with
//! every problem collected with its path; no allocation per cycle.

pub mod align;
pub mod articulation;
pub mod config;
pub mod control;
pub mod coupling_id;
pub mod drive_id;
pub mod earth;
pub mod fdir;
pub mod flight;
pub mod guidance;
pub mod jet;
pub mod models;
pub mod nav;
pub mod nominal;
pub mod sunrise;

pub use align::{align_constrain, AlignConstrain, AlignError, AttitudeReference};
pub use articulation::{sun_tracking_angle, sun_tracking_angle_axis, sun_tracking_angle_printed_eq24};
pub use config::FswConfig;
pub use flight::{BuildError, Fsw, FswOutput, Measurements, NavMode, Telemetry};
