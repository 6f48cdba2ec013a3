//! Multibody dynamics of a floating bus with a tree of revolute appendages
//! and reaction-wheel rotors, by the Natural Orthogonal Complement (paper
//! Sec. II, with the corrections of ERRATA E1-E3).
//!
//! Generalized speeds (DESIGN.md contract):
//! `nu = [omega_b (bus, B), v_i (bus CoM, inertial), theta_dot (body order, bus
//! skipped), wheel_speed (wheel order, relative to the bus)]`.

pub mod integrate;
pub mod loads;
pub mod momentum;
pub mod noc;
pub mod prescribed;
pub mod state;
pub mod substep;

mod forward;

pub use forward::{Accelerations, DynamicsError, JointCoupling, JointWrench, MomentumMap, Multibody};
pub use integrate::{propagate, propagate_until, IntegrationError, Method, PropagateOptions};
pub use loads::Loads;
pub use momentum::{momentum, Momentum};
pub use state::State;
