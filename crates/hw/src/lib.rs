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

/// `tanh(x)`, the smoothed sign of the friction models, from one `exp` (half
/// the time of `f64::tanh` for |x| of order one, the same near zero: glibc's
/// `tanh` goes through `expm1`, which saves and restores the rounding mode;
/// the profile of the 2 h default put `tanh` at 5 % of the loop, `exp` at 1.3 %
/// after); within 3e-16 of `tanh` in absolute value everywhere, and
/// exactly +-1 where `tanh` rounds to it (|x| > 19.1; `exp` would take its
/// slow underflow path far beyond, as for a spinning wheel's friction).
#[inline]
pub fn smooth_sign(x: f64) -> f64 {
    if x.abs() > 19.1 {
        return 1.0_f64.copysign(x);
    }
    let e = (-2.0 * x.abs()).exp();
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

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

#[cfg(test)]
mod tests {
    #[test]
    fn smooth_sign_is_tanh() {
        let mut worst = 0.0_f64;
        for i in -200_000..=200_000 {
            let x = i as f64 * 1e-4 * (1.0 + 1e-3 * (i % 7) as f64);
            worst = worst.max((super::smooth_sign(x) - x.tanh()).abs());
        }
        for x in [0.0, 1e-300, -1e-12, 1e-8, 19.0, 19.1, 19.2, -19.2, 40.0, -800.0, f64::INFINITY, f64::NEG_INFINITY] {
            worst = worst.max((super::smooth_sign(x) - x.tanh()).abs());
        }
        assert!(worst <= 3e-16, "{worst:e}");
        assert_eq!(super::smooth_sign(-0.0).to_bits(), (-0.0f64).to_bits());
        for x in [19.1001, 25.0, 1e6] {
            assert_eq!((super::smooth_sign(x), super::smooth_sign(-x)), (x.tanh(), (-x).tanh()));
        }
        assert!(super::smooth_sign(f64::NAN).is_nan());
    }
}
