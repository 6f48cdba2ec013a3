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

use crate::power::Battery;
use crate::scenario::Scenario;
use crate::targets::Pass;
use crate::telemetry::Telemetry;
use actuate::{actuate, Commands};
use record::Recorder;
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
}

fn config_error(path: &str, message: impl Into<String>) -> MissionError {
    MissionError::Config(ConfigError { problems: vec![Problem { path: path.into(), message: message.into() }] })
}

/// Runs `scenario` for `duration_s` (its own duration if `None`).
/// `progress(fraction)` is called about every simulated minute; returning
/// false stops the run cleanly.
pub fn run(scenario: &Scenario, duration_s: Option<f64>, progress: &mut dyn FnMut(f64) -> bool) -> Result<MissionOutput, MissionError> {
    let s = scenario;
    let duration_s = duration_s.unwrap_or(s.duration_s);
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        return Err(config_error("hours", format!("must be positive, found {} h", duration_s / 3600.0)));
    }
    let dt_ns = s.rates.dynamics_ns;
    let dt_s = dt_ns as f64 * 1e-9;
    let (plan, mut fsw, mut truth) = build::build(s, duration_s)?;
    let hw = &truth.hw;
    if hw.star_trackers.len() != fsw.star_tracker_heads() && !hw.star_trackers.is_empty() {
        return Err(config_error(
            "fsw.nav.star_tracker",
            format!("the flight software knows {} star-tracker head(s), [hw] has {}: give one [[fsw.nav.star_tracker]] per head", fsw.star_tracker_heads(), hw.star_trackers.len()),
        ));
    }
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
    let mut rec = Recorder::new(&s.spacecraft, &plan.arrays, &heads, duration_s, s.rates.telemetry_ns, s.array_power.p_max_w(), s.targets.mask_rad, s.hw.payload.axis_b(), battery.dod, first_orbit_s);
    let n_steps = (duration_s / dt_s).round() as i64;
    let progress_every = (60.0 / dt_s).max(1.0) as i64;
    let mut interrupted = false;

    for step in 0..=n_steps {
        let t_ns = step * dt_ns;
        if step % progress_every == 0 && !progress(step as f64 / n_steps as f64) {
            interrupted = true;
            break;
        }
        if t_ns % s.rates.environment_ns == 0 {
            truth.refresh_environment(t_ns)?;
        } else {
            truth.update_orbit(t_ns)?;
        }
        let geo = Geometry::of(&truth);
        sensing.sample(t_ns, &mut truth, &geo, &plan.arrays.fsw_joint_of, &mut meas);
        if t_ns % s.rates.fsw_ns == 0 {
            fsw.step(t_ns, &meas);
            meas.clear();
            cmd.latch(t_ns, fsw.output(), &plan.arrays.fsw_joint_of, &mut truth);
        }
        actuate(t_ns, &cmd, &geo.b_b_t, &mut truth);
        let gen_w = rec.observe(t_ns, &truth, &geo, &fsw, &plan, battery.dod, &sensing.st_head_valid);
        if step == n_steps {
            break;
        }
        truth.step_dynamics(t_ns, dt_ns)?;
        let dod = battery.step(gen_w, dt_s);
        rec.power_step(t_ns + dt_ns, gen_w, dt_s, dod);
    }

    let summary = rec.summary(&fsw, &truth, cmd.array_steps, sensing.st_samples, sensing.st_valid);
    Ok(MissionOutput { case: s.arrays.name(), telemetry: rec.telemetry, summary, targets: plan.targets, passes: plan.passes, interrupted })
}
