//! Spacecraft description for heliotrope: a floating bus carrying a tree of
//! revolute appendages and reaction-wheel rotors.
//!
//! Frames and units (DESIGN.md "Conventions"): SI inside; the bus frame B has
//! its origin at the bus centre of mass; an appendage frame has its origin at
//! its own joint point and is its parent's frame rotated by +theta about the
//! joint axis. Attitude quaternions are scalar-last, inertial-to-body.

pub mod attitude;
pub mod config;
pub mod kinematics;
pub mod linalg;
pub mod mass;
pub mod spacecraft;

pub use config::{ConfigError, Problem};
pub use kinematics::{BodyPose, Poses};
pub use mass::{lumped_inertia, LumpedInertia};
pub use spacecraft::{Body, Joint, Plate, Spacecraft, Wheel};
