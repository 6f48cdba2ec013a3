//! The record stage: what the truth and the flight software did at one
//! instant, into running metrics (every step) and telemetry (at its rate),
//! and the `summary.json` metrics at the end.

use heliotrope_env::geodetic::Geodetic;
use heliotrope_fsw::flight::{Fsw, NavMode};
use heliotrope_fsw::guidance::Mode;
use heliotrope_model::attitude::error_rotation_vector;
use heliotrope_model::Spacecraft;
use nalgebra::Vector3;

use super::build::Plan;
use crate::arrays::Arrays;
use super::sense::Geometry;
use crate::power::kelly_cosine;
use crate::telemetry::{percentile, Telemetry};
use crate::truth::Truth;

/// Telemetry channels (see the report contract); `_j` channels repeat per joint.
/// Truth unless the name says `_est`. Flags are 0/1; `mode` is the guidance
/// mode (0 detumble, 1 Sun-pointing safe, 2 target, 3 slew); `nav_mode` the
/// filter's update this cycle (0 uninitialised, 1 star tracker, 2 Sun +
/// magnetometer, 3 gyro propagation only); `target_id` indexes the target
/// table (-1: none). `q_bi_*` is the true attitude (scalar last, inertial to
/// body), `r_gcrf_*_m`, `v_gcrf_*_m_s` the true orbit, `sun_gcrf_*` the unit
/// Sun direction from the spacecraft, `earth_rotation_angle_rad` the angle
/// `a` of `C_ITRF,GCRF ~ R3(a)` (atan2 of its first row). `power_safe_est`
/// is the flight software's power-safe mode (0/1), `fdir_events_est` the
/// count of its fault detections and mode changes so far.
const HEAD: [&str; 35] = [
    "t_s", "body_rate_deg_s", "pointing_error_deg", "payload_op", "slewing", "target_id", "mode", "knowledge_error_deg",
    "est_3sigma_ok", "power_coeff", "illumination", "power_w", "dod", "lat_deg", "lon_deg", "wheel_momentum_nms",
    "pointing_error_est_deg", "target_visible_est", "nav_mode", "q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta",
    "r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m", "v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s", "sun_gcrf_x", "sun_gcrf_y",
    "sun_gcrf_z", "earth_rotation_angle_rad", "power_safe_est", "fdir_events_est",
];
/// Per array `j` (the flight software's appendage order): its drive joint's
/// angle, the desired angle and the error, the Sun angle of its power face
/// (NaN in eclipse), the deflection of its flexible hinges, and the drive's
/// rate limit and acceleration as the flight software knows them (identified),
/// and the flight software's estimate of its coupling error (`eps`, learnt),
/// and whether its FDIR has marked the array failed (0/1).
const PER_JOINT: [&str; 9] = ["theta_deg", "theta_des_deg", "artic_error_deg", "array_sun_angle_deg", "flex_deflection_deg", "drive_rate_fsw_deg_s", "drive_accel_fsw_deg_s2", "coupling_error_fsw", "array_failed_est"];

/// Per reaction wheel (named as in `[[spacecraft.wheel]]`): its speed
/// relative to the bus, the torque on its rotor (motor and friction), and
/// whether the flight software's FDIR has declared it failed (0/1).
const PER_WHEEL: [&str; 3] = ["wheel_speed_rpm", "wheel_torque_nm", "wheel_failed_est"];

/// Per star-tracker head (named as in `[hw.star_tracker]`): whether its latest output was valid (0/1).
const PER_HEAD: &str = "star_tracker_valid";

/// Number of telemetry channels with `n_arrays` arrays, `n_wheels` wheels and `n_heads` star-tracker heads.
pub(crate) fn channel_count(n_arrays: usize, n_wheels: usize, n_heads: usize) -> usize {
    HEAD.len() + PER_JOINT.len() * n_arrays + PER_WHEEL.len() * n_wheels + n_heads
}

fn channel_names(n_arrays: usize, wheels: &[String], heads: &[String]) -> Vec<String> {
    let mut v: Vec<String> = HEAD.map(String::from).to_vec();
    for j in 0..n_arrays {
        v.extend(PER_JOINT.iter().map(|base| format!("{base}_{j}")));
    }
    for w in wheels {
        v.extend(PER_WHEEL.iter().map(|base| format!("{base}_{w}")));
    }
    v.extend(heads.iter().map(|h| format!("{PER_HEAD}_{h}")));
    v
}

/// Running extrema and sums for the summary.
#[derive(Debug, Default)]
struct Metrics {
    pointing_ops_deg: Vec<f64>,
    pointing_sunlit_deg: Vec<f64>,
    pointing_eclipse_deg: Vec<f64>,
    /// True against estimated payload axis, and estimated axis against the reference, over payload operations.
    pointing_knowledge_deg: Vec<f64>,
    pointing_control_deg: Vec<f64>,
    knowledge_deg: Vec<f64>,
    dod_max_after_first_orbit: f64,
    drive_torque_max_nm: f64,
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
    h_wheel_max: f64,
}

/// Metrics and telemetry of a run.
pub struct Recorder {
    sc: Spacecraft,
    arrays: Arrays,
    p_max_w: f64,
    mask_rad: f64,
    /// The first orbit's end [ns] (DoD after it is the design's steady state).
    first_orbit_ns: i64,
    /// The payload's true line of sight, B (unit).
    payload_axis_b: Vector3<f64>,
    telemetry_ns: i64,
    metrics: Metrics,
    pub telemetry: Telemetry,
    row: Vec<f64>,
    /// Time of the last telemetry sample [s] (NaN before the first).
    last_sample_s: f64,
}

impl Recorder {
    /// For `sc` flown for `duration_s`, telemetry every `telemetry_ns` (room
    /// for `chunk_rows` samples, or the whole run if `None`); `p_max_w`
    /// is one array's power at normal incidence, `mask_rad` the payload's
    /// elevation mask, `payload_axis_b` its true line of sight.
    #[allow(clippy::too_many_arguments)]
    pub fn new(sc: &Spacecraft, arrays: &Arrays, heads: &[String], duration_s: f64, telemetry_ns: i64, chunk_rows: Option<usize>, p_max_w: f64, mask_rad: f64, payload_axis_b: Vector3<f64>, initial_dod: f64, first_orbit_s: f64) -> Self {
        let wheels: Vec<String> = sc.wheels.iter().map(|w| w.name.clone()).collect();
        let names = channel_names(arrays.len(), &wheels, heads);
        let whole_run = (duration_s / (telemetry_ns as f64 * 1e-9)) as usize + 2;
        let capacity = chunk_rows.map_or(whole_run, |c| c.min(whole_run));
        Recorder {
            sc: sc.clone(),
            arrays: arrays.clone(),
            p_max_w,
            mask_rad,
            first_orbit_ns: (first_orbit_s * 1e9) as i64,
            payload_axis_b,
            telemetry_ns,
            metrics: Metrics { dod_min: initial_dod, dod_max: initial_dod, ..Default::default() },
            row: vec![0.0; names.len()],
            telemetry: Telemetry::new(&names, capacity),
            last_sample_s: f64::NAN,
        }
    }

    /// Records the instant `t_ns` (before the step); `st_valid` is each
    /// star-tracker head's latest validity. Returns the array power generated [W].
    #[allow(clippy::too_many_arguments)]
    pub fn observe(&mut self, t_ns: i64, truth: &mut Truth, geo: &Geometry, fsw: &Fsw, plan: &Plan, dod: f64, st_valid: &[bool]) -> f64 {
        let m = &mut self.metrics;
        let fsw_tm = fsw.output().telemetry;
        let rate_deg_s = truth.state.omega_b.norm().to_degrees();
        m.max_rate = m.max_rate.max(rate_deg_s);
        let slewing = fsw_tm.mode == Mode::Slew;
        if slewing {
            m.max_slew_rate = m.max_slew_rate.max(rate_deg_s);
        }
        // Power: the Kelly cosine of each array's true incidence angle.
        // The truth's poses of this state, shared with the step's joint coupling that follows
        // (the truth spacecraft's geometry is the scenario's).
        let poses = truth.mb.update_poses(&truth.state.theta);
        let nj = self.arrays.len();
        let sunlit = truth.env.illumination > 0.0;
        let (mut gen_w, mut coeff_sum) = (0.0, 0.0);
        let tm_joint0 = HEAD.len();
        for j in 0..nj {
            let normal_b = poses.bodies[self.arrays.arrays[j].panel_body].c_bk * Vector3::z();
            let beta = normal_b.angle(&geo.sun_b);
            // gamma(beta) is the arrays' pointing (paper Eq. 27); the penumbra scales the power, not gamma.
            let g = kelly_cosine(beta);
            coeff_sum += g;
            gen_w += g * self.p_max_w * truth.env.illumination;
            let angle = if sunlit { beta.to_degrees() } else { f64::NAN };
            if sunlit {
                m.sun_angle_sum_deg += angle;
                m.sun_angle_n += 1;
            }
            self.row[tm_joint0 + PER_JOINT.len() * j + 3] = angle;
        }
        // Zero in the Earth's shadow, where no pointing yields power.
        let power_coeff = if nj > 0 && sunlit { coeff_sum / nj as f64 } else { 0.0 };
        if sunlit {
            m.power_coeff_sum += power_coeff;
            m.sunlit_n += 1;
        }
        // Pointing: the payload axis against the true direction to the current target.
        let target = fsw_tm.target;
        let los = match target {
            Some(k) if k < plan.pass_sites_itrf_m.len() => {
                let site = truth.env.c_itrf_gcrf.transpose() * plan.pass_sites_itrf_m[k];
                let los = site - truth.r_gcrf_m;
                // Elevation of the spacecraft seen from the site (spherical
                // up): the site-to-spacecraft direction is -los.
                let elevation = (-los.normalize().dot(&site.normalize())).asin();
                Some((los, elevation >= self.mask_rad))
            }
            _ => None,
        };
        let visible = los.is_some_and(|(_, v)| v);
        let payload_op = fsw_tm.payload_operation && visible;
        m.payload_steps += u64::from(payload_op);
        if let Some(&peak) = truth.joints.drive_torque_peak_nm.iter().max_by(|a, b| a.total_cmp(b)) {
            m.drive_torque_max_nm = m.drive_torque_max_nm.max(peak);
        }
        let h_wheel = fsw_tm.wheel_momentum_b_nms.norm();
        m.h_wheel_max = m.h_wheel_max.max(h_wheel);
        m.steps += 1;
        if t_ns % self.telemetry_ns != 0 {
            return gen_w;
        }
        // The samples at the telemetry rate.
        let pointing_deg = los.map_or(f64::NAN, |(los, _)| (geo.c_bi.transpose() * self.payload_axis_b).angle(&los).to_degrees());
        let err_b = error_rotation_vector(&fsw_tm.q_bi_est, &truth.state.q_bi);
        let knowledge_deg = err_b.norm().to_degrees();
        let contained = (0..3).all(|i| err_b[i].abs() <= fsw_tm.attitude_3sigma_b_rad[i]);
        if payload_op {
            m.pointing_ops_deg.push(pointing_deg);
            if sunlit { &mut m.pointing_sunlit_deg } else { &mut m.pointing_eclipse_deg }.push(pointing_deg);
            let axis_true_i = geo.c_bi.transpose() * self.payload_axis_b;
            let axis_est_i = heliotrope_model::attitude::dcm_from_quat(&fsw_tm.q_bi_est).transpose() * fsw.cfg.guidance.payload_axis_b;
            m.pointing_knowledge_deg.push(axis_true_i.angle(&axis_est_i).to_degrees());
            m.pointing_control_deg.push(fsw_tm.pointing_error_est_rad.to_degrees());
        }
        if fsw_tm.nav_mode != NavMode::Uninitialised {
            m.knowledge_deg.push(knowledge_deg);
            m.contained += u64::from(contained);
            m.contained_n += 1;
        }
        let geo_pos = Geodetic::from_itrf_m(&geo.r_itrf_m);
        let sun_gcrf = (truth.env.sun_gcrf_m - truth.r_gcrf_m).normalize();
        let (q, r, v, c) = (truth.state.q_bi, truth.r_gcrf_m, truth.v_gcrf_m_s, truth.env.c_itrf_gcrf);
        let head: [f64; HEAD.len()] = [
            t_ns as f64 * 1e-9,
            rate_deg_s,
            pointing_deg,
            f64::from(u8::from(payload_op)),
            f64::from(u8::from(slewing)),
            target.map_or(-1.0, |k| plan.passes.get(k).map_or(-1.0, |p| p.target as f64)),
            fsw_tm.mode as u8 as f64,
            knowledge_deg,
            f64::from(u8::from(contained)),
            power_coeff,
            truth.env.illumination,
            gen_w,
            dod,
            geo_pos.lat_rad.to_degrees(),
            geo_pos.lon_rad.to_degrees(),
            h_wheel,
            fsw_tm.pointing_error_est_rad.to_degrees(),
            f64::from(u8::from(fsw_tm.target_visible)),
            fsw_tm.nav_mode as u8 as f64,
            q[0],
            q[1],
            q[2],
            q[3],
            r.x,
            r.y,
            r.z,
            v.x,
            v.y,
            v.z,
            sun_gcrf.x,
            sun_gcrf.y,
            sun_gcrf.z,
            c[(0, 1)].atan2(c[(0, 0)]),
            f64::from(u8::from(fsw_tm.power_safe)),
            fsw_tm.fdir_events as f64,
        ];
        self.row[..HEAD.len()].copy_from_slice(&head);
        let out = fsw.output();
        for j in 0..nj {
            let c = tm_joint0 + PER_JOINT.len() * j;
            self.row[c] = truth.state.theta[self.arrays.arrays[j].drive_joint].to_degrees();
            self.row[c + 1] = out.array[j].desired_rad.to_degrees();
            self.row[c + 2] = out.array[j].error_rad.to_degrees();
            self.row[c + 4] = self.arrays.flex_deflection_rad(j, &self.sc, &truth.state.theta).to_degrees();
            let drive = &fsw.articulation(j).drive;
            self.row[c + 5] = drive.rate_rad_s.to_degrees();
            self.row[c + 6] = drive.accel_rad_s2.to_degrees();
            self.row[c + 7] = fsw.coupling_error()[j];
            self.row[c + 8] = f64::from(u8::from(fsw.fdir().state.array_failed[j]));
        }
        let w0 = tm_joint0 + PER_JOINT.len() * nj;
        for (w, speed) in truth.state.wheel_speed.iter().enumerate() {
            let c = w0 + PER_WHEEL.len() * w;
            self.row[c] = speed * 60.0 / std::f64::consts::TAU;
            self.row[c + 1] = truth.loads.wheel_torque[w];
            self.row[c + 2] = f64::from(u8::from(fsw.fdir().state.wheel_failed.get(w).copied().unwrap_or(false)));
        }
        let h0 = w0 + PER_WHEEL.len() * truth.state.wheel_speed.len();
        for (h, valid) in st_valid.iter().enumerate() {
            self.row[h0 + h] = f64::from(u8::from(*valid));
        }
        self.telemetry.record(&self.row);
        self.last_sample_s = self.row[0];
        gen_w
    }

    /// Accounts the step ending at `t_ns`, of `dt_s` at `gen_w`, that left the battery at `dod`.
    pub fn power_step(&mut self, t_ns: i64, gen_w: f64, dt_s: f64, dod: f64) {
        let m = &mut self.metrics;
        m.energy_wh += gen_w * dt_s / 3600.0;
        m.dod_max = m.dod_max.max(dod);
        m.dod_min = m.dod_min.min(dod);
        if t_ns > self.first_orbit_ns {
            m.dod_max_after_first_orbit = m.dod_max_after_first_orbit.max(dod);
        }
    }

    /// The `summary.json` metrics, in contract order.
    pub fn summary(&self, fsw: &Fsw, truth: &Truth, array_steps: u64, st_samples: u64, st_valid: u64) -> Vec<(&'static str, f64)> {
        let m = &self.metrics;
        let mut ops = m.pointing_ops_deg.clone();
        let mut know = m.knowledge_deg.clone();
        let p2 = |v: &[f64]| percentile(&mut v.to_vec(), 95.45);
        vec![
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
            ("array_steps", array_steps as f64),
            ("wheel_momentum_max_nms", m.h_wheel_max),
            ("star_tracker_valid_fraction", st_valid as f64 / st_samples.max(1) as f64),
            ("sim_duration_s", if self.last_sample_s.is_nan() { 0.0 } else { self.last_sample_s }),
            ("joint_substeps_mean", truth.joints.substeps_total as f64 / truth.joints.steps_total.max(1) as f64),
            ("pointing_knowledge_error_2sigma_deg", p2(&m.pointing_knowledge_deg)),
            ("pointing_control_error_2sigma_deg", p2(&m.pointing_control_deg)),
            ("pointing_error_2sigma_sunlit_deg", p2(&m.pointing_sunlit_deg)),
            ("pointing_error_2sigma_eclipse_deg", p2(&m.pointing_eclipse_deg)),
            ("dod_max_after_first_orbit", if self.last_sample_s * 1e9 > self.first_orbit_ns as f64 { m.dod_max_after_first_orbit } else { f64::NAN }),
            ("drive_missed_steps", truth.drive_missed_steps as f64),
            ("drive_torque_max_nm", m.drive_torque_max_nm),
        ]
    }
}
