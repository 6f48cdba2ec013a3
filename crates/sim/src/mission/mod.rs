//! One mission run: truth, sensors, flight software and actuators on the
//! integer-nanosecond clock, telemetry into columns, metrics at the end.
//!
//! Each base (dynamics) step is a sequence of stages, each in its own module:
//! environment (orbit every step, the rest at its rate) -> [`sense`] (every
//! sensor due, from the truth at the step's start) -> fly (the flight
//! software when due) -> [`actuate`] (commands through the actuator models
//! into the truth loads) -> [`record`] (metrics, telemetry when due) ->
//! integrate (one step of the multibody) -> power (battery). [`build`] makes
//! the run from the scenario.

mod actuate;
mod build;
mod record;
mod sense;

pub use build::{build, Plan};

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::EnvError;
use heliotrope_fsw::flight::Measurements;
use heliotrope_model::config::{ConfigError, Problem};

use crate::faults::{FaultKind, FaultRecord, Faults, UnitNames};
use crate::power::Battery;
use crate::preflight::check_run_duration;
use crate::scenario::Scenario;
use crate::schedule::Pacer;
use crate::targets::Pass;
use crate::telemetry::Telemetry;
use crate::watch::{self, Divergence, Watch};
use actuate::{actuate, Commands};
use record::Recorder;
pub(crate) use record::channel_count;
use sense::{Geometry, Sensing};

/// Failures of a run that a valid scenario can still meet.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("environment: {0}")]
    Env(#[from] EnvError),
    #[error("dynamics: {0}")]
    Dynamics(#[from] heliotrope_dynamics::DynamicsError),
    #[error("flight software: {0}")]
    Fsw(String),
    /// The state left its physical bounds ([`crate::watch`]); the output holds the run up to there.
    #[error("{}", .0.divergence)]
    Diverged(Box<DivergedRun>),
}

/// A run stopped by the state watch: why, and what was recorded before.
#[derive(Debug, Clone)]
pub struct DivergedRun {
    pub divergence: Divergence,
    pub output: MissionOutput,
}

/// Everything a run produces.
#[derive(Debug, Clone)]
pub struct MissionOutput {
    pub case: &'static str,
    pub telemetry: Telemetry,
    /// `summary.json` metrics, in contract order.
    pub summary: Vec<(&'static str, f64)>,
    pub targets: Vec<Geodetic>,
    pub passes: Vec<Pass>,
    /// The run was stopped before its end (Ctrl-C); telemetry holds what was recorded.
    pub interrupted: bool,
    /// `summary.json`'s `faults`: each injected fault and its detection, then the other FDIR events.
    pub faults: Vec<FaultRecord>,
}

/// The injected faults against the flight software's detections, units named as the scenario names them.
fn fault_records(s: &Scenario, faults: &Faults, fsw: &heliotrope_fsw::Fsw, truth: &crate::truth::Truth, plan: &Plan, heads: &[String]) -> Vec<FaultRecord> {
    let wheels: Vec<String> = s.spacecraft.wheels.iter().map(|w| w.name.clone()).collect();
    let arrays: Vec<String> = plan.arrays.arrays.iter().map(|a| s.spacecraft.bodies[a.drive_joint + 1].name.clone()).collect();
    let fsw_unit = |kind: FaultKind, u: usize| match kind {
        FaultKind::DriveStuck | FaultKind::DriveMissedSteps => truth.hw.array_drives.get(u).and_then(|(j, _)| plan.arrays.fsw_joint_of[*j]),
        _ => Some(u),
    };
    faults.records(&fsw.fdir().events, fsw_unit, &UnitNames { wheels: &wheels, arrays: &arrays, heads })
}

fn config_error(path: &str, message: impl Into<String>) -> MissionError {
    MissionError::Config(ConfigError { problems: vec![Problem { path: path.into(), message: message.into() }] })
}

/// Where a streamed run's telemetry goes, `chunk_rows` samples at a time.
pub struct TelemetryStream<'a> {
    pub chunk_rows: usize,
    /// Takes each full chunk, then the last (partial) one; returning false
    /// stops the run as interrupted.
    pub sink: &'a mut dyn FnMut(&Telemetry) -> bool,
}

/// Runs `scenario` for `duration_s` (its own duration if `None`; an
/// override is checked as `hours`). `progress(fraction)` is called about
/// every simulated minute, at most every 0.05 s and at least every 0.2 s of
/// wall time ([`Pacer`]); returning
/// false stops the run cleanly. A state leaving its physical bounds stops
/// the run with [`MissionError::Diverged`]. The output holds the whole
/// telemetry.
pub fn run(scenario: &Scenario, duration_s: Option<f64>, progress: &mut dyn FnMut(f64) -> bool) -> Result<MissionOutput, MissionError> {
    run_streamed(scenario, duration_s, progress, None)
}

/// As [`run`], handing the telemetry to `stream` as it is recorded (memory
/// flat in the duration); the output's telemetry then has its channels and
/// no samples.
pub fn run_streamed(scenario: &Scenario, duration_s: Option<f64>, progress: &mut dyn FnMut(f64) -> bool, mut stream: Option<TelemetryStream<'_>>) -> Result<MissionOutput, MissionError> {
    let s = scenario;
    if let Some(d) = duration_s {
        check_run_duration(s, d, "hours", stream.is_none())?;
    }
    let duration_s = duration_s.unwrap_or(s.duration_s);
    let dt_ns = s.rates.dynamics_ns;
    let dt_s = dt_ns as f64 * 1e-9;
    let (plan, mut fsw, mut truth) = build::build(s, duration_s)?;
    let hw = &truth.hw;
    let watch = Watch::new(&truth);
    let mut diverged: Option<Divergence> = None;
    let mut meas = Measurements::with_units(&fsw, hw.gyros.len(), hw.fine_sun_sensors.len(), hw.magnetometers.len());
    let mut sensing = Sensing::new(hw.star_trackers.len(), hw.gps.len());
    let mut cmd = Commands::new(s.spacecraft.n_wheels());
    let mut battery = Battery::new(s.battery.clone());
    let first_orbit_s = {
        let (r, v) = (truth.r_gcrf_m.norm(), truth.v_gcrf_m_s.norm());
        let a = 1.0 / (2.0 / r - v * v / heliotrope_env::orbit::EARTH_MU_M3_S2);
        std::f64::consts::TAU * (a * a * a / heliotrope_env::orbit::EARTH_MU_M3_S2).sqrt()
    };
    let heads: Vec<String> = s.hw.star_trackers.iter().map(|(name, _)| name.clone()).collect();
    let mut faults = Faults::new(&s.faults, &s.spacecraft, &s.hw);
    let mut rec = Recorder::new(&s.spacecraft, &plan.arrays, &heads, duration_s, s.rates.telemetry_ns, stream.as_ref().map(|st| st.chunk_rows.max(1)), s.array_power.p_max_w(), s.targets.mask_rad, s.hw.payload.axis_b(), battery.dod, first_orbit_s);
    let n_steps = (duration_s / dt_s).round() as i64;
    let mut pacer = Pacer::new((60.0 / dt_s).max(1.0) as i64);
    let mut interrupted = false;

    for step in 0..=n_steps {
        let t_ns = step * dt_ns;
        if pacer.due(step) && !progress(step as f64 / n_steps.max(1) as f64) {
            interrupted = true;
            break;
        }
        if t_ns % s.rates.environment_ns == 0 {
            truth.refresh_environment(t_ns)?;
        } else {
            truth.update_orbit(t_ns)?;
        }
        let geo = Geometry::of(&truth);
        sensing.sample(t_ns, &mut truth, &geo, &plan.arrays.fsw_joint_of, &faults, &mut meas);
        if t_ns % s.rates.fsw_ns == 0 {
            // The power system's telemetry: the battery's depth of discharge.
            meas.battery_dod = Some(battery.dod);
            fsw.step(t_ns, &meas);
            meas.clear();
            cmd.latch(t_ns, fsw.output(), &plan.arrays.fsw_joint_of, &mut truth);
        }
        actuate(t_ns, &cmd, &geo.b_b_t, &mut faults, &mut truth);
        if let Err(d) = watch.check(t_ns, &truth, &fsw.output().telemetry) {
            diverged = Some(d);
            break;
        }
        let gen_w = rec.observe(t_ns, &mut truth, &geo, &fsw, &plan, battery.dod, &sensing.st_head_valid);
        if let Some(st) = stream.as_mut().filter(|st| rec.telemetry.len() >= st.chunk_rows.max(1)) {
            let more = (st.sink)(&rec.telemetry);
            rec.telemetry.clear();
            if !more {
                interrupted = true;
                break;
            }
        }
        if step == n_steps {
            break;
        }
        if let Err(e) = truth.step_dynamics(t_ns, dt_ns) {
            diverged = Some(watch::integration_failed(t_ns, &truth, &e));
            break;
        }
        let dod = battery.step(gen_w, dt_s);
        rec.power_step(t_ns + dt_ns, gen_w, dt_s, dod);
    }

    if let Some(st) = stream.as_mut().filter(|_| !rec.telemetry.is_empty()) {
        (st.sink)(&rec.telemetry);
        rec.telemetry.clear();
    }
    let summary = rec.summary(&fsw, &truth, cmd.array_steps, sensing.st_samples, sensing.st_valid);
    let t_end_s = summary.iter().find(|(k, _)| *k == "sim_duration_s").map_or(0.0, |(_, t)| *t);
    let faults = fault_records(s, &faults, &fsw, &truth, &plan, &heads);
    let output = MissionOutput { case: s.arrays.name(), telemetry: rec.telemetry, summary, targets: plan.targets, passes: plan.passes.into_iter().filter(|p| p.start_s < duration_s).collect(), interrupted, faults };
    match diverged.map_or_else(|| watch::check_summary(t_end_s, &output.summary), Err) {
        Ok(()) => Ok(output),
        Err(divergence) => Err(MissionError::Diverged(Box::new(DivergedRun { divergence, output }))),
    }
}
