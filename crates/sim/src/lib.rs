//! Mission simulation: joins the truth side (dynamics, environment, hardware)
//! and the flight software into one multi-rate run.

pub mod arrays;
pub mod faults;
pub mod power;
pub mod schedule;
pub mod targets;
pub mod scenario;
pub mod joints;
pub mod preflight;
pub mod stiffness;
pub mod watch;
pub mod orbit_track;
pub mod truth;
pub mod telemetry;
pub mod onboard;
pub mod mission;
