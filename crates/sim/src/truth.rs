//! The truth side of a mission run: orbit (SGP4), environment, disturbance
//! loads, actuators and the multibody attitude/joint dynamics.
//!
//! The orbit is SGP4 truth (on a 1 s grid, interpolated between:
//! [`crate::orbit_track`]); the NOC multibody carries attitude, joint and
//! wheel motion (its own translation is not used). Environment quantities
//! (Sun, Moon, field, density, frame rotations, disturbance wrenches) are
//! refreshed at the environment rate and held in between. The joints (drive
//! chains, flexible hinges) move through each step as [`crate::joints`]
//! describes.

use heliotrope_dynamics::prescribed::PrescribedRk4;
use heliotrope_dynamics::{Loads, Multibody, State};
use heliotrope_env::disturbance::{body_wrench, Ambient, BodyState, Plate};
use heliotrope_env::eclipse::illumination;
use heliotrope_env::frames::{c_gcrf_teme, c_itrf_gcrf};
use heliotrope_env::igrf::{Igrf, IgrfField};
use heliotrope_env::moon::moon_position_gcrf_m;
use heliotrope_env::orbit::tle::Tle;
use heliotrope_env::orbit::{EARTH_MU_M3_S2, EARTH_RADIUS_M};
use heliotrope_env::sun::sun_position_gcrf_m;
use heliotrope_env::time::{add_seconds, EarthOrientation};
use heliotrope_env::{atmosphere, EnvError, Epoch};
use heliotrope_hw::Hw;
use heliotrope_model::attitude::dcm_from_quat;
use heliotrope_model::Spacecraft;

use crate::joints::Joints;
use crate::orbit_track::OrbitTrack;
use nalgebra::{Matrix3, Vector3};

/// Environment at one refresh, GCRF unless named otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    pub sun_gcrf_m: Vector3<f64>,
    pub moon_gcrf_m: Vector3<f64>,
    pub illumination: f64,
    /// Geomagnetic field at the spacecraft [T].
    pub b_gcrf_t: Vector3<f64>,
    pub density_kg_m3: f64,
    pub c_gcrf_teme: Matrix3<f64>,
    pub c_itrf_gcrf: Matrix3<f64>,
}

/// Earth orientation tabulated every `step_s` over a run and carried between
/// table points by the Earth's rotation rate: precession and nutation move
/// by milliarcseconds in that time, while a full evaluation costs microseconds.
/// The TEME -> GCRF rotation is held between table points (it moves with
/// precession and nutation only).
#[derive(Debug, Clone)]
pub struct EarthRotationTable {
    step_s: f64,
    c_itrf_gcrf: Vec<Matrix3<f64>>,
    c_gcrf_teme: Vec<Matrix3<f64>>,
}

impl EarthRotationTable {
    pub fn new(epoch0: Epoch, duration_s: f64, step_s: f64, eop: &EarthOrientation) -> Self {
        let n = (duration_s / step_s).ceil() as usize + 1;
        let epochs: Vec<Epoch> = (0..n).map(|k| add_seconds(epoch0, k as f64 * step_s)).collect();
        EarthRotationTable {
            step_s,
            c_itrf_gcrf: epochs.iter().map(|e| c_itrf_gcrf(*e, eop)).collect(),
            c_gcrf_teme: epochs.iter().map(|e| c_gcrf_teme(*e, eop)).collect(),
        }
    }

    fn index(&self, t_s: f64) -> usize {
        ((t_s / self.step_s).floor().max(0.0) as usize).min(self.c_itrf_gcrf.len() - 1)
    }

    /// ITRF <- GCRF at `t_s` after the table epoch.
    pub fn at(&self, t_s: f64) -> Matrix3<f64> {
        let k = self.index(t_s);
        heliotrope_env::frames::rot3(EARTH_ROTATION_RAD_S * (t_s - k as f64 * self.step_s)) * self.c_itrf_gcrf[k]
    }

    /// GCRF <- TEME at `t_s`.
    pub fn gcrf_teme(&self, t_s: f64) -> Matrix3<f64> {
        self.c_gcrf_teme[self.index(t_s)]
    }
}

/// Earth rotation rate relative to the stars [rad/s] (IERS).
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_146_706_979e-5;

/// Drag coefficient of every plate (free-molecular flat plate, typical 2.2).
const DRAG_COEFFICIENT: f64 = 2.2;

/// Truth state and models.
pub struct Truth {
    pub sc: Spacecraft,
    pub mb: Multibody,
    /// The step's integrator: every joint is prescribed over a step (sub-stepped or kinematic).
    rk: PrescribedRk4,
    /// Packed multibody state (see [`State::pack`]).
    y: Vec<f64>,
    /// Unpacked view of `y`, refreshed after each step.
    pub state: State,
    pub loads: Loads,
    plates: Vec<Vec<Plate>>,
    tle: Tle,
    orbit: OrbitTrack,
    earth: EarthRotationTable,
    pub epoch0: Epoch,
    igrf: IgrfField,
    pub env: Environment,
    /// Spacecraft position and velocity, GCRF [m, m/s].
    pub r_gcrf_m: Vector3<f64>,
    pub v_gcrf_m_s: Vector3<f64>,
    pub hw: Hw,
    /// Disturbance torque on the bus about its CoM and on each appendage (B) [N m].
    pub disturbance_b_nm: Vector3<f64>,
    /// The joints' integration state.
    pub joints: Joints,
    /// Full steps the drives have missed since the start (each slip counted once, however it ends).
    pub drive_missed_steps: u64,
    /// Each drive's slip at the last step's end [full steps].
    drive_slip: Vec<i64>,
}

impl Truth {
    pub fn new(sc: Spacecraft, state: State, tle: Tle, epoch0: Epoch, earth: EarthRotationTable, hw: Hw) -> Result<Self, EnvError> {
        let plates = sc
            .bodies
            .iter()
            .map(|b| {
                b.plates
                    .iter()
                    .map(|p| Plate::new(p.area_m2, p.normal.into_inner(), p.center_m, p.specular, p.diffuse, p.absorption))
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mb = Multibody::new(sc.clone());
        let joints = Joints::new(&sc, &hw.array_drives.iter().map(|(j, _)| *j).collect::<Vec<_>>());
        let rk = PrescribedRk4::new(&mb);
        let mut y = vec![0.0; State::packed_len(&sc)];
        state.pack(&mut y);
        let igrf = Igrf::igrf14().at(epoch0)?;
        let mut t = Truth {
            loads: Loads::zero(&sc),
            plates,
            env: Environment {
                sun_gcrf_m: Vector3::zeros(),
                moon_gcrf_m: Vector3::zeros(),
                illumination: 1.0,
                b_gcrf_t: Vector3::zeros(),
                density_kg_m3: 0.0,
                c_gcrf_teme: Matrix3::identity(),
                c_itrf_gcrf: Matrix3::identity(),
            },
            r_gcrf_m: Vector3::zeros(),
            v_gcrf_m_s: Vector3::zeros(),
            disturbance_b_nm: Vector3::zeros(),
            joints,
            drive_missed_steps: 0,
            drive_slip: vec![0; hw.array_drives.len()],
            sc,
            mb,
            rk,
            y,
            state,
            tle,
            orbit: OrbitTrack::default(),
            earth,
            epoch0,
            igrf,
            hw,
        };
        t.loads.prescribed_theta_ddot = vec![None; t.sc.n_joints()];
        t.refresh_environment(0)?;
        Ok(t)
    }

    pub fn epoch(&self, t_ns: i64) -> Epoch {
        add_seconds(self.epoch0, t_ns as f64 * 1e-9)
    }

    /// Spacecraft position and velocity at `t_ns` from SGP4 ([`OrbitTrack`]), with the held TEME->GCRF rotation.
    pub fn update_orbit(&mut self, t_ns: i64) -> Result<(), EnvError> {
        let (epoch0, tle_epoch) = (self.epoch0, self.tle.epoch());
        let minutes = |t_ns: i64| (add_seconds(epoch0, t_ns as f64 * 1e-9) - tle_epoch).to_seconds() / 60.0;
        let (r, v) = self.orbit.state_teme_m(&self.tle, t_ns, minutes)?;
        self.r_gcrf_m = self.env.c_gcrf_teme * r;
        self.v_gcrf_m_s = self.env.c_gcrf_teme * v;
        Ok(())
    }

    /// Recomputes the environment and the disturbance wrenches at `t_ns`.
    pub fn refresh_environment(&mut self, t_ns: i64) -> Result<(), EnvError> {
        let epoch = self.epoch(t_ns);
        let t_s = t_ns as f64 * 1e-9;
        self.env.c_gcrf_teme = self.earth.gcrf_teme(t_s);
        self.env.c_itrf_gcrf = self.earth.at(t_s);
        self.update_orbit(t_ns)?;
        let r = self.r_gcrf_m;
        self.env.sun_gcrf_m = sun_position_gcrf_m(epoch);
        self.env.moon_gcrf_m = moon_position_gcrf_m(epoch);
        self.env.illumination = illumination(&r, &self.env.sun_gcrf_m);
        let r_itrf = self.env.c_itrf_gcrf * r;
        self.env.b_gcrf_t = self.env.c_itrf_gcrf.transpose() * self.igrf.b_itrf_t(&r_itrf);
        self.env.density_kg_m3 = atmosphere::density_kg_m3(r.norm() - EARTH_RADIUS_M)?;
        self.disturbances();
        Ok(())
    }

    /// Gravity gradient, drag and SRP on every body, into the held loads.
    fn disturbances(&mut self) {
        let c_bi = dcm_from_quat(&self.state.q_bi);
        let poses = self.mb.update_poses(&self.state.theta);
        let ambient = Ambient {
            sun_gcrf_m: self.env.sun_gcrf_m,
            illumination: self.env.illumination,
            density_kg_m3: self.env.density_kg_m3,
            drag_coefficient: DRAG_COEFFICIENT,
            mu_m3_s2: EARTH_MU_M3_S2,
        };
        let nj = self.sc.n_joints();
        if self.loads.body_torque_b.len() != nj {
            self.loads.body_torque_b = vec![Vector3::zeros(); nj];
            self.loads.body_force_b = vec![Vector3::zeros(); nj];
        }
        for (k, pose) in poses.bodies.iter().enumerate() {
            let c_kb = pose.c_bk.transpose();
            // Each body's frame origin is its joint point (the bus: its CoM).
            let com_k = c_kb * (pose.com_b_m - pose.joint_b_m);
            let inertia_k = self.sc.bodies[k].inertia_kg_m2;
            let w = body_wrench(
                &BodyState {
                    c_b_gcrf: c_kb * c_bi,
                    r_gcrf_m: self.r_gcrf_m + c_bi.transpose() * pose.com_b_m,
                    v_gcrf_m_s: self.v_gcrf_m_s,
                    com_m: com_k,
                    inertia_kg_m2: &inertia_k,
                    plates: &self.plates[k],
                },
                &ambient,
            );
            let (tau_b, f_b) = (pose.c_bk * w.torque_nm, pose.c_bk * w.force_n);
            if k == 0 {
                self.disturbance_b_nm = tau_b;
                self.loads.force_b = f_b;
            } else {
                self.loads.body_torque_b[k - 1] = tau_b;
                self.loads.body_force_b[k - 1] = f_b;
            }
        }
    }

    /// Sun and Earth directions and the Earth's angular radius, in B.
    pub fn geometry_b(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64) {
        let c_bi = dcm_from_quat(&self.state.q_bi);
        let sun_b = c_bi * (self.env.sun_gcrf_m - self.r_gcrf_m).normalize();
        let moon_b = c_bi * (self.env.moon_gcrf_m - self.r_gcrf_m).normalize();
        let nadir_b = c_bi * (-self.r_gcrf_m.normalize());
        (sun_b, moon_b, nadir_b, (EARTH_RADIUS_M / self.r_gcrf_m.norm()).asin())
    }

    /// Field at the spacecraft in B [T].
    pub fn b_field_b_t(&self) -> Vector3<f64> {
        dcm_from_quat(&self.state.q_bi) * self.env.b_gcrf_t
    }

    /// Advances the multibody over `[t_ns, t_ns + dt_ns]` with the loads set by
    /// the caller (wheel torques, bus torque): the joints first
    /// ([`Joints::plan`], [`Joints::integrate`] against the coupling frozen at
    /// the step's start), then the whole craft with their motion prescribed;
    /// the drives then advance to the step's end.
    pub fn step_dynamics(&mut self, t_ns: i64, dt_ns: i64) -> Result<(), heliotrope_dynamics::DynamicsError> {
        let dt_s = dt_ns as f64 * 1e-9;
        self.joints.plan(t_ns, dt_ns, &mut self.hw.array_drives);
        self.mb.joint_coupling(&self.state, &self.loads, &mut self.joints.coupling)?;
        self.joints.integrate(t_ns, dt_s, &self.sc, &self.hw.array_drives, &self.state.theta, &self.state.theta_dot)?;
        // Every joint's end state is that of its motion (the step takes it as given).
        self.rk.step(&mut self.mb, &self.loads, &self.joints.motions, &mut self.y, dt_s)?;
        self.state.unpack_from(&self.y);
        for ((j, drive), last) in self.hw.array_drives.iter_mut().zip(self.drive_slip.iter_mut()) {
            drive.commit(t_ns + dt_ns, self.state.theta[*j]);
            let slip = drive.slip_full_steps(self.state.theta[*j]);
            self.drive_missed_steps += (slip - *last).unsigned_abs();
            *last = slip;
        }
        Ok(())
    }

    /// Overwrites the attitude (initial conditions) and refreshes the held loads.
    pub fn set_attitude(&mut self, q_bi: nalgebra::Vector4<f64>) {
        self.state.q_bi = q_bi / q_bi.norm();
        self.state.pack(&mut self.y);
        self.disturbances();
    }

    /// Sets every joint angle (at rest) and synchronises the drives to them (initial conditions).
    pub fn set_joint_angles(&mut self, theta_rad: &[f64]) {
        for (j, &theta) in theta_rad.iter().enumerate() {
            self.set_joint(j, theta, 0.0);
        }
        for (j, drive) in self.hw.array_drives.iter_mut() {
            let mode = drive.mode();
            *drive = heliotrope_hw::ArrayDrive::new(drive.spec().clone(), theta_rad[*j]);
            drive.set_mode(mode);
        }
        self.disturbances();
    }

    /// Overwrites joint `j`'s angle and rate.
    pub fn set_joint(&mut self, j: usize, theta_rad: f64, theta_dot_rad_s: f64) {
        let n = self.sc.n_joints();
        self.y[13 + j] = theta_rad;
        self.y[13 + n + j] = theta_dot_rad_s;
        self.state.theta[j] = theta_rad;
        self.state.theta_dot[j] = theta_dot_rad_s;
    }
}
