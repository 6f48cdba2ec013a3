//! `crates/hw/defaults.toml` documents every key: parsing it must give
//! exactly the Rust defaults, and an empty table must too.

use heliotrope_hw::*;

#[test]
fn documented_defaults_are_the_defaults() {
    let spec = HwSpec::from_toml_str(include_str!("../defaults.toml")).unwrap();
    assert_eq!(spec.gyros, vec![("gyro".to_string(), GyroSpec::default())]);
    assert_eq!(spec.star_trackers, vec![("star_tracker".to_string(), StarTrackerSpec::default())]);
    assert_eq!(spec.coarse_sun_sensors, vec![("coarse_sun_sensors".to_string(), CoarseSunSpec::default())]);
    assert_eq!(spec.fine_sun_sensors, vec![("fine_sun_sensor".to_string(), FineSunSpec::default())]);
    assert_eq!(spec.magnetometers, vec![("magnetometer".to_string(), MagnetometerSpec::default())]);
    assert_eq!(spec.gps, vec![("gps".to_string(), GpsSpec::default())]);
    assert_eq!(spec.encoders, vec![("encoder[0]".to_string(), EncoderSpec { joint: "array_py".into(), ..EncoderSpec::default() })]);
    assert_eq!(spec.reaction_wheels, vec![WheelSpec { name: "rw1".into(), ..WheelSpec::default() }]);
    assert_eq!(spec.magnetorquers, Some(MagnetorquerSpec::default()));
    assert_eq!(spec.array_drives, vec![("array_drive[0]".to_string(), ArrayDriveSpec { joint: "array_py".into(), ..ArrayDriveSpec::default() })]);
    let empty = HwSpec::from_toml_str("[hw.gyro]\n[hw.star_tracker]\n").unwrap();
    assert_eq!(empty.gyros[0].1, GyroSpec::default());
    assert_eq!(empty.star_trackers[0].1, StarTrackerSpec::default());
}
