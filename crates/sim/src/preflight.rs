//! Preflight: the checks across sections that a run would otherwise meet
//! after it started, each reported with the path of the field to change.
//!
//! * the orbit built at the epoch (Sun-synchronous design, TLE years
//!   1957-2056), SGP4 at the run's start and end, the field model's epochs;
//! * every sensor and actuator schedule a whole multiple of the dynamics
//!   step, the gyro's of the flight-software cycle; the flight software's
//!   star-tracker heads one per `[[hw.star_tracker]]`;
//! * the flight software's build (at least 3 wheels spanning 3 axes, its
//!   settings that the scenario sets itself);
//! * the initial state: mass matrix positive definite at the initial joint
//!   angles, wheel speeds within their limits;
//! * each `[[fault]]`'s target among the units it can break, its times within the run;
//! * numerical stiffness ([`crate::stiffness`]);
//! * resources, before anything is allocated ([`check_duration`]).
//!
//! Each check runs on the sections that read cleanly ([`Draft`]), so a
//! problem already reported does not come back as a follow-on.

use heliotrope_dynamics::{Loads, Multibody, State};
use heliotrope_env::igrf::Igrf;
use heliotrope_env::orbit::sso::sso_tle;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::orbit::EARTH_RADIUS_M;
use heliotrope_env::EnvError;
use heliotrope_fsw::control::WheelAllocator;
use heliotrope_fsw::config::FswConfig;
use heliotrope_hw::{HwSpec, ReactionWheel, WheelSpec};
use heliotrope_model::config::{ConfigError, Problems};
use heliotrope_model::Spacecraft;
use toml::Value;

use crate::scenario::{ArraysCase, Draft, MissionSpec, OrbitSpec, Rates, Scenario};
use crate::schedule::{period_ns, NS_PER_S};
use crate::{faults, mission, stiffness};

/// Most dynamics steps one run may take (24 h at the 1 kHz limit is 8.6e7).
pub const MAX_STEPS: f64 = 1e9;
/// Most telemetry one run may hold in memory [bytes] (24 h at 1 Hz is 28 MB); a
/// streamed run holds none.
pub const MAX_TELEMETRY_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;
/// Most target-visibility evaluations of the pass planning, targets x
/// duration / 30 s (120 targets over 24 h: 3.5e5 look angles, the spacecraft
/// position shared by all targets at each step: under 0.1 s).
pub const MAX_VISIBILITY_EVALUATIONS: f64 = 2e7;
/// Longest run [s]: one year (a single element set does not describe an
/// orbit for longer, and the field model is evaluated at the epoch).
pub const MAX_DURATION_S: f64 = 366.0 * 86_400.0;
/// Pass planning samples each target's elevation this often [s].
use crate::targets::SEARCH_STEP_S as VISIBILITY_STEP_S;

/// Every preflight check on the sections that read cleanly.
pub fn check(d: &Draft<'_>, errs: &mut Problems) {
    if let (Some(m), Some(o)) = (d.mission, d.orbit) {
        orbit_at_epoch(m, o, errs);
    }
    if let Some(m) = d.mission {
        if let Err(e) = Igrf::igrf14().at(m.epoch) {
            errs.push("mission.epoch", strip_field(&e));
        }
    }
    if let Some(rates) = d.rates {
        schedules(d.hw, rates, errs);
    }
    if let Some(cfg) = d.fsw_config {
        set_by_the_scenario(d.fsw, errs);
        star_tracker_heads(d.hw, cfg, errs);
        if let Some(sc) = d.fsw_spacecraft {
            wheel_cluster(sc, cfg, if d.fsw_spacecraft_given { "fsw_spacecraft.wheel" } else { "spacecraft.wheel" }, errs);
            travel_limits(sc, cfg, errs);
        }
    }
    if let Some(sc) = d.spacecraft {
        faults::check_targets(d.faults, sc, d.hw, errs);
    }
    if let (Some(sc), Some(init)) = (d.spacecraft, d.initial) {
        mass_matrix_at_start(sc, d.hw, d.mission.map(|m| m.arrays), init, errs);
        wheel_speeds(sc, d.hw, init.wheel_speed_rad_s.as_deref(), errs);
    }
    if let Some(rates) = d.rates {
        stiffness::check(&stiffness::modes(d), rates, errs);
    }
    if let Some(m) = d.mission {
        // The scenario's own duration is checked as a run that holds its telemetry in memory.
        check_duration(d, m.duration_s, "mission.duration_h", true, errs);
    }
}

/// The duration-dependent checks of a validated scenario run for
/// `duration_s` instead of its own (`path` names the override, e.g. `hours`);
/// `holds_telemetry`: the run keeps its telemetry in memory (not streamed).
pub fn check_run_duration(s: &Scenario, duration_s: f64, path: &str, holds_telemetry: bool) -> Result<(), ConfigError> {
    let mission = MissionSpec { epoch: s.epoch, duration_s, seed: s.seed, arrays: s.arrays };
    let mut errs = Problems::default();
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        errs.push(path, format!("must be positive and finite, found {} h", duration_s / 3600.0));
    } else {
        check_duration(&Draft::of(s, &mission), duration_s, path, holds_telemetry, &mut errs);
    }
    errs.into_result(|| ())
}

/// Resource bounds and the orbit over the run, for a run of `duration_s`; the
/// telemetry's size only when the run holds it in memory (`holds_telemetry`).
pub fn check_duration(d: &Draft<'_>, duration_s: f64, path: &str, holds_telemetry: bool, errs: &mut Problems) {
    let hours = |s: f64| s / 3600.0;
    if duration_s > MAX_DURATION_S {
        errs.push(path, format!("at most {} h (one year), found {} h", hours(MAX_DURATION_S), hours(duration_s)));
        return;
    }
    faults::check_times(d.faults, duration_s, path, errs);
    if let Some(r) = d.rates {
        let dt = r.dynamics_ns as f64 / NS_PER_S as f64;
        let steps = duration_s / dt;
        if steps > MAX_STEPS {
            errs.push(path, format!("{} h at rates.dynamics_hz = {} is {steps:.3e} steps, above the limit of {MAX_STEPS:e}", hours(duration_s), 1.0 / dt));
        }
        let period = r.telemetry_ns as f64 / NS_PER_S as f64;
        if duration_s < period.max(dt) {
            errs.push(path, format!("{duration_s} s is shorter than one telemetry period ({period} s) or dynamics step ({dt} s): the run would record nothing"));
        }
        if let (Some(sc), true) = (d.spacecraft, holds_telemetry) {
            // At most one array per appendage.
            let heads = d.hw.star_trackers.len();
            let bytes = (duration_s / period + 2.0) * mission::channel_count(sc.n_joints(), sc.n_wheels(), heads) as f64 * 8.0;
            if bytes > MAX_TELEMETRY_BYTES {
                errs.push(path, format!("{} h of telemetry at rates.telemetry_hz = {} is {:.2} GiB, above the limit of {} GiB: lower rates.telemetry_hz or the duration", hours(duration_s), 1.0 / period, bytes / MAX_TELEMETRY_BYTES, 1));
            }
        }
    }
    if let Some(t) = d.targets {
        let evaluations = t.count as f64 * duration_s / VISIBILITY_STEP_S;
        if evaluations > MAX_VISIBILITY_EVALUATIONS {
            errs.push("targets.count", format!("{} targets over {} h need {evaluations:.3e} visibility evaluations to plan, above the limit of {MAX_VISIBILITY_EVALUATIONS:e}: fewer targets or a shorter run", t.count, hours(duration_s)));
        }
    }
    if let (Some(m), Some(o)) = (d.mission, d.orbit) {
        if let Some(tle) = build_orbit(m, o) {
            for (when, t_s) in [("start", 0.0), ("end", duration_s)] {
                if let Err(msg) = orbit_usable(&tle, m, t_s) {
                    errs.push(orbit_path(o), format!("at the run's {when} ({} h): {msg}", hours(t_s)));
                }
            }
        }
    }
}

/// The path of the orbit's defining field.
fn orbit_path(o: &OrbitSpec) -> &'static str {
    match o {
        OrbitSpec::Sso { .. } => "orbit",
        OrbitSpec::Tle { .. } => "orbit.tle",
    }
}

/// The run's element set, as the run builds it.
fn build_orbit(m: &MissionSpec, o: &OrbitSpec) -> Option<Tle> {
    match o {
        OrbitSpec::Sso { alt_m, ltan_h } => sso_tle(*alt_m, *ltan_h, m.epoch).ok().and_then(|(l1, l2)| Tle::from_lines(&l1, &l2).ok()),
        OrbitSpec::Tle { line1, line2 } => Tle::from_lines(line1, line2).ok(),
    }
}

/// A message without the env crate's own argument name (the path replaces it).
fn strip_field(e: &EnvError) -> String {
    match e {
        EnvError::Input { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// The Sun-synchronous design at the epoch (its errors named by the field that causes them).
fn orbit_at_epoch(m: &MissionSpec, o: &OrbitSpec, errs: &mut Problems) {
    if let OrbitSpec::Sso { alt_m, ltan_h } = o {
        if let Err(e) = sso_tle(*alt_m, *ltan_h, m.epoch).and_then(|(l1, l2)| Tle::from_lines(&l1, &l2)) {
            let path = match &e {
                EnvError::Input { field, .. } if field == "epoch" => "mission.epoch",
                EnvError::Input { field, .. } if field == "ltan_h" => "orbit.ltan_h",
                EnvError::Input { field, .. } if field == "alt_m" => "orbit.alt_km",
                _ => "orbit",
            };
            errs.push(path, strip_field(&e));
        }
    }
}

/// SGP4 works `t_s` into the run and leaves the spacecraft above the surface
/// (and the density model's range).
fn orbit_usable(tle: &Tle, m: &MissionSpec, t_s: f64) -> Result<(), String> {
    let minutes = (heliotrope_env::time::add_seconds(m.epoch, t_s) - tle.epoch()).to_seconds() / 60.0;
    let (r, _) = tle.state_teme_m(minutes).map_err(|e| e.to_string())?;
    let alt_m = r.norm() - EARTH_RADIUS_M;
    heliotrope_env::atmosphere::density_kg_m3(alt_m).map_err(|_| format!("the orbit is at {:.1} km altitude (below the surface or not finite)", alt_m / 1e3))?;
    Ok(())
}

/// The flight software knows each star-tracker head (`[[fsw.nav.star_tracker]]`,
/// one per `[[hw.star_tracker]]`, or the single `[fsw.nav]` head for one).
fn star_tracker_heads(hw: &HwSpec, cfg: &FswConfig, errs: &mut Problems) {
    let (n_hw, n_fsw) = (hw.star_trackers.len(), cfg.nav.star_trackers.len().max(1));
    if n_hw > 0 && n_hw != n_fsw {
        errs.push("fsw.nav.star_tracker", format!("the flight software knows {n_fsw} star-tracker head(s), [hw] has {n_hw}: give one [[fsw.nav.star_tracker]] per head"));
    }
}

/// Every component's period a whole multiple of the dynamics step (they run
/// on the step's clock), the gyro's also of the flight-software cycle: its
/// samples are mean rates that the filter integrates over whole cycles.
fn schedules(hw: &HwSpec, rates: &Rates, errs: &mut Problems) {
    let base = rates.dynamics_ns;
    let mut at = |key: &str, i: usize, rate_hz: f64, base_ns: i64| {
        period_ns(rate_hz, base_ns, &format!("{}.rate_hz", hw.path_of(key, i)), errs);
    };
    for (i, (_, g)) in hw.gyros.iter().enumerate() {
        at("gyro", i, g.rate_hz, rates.fsw_ns);
    }
    hw.star_trackers.iter().enumerate().for_each(|(i, x)| at("star_tracker", i, x.1.rate_hz, base));
    hw.coarse_sun_sensors.iter().enumerate().for_each(|(i, x)| at("coarse_sun_sensors", i, x.1.rate_hz, base));
    hw.fine_sun_sensors.iter().enumerate().for_each(|(i, x)| at("fine_sun_sensor", i, x.1.rate_hz, base));
    hw.magnetometers.iter().enumerate().for_each(|(i, x)| at("magnetometer", i, x.1.rate_hz, base));
    hw.gps.iter().enumerate().for_each(|(i, x)| at("gps", i, x.1.rate_hz, base));
    hw.encoders.iter().enumerate().for_each(|(i, x)| at("encoder", i, x.1.rate_hz, base));
}

/// `[fsw]` keys a scenario sets from its own sections: a value there would be ignored.
fn set_by_the_scenario(fsw: &Value, errs: &mut Problems) {
    let set = |path: &[&str]| path.iter().try_fold(fsw, |v, k| v.get(k)).is_some();
    for (keys, by) in [
        (&["cycle_hz"][..], "rates.fsw_hz"),
        (&["guidance", "target"][..], "the [targets] section (the planned passes)"),
        (&["articulation", "mode"][..], "mission.arrays"),
        (&["articulation", "fixed_angle_deg"][..], "mission.fixed_angle_deg"),
    ] {
        if set(keys) {
            errs.push(format!("fsw.{}", keys.join(".")), format!("set by {by} in a scenario: remove it here"));
        }
    }
}

/// The flight software's wheel allocation builds (at least 3 wheels whose
/// axes span 3 dimensions), as the run's does.
fn wheel_cluster(sc: &Spacecraft, cfg: &FswConfig, path: &str, errs: &mut Problems) {
    let c = &cfg.control;
    if let Err(msg) = WheelAllocator::new(sc, c.wheel_max_torque_nm, c.wheel_max_speed_rad_s, c.null_gain_per_s, c.null_bias_nms) {
        errs.push(path, msg);
    }
}

/// `fsw.articulation.travel_limit_deg`: one value, or one per array of the
/// flight software's model, as its build requires.
fn travel_limits(sc: &Spacecraft, cfg: &FswConfig, errs: &mut Problems) {
    if let Err(e) = cfg.articulation.check_travel_limits(sc.n_joints()) {
        errs.push("fsw.articulation.travel_limit_deg", e);
    }
}

/// The multibody at the initial joint angles: its mass matrix must be
/// positive definite and its accelerations finite.
fn mass_matrix_at_start(sc: &Spacecraft, hw: &HwSpec, arrays: Option<ArraysCase>, init: &crate::scenario::Initial, errs: &mut Problems) {
    // As the run starts: given angles, else hinges at rest and driven joints at the fixed case's angle.
    let theta = init.theta_rad.clone().unwrap_or_else(|| {
        (1..sc.bodies.len())
            .map(|k| match arrays {
                Some(ArraysCase::Fixed { angle_rad }) if hw.array_drives.iter().any(|(_, d)| d.joint == sc.bodies[k].name) => angle_rad,
                _ => sc.joint(k).rest_angle_rad,
            })
            .collect()
    });
    let mut state = State::rest(sc);
    state.theta = theta;
    if let Some(w) = &init.wheel_speed_rad_s {
        state.wheel_speed.clone_from(w);
    }
    state.omega_b = init.omega_b_rad_s;
    let mut mb = Multibody::new(sc.clone());
    match mb.forward_dynamics(&state, &Loads::zero(sc)) {
        Ok(acc) if acc.omega_dot_b.iter().chain(acc.theta_ddot.iter()).all(|x| x.is_finite()) => {}
        Ok(_) => errs.push("spacecraft", "the accelerations at the initial state are not finite (masses, inertias or lengths out of scale)"),
        Err(e) => errs.push("spacecraft", format!("at the initial joint angles: {e}")),
    }
}

/// Initial wheel speeds within each wheel's speed limit.
fn wheel_speeds(sc: &Spacecraft, hw: &HwSpec, speeds: Option<&[f64]>, errs: &mut Problems) {
    for (i, (w, speed)) in sc.wheels.iter().zip(speeds.unwrap_or(&[])).enumerate() {
        let k = hw.reaction_wheels.iter().position(|x| x.name == w.name);
        let spec = k.map_or_else(WheelSpec::default, |k| hw.reaction_wheels[k].clone());
        let max = ReactionWheel::new(spec, w.spin_inertia_kg_m2).max_speed_rad_s();
        if speed.abs() > max {
            let rpm = 60.0 / std::f64::consts::TAU;
            let set_by = k.map_or_else(|| "the default drive".to_string(), |k| format!("{}.max_speed_rpm / max_momentum_nms", hw.path_of("reaction_wheel", k)));
            errs.push(format!("initial.wheel_speed_rpm[{i}]"), format!("{} rpm is beyond wheel '{}''s speed limit of {:.4} rpm ({set_by})", speed * rpm, w.name, max * rpm));
        }
    }
}
