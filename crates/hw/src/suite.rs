//! The `[hw]` section of a scenario: every component's spec, read once with
//! all problems collected, and the built suite.
//!
//! Each key of `[hw]` holds one table or an array of tables of one kind:
//! `gyro`, `star_tracker`, `coarse_sun_sensors`, `fine_sun_sensor`,
//! `magnetometer`, `gps`, `encoder`, `reaction_wheel`, `magnetorquers`,
//! `array_drive`, and `payload` (the payload's true line of sight). A component's `name` (default: the key for a single table,
//! `key[i]` in an array; reaction wheels use the spacecraft's wheel names)
//! seeds its random stream and must be unique.

use heliotrope_model::config::{parse_toml, ConfigError, Fields, Problems};
use heliotrope_model::Spacecraft;
use toml::Value;

use crate::encoder::{Encoder, EncoderSpec};
use crate::gps::{Gps, GpsSpec};
use crate::gyro::{Gyro, GyroSpec};
use crate::magnetometer::{Magnetometer, MagnetometerSpec};
use crate::magnetorquer::{MagnetorquerSpec, Magnetorquers};
use crate::payload::PayloadSpec;
use crate::star_tracker::{StarTracker, StarTrackerSpec};
use crate::stepper::{ArrayDrive, ArrayDriveSpec};
use crate::sun_sensor::{CoarseSunSensors, CoarseSunSpec, FineSunSensor, FineSunSpec};
use crate::wheel::{ReactionWheel, WheelSpec};

/// Every hardware spec of a scenario.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HwSpec {
    pub gyros: Vec<(String, GyroSpec)>,
    pub star_trackers: Vec<(String, StarTrackerSpec)>,
    pub coarse_sun_sensors: Vec<(String, CoarseSunSpec)>,
    pub fine_sun_sensors: Vec<(String, FineSunSpec)>,
    pub magnetometers: Vec<(String, MagnetometerSpec)>,
    pub gps: Vec<(String, GpsSpec)>,
    pub encoders: Vec<(String, EncoderSpec)>,
    /// By wheel name; spacecraft wheels without an entry use the defaults.
    pub reaction_wheels: Vec<WheelSpec>,
    pub magnetorquers: Option<MagnetorquerSpec>,
    pub array_drives: Vec<(String, ArrayDriveSpec)>,
    /// The payload's true line of sight (`[hw.payload]`).
    pub payload: PayloadSpec,
    /// The table path of every entry read (`hw.gyro`, `hw.encoder[1]`), with
    /// its `[hw]` key, in reading order; see [`HwSpec::path_of`].
    pub paths: Vec<(&'static str, String)>,
}

/// The tables under `key`: one table or an array of tables, with default names.
fn entries<'a>(t: &mut Fields<'a>, key: &str, errs: &mut Problems) -> Vec<(String, Fields<'a>)> {
    match t.raw(key) {
        None => Vec::new(),
        Some(Value::Table(_)) => {
            let f = t.opt_table(key, errs).expect("a table");
            vec![(key.to_string(), f)]
        }
        Some(Value::Array(_)) => t.tables(key, errs).into_iter().enumerate().map(|(i, f)| (format!("{key}[{i}]"), f)).collect(),
        Some(_) => {
            errs.push(t.key_path(key), "expected a table or an array of tables");
            Vec::new()
        }
    }
}

/// Reads every entry under `key`, recording its table path in `paths`.
fn read_all<'a, S>(t: &mut Fields<'a>, key: &'static str, paths: &mut Vec<(&'static str, String)>, errs: &mut Problems, read: impl Fn(&mut Fields<'a>, &mut Problems) -> S) -> Vec<(String, S)> {
    entries(t, key, errs)
        .into_iter()
        .map(|(default_name, mut f)| {
            paths.push((key, f.path().to_string()));
            let name = f.opt_str("name", errs).map(str::to_string).unwrap_or(default_name);
            let s = read(&mut f, errs);
            f.finish(errs);
            (name, s)
        })
        .collect()
}

impl HwSpec {
    /// Reads the contents of an `[hw]` table.
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let mut p = Vec::new();
        let mut s = HwSpec {
            gyros: read_all(t, "gyro", &mut p, errs, GyroSpec::read),
            star_trackers: read_all(t, "star_tracker", &mut p, errs, StarTrackerSpec::read),
            coarse_sun_sensors: read_all(t, "coarse_sun_sensors", &mut p, errs, CoarseSunSpec::read),
            fine_sun_sensors: read_all(t, "fine_sun_sensor", &mut p, errs, FineSunSpec::read),
            magnetometers: read_all(t, "magnetometer", &mut p, errs, MagnetometerSpec::read),
            gps: read_all(t, "gps", &mut p, errs, GpsSpec::read),
            encoders: read_all(t, "encoder", &mut p, errs, EncoderSpec::read),
            reaction_wheels: Vec::new(),
            magnetorquers: None,
            array_drives: read_all(t, "array_drive", &mut p, errs, ArrayDriveSpec::read),
            payload: PayloadSpec::default(),
            paths: Vec::new(),
        };
        match t.raw("payload") {
            Some(Value::Table(_)) => {
                let mut f = t.opt_table("payload", errs).expect("a table");
                s.payload = PayloadSpec::read(&mut f, errs);
                f.finish(errs);
            }
            Some(_) => errs.push(t.key_path("payload"), "expected a table"),
            None => {}
        }
        for (_, mut f) in entries(t, "reaction_wheel", errs) {
            p.push(("reaction_wheel", f.path().to_string()));
            let w = WheelSpec::read(&mut f, errs);
            f.finish(errs);
            s.reaction_wheels.push(w);
        }
        if let Some(Value::Table(_)) = t.raw("magnetorquers") {
            let mut f = t.opt_table("magnetorquers", errs).expect("a table");
            p.push(("magnetorquers", f.path().to_string()));
            s.magnetorquers = Some(MagnetorquerSpec::read(&mut f, errs));
            f.finish(errs);
        } else if t.raw("magnetorquers").is_some() {
            errs.push(t.key_path("magnetorquers"), "expected a table");
        }
        s.paths = p;
        let mut seen: Vec<String> = Vec::new();
        for (path, name) in s.stream_entries() {
            if seen.contains(&name) {
                errs.push(format!("{path}.name"), format!("duplicate component name '{name}' (names seed the random streams)"));
            } else {
                seen.push(name);
            }
        }
        s
    }

    /// The table path of entry `index` under `[hw] key` as read (`hw.{key}[{index}]`
    /// for a spec built in code).
    pub fn path_of(&self, key: &str, index: usize) -> String {
        self.paths.iter().filter(|(k, _)| *k == key).nth(index).map_or_else(|| format!("hw.{key}[{index}]"), |(_, p)| p.clone())
    }

    /// The components that own random streams: (table path, name).
    fn stream_entries(&self) -> Vec<(String, String)> {
        let named = |key: &str, names: Vec<&String>| names.into_iter().enumerate().map(|(i, n)| (self.path_of(key, i), n.clone())).collect::<Vec<_>>();
        [
            named("gyro", self.gyros.iter().map(|x| &x.0).collect()),
            named("star_tracker", self.star_trackers.iter().map(|x| &x.0).collect()),
            named("coarse_sun_sensors", self.coarse_sun_sensors.iter().map(|x| &x.0).collect()),
            named("fine_sun_sensor", self.fine_sun_sensors.iter().map(|x| &x.0).collect()),
            named("magnetometer", self.magnetometers.iter().map(|x| &x.0).collect()),
            named("gps", self.gps.iter().map(|x| &x.0).collect()),
            named("encoder", self.encoders.iter().map(|x| &x.0).collect()),
        ]
        .concat()
    }

    /// Names of the components that own random streams.
    pub fn stream_names(&self) -> Vec<String> {
        self.stream_entries().into_iter().map(|(_, name)| name).collect()
    }

    /// Parses an `[hw]` table value.
    pub fn from_value(value: &Value) -> Result<Self, ConfigError> {
        let mut errs = Problems::default();
        let spec = Fields::new(value, "hw", &mut errs).map(|mut t| {
            let s = Self::read(&mut t, &mut errs);
            t.finish(&mut errs);
            s
        });
        errs.into_result(|| spec.expect("no problems"))
    }

    /// Parses a document whose `[hw]` table holds the specs (other top-level keys are ignored).
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let doc = parse_toml(text)?;
        match doc.get("hw") {
            Some(v) => Self::from_value(v),
            None => Ok(HwSpec::default()),
        }
    }

    /// Checks names against a spacecraft: wheel names, encoder and drive joints.
    pub fn check_against(&self, sc: &Spacecraft, errs: &mut Problems) {
        let wheels = sc.wheels.iter().map(|w| format!("'{}'", w.name)).collect::<Vec<_>>().join(", ");
        for (i, w) in self.reaction_wheels.iter().enumerate() {
            if !w.name.is_empty() && !sc.wheels.iter().any(|x| x.name == w.name) {
                errs.push(format!("{}.name", self.path_of("reaction_wheel", i)), format!("no wheel named '{}' in the spacecraft (its wheels: {wheels})", w.name));
            }
        }
        let joint_ok = |j: &str| j.is_empty() || sc.bodies.iter().skip(1).any(|b| b.name == j);
        let appendages = sc.bodies.iter().skip(1).map(|b| format!("'{}'", b.name)).collect::<Vec<_>>().join(", ");
        for (i, (_, e)) in self.encoders.iter().enumerate() {
            if !joint_ok(&e.joint) {
                errs.push(format!("{}.joint", self.path_of("encoder", i)), format!("no appendage named '{}' (the spacecraft's: {appendages})", e.joint));
            }
        }
        for (i, (_, d)) in self.array_drives.iter().enumerate() {
            if !joint_ok(&d.joint) {
                errs.push(format!("{}.joint", self.path_of("array_drive", i)), format!("no appendage named '{}' (the spacecraft's: {appendages})", d.joint));
            } else if let Some(k) = self.array_drives[..i].iter().position(|(_, x)| x.joint == d.joint) {
                errs.push(format!("{}.joint", self.path_of("array_drive", i)), format!("'{}' is already driven by {}", d.joint, self.path_of("array_drive", k)));
            }
        }
        for (i, w) in self.reaction_wheels.iter().enumerate() {
            if let Some(k) = self.reaction_wheels[..i].iter().position(|x| x.name == w.name && !w.name.is_empty()) {
                errs.push(format!("{}.name", self.path_of("reaction_wheel", i)), format!("wheel '{}' is already specified by {}", w.name, self.path_of("reaction_wheel", k)));
            }
        }
    }
}

/// The built suite: every component with its state and stream.
#[derive(Debug, Clone)]
pub struct Hw {
    pub gyros: Vec<Gyro>,
    pub star_trackers: Vec<StarTracker>,
    pub coarse_sun_sensors: Vec<CoarseSunSensors>,
    pub fine_sun_sensors: Vec<FineSunSensor>,
    pub magnetometers: Vec<Magnetometer>,
    pub gps: Vec<Gps>,
    /// With the joint index (0-based, appendage order) each reads.
    pub encoders: Vec<(usize, Encoder)>,
    /// In the spacecraft's wheel order.
    pub reaction_wheels: Vec<ReactionWheel>,
    pub magnetorquers: Option<Magnetorquers>,
    /// With the joint index each drives.
    pub array_drives: Vec<(usize, ArrayDrive)>,
}

impl Hw {
    /// Builds every component; `theta0_rad` are the initial joint angles the
    /// drives synchronise to. Call [`HwSpec::check_against`] first: unknown
    /// joints panic here.
    pub fn new(spec: &HwSpec, sc: &Spacecraft, master_seed: u64, theta0_rad: &[f64]) -> Self {
        let joint = |j: &str| sc.bodies.iter().skip(1).position(|b| b.name == j).unwrap_or_else(|| panic!("no appendage named '{j}'"));
        Hw {
            gyros: spec.gyros.iter().map(|(n, s)| Gyro::new(s.clone(), n, master_seed)).collect(),
            star_trackers: spec.star_trackers.iter().map(|(n, s)| StarTracker::new(s.clone(), n, master_seed)).collect(),
            coarse_sun_sensors: spec.coarse_sun_sensors.iter().map(|(n, s)| CoarseSunSensors::new(s.clone(), n, master_seed)).collect(),
            fine_sun_sensors: spec.fine_sun_sensors.iter().map(|(n, s)| FineSunSensor::new(s.clone(), n, master_seed)).collect(),
            magnetometers: spec.magnetometers.iter().map(|(n, s)| Magnetometer::new(s.clone(), n, master_seed)).collect(),
            gps: spec.gps.iter().map(|(n, s)| Gps::new(s.clone(), n, master_seed)).collect(),
            encoders: spec.encoders.iter().map(|(n, s)| (joint(&s.joint), Encoder::new(s.clone(), n, master_seed))).collect(),
            reaction_wheels: sc
                .wheels
                .iter()
                .map(|w| {
                    let s = spec.reaction_wheels.iter().find(|x| x.name == w.name).cloned().unwrap_or_else(|| WheelSpec { name: w.name.clone(), ..WheelSpec::default() });
                    ReactionWheel::new(s, w.spin_inertia_kg_m2)
                })
                .collect(),
            magnetorquers: spec.magnetorquers.clone().map(Magnetorquers::new),
            array_drives: spec
                .array_drives
                .iter()
                .map(|(_, s)| {
                    let j = joint(&s.joint);
                    (j, ArrayDrive::new(s.clone(), theta0_rad.get(j).copied().unwrap_or(0.0)))
                })
                .collect(),
        }
    }
}
