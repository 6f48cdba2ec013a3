//! ns per sample of the full sensor suite (gyro, star tracker, six coarse
//! Sun sensors, fine Sun sensor, magnetometer, GPS, two encoders), and of
//! each component alone. Not a timed test: `cargo bench -p heliotrope-hw`.

use criterion::{criterion_group, criterion_main, Criterion};
use heliotrope_hw::*;
use nalgebra::{Vector3, Vector4};
use std::hint::black_box;

fn suite(c: &mut Criterion) {
    let seed = 1;
    let mut gyro = Gyro::new(GyroSpec::default(), "gyro", seed);
    let mut st = StarTracker::new(StarTrackerSpec::default(), "st", seed);
    let mut css = CoarseSunSensors::new(CoarseSunSpec::default(), "css", seed);
    let mut fss = FineSunSensor::new(FineSunSpec::default(), "fss", seed);
    let mut mag = Magnetometer::new(MagnetometerSpec::default(), "mag", seed);
    let mut gps = Gps::new(GpsSpec { correlation_time_s: 300.0, ..GpsSpec::default() }, "gps", seed);
    let mut enc = [Encoder::new(EncoderSpec::default(), "enc1", seed), Encoder::new(EncoderSpec::default(), "enc2", seed)];
    let q = Vector4::new(0.1, 0.2, -0.3, 0.9).normalize();
    let w = Vector3::new(0.001, -0.002, 0.003);
    let sun = Vector3::new(0.2, 0.9, 0.1).normalize();
    let truth = StarTrackerTruth { q_bi: q, omega_b: w, sun_b: Vector3::x(), nadir_b: Vector3::z(), earth_angular_radius_rad: 1.1, moon_b: Some(Vector3::y()) };
    let b = Vector3::new(2e-5, -1e-5, 3e-5);
    let (r, v) = (Vector3::new(7e6, 0.0, 0.0), Vector3::new(0.0, 7.5e3, 0.0));
    let mut t = 0i64;
    c.bench_function("hw/full_sensor_suite_sample", |bch| {
        bch.iter(|| {
            t += 100_000_000;
            black_box(gyro.sample(t, black_box(&w)));
            black_box(st.sample(t, black_box(&truth)));
            black_box(css.sample(t, &sun, 1.0));
            black_box(fss.sample(t, &sun, 1.0));
            black_box(mag.sample(t, &b, &Vector3::zeros()));
            black_box(gps.sample(t, &r, &v));
            for (i, e) in enc.iter_mut().enumerate() {
                black_box(e.sample(t, 0.3 * i as f64));
            }
        })
    });
    c.bench_function("hw/gyro_sample", |bch| {
        bch.iter(|| {
            t += 100_000_000;
            black_box(gyro.sample(t, black_box(&w)))
        })
    });
    c.bench_function("hw/star_tracker_sample", |bch| {
        bch.iter(|| {
            t += 100_000_000;
            black_box(st.sample(t, black_box(&truth)))
        })
    });
    let mut drive = ArrayDrive::new(ArrayDriveSpec { joint: "array_py".into(), ..ArrayDriveSpec::default() }, 0.0);
    drive.command_angle(0, 1000.0);
    let mut wheel = ReactionWheel::new(WheelSpec::default(), 2e-4);
    c.bench_function("hw/actuators_update (4 wheels + 2 array drives)", |bch| {
        bch.iter(|| {
            t += 1_000_000;
            for _ in 0..4 {
                black_box(wheel.update(t, black_box(0.003), 300.0));
            }
            for _ in 0..2 {
                black_box(drive.torque(t, black_box(0.1), 0.01));
            }
        })
    });
}

criterion_group!(benches, suite);
criterion_main!(benches);
