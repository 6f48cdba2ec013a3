//! The scenario document: mission, orbit, rates, targets, power, spacecraft,
//! hardware and flight-software sections, read once with every problem
//! collected and named by its path.

use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::time::parse_epoch;
use heliotrope_env::Epoch;
use heliotrope_fsw::config::FswConfig;
use heliotrope_hw::HwSpec;
use heliotrope_model::config::{parse_toml, show, ConfigError, Fields, Problems};
use heliotrope_model::Spacecraft;
use nalgebra::{Vector3, Vector4};
use toml::Value;

use crate::faults::{read_faults, FaultSpec};
use crate::power::{ArraySpec, BatterySpec};
use crate::preflight;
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
    /// Rotation vector from that attitude to the initial one, bus frame [rad].
    pub attitude_error_b_rad: Vector3<f64>,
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
    /// The `[[fault]]` tables: what breaks, when ([`crate::faults`]).
    pub faults: Vec<FaultSpec>,
    /// The document as read, for reports and reproduction.
    pub document: Value,
}

impl Scenario {
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        Self::from_value(parse_toml(text)?)
    }

    /// Validates a parsed document: reads every section, then runs the
    /// preflight checks (see [`crate::preflight`]) on what read cleanly, so
    /// every problem is reported once, with its path, before any run starts.
    pub fn from_value(doc: Value) -> Result<Self, ConfigError> {
        let mut errs = Problems::default();
        let Some(mut top) = Fields::new(&doc, "", &mut errs) else { return Err(errs.into_result(|| ()).unwrap_err()) };
        let mission = section(&mut top, "mission", &mut errs, read_mission);
        let orbit = section(&mut top, "orbit", &mut errs, read_orbit).flatten();
        let rates = section(&mut top, "rates", &mut errs, read_rates).flatten();
        let targets = section(&mut top, "targets", &mut errs, read_targets).flatten();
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
                if top.raw("spacecraft").is_none() {
                    errs.push("spacecraft", "missing field: the [spacecraft] section is required");
                }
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
        let fsw_config = section(&mut top, "fsw", &mut errs, FswConfig::read);
        let initial = section(&mut top, "initial", &mut errs, |t, e| read_initial(t, spacecraft.as_ref(), e)).flatten();
        let faults = read_faults(&mut top, &mut errs);
        top.finish(&mut errs);
        let mission = mission.flatten();
        preflight::check(
            &Draft {
                mission: mission.as_ref(),
                orbit: orbit.as_ref(),
                rates: rates.as_ref(),
                targets: targets.as_ref(),
                spacecraft: spacecraft.as_ref(),
                fsw_spacecraft: fsw_spacecraft.as_ref(),
                fsw_spacecraft_given: matches!(doc.get("fsw_spacecraft"), Some(Value::Table(_))),
                hw: &hw,
                fsw: &fsw,
                fsw_config: fsw_config.as_ref(),
                initial: initial.as_ref(),
                faults: &faults,
            },
            &mut errs,
        );
        match (mission, orbit, rates, targets, spacecraft, fsw_spacecraft, initial) {
            (Some(mission), Some(orbit), Some(rates), Some(targets), Some(spacecraft), Some(fsw_spacecraft), Some(initial)) if errs.is_empty() => Ok(Scenario {
                epoch: mission.epoch,
                duration_s: mission.duration_s,
                seed: mission.seed,
                arrays: mission.arrays,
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
                faults,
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

/// The `[mission]` section as read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionSpec {
    pub epoch: Epoch,
    pub duration_s: f64,
    pub seed: u64,
    pub arrays: ArraysCase,
}

/// The sections of a scenario that read cleanly (`None`: reported already),
/// for the preflight checks.
pub struct Draft<'a> {
    pub mission: Option<&'a MissionSpec>,
    pub orbit: Option<&'a OrbitSpec>,
    pub rates: Option<&'a Rates>,
    pub targets: Option<&'a TargetsSpec>,
    pub spacecraft: Option<&'a Spacecraft>,
    pub fsw_spacecraft: Option<&'a Spacecraft>,
    /// `[fsw_spacecraft]` is a table of its own (else the FSW model is `[spacecraft]`).
    pub fsw_spacecraft_given: bool,
    pub hw: &'a HwSpec,
    /// The `[fsw]` table as written (which keys the user set).
    pub fsw: &'a Value,
    pub fsw_config: Option<&'a FswConfig>,
    pub initial: Option<&'a Initial>,
    pub faults: &'a [FaultSpec],
}

impl<'a> Draft<'a> {
    /// A validated scenario's parts (for checks that depend on a run's duration).
    pub fn of(s: &'a Scenario, mission: &'a MissionSpec) -> Self {
        Draft {
            mission: Some(mission),
            orbit: Some(&s.orbit),
            rates: Some(&s.rates),
            targets: Some(&s.targets),
            spacecraft: Some(&s.spacecraft),
            fsw_spacecraft: Some(&s.fsw_spacecraft),
            fsw_spacecraft_given: matches!(s.document.get("fsw_spacecraft"), Some(Value::Table(_))),
            hw: &s.hw,
            fsw: &s.fsw,
            fsw_config: None,
            initial: Some(&s.initial),
            faults: &s.faults,
        }
    }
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

/// A sub-table read with `read`; its defaults when it is not a table (reported).
fn sub<'a, T: Default>(t: &mut Fields<'a>, key: &str, errs: &mut Problems, read: impl FnOnce(&mut Fields<'a>, &mut Problems) -> T) -> T {
    section(t, key, errs, read).unwrap_or_default()
}

/// Largest seed accepted: seeds are read as TOML numbers, exact as whole numbers up to 2^53.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

/// A whole number in `[lo, hi]` (TOML integers, or floats without a fraction).
fn whole(t: &mut Fields<'_>, key: &str, default: f64, lo: f64, hi: f64, what: &str, errs: &mut Problems) -> Option<u64> {
    let x = t.opt_f64(key, errs).unwrap_or(default);
    if x.fract() != 0.0 || !(lo..=hi).contains(&x) {
        errs.push(t.key_path(key), format!("must be a whole number of {what} in [{lo}, {}], found {}", show(hi), show(x)));
        return None;
    }
    Some(x as u64)
}

fn read_mission(t: &mut Fields<'_>, errs: &mut Problems) -> Option<MissionSpec> {
    let epoch = read_epoch(t, errs);
    let duration_h = t.opt_f64("duration_h", errs).unwrap_or(24.0);
    if duration_h <= 0.0 {
        errs.push(t.key_path("duration_h"), format!("must be positive, found {}", show(duration_h)));
    }
    let seed = whole(t, "seed", 1.0, 0.0, MAX_SEED, "seed values", errs);
    let fixed_angle = t.opt_f64("fixed_angle_deg", errs).unwrap_or(0.0);
    if fixed_angle.abs() > 360.0 {
        errs.push(t.key_path("fixed_angle_deg"), format!("must be within [-360, 360], found {}", show(fixed_angle)));
    }
    let arrays = match t.opt_str("arrays", errs).unwrap_or("sun_track") {
        "sun_track" => Some(ArraysCase::SunTrack),
        "fixed" => Some(ArraysCase::Fixed { angle_rad: fixed_angle.to_radians() }),
        other => {
            errs.push(t.key_path("arrays"), format!("expected \"fixed\" or \"sun_track\", found {other:?}"));
            None
        }
    };
    (duration_h > 0.0).then_some(())?;
    Some(MissionSpec { epoch: epoch?, duration_s: duration_h * 3600.0, seed: seed?, arrays: arrays? })
}

/// `mission.epoch`: an ISO-8601 string (UTC unless it names a scale) or a
/// TOML date-time (UTC unless it carries an offset).
fn read_epoch(t: &mut Fields<'_>, errs: &mut Problems) -> Option<Epoch> {
    let path = t.key_path("epoch");
    let parsed = match t.required("epoch", errs)? {
        Value::String(s) => parse_epoch(s).map_err(|e| e.to_string()),
        Value::Datetime(d) => epoch_of_datetime(d),
        other => Err(format!("expected an ISO-8601 date string, found {}", other.type_str())),
    };
    parsed.map_err(|m| errs.push(path, m)).ok()
}

/// A TOML date-time as a UTC epoch: offset applied, a local time read as UTC.
fn epoch_of_datetime(d: &toml::value::Datetime) -> Result<Epoch, String> {
    let Some(date) = d.date else { return Err(format!("a time of day without a date ({d})")) };
    let (h, m, sec, ns) = d.time.map_or((0, 0, 0, 0), |t| (t.hour, t.minute, t.second.unwrap_or(0), t.nanosecond.unwrap_or(0)));
    let utc = Epoch::maybe_from_gregorian_utc(i32::from(date.year), date.month, date.day, h, m, sec, ns).map_err(|e| format!("{d}: {e}"))?;
    let offset_min = match d.offset {
        Some(toml::value::Offset::Custom { minutes }) => f64::from(minutes),
        _ => 0.0,
    };
    Ok(heliotrope_env::time::add_seconds(utc, -60.0 * offset_min))
}

fn read_orbit(t: &mut Fields<'_>, errs: &mut Problems) -> Option<OrbitSpec> {
    if let Some(v) = t.raw("tle") {
        for key in ["alt_km", "ltan_h"] {
            if t.raw(key).is_some() {
                errs.push(t.key_path(key), "not used with orbit.tle: give either the TLE or the Sun-synchronous design (alt_km, ltan_h)");
            }
        }
        let lines: Option<Vec<&str>> = v.as_array().and_then(|a| a.iter().map(Value::as_str).collect());
        return match lines.as_deref() {
            Some([l1, l2]) => match Tle::from_lines(l1, l2) {
                Ok(_) => Some(OrbitSpec::Tle { line1: l1.to_string(), line2: l2.to_string() }),
                Err(e) => {
                    errs.push(t.key_path("tle"), e.to_string());
                    None
                }
            },
            _ => {
                errs.push(t.key_path("tle"), "expected two strings (the TLE lines)");
                None
            }
        };
    }
    let alt_km = t.opt_f64("alt_km", errs).unwrap_or(525.0);
    let ltan_h = t.opt_f64("ltan_h", errs).unwrap_or(15.0);
    let mut ok = true;
    if !(150.0..=5000.0).contains(&alt_km) {
        errs.push(t.key_path("alt_km"), format!("a Sun-synchronous circular orbit needs 150 km to 5000 km, found {}", show(alt_km)));
        ok = false;
    }
    if !(0.0..24.0).contains(&ltan_h) {
        errs.push(t.key_path("ltan_h"), format!("must be in [0, 24) h, found {}", show(ltan_h)));
        ok = false;
    }
    ok.then_some(OrbitSpec::Sso { alt_m: alt_km * 1e3, ltan_h })
}

/// Fastest dynamics rate [Hz]: a 1 ms step resolves every mode the truth
/// models have (the joints are sub-stepped within it, and the stiffness
/// checks name any mode that would need a shorter step); beyond it a run
/// only burns time (24 h at 1 kHz is already 8.6e7 steps, about an hour).
pub const MAX_DYNAMICS_HZ: f64 = 1_000.0;

fn read_rates(t: &mut Fields<'_>, errs: &mut Problems) -> Option<Rates> {
    let mut hz = |key: &'static str, default: f64| (key, t.opt_f64(key, errs).unwrap_or(default));
    let all = [hz("dynamics_hz", 10.0), hz("fsw_hz", 10.0), hz("telemetry_hz", 1.0), hz("environment_hz", 1.0)];
    let dyn_hz = all[0].1;
    if dyn_hz > MAX_DYNAMICS_HZ {
        errs.push(t.key_path("dynamics_hz"), format!("at most {MAX_DYNAMICS_HZ} Hz (a 1 ms step resolves every modelled mode), found {}", show(dyn_hz)));
        return None;
    }
    let base = period_ns(dyn_hz, 1, &t.key_path("dynamics_hz"), errs)?;
    let [fsw, telemetry, environment] = [1, 2, 3].map(|i| period_ns(all[i].1, base, &t.key_path(all[i].0), errs));
    Some(Rates { dynamics_ns: base, fsw_ns: fsw?, telemetry_ns: telemetry?, environment_ns: environment? })
}

/// Most targets a scenario may scatter: pass planning evaluates each every
/// 30 s of the run (see also [`crate::preflight`] for the total).
pub const MAX_TARGETS: f64 = 10_000.0;

fn read_targets(t: &mut Fields<'_>, errs: &mut Problems) -> Option<TargetsSpec> {
    let count = whole(t, "count", 120.0, 1.0, MAX_TARGETS, "targets", errs);
    let seed = whole(t, "seed", 7.0, 0.0, MAX_SEED, "seed values", errs);
    let max_lat = t.opt_f64("max_lat_deg", errs).unwrap_or(70.0);
    let mut ok = true;
    if !(0.0..=90.0).contains(&max_lat) {
        errs.push(t.key_path("max_lat_deg"), format!("must be in [0, 90], found {}", show(max_lat)));
        ok = false;
    }
    let mask = t.opt_f64("mask_deg", errs).unwrap_or(10.0);
    if !(0.0..90.0).contains(&mask) {
        errs.push(t.key_path("mask_deg"), format!("must be in [0, 90), found {}", show(mask)));
        ok = false;
    }
    let mut non_negative = |key: &str, default: f64| {
        let x = t.opt_f64(key, errs).unwrap_or(default);
        if x < 0.0 {
            errs.push(t.key_path(key), format!("must be >= 0 s, found {}", show(x)));
            ok = false;
        }
        x
    };
    let gap_s = non_negative("gap_s", 180.0);
    let min_pass_s = non_negative("min_pass_s", 120.0);
    ok.then_some(())?;
    Some(TargetsSpec { count: count? as usize, seed: seed?, max_lat_rad: max_lat.to_radians(), mask_rad: mask.to_radians(), gap_s, min_pass_s })
}

/// Largest initial attitude error [deg]: half a turn.
const MAX_ATTITUDE_ERROR_DEG: f64 = 180.0;

/// Largest initial joint angle magnitude [deg]: one turn either way.
const MAX_INITIAL_THETA_DEG: f64 = 360.0;

fn read_initial(t: &mut Fields<'_>, sc: Option<&Spacecraft>, errs: &mut Problems) -> Option<Initial> {
    let before = errs.len();
    let q_bi = t.opt_numbers("q_bi", Some(4), errs).and_then(|q| {
        let q = Vector4::new(q[0], q[1], q[2], q[3]);
        let scale = q.amax();
        if scale > 1e-12 {
            Some((q / scale).normalize())
        } else {
            errs.push(t.key_path("q_bi"), "expected 4 numbers, not all zero (scalar last)");
            None
        }
    });
    let attitude_error = t.opt_vec3("attitude_error_deg", errs).unwrap_or_default();
    if attitude_error.norm() > MAX_ATTITUDE_ERROR_DEG {
        errs.push(t.key_path("attitude_error_deg"), format!("|rotation| = {:.4} deg is above {MAX_ATTITUDE_ERROR_DEG} deg (a rotation vector is unique up to half a turn)", attitude_error.norm()));
    }
    let omega = t.opt_vec3("omega_b_deg_s", errs).unwrap_or_default();
    let max_rate = crate::watch::MAX_BODY_RATE_DEG_S;
    if omega.norm() >= max_rate {
        errs.push(t.key_path("omega_b_deg_s"), format!("|omega| = {:.4} deg/s is at or above {max_rate} deg/s, beyond any small spacecraft (the run stops there as diverged)", omega.norm()));
    }
    // Without a spacecraft (reported already) the lengths cannot be checked;
    // the entries still are.
    let theta = t.opt_numbers("theta_deg", sc.map(Spacecraft::n_joints), errs);
    for (i, x) in theta.iter().flatten().enumerate() {
        if x.abs() > MAX_INITIAL_THETA_DEG {
            errs.push(format!("{}[{i}]", t.key_path("theta_deg")), format!("must be within [-{MAX_INITIAL_THETA_DEG}, {MAX_INITIAL_THETA_DEG}] deg, found {}", show(*x)));
        }
    }
    let wheels = t.opt_numbers("wheel_speed_rpm", sc.map(Spacecraft::n_wheels), errs);
    (errs.len() == before).then_some(())?;
    Some(Initial {
        q_bi,
        attitude_error_b_rad: attitude_error * 1f64.to_radians(),
        omega_b_rad_s: omega * 1f64.to_radians(),
        theta_rad: theta.map(|v| v.into_iter().map(f64::to_radians).collect()),
        wheel_speed_rad_s: wheels.map(|v| v.into_iter().map(|x| x * std::f64::consts::TAU / 60.0).collect()),
    })
}
