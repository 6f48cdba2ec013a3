//! One mission run: truth, sensors, flight software and actuators on the
//! integer-nanosecond clock, telemetry into columns, metrics at the end.
//!
//! Per base (dynamics) step: orbit; environment when due; every sensor when
//! due, from the truth at the step's start (measurements with latency are
//! held until available; the gyro reports the mean rate since its previous
//! sample, from the truth attitude increment); the flight
//! software when due, whose commands go to the wheels, magnetorquers and
//! array drives; then one RK4 step of the multibody with wheel motor torques,
//! magnetorquer and disturbance torques, and the stiff drives' prescribed
//! joint motion; then power and battery; telemetry when due.

use heliotrope_env::geodetic::Geodetic;
use heliotrope_env::orbit::sso::sso_tle;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::targets::Target as EnvTarget;
use heliotrope_env::time::EarthOrientation;
use heliotrope_env::EnvError;
use heliotrope_fsw::config::FswConfig;
use heliotrope_fsw::flight::{Fsw, GyroSample, MagnetometerSample, Measurements, StarTrackerSample};
use heliotrope_fsw::guidance::{Mode, Target as FswTarget};
use heliotrope_fsw::nav::GpsFix;
use heliotrope_fsw::align_constrain;
use heliotrope_hw::{DriveMode, GpsMeasurement, Hw, StarTrackerMeasurement, StarTrackerTruth};
use heliotrope_model::attitude::{dcm_from_quat, error_rotation_vector};
use heliotrope_model::config::{ConfigError, Problem};
use heliotrope_dynamics::State;
use nalgebra::Vector3;

use crate::onboard::{EnvEphemeris, TleOrbit};
use crate::power::{kelly_cosine, Battery};
use crate::scenario::{ArraysCase, OrbitSpec, Scenario};
use crate::targets::{plan_passes, scatter, Pass};
use crate::telemetry::{percentile, Telemetry};
use crate::truth::{EarthRotationTable, Truth};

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

/// Running extrema and sums for the summary.
#[derive(Debug, Default)]
struct Metrics {
    pointing_ops_deg: Vec<f64>,
    knowledge_deg: Vec<f64>,
    contained: u64,
    contained_n: u64,
    sun_angle_sum_deg: f64,
    sun_angle_n: u64,
    power_coeff_sum: f64,
    sunlit_n: u64,
    energy_wh: f64,
    dod_max: f64,
    dod_min: f64,
    payload_steps: u64,
    steps: u64,
    max_rate: f64,
    max_slew_rate: f64,
    array_steps: u64,
    h_wheel_max: f64,
    st_samples: u64,
    st_valid: u64,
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

fn config_error(path: &str, message: impl Into<String>) -> MissionError {
    MissionError::Config(ConfigError { problems: vec![Problem { path: path.into(), message: message.into() }] })
}

/// Telemetry channels (see the report contract); `_j` channels repeat per joint.
/// Truth unless the name says `_est`. Flags are 0/1; `mode` is the guidance
/// mode (0 detumble, 1 Sun-pointing safe, 2 target, 3 slew); `nav_mode` the
/// filter's update this cycle (0 uninitialised, 1 star tracker, 2 Sun +
/// magnetometer, 3 gyro propagation only); `target_id` indexes the target
/// table (-1: none). `q_bi_*` is the true attitude (scalar last, inertial to
/// body), `r_gcrf_*_m`, `v_gcrf_*_m_s` the true orbit, `sun_gcrf_*` the unit
/// Sun direction from the spacecraft, `earth_rotation_angle_rad` the angle
/// `a` of `C_ITRF,GCRF ~ R3(a)` (atan2 of its first row).
fn channel_names(n_joints: usize) -> Vec<String> {
    let mut v: Vec<String> = [
        "t_s", "body_rate_deg_s", "pointing_error_deg", "payload_op", "slewing", "target_id", "mode", "knowledge_error_deg",
        "est_3sigma_ok", "power_coeff", "illumination", "power_w", "dod", "lat_deg", "lon_deg", "wheel_momentum_nms",
        "pointing_error_est_deg", "target_visible_est", "nav_mode", "q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta",
        "r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m", "v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s", "sun_gcrf_x", "sun_gcrf_y",
        "sun_gcrf_z", "earth_rotation_angle_rad",
    ]
    .map(String::from)
    .to_vec();
    for j in 0..n_joints {
        for base in ["theta_deg", "theta_des_deg", "artic_error_deg", "array_sun_angle_deg"] {
            v.push(format!("{base}_{j}"));
        }
    }
    v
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
    let sc = s.spacecraft.clone();
    let nj = sc.n_joints();
    let eop = EarthOrientation::default();

    // Orbit, targets and the pass schedule.
    let tle = orbit_tle(s)?;
    let targets = scatter(s.targets.count, s.targets.max_lat_rad, s.targets.seed);
    let env_targets: Vec<EnvTarget> = targets.iter().map(|g| EnvTarget::new(*g)).collect::<Result<_, _>>()?;
    let earth = EarthRotationTable::new(s.epoch, duration_s, 600.0, &eop);
    let r_itrf_of = |e: heliotrope_env::Epoch| {
        let t_s = (e - s.epoch).to_seconds();
        tle.state_teme_m((e - tle.epoch()).to_seconds() / 60.0).map(|(r, _)| earth.at(t_s) * (earth.gcrf_teme(t_s) * r))
    };
    let passes = plan_passes(&env_targets, s.epoch, duration_s, s.targets.mask_rad, s.targets.gap_s, s.targets.min_pass_s, r_itrf_of)?;
    if passes.is_empty() {
        return Err(config_error("targets", "no target is visible during the run: nothing to schedule"));
    }

    // Flight software with its nominal model, onboard models and the schedule.
    let mut cfg = FswConfig::from_value(&s.fsw, "fsw")?;
    // The scheduler calls the flight software every `rates.fsw_hz`; its
    // cycle (held torques, drive feedforward) is that period.
    cfg.cycle_hz = 1e9 / s.rates.fsw_ns as f64;
    // Targets are tracked while above the scenario's mask (the passes are
    // planned with it) unless [fsw.guidance] sets its own.
    if s.fsw.get("guidance").and_then(|g| g.get("elevation_mask_deg")).is_none() {
        cfg.guidance.elevation_mask_rad = s.targets.mask_rad;
    }
    cfg.targets = passes
        .iter()
        .map(|p| {
            let g = targets[p.target];
            FswTarget::from_geodetic(format!("t{}", p.target), g.lat_rad, g.lon_rad, g.alt_m)
        })
        .collect();
    let theta0: Vec<f64> = match (s.arrays, &s.initial.theta_rad) {
        (_, Some(t)) => t.clone(),
        (ArraysCase::Fixed { angle_rad }, None) => vec![angle_rad; nj],
        (ArraysCase::SunTrack, None) => vec![0.0; nj],
    };
    match s.arrays {
        ArraysCase::Fixed { angle_rad } => {
            cfg.articulation.sun_track = false;
            cfg.articulation.fixed_angle_rad = angle_rad;
        }
        ArraysCase::SunTrack => cfg.articulation.sun_track = true,
    }
    let ephem = EnvEphemeris::new(s.epoch)?;
    let mut fsw = Fsw::new(s.fsw_spacecraft.clone(), cfg, Box::new(ephem), Some(Box::new(TleOrbit::new(tle.clone(), s.epoch)))).map_err(|e| MissionError::Fsw(e.to_string()))?;
    let mut meas = Measurements::new(&fsw);

    // Truth: initial attitude on the first target with +Y toward the Sun.
    let mut hw = Hw::new(&s.hw, &sc, s.seed, &theta0);
    if let ArraysCase::Fixed { .. } = s.arrays {
        for (_, d) in hw.array_drives.iter_mut() {
            d.set_mode(DriveMode::Locked);
        }
    }
    let mut state = State::rest(&sc);
    state.theta = theta0;
    state.omega_b = s.initial.omega_b_rad_s;
    if let Some(w) = &s.initial.wheel_speed_rad_s {
        state.wheel_speed = w.clone();
    }
    let mut truth = Truth::new(sc.clone(), state, tle, s.epoch, earth, hw)?;
    let first = env_targets[passes[0].target].site.to_itrf_m();
    let los = truth.env.c_itrf_gcrf.transpose() * first - truth.r_gcrf_m;
    let sun = truth.env.sun_gcrf_m - truth.r_gcrf_m;
    let q0 = s.initial.q_bi.unwrap_or(align_constrain(&Vector3::z(), &los, &Vector3::y(), &sun).map_err(|e| MissionError::Fsw(e.to_string()))?);
    truth.set_attitude(q0);

    let mut battery = Battery::new(s.battery.clone());
    let p_max_w = s.array_power.p_max_w();
    let names = channel_names(nj);
    let n_steps = (duration_s / dt_s).round() as i64;
    let mut telem = Telemetry::new(&names, (duration_s / (s.rates.telemetry_ns as f64 * 1e-9)) as usize + 2);
    let mut row = vec![0.0; names.len()];
    let mut m = Metrics { dod_min: battery.dod, dod_max: battery.dod, ..Default::default() };
    let mut pending_st: Option<StarTrackerMeasurement> = None;
    let mut pending_gps: Option<GpsMeasurement> = None;
    let mut wheel_cmd = vec![0.0; sc.n_wheels()];
    let mut mtq_dipole = Vector3::zeros();
    let mut interrupted = false;
    let progress_every = (60.0 / dt_s).max(1.0) as i64;
    let target_sites: Vec<Vector3<f64>> = passes.iter().map(|p| env_targets[p.target].site.to_itrf_m()).collect();
    let mask = s.targets.mask_rad;
    let mut poses = heliotrope_model::Poses::new(&sc);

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
        let c_bi = dcm_from_quat(&truth.state.q_bi);
        let (sun_b, moon_b, nadir_b, earth_radius) = truth.geometry_b();
        let b_b = truth.b_field_b_t();

        // Sensors, each at its own period.
        let hw = &mut truth.hw;
        for g in hw.gyros.iter_mut().take(1) {
            if t_ns % g.period_ns() == 0 {
                let x = g.sample_attitude(t_ns, &truth.state.q_bi, &truth.state.omega_b);
                meas.gyro = Some(GyroSample { t_ns: x.t_ns, omega_b_rad_s: x.omega_b });
            }
        }
        for st in hw.star_trackers.iter_mut().take(1) {
            if t_ns % st.period_ns() == 0 {
                let tr = StarTrackerTruth { q_bi: truth.state.q_bi, omega_b: truth.state.omega_b, sun_b, nadir_b, earth_angular_radius_rad: earth_radius, moon_b: Some(moon_b) };
                pending_st = Some(st.sample(t_ns, &tr));
            }
        }
        if let Some(x) = pending_st.filter(|x| x.available_ns <= t_ns) {
            m.st_samples += 1;
            m.st_valid += u64::from(x.valid);
            if x.valid {
                meas.star_tracker = Some(StarTrackerSample { t_ns: x.t_ns, q_bi: x.q_bi });
            }
            pending_st = None;
        }
        for css in hw.coarse_sun_sensors.iter_mut().take(1) {
            if t_ns % css.period_ns() == 0 {
                let x = css.sample(t_ns, &sun_b, truth.env.illumination);
                let n = meas.css_currents.len().min(x.currents().len());
                meas.css_currents[..n].copy_from_slice(&x.currents()[..n]);
                meas.css_valid = true;
            }
        }
        for fss in hw.fine_sun_sensors.iter_mut().take(1) {
            if t_ns % fss.period_ns() == 0 {
                let x = fss.sample(t_ns, &sun_b, truth.env.illumination);
                meas.fine_sun_b = x.valid.then_some(x.sun_b);
            }
        }
        let mtq_b = hw.magnetorquers.as_ref().map_or(Vector3::zeros(), |q| q.dipole_b_am2());
        for mag in hw.magnetometers.iter_mut().take(1) {
            if t_ns % mag.period_ns() == 0 {
                let x = mag.sample(t_ns, &b_b, &mtq_b);
                meas.magnetometer = x.valid.then_some(MagnetometerSample { t_ns: x.t_ns, b_b_t: x.b_b_t });
            }
        }
        let (r_itrf, v_itrf) = {
            let c = truth.env.c_itrf_gcrf;
            let r = c * truth.r_gcrf_m;
            let w = Vector3::new(0.0, 0.0, heliotrope_fsw::earth::OMEGA_EARTH_RAD_S);
            (r, c * truth.v_gcrf_m_s - w.cross(&r))
        };
        for gps in hw.gps.iter_mut().take(1) {
            if t_ns % gps.period_ns() == 0 {
                pending_gps = Some(gps.sample(t_ns, &r_itrf, &v_itrf));
            }
        }
        if let Some(x) = pending_gps.filter(|x| x.available_ns <= t_ns) {
            if x.valid {
                meas.gps = Some(GpsFix { t_ns: x.t_ns, r_ecef_m: x.r_m, v_ecef_m_s: x.v_m_s });
            }
            pending_gps = None;
        }
        for (j, enc) in hw.encoders.iter_mut() {
            if t_ns % enc.period_ns() == 0 {
                meas.encoder_rad[*j] = Some(enc.sample(t_ns, truth.state.theta[*j]).angle_rad);
            }
        }
        meas.wheel_speed_rad_s.copy_from_slice(&truth.state.wheel_speed);

        // Flight software.
        if t_ns % s.rates.fsw_ns == 0 {
            let out = fsw.step(t_ns, &meas);
            meas.clear();
            wheel_cmd.copy_from_slice(&out.wheel_torque_nm);
            mtq_dipole = out.mtq_dipole_b_am2;
            for (j, drive) in truth.hw.array_drives.iter_mut() {
                let cmd = out.array[*j];
                if cmd.issued && drive.command_angle(t_ns, cmd.target_rad) {
                    m.array_steps += 1;
                }
            }
        }
        let fsw_tm = fsw.output().telemetry;

        // Actuators.
        let hw = &mut truth.hw;
        for (w, rw) in hw.reaction_wheels.iter_mut().enumerate() {
            truth.loads.wheel_torque[w] = rw.update(t_ns, wheel_cmd[w], truth.state.wheel_speed[w]).total_nm;
        }
        let mtq_torque = match hw.magnetorquers.as_mut() {
            Some(q) => {
                q.command(&mtq_dipole);
                q.torque_b(&b_b)
            }
            None => Vector3::zeros(),
        };
        truth.loads.torque_b = truth.disturbance_b_nm + mtq_torque;
        let mut snaps = [(0usize, 0.0, 0.0); 8];
        let mut n_snaps = 0;
        for (j, drive) in hw.array_drives.iter_mut() {
            let m0 = drive.rigid_motion(t_ns);
            let m1 = drive.rigid_motion(t_ns + dt_ns);
            truth.loads.prescribed_theta_ddot[*j] = Some((m1.theta_dot_rad_s - m0.theta_dot_rad_s) / dt_s);
            if n_snaps < snaps.len() {
                snaps[n_snaps] = (*j, m1.theta_rad, m1.theta_dot_rad_s);
                n_snaps += 1;
            }
        }

        // Telemetry and metrics at this instant (before the step).
        let omega = truth.state.omega_b;
        let rate_deg_s = omega.norm().to_degrees();
        m.max_rate = m.max_rate.max(rate_deg_s);
        let slewing = fsw_tm.mode == Mode::Slew;
        if slewing {
            m.max_slew_rate = m.max_slew_rate.max(rate_deg_s);
        }
        poses.update(&sc, &truth.state.theta);
        let mut gen_w = 0.0;
        let mut coeff_sum = 0.0;
        let sunlit = truth.env.illumination > 0.0;
        let mut sun_angles = [f64::NAN; 8];
        for j in 0..nj {
            let normal_b = poses.bodies[j + 1].c_bk * Vector3::z();
            let beta = normal_b.angle(&sun_b);
            let g = kelly_cosine(beta) * truth.env.illumination;
            coeff_sum += g;
            gen_w += g * p_max_w;
            if sunlit && j < sun_angles.len() {
                sun_angles[j] = beta.to_degrees();
                m.sun_angle_sum_deg += beta.to_degrees();
                m.sun_angle_n += 1;
            }
        }
        let power_coeff = if nj > 0 { coeff_sum / nj as f64 } else { 0.0 };
        if sunlit {
            m.power_coeff_sum += power_coeff;
            m.sunlit_n += 1;
        }
        // True desired direction: the current target, from the true position.
        let target = fsw_tm.target;
        let (pointing_deg, visible) = match target {
            Some(k) if k < target_sites.len() => {
                let site = truth.env.c_itrf_gcrf.transpose() * target_sites[k];
                let los = site - truth.r_gcrf_m;
                // Elevation of the spacecraft seen from the site (spherical
                // up): the site-to-spacecraft direction is -los.
                let up = site.normalize();
                let elevation = (-los.normalize().dot(&up)).asin();
                ((c_bi.transpose() * Vector3::z()).angle(&los).to_degrees(), elevation >= mask)
            }
            _ => (f64::NAN, false),
        };
        let payload_op = fsw_tm.payload_operation && visible;
        if payload_op {
            m.payload_steps += 1;
        }
        let err_b = error_rotation_vector(&fsw_tm.q_bi_est, &truth.state.q_bi);
        let knowledge_deg = err_b.norm().to_degrees();
        let contained = (0..3).all(|i| err_b[i].abs() <= fsw_tm.attitude_3sigma_b_rad[i]);
        let h_wheel = fsw_tm.wheel_momentum_b_nms.norm();
        m.h_wheel_max = m.h_wheel_max.max(h_wheel);
        m.steps += 1;
        if t_ns % s.rates.telemetry_ns == 0 {
            if payload_op {
                m.pointing_ops_deg.push(pointing_deg);
            }
            if fsw_tm.nav_mode != heliotrope_fsw::flight::NavMode::Uninitialised {
                m.knowledge_deg.push(knowledge_deg);
                m.contained += u64::from(contained);
                m.contained_n += 1;
            }
            let geo = Geodetic::from_itrf_m(&r_itrf);
            let sun_gcrf = (truth.env.sun_gcrf_m - truth.r_gcrf_m).normalize();
            let head = [
                t_ns as f64 * 1e-9,
                rate_deg_s,
                pointing_deg,
                f64::from(u8::from(payload_op)),
                f64::from(u8::from(slewing)),
                target.map_or(-1.0, |k| passes.get(k).map_or(-1.0, |p| p.target as f64)),
                fsw_tm.mode as u8 as f64,
                knowledge_deg,
                f64::from(u8::from(contained)),
                power_coeff,
                truth.env.illumination,
                gen_w,
                battery.dod,
                geo.lat_rad.to_degrees(),
                geo.lon_rad.to_degrees(),
                h_wheel,
                fsw_tm.pointing_error_est_rad.to_degrees(),
                f64::from(u8::from(fsw_tm.target_visible)),
                fsw_tm.nav_mode as u8 as f64,
                truth.state.q_bi[0],
                truth.state.q_bi[1],
                truth.state.q_bi[2],
                truth.state.q_bi[3],
                truth.r_gcrf_m.x,
                truth.r_gcrf_m.y,
                truth.r_gcrf_m.z,
                truth.v_gcrf_m_s.x,
                truth.v_gcrf_m_s.y,
                truth.v_gcrf_m_s.z,
                sun_gcrf.x,
                sun_gcrf.y,
                sun_gcrf.z,
                truth.env.c_itrf_gcrf[(0, 1)].atan2(truth.env.c_itrf_gcrf[(0, 0)]),
            ];
            row[..head.len()].copy_from_slice(&head);
            let out = fsw.output();
            for j in 0..nj {
                let c = head.len() + 4 * j;
                row[c] = truth.state.theta[j].to_degrees();
                row[c + 1] = out.array[j].desired_rad.to_degrees();
                row[c + 2] = out.array[j].error_rad.to_degrees();
                row[c + 3] = sun_angles.get(j).copied().unwrap_or(f64::NAN);
            }
            telem.record(&row);
        }
        if step == n_steps {
            break;
        }

        // Dynamics, then the stiff drives' kinematic snap to their profile.
        truth.step_dynamics(dt_s)?;
        for &(j, th, thd) in &snaps[..n_snaps] {
            truth.set_joint(j, th, thd);
        }
        let dod = battery.step(gen_w, dt_s);
        m.energy_wh += gen_w * dt_s / 3600.0;
        m.dod_max = m.dod_max.max(dod);
        m.dod_min = m.dod_min.min(dod);
    }

    let mut ops = m.pointing_ops_deg.clone();
    let mut know = m.knowledge_deg.clone();
    let summary = vec![
        ("pointing_error_2sigma_deg", percentile(&mut ops, 95.45)),
        ("pointing_error_max_deg", ops.iter().copied().fold(f64::NAN, f64::max)),
        ("array_sun_angle_mean_deg", m.sun_angle_sum_deg / m.sun_angle_n.max(1) as f64),
        ("power_coefficient_mean_sunlit", m.power_coeff_sum / m.sunlit_n.max(1) as f64),
        ("energy_generated_wh", m.energy_wh),
        ("dod_max", m.dod_max),
        ("dod_min", m.dod_min),
        ("payload_duty_cycle", m.payload_steps as f64 / m.steps.max(1) as f64),
        ("slew_count", fsw.output().telemetry.slew_count as f64),
        ("max_body_rate_deg_s", m.max_rate),
        ("max_slew_rate_deg_s", m.max_slew_rate),
        ("attitude_knowledge_error_2sigma_deg", percentile(&mut know, 95.45)),
        ("estimator_3sigma_containment", m.contained as f64 / m.contained_n.max(1) as f64),
        ("array_steps", m.array_steps as f64),
        ("wheel_momentum_max_nms", m.h_wheel_max),
        ("star_tracker_valid_fraction", m.st_valid as f64 / m.st_samples.max(1) as f64),
        ("sim_duration_s", telem.column("t_s").and_then(|t| t.last().copied()).unwrap_or(0.0)),
    ];
    Ok(MissionOutput { case: s.arrays.name(), telemetry: telem, summary, targets, passes, interrupted })
}
