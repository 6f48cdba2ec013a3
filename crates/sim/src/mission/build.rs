//! Building a run from a scenario: the orbit, the targets and their pass
//! schedule, the flight software on its nominal model, and the truth side
//! starting on the first target.

use heliotrope_dynamics::State;
use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::orbit::sso::sso_tle;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::targets::Target as EnvTarget;
use heliotrope_env::time::EarthOrientation;
use heliotrope_env::EnvError;
use heliotrope_fsw::articulation::unwound_target;
use heliotrope_fsw::{align_constrain, sun_tracking_angle_axis};
use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_fsw::config::FswConfig;
use heliotrope_fsw::flight::Fsw;
use heliotrope_fsw::guidance::Target as FswTarget;
use heliotrope_hw::{DriveMode, Hw};
use nalgebra::Vector3;

use super::{config_error, MissionError};
use crate::arrays::Arrays;
use crate::onboard::{EnvEphemeris, TleOrbit};
use crate::scenario::{ArraysCase, OrbitSpec, Scenario};
use crate::targets::{plan_passes, scatter, Pass};
use crate::truth::{EarthRotationTable, Truth};

/// The target scatter and the pass schedule the flight software flies.
pub struct Plan {
    pub targets: Vec<Geodetic>,
    pub passes: Vec<Pass>,
    /// Site of each pass's target, ITRF [m] (pass order: the FSW's target index).
    pub pass_sites_itrf_m: Vec<Vector3<f64>>,
    /// The arrays the flight software flies, as the truth models them.
    pub arrays: Arrays,
}

/// Builds the ephemeris orbit of the scenario.
fn orbit_tle(s: &Scenario) -> Result<Tle, EnvError> {
    match &s.orbit {
        OrbitSpec::Sso { alt_m, ltan_h } => {
            let (l1, l2) = sso_tle(*alt_m, *ltan_h, s.epoch)?;
            Tle::from_lines(&l1, &l2)
        }
        OrbitSpec::Tle { line1, line2 } => Tle::from_lines(line1, line2),
    }
}

/// How far past a run's end the first pass is searched when none falls within it [s].
const PASS_SEARCH_S: f64 = 86_400.0;

/// The orbit, the plan, the flight software and the truth of a run of `duration_s`
/// (a run that sees no pass gets the first one after it, to slew towards).
pub fn build(s: &Scenario, duration_s: f64) -> Result<(Plan, Fsw, Truth), MissionError> {
    let eop = EarthOrientation::default();
    let tle = orbit_tle(s)?;
    let targets = scatter(s.targets.count, s.targets.max_lat_rad, s.targets.seed);
    let env_targets: Vec<EnvTarget> = targets.iter().map(|g| EnvTarget::new(*g)).collect::<Result<_, _>>()?;
    // A run too short to see a pass flies towards the first pass after it.
    let horizon_s = duration_s.max(PASS_SEARCH_S);
    let earth = EarthRotationTable::new(s.epoch, horizon_s, 600.0, &eop);
    let r_itrf_of = |e: heliotrope_env::Epoch| {
        let t_s = (e - s.epoch).to_seconds();
        tle.state_teme_m((e - tle.epoch()).to_seconds() / 60.0).map(|(r, _)| earth.at(t_s) * (earth.gcrf_teme(t_s) * r))
    };
    let plan = |t_s: f64| plan_passes(&env_targets, s.epoch, t_s, s.targets.mask_rad, s.targets.gap_s, s.targets.min_pass_s, r_itrf_of);
    let mut passes = plan(duration_s)?;
    if passes.is_empty() {
        passes = plan(horizon_s)?;
        passes.truncate(1);
    }
    if passes.is_empty() {
        return Err(config_error("targets", format!("no target is visible within {} h of the epoch: nothing to schedule", horizon_s / 3600.0)));
    }
    let pass_sites_itrf_m = passes.iter().map(|p| env_targets[p.target].site.to_itrf_m()).collect();
    let fsw = flight_software(s, &passes, &targets, &tle)?;
    let arrays = Arrays::new(&s.spacecraft, &s.fsw_spacecraft).map_err(|e| config_error("fsw_spacecraft", e))?;
    let travel_limits_rad: Vec<f64> = (0..arrays.arrays.len()).map(|j| fsw.cfg.articulation.travel_limit_of(j)).collect();
    let truth = truth_on_first_target(s, tle, earth, &arrays, env_targets[passes[0].target].site.to_itrf_m(), &travel_limits_rad)?;
    Ok((Plan { targets, passes, pass_sites_itrf_m, arrays }, fsw, truth))
}

/// The flight software on its nominal model, its cycle at `rates.fsw_hz`,
/// its targets the planned passes, its array mode the scenario's case.
fn flight_software(s: &Scenario, passes: &[Pass], targets: &[Geodetic], tle: &Tle) -> Result<Fsw, MissionError> {
    let mut cfg = FswConfig::from_value(&s.fsw, "fsw")?;
    // The scheduler calls the flight software every `rates.fsw_hz`; its
    // cycle (held torques, drive feedforward) is that period.
    cfg.cycle_hz = 1e9 / s.rates.fsw_ns as f64;
    // Targets are tracked while above the scenario's mask (the passes are
    // planned with it) unless [fsw.guidance] sets its own.
    if s.fsw.get("guidance").and_then(|g| g.get("elevation_mask_deg")).is_none() {
        cfg.guidance.elevation_mask_rad = s.targets.mask_rad;
    }
    // The power-safe logic knows the battery's and the arrays' design (not the battery's state: that it measures).
    let b = &s.battery;
    let f = &mut cfg.fdir;
    (f.battery_capacity_wh, f.load_w, f.charge_efficiency, f.discharge_efficiency) = (b.capacity_wh, b.load_w, b.charge_efficiency, b.discharge_efficiency);
    f.array_power_w = s.array_power.p_max_w();
    if s.fsw.get("fdir").and_then(|f| f.get("dod_limit")).is_none() {
        cfg.fdir.dod_limit = b.dod_limit;
    }
    cfg.targets = passes
        .iter()
        .map(|p| {
            let g = targets[p.target];
            FswTarget::from_geodetic(format!("t{}", p.target), g.lat_rad, g.lon_rad, g.alt_m)
        })
        .collect();
    match s.arrays {
        ArraysCase::Fixed { angle_rad } => {
            cfg.articulation.sun_track = false;
            cfg.articulation.fixed_angle_rad = angle_rad;
        }
        ArraysCase::SunTrack => cfg.articulation.sun_track = true,
    }
    let ephem = EnvEphemeris::new(s.epoch)?;
    Fsw::new(s.fsw_spacecraft.clone(), cfg, Box::new(ephem), Some(Box::new(TleOrbit::new(tle.clone(), s.epoch)))).map_err(|e| MissionError::Fsw(e.to_string()))
}

/// The truth side at the epoch: hardware built (drives locked for fixed
/// arrays), attitude on the first target with +Y toward the Sun, joints at
/// `initial.theta_deg` when the scenario gives them; else the flexible
/// hinges at rest and the drives at the case's angle: the fixed angle, or
/// for Sun tracking the angle facing the Sun (a mission starts in its
/// nominal state, not with a half-turn of the arrays to make), in the turn
/// with room to wind through the sunlit arc ahead ([`winding_direction`]), as
/// an eclipse's unwinding would have left it.
fn truth_on_first_target(s: &Scenario, tle: Tle, earth: EarthRotationTable, arrays: &Arrays, first_site_itrf_m: Vector3<f64>, travel_limits_rad: &[f64]) -> Result<Truth, MissionError> {
    let mut theta0: Vec<f64> = match &s.initial.theta_rad {
        Some(t) => t.clone(),
        None => (1..=s.spacecraft.n_joints()).map(|k| s.spacecraft.joint(k).rest_angle_rad).collect(),
    };
    if let (None, ArraysCase::Fixed { angle_rad }) = (&s.initial.theta_rad, s.arrays) {
        for a in &arrays.arrays {
            theta0[a.drive_joint] = angle_rad;
        }
    }
    let mut sc = s.spacecraft.clone();
    let mut hw = Hw::new(&s.hw, &sc, s.seed, &theta0);
    // The drives' rotors turn with their joints, geared up: their reflected inertia is the joint's.
    for (_, d) in &hw.array_drives {
        d.apply_reflected_inertia(&mut sc).map_err(|e| MissionError::Fsw(e))?;
    }
    if let ArraysCase::Fixed { .. } = s.arrays {
        for (_, d) in hw.array_drives.iter_mut() {
            d.set_mode(DriveMode::Locked);
        }
    }
    let mut state = State::rest(&sc);
    state.theta = theta0.clone();
    state.omega_b = s.initial.omega_b_rad_s;
    if let Some(w) = &s.initial.wheel_speed_rad_s {
        state.wheel_speed = w.clone();
    }
    let mut truth = Truth::new(sc, state, tle, s.epoch, earth, hw)?;
    let los = truth.env.c_itrf_gcrf.transpose() * first_site_itrf_m - truth.r_gcrf_m;
    let sun = truth.env.sun_gcrf_m - truth.r_gcrf_m;
    let q_ref = match s.initial.q_bi {
        Some(q) => q,
        None => align_constrain(&Vector3::z(), &los, &Vector3::y(), &sun).map_err(|e| MissionError::Fsw(e.to_string()))?,
    };
    // The initial error turns the bus about its own axes: q = dq (x) q_ref.
    let q0 = heliotrope_model::attitude::mul(&heliotrope_model::attitude::from_rotation_vector(&s.initial.attitude_error_b_rad), &q_ref);
    truth.set_attitude(q0);
    if let (None, ArraysCase::SunTrack) = (&s.initial.theta_rad, s.arrays) {
        let sun_b = dcm_from_quat(&q0) * sun;
        let poses = heliotrope_model::Poses::at(&truth.sc, &truth.state.theta);
        for (a, &limit) in arrays.arrays.iter().zip(travel_limits_rad) {
            let (k, pose) = (a.drive_joint + 1, &poses.bodies[a.drive_joint + 1]);
            let axis_b = nalgebra::Unit::new_normalize(pose.axis_b);
            let normal0_b = poses.bodies[truth.sc.joint(k).parent].c_bk * Vector3::z();
            if let Some(angle) = sun_tracking_angle_axis(&axis_b, &normal0_b, &sun_b, 0.0) {
                let w = if limit.is_finite() { std::f64::consts::TAU * winding_direction(&truth, &axis_b, &normal0_b, angle) } else { 0.0 };
                theta0[a.drive_joint] = if w == 0.0 { angle } else { unwound_target(angle, angle, limit, w.max(0.0), (-w).max(0.0)) };
            }
        }
        truth.set_joint_angles(&theta0);
    }
    Ok(truth)
}

/// The direction (+1, -1; 0 when unknown) a Sun-tracking drive winds at the
/// start: the sign of its rate in the nominal attitude (payload on nadir, +Y
/// toward the Sun) over the next minute. The arcs' roll switches add to the
/// orbit's turn (up to 300 deg in a sunlit arc of the sample mission), so the
/// start leaves a full turn of room that way.
fn winding_direction(truth: &Truth, axis_b: &nalgebra::Unit<Vector3<f64>>, normal0_b: &Vector3<f64>, angle_rad: f64) -> f64 {
    const DT_S: f64 = 60.0;
    let (r, v, sun) = (truth.r_gcrf_m, truth.v_gcrf_m_s, truth.env.sun_gcrf_m);
    let n = nalgebra::Unit::new_normalize(r.cross(&v));
    let r1 = nalgebra::Rotation3::from_axis_angle(&n, v.norm() / r.norm() * DT_S) * r;
    let angle_at = |r: &Vector3<f64>| {
        let q = align_constrain(&Vector3::z(), &-r, &Vector3::y(), &(sun - r)).ok()?;
        sun_tracking_angle_axis(axis_b, normal0_b, &(dcm_from_quat(&q) * (sun - r)), angle_rad)
    };
    match (angle_at(&r), angle_at(&r1)) {
        (Some(a0), Some(a1)) => (a1 - a0).signum(),
        _ => 0.0,
    }
}
