//! Sensor and actuator models (truth side) for heliotrope.
//!
//! Each component is an immutable spec (read from a scenario table with
//! documented defaults), a state, and its own random stream derived from
//! `(master seed, component name)` ([`rng`]). The simulation calls each at
//! its own rate with integer-nanosecond time and plain truth vectors
//! (`sample(&mut self, t_ns, truth...) -> Measurement`); nothing allocates
//! per sample. Actuators return the loads for the multibody dynamics:
//! reaction-wheel torque for `Loads::wheel_torque`, the array drive's joint
//! torque for `Loads::joint_torque` (its reaction on the bus comes from the
//! dynamics), magnetorquer torque `m x B` for `Loads::torque_b`.
//!
//! Units are SI inside; configuration uses the habitual units named in each key.

pub mod allan;
pub mod chain;
pub mod encoder;
pub mod gps;
pub mod gyro;
pub mod magnetometer;
pub mod magnetorquer;
pub mod payload;
pub mod rng;
pub mod spec;
pub mod star_tracker;
pub mod stepper;
pub mod suite;
pub mod sun_sensor;
pub mod wheel;

pub use encoder::{Encoder, EncoderMeasurement, EncoderSpec};
pub use gps::{Gps, GpsMeasurement, GpsSpec};
pub use gyro::{Gyro, GyroMeasurement, GyroSpec};
pub use magnetometer::{Magnetometer, MagnetometerMeasurement, MagnetometerSpec};
pub use magnetorquer::{MagnetorquerSpec, Magnetorquers};
pub use payload::PayloadSpec;
pub use rng::Stream;
pub use star_tracker::{StarTracker, StarTrackerMeasurement, StarTrackerSpec, StarTrackerStatus, StarTrackerTruth};
pub use stepper::{ArrayDrive, ArrayDriveSpec, DriveMode, DriveModel, FieldSpan, RigidMotion, StepperOutput};
pub use suite::{Hw, HwSpec};
pub use sun_sensor::{CoarseSunMeasurement, CoarseSunSensors, CoarseSunSpec, FineSunMeasurement, FineSunSensor, FineSunSpec};
pub use wheel::{ReactionWheel, WheelSpec, WheelTorque};
