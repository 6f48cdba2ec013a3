//! The truth side's joints through one base step: compliant stepper drive
//! chains, flexible hinges (joint springs) and free joints sub-stepped
//! against the frozen rest of the craft ([`heliotrope_dynamics::substep`]),
//! kinematic drives on their rate profile, and settled drives held.
//!
//! Per joint and step, one of:
//! * **fast**: sub-stepped under its own torques — the drive chain of
//!   [`heliotrope_hw::ArrayDrive::torque_at`] (magnet and gear, driver
//!   damping, friction, harness) and the joint's spring-damper;
//! * **kinematic**: a `drive_model = "kinematic"` drive, on its smooth
//!   profile (constant acceleration over the step, snapped to the profile);
//! * **held**: a compliant drive at rest that has settled (no move for its
//!   settling time `8 S / c`, rate below [`HOLD_RATE_RAD_S`]) is held at its
//!   angle while the torque it takes stays below [`HOLD_TORQUE_FRACTION`] of
//!   its holding torque: the holding mode (tens of rad/s) is then not
//!   excited, and resolving it would cost sub-steps for nothing; the joint's
//!   residual rate is stopped as an inelastic catch (the bus and wheel rates
//!   take up its momentum: [`Joints::catch_impulse_b`]). A move, or a load
//!   approaching pull-out, releases it. Physically the output's Coulomb
//!   friction and the magnet's stiffness hold it: the panel's ringing puts
//!   hundredths of a newton metre through it, the holding mode's deflection
//!   under that is a few microradians.
//!
//! The number of sub-steps is chosen each step from a bound on the fastest
//! mode of the frozen sub-system (Gershgorin on `S^-1 K` and `S^-1 C` with
//! each joint's own stiffness and damping slope): `omega h / n <= 0.5` (RK4
//! then loses under 2e-4 of an oscillation's amplitude per sub-step, far
//! below the 1 % of critical damping of a panel mode).

use heliotrope_dynamics::substep::{FastJoints, JointMotion};
use heliotrope_dynamics::{DynamicsError, JointCoupling};
use heliotrope_hw::{ArrayDrive, DriveMode, DriveModel};
use heliotrope_model::Spacecraft;

/// A held drive is released when the torque it takes reaches this fraction of its holding torque.
pub const HOLD_TORQUE_FRACTION: f64 = 0.5;
/// A drive is held only once its joint rate is below this [rad/s] (0.06 deg/s).
pub const HOLD_RATE_RAD_S: f64 = 1e-3;
/// Largest `omega h` per sub-step.
pub const OMEGA_H_MAX: f64 = 0.5;
/// Sub-steps per base step at most (validation refuses a joint mode that
/// would need more: [`crate::stiffness`]).
pub const MAX_SUBSTEPS: usize = 2000;

/// How a joint moves through the coming step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointRole {
    Fast,
    /// Prescribed constant acceleration [rad/s^2], then snapped to `(theta, theta_dot)`.
    Kinematic { theta_ddot: f64, theta_end: f64, theta_dot_end: f64 },
    Held,
}

/// Per-run state of the joint integration, with preallocated scratch.
#[derive(Debug, Clone)]
pub struct Joints {
    /// Drive index (into the hardware's drive list) of each joint.
    drive_of: Vec<Option<usize>>,
    pub roles: Vec<JointRole>,
    held: Vec<bool>,
    /// Joints held from this step on (their rate is caught).
    pub newly_held: Vec<bool>,
    pub coupling: JointCoupling,
    fast: FastJoints,
    fast_idx: Vec<usize>,
    theta_ddot_other: Vec<f64>,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    theta0: Vec<f64>,
    theta_dot0: Vec<f64>,
    motions: Vec<JointMotion>,
    pub profile: Vec<Option<(f64, f64)>>,
    /// Largest |drive torque| over the sub-steps of the last step, per drive [N m].
    pub drive_torque_peak_nm: Vec<f64>,
    /// Sub-steps taken in the last step.
    pub substeps: usize,
    /// Base steps and sub-steps since the start, and base steps each joint was held.
    pub steps_total: u64,
    pub substeps_total: u64,
    pub held_steps: Vec<u64>,
}

impl Joints {
    /// For `sc` with drives on joints `drive_joints` (hardware drive order).
    pub fn new(sc: &Spacecraft, drive_joints: &[usize]) -> Self {
        let n = sc.n_joints();
        let mut drive_of = vec![None; n];
        for (d, &j) in drive_joints.iter().enumerate() {
            drive_of[j] = Some(d);
        }
        Joints {
            drive_of,
            roles: vec![JointRole::Fast; n],
            held: vec![false; n],
            newly_held: vec![false; n],
            coupling: JointCoupling::default(),
            fast: FastJoints::default(),
            fast_idx: Vec::with_capacity(n),
            theta_ddot_other: vec![0.0; n],
            stiffness: Vec::with_capacity(n),
            damping: Vec::with_capacity(n),
            theta0: Vec::with_capacity(n),
            theta_dot0: Vec::with_capacity(n),
            motions: vec![JointMotion::default(); n],
            profile: vec![None; n],
            drive_torque_peak_nm: vec![0.0; drive_joints.len()],
            substeps: 0,
            steps_total: 0,
            substeps_total: 0,
            held_steps: vec![0; n],
        }
    }

    /// Decides each joint's role for the step `[t_ns, t_ns + dt_ns]` (kinematic
    /// drives advance to both ends). `theta_dot` are the joint rates now.
    pub fn plan(&mut self, t_ns: i64, dt_ns: i64, drives: &mut [(usize, ArrayDrive)], theta_dot: &[f64]) {
        let dt_s = dt_ns as f64 * 1e-9;
        for j in 0..self.roles.len() {
            self.roles[j] = match self.drive_of[j].map(|d| &mut drives[d].1) {
                Some(drive) if drive.spec().drive_model == DriveModel::Kinematic => {
                    let m0 = drive.rigid_motion(t_ns);
                    let m1 = drive.rigid_motion(t_ns + dt_ns);
                    JointRole::Kinematic { theta_ddot: (m1.theta_dot_rad_s - m0.theta_dot_rad_s) / dt_s, theta_end: m1.theta_rad, theta_dot_end: m1.theta_dot_rad_s }
                }
                Some(drive) => {
                    self.newly_held[j] = false;
                    if self.held[j] && drive.is_moving() {
                        self.held[j] = false;
                    }
                    if !self.held[j] && drive.mode() != DriveMode::Unpowered && theta_dot[j].abs() < HOLD_RATE_RAD_S {
                        let settle_ns = (drive.settle_time_s(self.inertia(j).unwrap_or(0.0)) * 1e9) as i64;
                        self.held[j] = drive.idle_since_ns().map_or(!drive.is_moving(), |t| t_ns - t >= settle_ns);
                        self.newly_held[j] = self.held[j];
                    }
                    if self.held[j] {
                        JointRole::Held
                    } else {
                        JointRole::Fast
                    }
                }
                None => JointRole::Fast,
            };
        }
    }

    /// The bus rate change that stops joint `j` moving at `theta_dot_rad_s`
    /// with the system's momentum kept (an impulse in the joint alone):
    /// `K_ww d_omega = K_wj theta_dot`, from the coupling at the step's start;
    /// the wheels' relative rates change by `-e . d_omega` [rad/s].
    pub fn catch_impulse_b(&self, j: usize, theta_dot_rad_s: f64) -> nalgebra::Vector3<f64> {
        self.coupling.x[j] * theta_dot_rad_s
    }

    /// The frozen inertia of joint `j` with the bus free, once a coupling is known [kg m^2].
    fn inertia(&self, j: usize) -> Option<f64> {
        let n = self.coupling.h.len();
        (n > j).then(|| self.coupling.s[j * n + j])
    }

    /// Integrates the fast joints over `dt_s` after [`Self::plan`], with
    /// `self.coupling` computed at the step's start. Fills `self.profile`
    /// for the base step and returns each joint's angle and rate at its end.
    pub fn integrate(&mut self, t_ns: i64, dt_s: f64, sc: &Spacecraft, drives: &[(usize, ArrayDrive)], theta: &[f64], theta_dot: &[f64]) -> Result<(), DynamicsError> {
        self.fast_idx.clear();
        self.theta0.clear();
        self.theta_dot0.clear();
        for (j, role) in self.roles.iter().enumerate() {
            match *role {
                JointRole::Fast => {
                    self.fast_idx.push(j);
                    self.theta0.push(theta[j]);
                    self.theta_dot0.push(theta_dot[j]);
                }
                JointRole::Kinematic { theta_ddot, .. } => self.theta_ddot_other[j] = theta_ddot,
                JointRole::Held => self.theta_ddot_other[j] = 0.0,
            }
        }
        self.fast.freeze(&self.coupling, &self.fast_idx, &self.theta_ddot_other)?;
        // Sub-steps from a bound on the fastest mode of the frozen sub-system
        // `M q'' = -K q - C q'` (K, C diagonal: each joint's own stiffness and
        // damping slope): Gershgorin on M^-1 K and M^-1 C.
        self.stiffness.clear();
        self.damping.clear();
        for &j in &self.fast_idx {
            let joint = sc.joint(j + 1);
            let (mut k, mut c) = (joint.stiffness_nm_rad, joint.damping_nm_s_rad);
            if let Some(d) = self.drive_of[j] {
                let spec = drives[d].1.spec();
                k += spec.stiffness_nm_rad() + spec.harness_stiffness_nm_rad;
                c += spec.damping_slope_nm_s_rad(theta_dot[j]);
            }
            self.stiffness.push(k);
            self.damping.push(c);
        }
        let m_inv = self.fast.inertia_inverse();
        let nf = self.fast_idx.len();
        let row_bound = |g: &[f64], a: usize| (0..nf).map(|b| m_inv[a * nf + b].abs() * g[b]).sum::<f64>();
        let rate_max = (0..nf).map(|a| row_bound(&self.stiffness, a).sqrt().max(row_bound(&self.damping, a))).fold(0.0, f64::max);
        self.substeps = ((rate_max * dt_s / OMEGA_H_MAX).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        self.steps_total += 1;
        self.substeps_total += self.substeps as u64;
        for (h, r) in self.held_steps.iter_mut().zip(&self.roles) {
            *h += u64::from(*r == JointRole::Held);
        }
        for p in self.drive_torque_peak_nm.iter_mut() {
            *p = 0.0;
        }
        let (fast_idx, drive_of, peaks) = (&self.fast_idx, &self.drive_of, &mut self.drive_torque_peak_nm);
        let mut torque = |t: f64, th: &[f64], thd: &[f64], out: &mut [f64]| {
            let t_at = t_ns + (t * 1e9).round() as i64;
            for (a, &j) in fast_idx.iter().enumerate() {
                let mut tau = sc.joint(j + 1).spring_torque_nm(th[a], thd[a]);
                if let Some(d) = drive_of[j] {
                    let td = drives[d].1.torque_at_smooth(t_at, th[a], thd[a]);
                    peaks[d] = peaks[d].max(td.abs());
                    tau += td;
                }
                out[a] = tau;
            }
        };
        self.fast.integrate(&self.theta0, &self.theta_dot0, dt_s, self.substeps, &mut torque, &mut self.motions[..nf]);
        for (j, role) in self.roles.iter().enumerate() {
            self.profile[j] = match *role {
                JointRole::Fast => None,
                JointRole::Kinematic { theta_ddot, .. } => Some((theta_ddot, 0.0)),
                JointRole::Held => Some((0.0, 0.0)),
            };
        }
        for (a, &j) in self.fast_idx.iter().enumerate() {
            self.profile[j] = Some((self.motions[a].a, self.motions[a].b));
        }
        // Held drives: the torque they take, from the coupling and the mean accelerations.
        let n = self.coupling.h.len();
        for (j, role) in self.roles.iter().enumerate() {
            if *role != JointRole::Held {
                continue;
            }
            let mean_acc = |i: usize| match self.profile[i] {
                Some((a, b)) => a + 0.5 * b * dt_s,
                None => 0.0,
            };
            let required = (0..n).map(|i| self.coupling.s[j * n + i] * mean_acc(i)).sum::<f64>() - self.coupling.h[j] - sc.joint(j + 1).spring_torque_nm(theta[j], 0.0);
            if let Some(d) = self.drive_of[j] {
                let spec = drives[d].1.spec();
                let harness = -spec.harness_stiffness_nm_rad * (theta[j] - spec.harness_rest_deg.to_radians());
                let drive = required - harness;
                self.drive_torque_peak_nm[d] = drive.abs();
                if drive.abs() > HOLD_TORQUE_FRACTION * spec.holding_torque_nm {
                    self.held[j] = false;
                }
            }
        }
        Ok(())
    }

    /// The angle and rate of joint `j` at the end of the step: the fast
    /// solution or the kinematic profile; `None` for a held joint (it keeps its angle, at rest).
    pub fn end_state(&self, j: usize) -> Option<(f64, f64)> {
        match self.roles[j] {
            JointRole::Fast => self.fast_idx.iter().position(|&i| i == j).map(|a| (self.motions[a].theta_rad, self.motions[a].theta_dot_rad_s)),
            JointRole::Kinematic { theta_end, theta_dot_end, .. } => Some((theta_end, theta_dot_end)),
            JointRole::Held => None,
        }
    }
}
