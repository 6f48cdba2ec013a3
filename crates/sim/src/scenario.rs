//! The scenario document: mission, orbit, rates, targets, power, spacecraft,
//! hardware and flight-software sections, read once with every problem
//! collected and named by its path.

use heliotrope_env::time::parse_epoch;
use heliotrope_env::Epoch;
use heliotrope_hw::HwSpec;
use heliotrope_model::config::{parse_toml, ConfigError, Fields, Problems};
use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};
use toml::Value;

use crate::power::{ArraySpec, BatterySpec};
use crate::schedule::period_ns;

/// The sample mission of the paper, embedded (also `examples/scenarios/sample_mission.toml`).
pub const SAMPLE_MISSION_TOML: &str = include_str!("../../../examples/scenarios/sample_mission.toml");

/// Which array case to fly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArraysCase {
    /// Joints locked at this angle [rad].
    Fixed { angle_rad: f64 },
    /// Sun tracking by the stepper drives.
    SunTrack,
}

impl ArraysCase {
    pub fn name(&self) -> &'static str {
        match self {
            ArraysCase::Fixed { .. } => "fixed",
            ArraysCase::SunTrack => "sun_track",
        }
    }
}

/// The orbit: a designed Sun-synchronous circle, or a TLE.
#[derive(Debug, Clone, PartialEq)]
pub enum OrbitSpec {
    Sso { alt_m: f64, ltan_h: f64 },
    Tle { line1: String, line2: String },
}

/// Periods of the scheduled components [ns]; all multiples of `dynamics_ns`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    pub dynamics_ns: i64,
    pub fsw_ns: i64,
    pub telemetry_ns: i64,
    /// Environment (Sun, field, density) refresh period.
    pub environment_ns: i64,
}

/// Target scatter and pass planning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetsSpec {
    pub count: usize,
    pub seed: u64,
    pub max_lat_rad: f64,
    /// Elevation mask for visibility [rad].
    pub mask_rad: f64,
    /// Minimum time between the end of a pass and the start of the next [s].
    pub gap_s: f64,
    /// Shortest window worth a pass [s].
    pub min_pass_s: f64,
}

/// Initial truth state of the bus and appendages.
#[derive(Debug, Clone, PartialEq)]
pub struct Initial {
    /// `None`: start at the first reference attitude.
    pub q_bi: Option<Vector4<f64>>,
    pub omega_b_rad_s: Vector3<f64>,
    /// `None`: the case's starting angle for every joint.
    pub theta_rad: Option<Vec<f64>>,
    pub wheel_speed_rad_s: Option<Vec<f64>>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub epoch: Epoch,
    pub duration_s: f64,
    pub seed: u64,
    pub arrays: ArraysCase,
    pub orbit: OrbitSpec,
    pub rates: Rates,
    pub targets: TargetsSpec,
    pub array_power: ArraySpec,
    pub battery: BatterySpec,
    pub spacecraft: Spacecraft,
    /// The flight software's own model of the craft (`[fsw_spacecraft]`,
    /// default: `[spacecraft]`). Monte Carlo disperses the truth and keeps this nominal.
    pub fsw_spacecraft: Spacecraft,
    pub hw: HwSpec,
    /// The `[fsw]` table, handed to the flight software's own reader.
    pub fsw: Value,
    pub initial: Initial,
    /// The document as read, for reports and reproduction.
    pub document: Value,
}

impl Scenario {
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        Self::from_value(parse_toml(text)?)
    }

    /// Validates a parsed document.
    pub fn from_value(doc: Value) -> Result<Self, ConfigError> {
        let mut errs = Problems::default();
        let Some(mut top) = Fields::new(&doc, "", &mut errs) else { return Err(errs.into_result(|| ()).unwrap_err()) };
        let mission = section(&mut top, "mission", &mut errs, read_mission);
        let orbit = section(&mut top, "orbit", &mut errs, read_orbit);
        let rates = section(&mut top, "rates", &mut errs, read_rates);
        let targets = section(&mut top, "targets", &mut errs, read_targets);
        let (array_power, battery) = section(&mut top, "power", &mut errs, |t, e| {
            let a = sub(t, "array", e, ArraySpec::read);
            let b = sub(t, "battery", e, BatterySpec::read);
            (a, b)
        })
        .unwrap_or_default();
        let spacecraft = match top.opt_table("spacecraft", &mut errs) {
            Some(mut t) => {
                let sc = Spacecraft::read(&mut t, &mut errs);
                t.finish(&mut errs);
                sc
            }
            None => {
                errs.push("spacecraft", "missing field: the [spacecraft] section is required");
                None
            }
        };
        let fsw_spacecraft = read_fsw_spacecraft(&mut top, spacecraft.as_ref(), &mut errs);
        // `[[dispersion]]` tables belong to Monte Carlo campaigns (heliotrope.mc), which
        // validate and apply them before a run; a single run ignores them.
        let _ = top.raw("dispersion");
        let hw = section(&mut top, "hw", &mut errs, HwSpec::read).unwrap_or_default();
        if let Some(sc) = &spacecraft {
            hw.check_against(sc, &mut errs);
        }
        let fsw = top.raw("fsw").cloned().unwrap_or(Value::Table(Default::default()));
        let initial = section(&mut top, "initial", &mut errs, |t, e| read_initial(t, spacecraft.as_ref(), e));
        top.finish(&mut errs);
        let (epoch, duration_s, seed, arrays) = mission.flatten().unwrap_or((Epoch::from_gregorian_utc_at_midnight(2000, 1, 1), 0.0, 0, ArraysCase::SunTrack));
        match (orbit.flatten(), rates.flatten(), targets, spacecraft, fsw_spacecraft, initial) {
            (Some(orbit), Some(rates), Some(targets), Some(spacecraft), Some(fsw_spacecraft), Some(initial)) if errs.is_empty() => Ok(Scenario {
                epoch,
                duration_s,
                seed,
                arrays,
                orbit,
                rates,
                targets,
                array_power,
                battery,
                spacecraft,
                fsw_spacecraft,
                hw,
                fsw,
                initial,
                document: doc,
            }),
            _ => Err(errs.into_result(|| ()).expect_err("problems were recorded")),
        }
    }

    /// The same scenario flying another array case.
    pub fn with_arrays(&self, arrays: ArraysCase) -> Self {
        Scenario { arrays, ..self.clone() }
    }
}

/// The flight software's own model of the craft: a `[fsw_spacecraft]` table
/// (required: its nominal mass properties), or `fsw_spacecraft = "truth"`
/// (the ablation that hands it the truth's mass properties, flexible hinges
/// frozen: [`Spacecraft::rigidized`]). Its appendages are arrays named
/// as truth appendages (the truth may add flexible hinges outboard of
/// them); its wheels are the truth's, by name and order.
fn read_fsw_spacecraft(top: &mut Fields<'_>, truth: Option<&Spacecraft>, errs: &mut Problems) -> Option<Spacecraft> {
    let model = match top.raw("fsw_spacecraft") {
        Some(Value::String(s)) if s == "truth" => {
            return truth.and_then(|t| match t.rigidized() {
                Ok(sc) => Some(sc),
                Err(e) => {
                    errs.push("fsw_spacecraft", e);
                    None
                }
            })
        }
        Some(Value::Table(_)) => {
            let mut t = top.opt_table("fsw_spacecraft", errs)?;
            let sc = Spacecraft::read(&mut t, errs);
            t.finish(errs);
            sc?
        }
        Some(_) => {
            errs.push("fsw_spacecraft", "expected a [fsw_spacecraft] table (the flight software's nominal model) or \"truth\"");
            return None;
        }
        None => {
            errs.push(
                "fsw_spacecraft",
                "missing field: the flight software's own model of the craft, a [fsw_spacecraft] table with its nominal mass properties (or fsw_spacecraft = \"truth\" to give it the truth, an ablation)",
            );
            return None;
        }
    };
    if let Some(truth) = truth {
        if let Err(e) = crate::arrays::Arrays::new(truth, &model) {
            errs.push("fsw_spacecraft", e);
        }
        let names = |sc: &Spacecraft| sc.wheels.iter().map(|w| w.name.clone()).collect::<Vec<_>>();
        if names(truth) != names(&model) {
            errs.push("fsw_spacecraft.wheel", format!("must name the wheels of [spacecraft] in the same order ({})", names(truth).join(", ")));
        }
    }
    Some(model)
}

/// Reads an optional top-level table with `read` (absent: an empty table, so defaults apply).
fn section<'a, T>(top: &mut Fields<'a>, key: &str, errs: &mut Problems, read: impl FnOnce(&mut Fields<'a>, &mut Problems) -> T) -> Option<T> {
    static EMPTY: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    let empty = EMPTY.get_or_init(|| Value::Table(Default::default()));
    let path = top.key_path(key);
    let mut t = match top.raw(key) {
        Some(v) => Fields::new(v, path, errs)?,
        None => Fields::new(empty, path, errs)?,
    };
    let out = read(&mut t, errs);
    t.finish(errs);
    Some(out)
}

fn sub<'a, T>(t: &mut Fields<'a>, key: &str, errs: &mut Problems, read: impl FnOnce(&mut Fields<'a>, &mut Problems) -> T) -> T {
    section(t, key, errs, read).expect("sub-tables of a table are tables or reported")
}

fn read_mission(t: &mut Fields<'_>, errs: &mut Problems) -> Option<(Epoch, f64, u64, ArraysCase)> {
    let epoch = match t.str("epoch", errs) {
        Some(s) => match parse_epoch(s) {
            Ok(e) => Some(e),
            Err(e) => {
                errs.push(t.key_path("epoch"), e.to_string());
                None
            }
        },
        None => None,
    };
    let duration_h = t.opt_f64("duration_h", errs).unwrap_or(24.0);
    if duration_h <= 0.0 {
        errs.push(t.key_path("duration_h"), format!("must be positive, found {duration_h}"));
    }
    let seed = t.opt_f64("seed", errs).unwrap_or(1.0);
    if seed < 0.0 || seed.fract() != 0.0 || seed > 2f64.powi(53) {
        errs.push(t.key_path("seed"), format!("must be a non-negative whole number, found {seed}"));
    }
    let fixed_angle = t.opt_f64("fixed_angle_deg", errs).unwrap_or(0.0).to_radians();
    let arrays = match t.opt_str("arrays", errs).unwrap_or("sun_track") {
        "sun_track" => Some(ArraysCase::SunTrack),
        "fixed" => Some(ArraysCase::Fixed { angle_rad: fixed_angle }),
        other => {
            errs.push(t.key_path("arrays"), format!("expected \"fixed\" or \"sun_track\", found {other:?}"));
            None
        }
    };
    Some((epoch?, duration_h * 3600.0, seed as u64, arrays?))
}

fn read_orbit(t: &mut Fields<'_>, errs: &mut Problems) -> Option<OrbitSpec> {
    if let Some(v) = t.raw("tle") {
        let lines: Option<Vec<&str>> = v.as_array().and_then(|a| a.iter().map(Value::as_str).collect());
        return match lines.as_deref() {
            Some([l1, l2]) => Some(OrbitSpec::Tle { line1: l1.to_string(), line2: l2.to_string() }),
            _ => {
                errs.push(t.key_path("tle"), "expected two strings (the TLE lines)");
                None
            }
        };
    }
    let alt_km = t.opt_f64("alt_km", errs).unwrap_or(525.0);
    let ltan_h = t.opt_f64("ltan_h", errs).unwrap_or(15.0);
    let mut ok = true;
    if !(150.0..=6000.0).contains(&alt_km) {
        errs.push(t.key_path("alt_km"), format!("a Sun-synchronous circular orbit needs 150 km to 6000 km, found {alt_km}"));
        ok = false;
    }
    if !(0.0..24.0).contains(&ltan_h) {
        errs.push(t.key_path("ltan_h"), format!("must be in [0, 24) h, found {ltan_h}"));
        ok = false;
    }
    ok.then_some(OrbitSpec::Sso { alt_m: alt_km * 1e3, ltan_h })
}

fn read_rates(t: &mut Fields<'_>, errs: &mut Problems) -> Option<Rates> {
    let dyn_hz = t.opt_f64("dynamics_hz", errs).unwrap_or(10.0);
    let base = period_ns(dyn_hz, 1, &t.key_path("dynamics_hz"), errs)?;
    let mut rate = |key: &str, default: f64| {
        let hz = t.opt_f64(key, errs).unwrap_or(default);
        period_ns(hz, base, &t.key_path(key), errs)
    };
    let fsw = rate("fsw_hz", 10.0);
    let telemetry = rate("telemetry_hz", 1.0);
    let environment = rate("environment_hz", 1.0);
    Some(Rates { dynamics_ns: base, fsw_ns: fsw?, telemetry_ns: telemetry?, environment_ns: environment? })
}

fn read_targets(t: &mut Fields<'_>, errs: &mut Problems) -> TargetsSpec {
    let count = t.opt_f64("count", errs).unwrap_or(120.0);
    if count < 1.0 || count.fract() != 0.0 {
        errs.push(t.key_path("count"), format!("must be a whole number of targets >= 1, found {count}"));
    }
    let seed = t.opt_f64("seed", errs).unwrap_or(7.0);
    let max_lat = t.opt_f64("max_lat_deg", errs).unwrap_or(70.0);
    if !(0.0..=90.0).contains(&max_lat) {
        errs.push(t.key_path("max_lat_deg"), format!("must be in [0, 90], found {max_lat}"));
    }
    let mask = t.opt_f64("mask_deg", errs).unwrap_or(10.0);
    if !(0.0..90.0).contains(&mask) {
        errs.push(t.key_path("mask_deg"), format!("must be in [0, 90), found {mask}"));
    }
    let gap_s = t.opt_f64("gap_s", errs).unwrap_or(180.0).max(0.0);
    let min_pass_s = t.opt_f64("min_pass_s", errs).unwrap_or(120.0).max(0.0);
    TargetsSpec { count: count.max(1.0) as usize, seed: seed.abs() as u64, max_lat_rad: max_lat.to_radians(), mask_rad: mask.to_radians(), gap_s, min_pass_s }
}

fn read_initial(t: &mut Fields<'_>, sc: Option<&Spacecraft>, errs: &mut Problems) -> Initial {
    let q_bi = t.raw("q_bi").and_then(|v| {
        let q: Option<Vec<f64>> = v.as_array().and_then(|a| a.iter().map(heliotrope_model::config::as_f64).collect());
        match q.as_deref() {
            Some([a, b, c, d]) if (a * a + b * b + c * c + d * d) > 1e-12 => Some(Vector4::new(*a, *b, *c, *d).normalize()),
            _ => {
                errs.push(t.key_path("q_bi"), "expected 4 numbers, not all zero (scalar last)");
                None
            }
        }
    });
    let omega = t.opt_vec3("omega_b_deg_s", errs).unwrap_or_default() * 1f64.to_radians();
    let list = |t: &mut Fields<'_>, key: &str, n: Option<usize>, scale: f64, errs: &mut Problems| -> Option<Vec<f64>> {
        let v = t.raw(key)?;
        let xs: Option<Vec<f64>> = v.as_array().and_then(|a| a.iter().map(heliotrope_model::config::as_f64).collect());
        match (xs, n) {
            (Some(xs), Some(n)) if xs.len() == n => Some(xs.into_iter().map(|x| x * scale).collect()),
            (Some(xs), None) => Some(xs),
            _ => {
                errs.push(t.key_path(key), format!("expected {} numbers", n.map_or("a list of".into(), |n| n.to_string())));
                None
            }
        }
    };
    let theta = list(t, "theta_deg", sc.map(Spacecraft::n_joints), 1f64.to_radians(), errs);
    let wheels = list(t, "wheel_speed_rpm", sc.map(Spacecraft::n_wheels), std::f64::consts::TAU / 60.0, errs);
    Initial { q_bi, omega_b_rad_s: omega, theta_rad: theta, wheel_speed_rad_s: wheels }
}
