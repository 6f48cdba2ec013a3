//! Fault injection: the scenario's `[[fault]]` tables, checked with the rest
//! of the scenario, and applied to the truth side's hardware in the mission's
//! sense and actuate stages. The flight software is not told: it has to
//! notice from its measurements (`heliotrope_fsw::fdir`).
//!
//! Kinds (`target` names a unit as `[hw]` and `[spacecraft]` name them; a
//! sensor kind's own key, e.g. `"star_tracker"`, names every unit of it):
//!
//! | kind | target | effect | extra fields |
//! |---|---|---|---|
//! | `wheel_failure` | a wheel | its motor gives no torque from `start_s` (friction spins it down) | |
//! | `star_tracker_outage` | a head, or `star_tracker` | no valid output in `[start_s, end_s)` | `end_s` (default: the run's end) |
//! | `drive_stuck` | a driven joint | the drive stops where it is at `start_s` and refuses every later command | |
//! | `gyro_bias_step` | a gyro, or `gyro` | its bias steps by `bias_deg_h` (body axes) at `start_s` | `bias_deg_h` |
//! | `magnetometer_failure` | a magnetometer, or `magnetometer` | no valid output in `[start_s, end_s)` | `end_s` (default: the run's end) |
//! | `gps_outage` | a receiver, or `gps` | no valid fix in `[start_s, end_s)` | `end_s` (default: the run's end) |
//! | `drive_missed_steps` | a driven joint | from `start_s` the next `steps` full steps the driver counts never reach the rotor | `steps` |

use heliotrope_fsw::fdir::{Event, EventKind};
use heliotrope_hw::{DriveMode, HwSpec};
use heliotrope_model::config::{show, Fields, Problems};
use heliotrope_model::Spacecraft;
use nalgebra::Vector3;

use crate::schedule::NS_PER_S;
use crate::truth::Truth;

/// What breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    WheelFailure,
    StarTrackerOutage,
    DriveStuck,
    GyroBiasStep,
    MagnetometerFailure,
    GpsOutage,
    DriveMissedSteps,
}

/// Every kind, in the order of the table above.
pub const FAULT_KINDS: [FaultKind; 7] = [
    FaultKind::WheelFailure,
    FaultKind::StarTrackerOutage,
    FaultKind::DriveStuck,
    FaultKind::GyroBiasStep,
    FaultKind::MagnetometerFailure,
    FaultKind::GpsOutage,
    FaultKind::DriveMissedSteps,
];

impl FaultKind {
    /// The scenario's name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::WheelFailure => "wheel_failure",
            FaultKind::StarTrackerOutage => "star_tracker_outage",
            FaultKind::DriveStuck => "drive_stuck",
            FaultKind::GyroBiasStep => "gyro_bias_step",
            FaultKind::MagnetometerFailure => "magnetometer_failure",
            FaultKind::GpsOutage => "gps_outage",
            FaultKind::DriveMissedSteps => "drive_missed_steps",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        FAULT_KINDS.into_iter().find(|k| k.name() == s)
    }

    /// The `[hw]` key of the units it targets (`None`: the spacecraft's wheels, or driven joints).
    fn sensor_key(self) -> Option<&'static str> {
        match self {
            FaultKind::StarTrackerOutage => Some("star_tracker"),
            FaultKind::GyroBiasStep => Some("gyro"),
            FaultKind::MagnetometerFailure => Some("magnetometer"),
            FaultKind::GpsOutage => Some("gps"),
            _ => None,
        }
    }

    /// An outage ends (`end_s`); the other kinds last to the run's end.
    fn has_end(self) -> bool {
        matches!(self, FaultKind::StarTrackerOutage | FaultKind::MagnetometerFailure | FaultKind::GpsOutage)
    }
}

/// One `[[fault]]` table as read.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSpec {
    /// Its table's path, `fault[i]` (for messages).
    pub path: String,
    pub kind: FaultKind,
    pub target: String,
    pub start_s: f64,
    /// End of an outage [s] (`None`: the run's end).
    pub end_s: Option<f64>,
    /// `gyro_bias_step`: the bias added, body axes [rad/s].
    pub bias_b_rad_s: Vector3<f64>,
    /// `drive_missed_steps`: full steps lost.
    pub steps: u64,
}

/// Reads the `fault` array of tables (each problem named `fault[i].field`).
pub fn read_faults(top: &mut Fields<'_>, errs: &mut Problems) -> Vec<FaultSpec> {
    let mut out = Vec::new();
    for mut t in top.tables("fault", errs) {
        let path = t.path().to_string();
        let kind_name = t.str("kind", errs);
        let kind = kind_name.and_then(|k| {
            let kind = FaultKind::parse(k);
            if kind.is_none() {
                let names: Vec<&str> = FAULT_KINDS.iter().map(|k| k.name()).collect();
                errs.push(t.key_path("kind"), format!("unknown fault kind {k:?} (expected one of {})", names.join(", ")));
            }
            kind
        });
        let target = t.name("target", errs).map(str::to_string);
        let start_s = t.f64("start_s", errs);
        if let Some(s) = start_s.filter(|s| *s < 0.0) {
            errs.push(t.key_path("start_s"), format!("must be >= 0 s (from the mission epoch), found {}", show(s)));
        }
        let end_s = t.opt_f64("end_s", errs);
        let bias = if kind == Some(FaultKind::GyroBiasStep) { t.vec3("bias_deg_h", errs) } else { None };
        let steps = if kind == Some(FaultKind::DriveMissedSteps) {
            let n = heliotrope_model::config::count(&mut t, "steps", 0, 1, errs);
            if t.raw("steps").is_none() {
                errs.push(t.key_path("steps"), "missing field: the full steps the burst loses (an integer >= 1)");
            }
            n
        } else {
            0
        };
        if let Some(k) = kind {
            if !k.has_end() && end_s.is_some() {
                errs.push(t.key_path("end_s"), format!("a {} lasts to the end of the run: it has no end_s", k.name()));
            }
            if let (Some(s), Some(e)) = (start_s, end_s) {
                if e <= s {
                    errs.push(t.key_path("end_s"), format!("must be after start_s ({}), found {}", show(s), show(e)));
                }
            }
        }
        t.finish(errs);
        if let (Some(kind), Some(target), Some(start_s)) = (kind, target, start_s) {
            out.push(FaultSpec { path, kind, target, start_s, end_s, bias_b_rad_s: bias.unwrap_or_default() * (1f64.to_radians() / 3600.0), steps });
        }
    }
    out
}

/// The units of `[hw]` or `[spacecraft]` a fault's target names (indices
/// into the built hardware's list of that kind), or why it names none.
fn units_of(f: &FaultSpec, sc: &Spacecraft, hw: &HwSpec) -> Result<Vec<usize>, String> {
    let (names, what): (Vec<&str>, &str) = match f.kind {
        FaultKind::WheelFailure => (sc.wheels.iter().map(|w| w.name.as_str()).collect(), "wheels ([[spacecraft.wheel]])"),
        FaultKind::DriveStuck | FaultKind::DriveMissedSteps => (hw.array_drives.iter().map(|(_, d)| d.joint.as_str()).collect(), "driven joints ([[hw.array_drive]])"),
        FaultKind::StarTrackerOutage => (hw.star_trackers.iter().map(|x| x.0.as_str()).collect(), "star-tracker heads"),
        FaultKind::GyroBiasStep => (hw.gyros.iter().map(|x| x.0.as_str()).collect(), "gyros"),
        FaultKind::MagnetometerFailure => (hw.magnetometers.iter().map(|x| x.0.as_str()).collect(), "magnetometers"),
        FaultKind::GpsOutage => (hw.gps.iter().map(|x| x.0.as_str()).collect(), "GPS receivers"),
    };
    if f.kind.sensor_key() == Some(f.target.as_str()) && !names.is_empty() {
        return Ok((0..names.len()).collect());
    }
    match names.iter().position(|n| *n == f.target) {
        Some(i) => Ok(vec![i]),
        None if names.is_empty() => Err(format!("a {} needs one of the {what}, and the scenario has none", f.kind.name())),
        None => {
            let all = f.kind.sensor_key().map_or(String::new(), |k| format!(", or \"{k}\" for all of them"));
            Err(format!("no unit named {:?} among the {what}: {}{all}", f.target, names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")))
        }
    }
}

/// Each fault's target against the spacecraft and the hardware.
pub fn check_targets(faults: &[FaultSpec], sc: &Spacecraft, hw: &HwSpec, errs: &mut Problems) {
    for f in faults {
        if let Err(e) = units_of(f, sc, hw) {
            errs.push(format!("{}.target", f.path), e);
        }
    }
}

/// Each fault's times within a run of `duration_s` (`path` names the duration, e.g. `mission.duration_h`).
pub fn check_times(faults: &[FaultSpec], duration_s: f64, path: &str, errs: &mut Problems) {
    for f in faults {
        if f.start_s >= duration_s {
            errs.push(format!("{}.start_s", f.path), format!("{} s is at or after the run's end ({} s, {path}): the fault would never happen", show(f.start_s), show(duration_s)));
        }
        if let Some(e) = f.end_s.filter(|e| *e > duration_s) {
            errs.push(format!("{}.end_s", f.path), format!("{} s is after the run's end ({} s, {path})", show(e), show(duration_s)));
        }
    }
}

/// A fault resolved against the built hardware, on the nanosecond clock.
#[derive(Debug, Clone)]
struct Active {
    spec: FaultSpec,
    units: Vec<usize>,
    start_ns: i64,
    end_ns: i64,
    fired: bool,
}

impl Active {
    fn on(&self, t_ns: i64) -> bool {
        (self.start_ns..self.end_ns).contains(&t_ns)
    }
}

/// The run's faults, applied stage by stage (no allocation per step).
#[derive(Debug, Clone, Default)]
pub struct Faults {
    list: Vec<Active>,
}

impl Faults {
    /// Resolves checked faults ([`check_targets`]) for `sc` and `hw`.
    pub fn new(faults: &[FaultSpec], sc: &Spacecraft, hw: &HwSpec) -> Self {
        let ns = |s: f64| (s * NS_PER_S as f64).round() as i64;
        let list = faults
            .iter()
            .map(|f| Active { spec: f.clone(), units: units_of(f, sc, hw).unwrap_or_default(), start_ns: ns(f.start_s), end_ns: f.end_s.map_or(i64::MAX, ns), fired: false })
            .collect();
        Faults { list }
    }

    pub fn specs(&self) -> impl Iterator<Item = &FaultSpec> {
        self.list.iter().map(|a| &a.spec)
    }

    fn hits(&self, kind: FaultKind, unit: usize, t_ns: i64) -> bool {
        self.list.iter().any(|a| a.spec.kind == kind && a.on(t_ns) && a.units.contains(&unit))
    }

    /// Whether wheel `w`'s motor has failed at `t_ns`.
    pub fn wheel_failed(&self, w: usize, t_ns: i64) -> bool {
        self.hits(FaultKind::WheelFailure, w, t_ns)
    }

    /// Whether star-tracker head `h`'s exposure at `t_ns` is lost.
    pub fn star_tracker_out(&self, h: usize, t_ns: i64) -> bool {
        self.hits(FaultKind::StarTrackerOutage, h, t_ns)
    }

    pub fn magnetometer_out(&self, m: usize, t_ns: i64) -> bool {
        self.hits(FaultKind::MagnetometerFailure, m, t_ns)
    }

    pub fn gps_out(&self, g: usize, t_ns: i64) -> bool {
        self.hits(FaultKind::GpsOutage, g, t_ns)
    }

    /// The bias added to gyro `g`'s output at `t_ns`, body axes [rad/s].
    pub fn gyro_bias_b_rad_s(&self, g: usize, t_ns: i64) -> Vector3<f64> {
        self.list.iter().filter(|a| a.spec.kind == FaultKind::GyroBiasStep && a.on(t_ns) && a.units.contains(&g)).map(|a| a.spec.bias_b_rad_s).sum()
    }

    /// The drive faults due at `t_ns`, once each: a stuck drive is held
    /// where it is (commands refused), a burst starts losing steps.
    pub fn strike_drives(&mut self, t_ns: i64, truth: &mut Truth) {
        let drive_fault = |k: FaultKind| matches!(k, FaultKind::DriveStuck | FaultKind::DriveMissedSteps);
        for a in self.list.iter_mut().filter(|a| !a.fired && t_ns >= a.start_ns && drive_fault(a.spec.kind)) {
            // `units` index the drives only for a drive fault (a wheel's index is not a drive's).
            for &d in &a.units {
                let drive = &mut truth.hw.array_drives[d].1;
                match a.spec.kind {
                    FaultKind::DriveStuck => drive.set_mode(DriveMode::Locked),
                    FaultKind::DriveMissedSteps => drive.miss_steps(t_ns, a.spec.steps),
                    _ => {}
                }
            }
            a.fired = true;
        }
    }

    /// The injected faults with each unit's index (hardware order of its kind).
    pub fn injected(&self) -> impl Iterator<Item = (&FaultSpec, &[usize])> {
        self.list.iter().map(|a| (&a.spec, a.units.as_slice()))
    }
}

/// One line of `summary.json`'s `faults`: an injected fault with the
/// flight software's detection of it, or a detection or mode change that
/// matches no injected fault (a false alarm, or power-safe mode), with
/// `injected_s` None.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultRecord {
    pub kind: String,
    pub target: String,
    pub injected_s: Option<f64>,
    /// None: not detected.
    pub detected_s: Option<f64>,
    pub response: String,
}

/// The flight software's event kind that answers an injected kind.
fn answer(kind: FaultKind) -> EventKind {
    match kind {
        FaultKind::WheelFailure => EventKind::WheelFailed,
        FaultKind::StarTrackerOutage => EventKind::StarTrackerLost,
        FaultKind::DriveStuck | FaultKind::DriveMissedSteps => EventKind::DriveFailed,
        FaultKind::GyroBiasStep => EventKind::GyroBiasStep,
        FaultKind::MagnetometerFailure => EventKind::MagnetometerLost,
        FaultKind::GpsOutage => EventKind::GpsLost,
    }
}

/// The units of an event kind as the flight software numbers them, named.
pub struct UnitNames<'a> {
    pub wheels: &'a [String],
    /// The truth joint name of each flight-software array.
    pub arrays: &'a [String],
    pub heads: &'a [String],
}

impl Faults {
    /// Each injected fault with its first detection at or after the
    /// injection, then the events left over. `fsw_unit` maps a fault's
    /// hardware unit to the flight software's numbering of its event kind.
    pub fn records(&self, events: &[Event], fsw_unit: impl Fn(FaultKind, usize) -> Option<usize>, names: &UnitNames<'_>) -> Vec<FaultRecord> {
        let mut used = vec![false; events.len()];
        let mut out = Vec::new();
        for a in &self.list {
            let want = answer(a.spec.kind);
            let units: Vec<usize> = a.units.iter().filter_map(|u| fsw_unit(a.spec.kind, *u)).collect();
            // The first answer for each unit (one for a kind-wide event); the earliest is the detection.
            let mut hit: Option<usize> = None;
            for u in if per_unit(want) { units.clone() } else { vec![0] } {
                if let Some(k) = (0..events.len()).find(|&k| !used[k] && events[k].kind == want && events[k].t_ns >= a.start_ns && (events[k].unit == u || !per_unit(want))) {
                    used[k] = true;
                    hit = Some(hit.map_or(k, |h| if events[k].t_ns < events[h].t_ns { k } else { h }));
                }
            }
            out.push(FaultRecord {
                kind: a.spec.kind.name().into(),
                target: a.spec.target.clone(),
                injected_s: Some(a.start_ns as f64 / NS_PER_S as f64),
                detected_s: hit.map(|k| events[k].t_ns as f64 / NS_PER_S as f64),
                response: hit.map_or("not detected".into(), |k| events[k].kind.response().into()),
            });
        }
        for (e, _) in events.iter().zip(&used).filter(|(_, u)| !**u) {
            let name = |v: &[String]| v.get(e.unit).cloned().unwrap_or_default();
            let target = match e.kind {
                EventKind::WheelFailed => name(names.wheels),
                EventKind::DriveFailed => name(names.arrays),
                EventKind::StarTrackerLost => name(names.heads),
                EventKind::MagnetometerLost => "magnetometer".into(),
                EventKind::GpsLost => "gps".into(),
                EventKind::GyroBiasStep => "gyro".into(),
                EventKind::PowerSafeEntered | EventKind::PowerSafeLeft => "battery".into(),
            };
            out.push(FaultRecord { kind: e.kind.name().into(), target, injected_s: None, detected_s: Some(e.t_ns as f64 / NS_PER_S as f64), response: e.kind.response().into() });
        }
        out
    }
}

/// Whether an event kind names one unit (else it speaks for the whole sensor kind).
fn per_unit(kind: EventKind) -> bool {
    matches!(kind, EventKind::WheelFailed | EventKind::DriveFailed | EventKind::StarTrackerLost)
}
