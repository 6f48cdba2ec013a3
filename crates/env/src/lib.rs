//! Orbit and space environment (truth side).
