//! A closed-loop harness for the fsw tests: truth multibody dynamics
//! (heliotrope-dynamics), an analytic circular orbit and environment, simple
//! synthetic sensors, and either an ideal servo joint or the hw crate's
//! stepper drive. Dev-dependency only: the fsw crate never sees this.

use heliotrope_dynamics::integrate::Rk4;
use heliotrope_dynamics::{Loads, Multibody, State};
use heliotrope_fsw::articulation::{array_sun_angle, MoveProfile};
use heliotrope_fsw::control::ControlFlags;
use heliotrope_fsw::earth;
use heliotrope_fsw::flight::{GyroSample, MagnetometerSample, StarTrackerSample};
use heliotrope_fsw::guidance::{Mode, Target};
use heliotrope_fsw::models::{AnalyticEphemeris, CircularOrbit, OnboardEphemeris};
use heliotrope_fsw::nav::{sensor_frame_b, GpsFix};
use heliotrope_fsw::{Fsw, FswConfig, Measurements};
use heliotrope_model::attitude as quat;
use heliotrope_hw::{ArrayDrive, ArrayDriveSpec};
use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_model::Spacecraft;
use nalgebra::{Unit, Vector3, Vector4};

use super::Noise;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Drive {
    /// A stiff servo following the drive's trapezoid (large steps allowed).
    Servo,
    /// heliotrope-hw's stepper (needs a ~1 ms dynamics step).
    Stepper,
}

pub struct Options {
    pub duration_s: f64,
    pub dt_dyn_s: f64,
    pub drive: Drive,
    pub cfg: FswConfig,
    pub flags: ControlFlags,
    pub seed: u64,
    pub orbit: CircularOrbit,
    pub eph: AnalyticEphemeris,
    pub q0: Vector4<f64>,
    pub omega0_b: Vector3<f64>,
}

pub fn reference_orbit() -> CircularOrbit {
    CircularOrbit { radius_m: earth::R_EARTH_M + 525e3, inclination_rad: 97.5_f64.to_radians(), raan_rad: 45f64.to_radians(), arg_lat0_rad: 0.0 }
}

/// Targets near the ground track: the sub-satellite point at each time, moved across-track by the offset.
pub fn targets_along_track(orbit: &CircularOrbit, eph: &AnalyticEphemeris, times_s: &[f64], offsets_km: &[f64]) -> Vec<Target> {
    times_s
        .iter()
        .zip(offsets_km)
        .enumerate()
        .map(|(i, (&t, &off))| {
            let (r, v, _) = orbit.rva(t);
            let n = r.cross(&v).normalize();
            let u = r.normalize();
            // Rotate the sub-satellite direction about the along-track axis by off / R.
            let ang = off * 1e3 / earth::R_EARTH_M;
            let p = (u * ang.cos() + n * ang.sin()).normalize();
            let pe = eph.c_ecef_eci((t * 1e9) as i64) * p;
            let lat = pe.z.asin();
            let lon = pe.y.atan2(pe.x);
            Target::from_geodetic(format!("t{i}"), lat, lon, 0.0)
        })
        .collect()
}

/// One recorded FSW cycle.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub t_s: f64,
    pub mode: Mode,
    pub payload_operation: bool,
    pub blending: bool,
    pub roll_frozen: bool,
    pub sunlit: bool,
    pub target: Option<usize>,
    pub rate_true_deg_s: f64,
    pub ref_rate_deg_s: f64,
    /// True payload axis against the true line of sight to the current target.
    pub pointing_true_deg: f64,
    /// True payload axis against the reference payload axis.
    pub pointing_ref_deg: f64,
    pub knowledge_deg: f64,
    pub array_sun_deg: [f64; 2],
    pub array_target_err_deg: [f64; 2],
    pub drive_moving: bool,
    pub slew_count: u64,
    pub last_settle_s: f64,
    pub last_slew_duration_s: f64,
    pub wheel_momentum_nms: f64,
    pub steps: u64,
    pub wheel_scale: f64,
    /// Safe-mode Sun axis against the true Sun.
    pub safe_axis_sun_deg: f64,
}

pub struct Outcome {
    pub samples: Vec<Sample>,
    pub truth_sc: Spacecraft,
}

struct Servo {
    active: Option<MoveProfile>,
    pending: Option<f64>,
    target: f64,
    moving: bool,
    rate: f64,
    accel: f64,
}

impl Servo {
    fn command(&mut self, t: f64, target: f64) {
        // As the driver does: a move that ended hands over to its pending target first.
        self.profile(t);
        match self.active {
            Some(m) if t < m.end_s() => self.pending = Some(target),
            _ => self.active = Some(MoveProfile::new(t, self.target, target, self.rate, self.accel)),
        }
        self.target = target;
    }

    fn profile(&mut self, t: f64) -> (f64, f64, f64) {
        loop {
            let Some(m) = self.active else {
                self.moving = false;
                return (self.target, 0.0, 0.0);
            };
            if t < m.end_s() {
                self.moving = true;
                return m.at(t);
            }
            match self.pending.take() {
                Some(n) => self.active = Some(MoveProfile::new(m.end_s(), m.to_rad, n, self.rate, self.accel)),
                None => {
                    self.active = None;
                }
            }
        }
    }
}

pub fn run(o: &Options) -> Outcome {
    let nominal = super::reference_craft();
    let mut truth_sc = nominal.clone();
    let art = &o.cfg.articulation;
    let spec = ArrayDriveSpec { max_rate_deg_s: art.drive_rate_rad_s.to_degrees(), accel_deg_s2: art.drive_accel_rad_s2.to_degrees(), ..ArrayDriveSpec::default() };
    let mut steppers: Vec<ArrayDrive> = Vec::new();
    for name in ["array_py", "array_my"] {
        let s = ArrayDriveSpec { joint: name.into(), ..spec.clone() };
        let d = ArrayDrive::new(s, 0.0);
        if o.drive == Drive::Stepper {
            d.apply_reflected_inertia(&mut truth_sc).unwrap();
        }
        steppers.push(d);
    }
    let mut servos: Vec<Servo> = (0..2).map(|_| Servo { active: None, pending: None, target: 0.0, moving: false, rate: art.drive_rate_rad_s, accel: art.drive_accel_rad_s2 }).collect();
    // Joint inertia about the axis through the joint point (for the servo feedforward).
    let j_axis: Vec<f64> = (1..3)
        .map(|k| {
            let b = &truth_sc.bodies[k];
            let j = truth_sc.joint(k);
            let e = j.axis.into_inner();
            let rho = j.child_com_m - e * e.dot(&j.child_com_m);
            e.dot(&(b.inertia_kg_m2 * e)) + b.mass_kg * rho.norm_squared()
        })
        .collect();

    let mut mb = Multibody::new(truth_sc.clone());
    let mut rk = Rk4::new(&mb);
    let mut state = State::rest(&truth_sc);
    state.q_bi = o.q0;
    state.omega_b = o.omega0_b;
    let mut y = vec![0.0; State::packed_len(&truth_sc)];
    state.pack(&mut y);
    let mut loads = Loads::zero(&truth_sc);

    let mut fsw = Fsw::new(nominal.clone(), o.cfg.clone(), Box::new(o.eph), None).expect("fsw builds");
    let targets = fsw.guidance().refs.targets.clone();
    fsw.set_control_flags(o.flags);
    let mut meas = Measurements::new(&fsw);
    let mut noise = Noise::new(o.seed);
    let bias = Vector3::new(1.0, -0.8, 0.5).map(|x: f64| (x / 3600.0).to_radians());
    let ms = o.cfg.nav.mekf;
    let c_bs = sensor_frame_b(&ms.st_boresight_b);
    let cycle_ns = fsw.cycle_ns();
    let dt_ns = (o.dt_dyn_s * 1e9).round() as i64;
    assert_eq!(cycle_ns % dt_ns, 0);
    let n_steps = (o.duration_s * 1e9 / dt_ns as f64) as i64;
    let mut samples = Vec::with_capacity((o.duration_s * o.cfg.cycle_hz) as usize + 1);
    let mut angle_sum = Vector3::zeros();
    let mut dipole = Vector3::zeros();
    let mut cycle = 0i64;
    let normal_a = o.cfg.articulation.power_normal_a;
    for k in 0..=n_steps {
        let t_ns = k * dt_ns;
        let t = t_ns as f64 * 1e-9;
        state.unpack_from(&y);
        if t_ns % cycle_ns == 0 {
            let (r, v, _) = o.orbit.rva(t);
            let c_bi = dcm_from_quat(&state.q_bi);
            meas.clear();
            let dt_c = cycle_ns as f64 * 1e-9;
            // Gyro: mean rate over the last cycle (accumulated) + bias + ARW.
            let w_mean = if k == 0 { state.omega_b } else { angle_sum / dt_c };
            angle_sum = Vector3::zeros();
            meas.gyros[0] = Some(GyroSample { t_ns, omega_b_rad_s: w_mean + bias + noise.n3() * (ms.arw_rad_rt_s / dt_c.sqrt()) });
            if cycle % 2 == 0 {
                let e = Vector3::new(noise.n() * ms.st_cross_rad, noise.n() * ms.st_cross_rad, noise.n() * ms.st_about_rad);
                meas.star_trackers[0] = Some(StarTrackerSample { t_ns, q_bi: quat::mul(&quat::from_rotation_vector(&(c_bs * e)), &state.q_bi) });
            }
            let b_i = o.eph.b_field_eci_t(t_ns, &r);
            meas.magnetometers[0] = Some(MagnetometerSample { t_ns, b_b_t: c_bi * b_i + noise.n3() * 5e-8 });
            if cycle % 10 == 0 {
                let c_ei = o.eph.c_ecef_eci(t_ns);
                let we = Vector3::new(0.0, 0.0, earth::OMEGA_EARTH_RAD_S);
                let re = c_ei * r;
                let ve = c_ei * v - we.cross(&re);
                meas.gps = Some(GpsFix { t_ns, r_ecef_m: re + noise.n3() * 5.0, v_ecef_m_s: ve + noise.n3() * 0.05 });
            }
            for j in 0..2 {
                let res = std::f64::consts::TAU / 65536.0;
                meas.encoder_rad[j] = Some((state.theta[j] / res).round() * res);
            }
            meas.wheel_speed_rad_s.copy_from_slice(&state.wheel_speed);
            let out = fsw.step(t_ns, &meas).clone();
            let tm = out.telemetry;
            for (i, w) in out.wheel_torque_nm.iter().enumerate() {
                loads.wheel_torque[i] = w.clamp(-o.cfg.control.wheel_max_torque_nm, o.cfg.control.wheel_max_torque_nm);
            }
            dipole = out.mtq_dipole_b_am2;
            for j in 0..2 {
                let a = out.array[j];
                if a.issued {
                    match o.drive {
                        Drive::Stepper => {
                            steppers[j].command_angle(t_ns, a.target_rad);
                        }
                        Drive::Servo => servos[j].command(t, a.target_rad),
                    }
                }
            }
            // Truth metrics.
            let sun = o.eph.sun_dir_eci(t_ns);
            let pay = c_bi.transpose() * o.cfg.guidance.payload_axis_b;
            let los = tm.target.map(|i| {
                let tg = &targets[i];
                (o.eph.c_ecef_eci(t_ns).transpose() * tg.r_ecef_m - r).normalize()
            });
            let ref_pay = dcm_from_quat(&tm.reference.q_ri).transpose() * o.cfg.guidance.payload_axis_b;
            let mut a_sun = [0.0; 2];
            let mut a_err = [0.0; 2];
            let sun_b = c_bi * sun;
            for j in 0..2 {
                let ax = Unit::new_normalize(mb.poses().bodies[j + 1].axis_b);
                a_sun[j] = array_sun_angle(&ax, &normal_a, &sun_b, state.theta[j]).to_degrees();
                a_err[j] = (out.array[j].target_rad - state.theta[j]).abs().to_degrees();
            }
            let moving = match o.drive {
                Drive::Stepper => steppers.iter().any(|s| s.is_moving()),
                Drive::Servo => servos.iter().any(|s| s.moving),
            };
            samples.push(Sample {
                t_s: t,
                mode: tm.mode,
                payload_operation: tm.payload_operation,
                blending: tm.blending,
                roll_frozen: tm.roll_frozen,
                sunlit: !earth::in_shadow(&r, &sun),
                target: tm.target,
                rate_true_deg_s: state.omega_b.norm().to_degrees(),
                ref_rate_deg_s: tm.reference.omega_r_rad_s.norm().to_degrees(),
                pointing_true_deg: los.map_or(f64::NAN, |l| pay.dot(&l).clamp(-1.0, 1.0).acos().to_degrees()),
                pointing_ref_deg: pay.dot(&ref_pay).clamp(-1.0, 1.0).acos().to_degrees(),
                knowledge_deg: quat::angle_between(&state.q_bi, &tm.q_bi_est).to_degrees(),
                array_sun_deg: a_sun,
                array_target_err_deg: a_err,
                drive_moving: moving,
                slew_count: tm.slew_count,
                last_settle_s: tm.last_settle_s,
                last_slew_duration_s: tm.last_slew_duration_s,
                wheel_momentum_nms: tm.wheel_momentum_b_nms.norm(),
                steps: 0,
                wheel_scale: tm.wheel_scale,
                safe_axis_sun_deg: (c_bi.transpose() * o.cfg.guidance.safe_sun_axis_b).dot(&sun).clamp(-1.0, 1.0).acos().to_degrees(),
            });
            cycle += 1;
        }
        if k == n_steps {
            break;
        }
        // Joint torques for the coming step.
        for j in 0..2 {
            loads.joint_torque[j] = match o.drive {
                Drive::Stepper => steppers[j].torque(t_ns, state.theta[j], state.theta_dot[j]).torque_nm,
                Drive::Servo => {
                    let (p, v, a) = servos[j].profile(t);
                    let ws: f64 = 5.0;
                    j_axis[j] * (a + ws * ws * (p - state.theta[j]) + 2.0 * 0.8 * ws * (v - state.theta_dot[j]))
                }
            };
        }
        let (r, _, _) = o.orbit.rva(t);
        let b_b = dcm_from_quat(&state.q_bi) * o.eph.b_field_eci_t(t_ns, &r);
        loads.torque_b = dipole.cross(&b_b);
        rk.step(&mut mb, &loads, &mut y, o.dt_dyn_s).expect("dynamics");
        state.unpack_from(&y);
        angle_sum += state.omega_b * o.dt_dyn_s;
    }
    Outcome { samples, truth_sc }
}
