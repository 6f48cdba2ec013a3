//! Sensor and actuator models (truth side).
