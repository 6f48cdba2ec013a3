//! The truth side's joints through one base step: compliant stepper drive
//! chains, flexible hinges (joint springs) and free joints sub-stepped
//! against the frozen rest of the craft ([`heliotrope_dynamics::substep`]),
//! kinematic drives on their rate profile.
//!
//! Per joint and step, one of:
//! * **fast**: sub-stepped under its own torques — the drive chain of
//!   [`heliotrope_hw::ArrayDrive::torque_at_smooth`] (magnet and gear,
//!   driver damping, friction, harness) and the joint's spring-damper;
//! * **kinematic**: a `drive_model = "kinematic"` drive, on its smooth
//!   profile (constant acceleration over the step, ending on the profile's state).
//!
//! The sub-steps (linearly implicit trapezoidal rule) resolve the modes that
//! matter for the bus: `omega h / n <= 0.3` (period error under 0.8 %) for a
//! bound on the fastest mode of the joint springs and harnesses (Gershgorin
//! on `S^-1 K`), and a drive chain's own mode too while it rings: within
//! [`CORNER_SETTLE_TIMES`] settling times `8 S / c` (`c` the chain's damping
//! while moving, its least) of a corner of the field's profile (a move's
//! start, the ends of its acceleration phases, its end:
//! [`ArrayDrive::corner_near`]), or while the drive leads its field by more
//! than half its pull-out distance (where the torque-angle curve bends and
//! steps may be missed). The chain's transient carries the drive's reaction
//! on the bus at a move's corners; between them the field's acceleration is
//! constant and the chain follows it quasi-statically. Its mode (tens of
//! rad/s, damped by driver and friction to about 30 % of critical moving,
//! 65 % at rest) is otherwise left to the implicit step, which keeps it
//! bounded and damped; a corner's transient is down to
//! `exp(-4 CORNER_SETTLE_TIMES)` when the resolution stops. The drive's peak
//! torque ([`Joints::drive_torque_peak_nm`]) is taken over the sub-steps' own
//! states, not the trapezoidal predictor's points (which carry `k h` times
//! the chain's velocity, growing with the sub-step).

use heliotrope_dynamics::substep::{FastJoints, JointMotion};
use heliotrope_dynamics::{DynamicsError, JointCoupling};
use heliotrope_hw::{ArrayDrive, DriveModel, FieldSpan};
use heliotrope_model::{Joint, Spacecraft};

/// Largest `omega h` per sub-step for the resolved modes.
pub const OMEGA_H_MAX: f64 = 0.3;
/// Sub-steps per base step at most (validation refuses a joint mode that
/// would need more: [`crate::stiffness`]).
pub const MAX_SUBSTEPS: usize = 2000;
/// A drive's chain mode is resolved while its lead passes this fraction of its pull-out distance.
const NONLINEAR_LEAD: f64 = 0.5;
/// A drive's chain mode is resolved for this many settling times `8 S / c`
/// after each corner of its field's profile (amplitude `e^-6`, 0.25 %, by
/// then; 2, `e^-8`, gave the same 6 h mission within 0.1 % of a fine run's
/// metrics for 12 % more sub-steps, 1 left 1.3 % on the sunlit pointing:
/// validation/mission/README.md).
pub const CORNER_SETTLE_TIMES: f64 = 1.5;

/// `x.round() as i64` for `0 <= x < 2^52` (a sub-step's time into the step
/// [ns]) without libm's `round`: there `x - trunc(x)` is exact, and `round`
/// takes halves away from zero.
#[inline]
fn round_nonneg(x: f64) -> i64 {
    let i = x as i64;
    i + (x - i as f64 >= 0.5) as i64
}

/// How a joint moves through the coming step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointRole {
    Fast,
    /// Constant acceleration [rad/s^2] over the step, ending on the profile's `(theta, theta_dot)`.
    Kinematic { theta_ddot: f64, theta_end: f64, theta_dot_end: f64 },
}

/// A fast joint's own torques: its spring-damper (the joint), and its drive if it has one.
#[derive(Debug, Clone)]
struct FastTorque {
    joint: Joint,
    drive: Option<usize>,
}

/// Per-run state of the joint integration, with preallocated scratch.
#[derive(Debug, Clone)]
pub struct Joints {
    /// Drive index (into the hardware's drive list) of each joint.
    drive_of: Vec<Option<usize>>,
    pub roles: Vec<JointRole>,
    pub coupling: JointCoupling,
    fast: FastJoints,
    fast_idx: Vec<usize>,
    theta_ddot_other: Vec<f64>,
    /// Each fast joint's spring-damper and drive index (fast-joint order), gathered once a step.
    fast_torques: Vec<FastTorque>,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    resolved: Vec<f64>,
    theta0: Vec<f64>,
    theta_dot0: Vec<f64>,
    /// The fast joints' motions, in fast-joint order.
    fast_motions: Vec<JointMotion>,
    /// Every joint's motion over the last step (its acceleration profile and end state).
    pub motions: Vec<JointMotion>,
    /// Each drive's field through the step ([`ArrayDrive::field_through`]).
    fields: Vec<FieldSpan>,
    /// Largest |drive torque| at the sub-steps' states of the last step, per drive [N m].
    pub drive_torque_peak_nm: Vec<f64>,
    /// Base steps and sub-steps since the start.
    pub steps_total: u64,
    pub substeps_total: u64,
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
            coupling: JointCoupling::default(),
            fast: FastJoints::default(),
            fast_idx: Vec::with_capacity(n),
            theta_ddot_other: vec![0.0; n],
            fast_torques: Vec::with_capacity(n),
            stiffness: Vec::with_capacity(n),
            damping: Vec::with_capacity(n),
            resolved: Vec::with_capacity(n),
            theta0: Vec::with_capacity(n),
            theta_dot0: Vec::with_capacity(n),
            fast_motions: vec![JointMotion::default(); n],
            motions: vec![JointMotion::default(); n],
            fields: Vec::with_capacity(drive_joints.len()),
            drive_torque_peak_nm: vec![0.0; drive_joints.len()],
            steps_total: 0,
            substeps_total: 0,
        }
    }

    /// Decides each joint's role for the step `[t_ns, t_ns + dt_ns]`
    /// (kinematic drives advance to both ends).
    pub fn plan(&mut self, t_ns: i64, dt_ns: i64, drives: &mut [(usize, ArrayDrive)]) {
        let dt_s = dt_ns as f64 * 1e-9;
        for j in 0..self.roles.len() {
            self.roles[j] = match self.drive_of[j].map(|d| &mut drives[d].1) {
                Some(drive) if drive.spec().drive_model == DriveModel::Kinematic => {
                    let m0 = drive.rigid_motion(t_ns);
                    let m1 = drive.rigid_motion(t_ns + dt_ns);
                    JointRole::Kinematic { theta_ddot: (m1.theta_dot_rad_s - m0.theta_dot_rad_s) / dt_s, theta_end: m1.theta_rad, theta_dot_end: m1.theta_dot_rad_s }
                }
                _ => JointRole::Fast,
            };
        }
    }

    /// Integrates the fast joints over `dt_s` after [`Self::plan`], with
    /// `self.coupling` computed at the step's start, and fills `self.motions`
    /// for the base step.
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
            }
        }
        self.fast.freeze(&self.coupling, &self.fast_idx, &self.theta_ddot_other)?;
        let t_end_ns = t_ns + (dt_s * 1e9).round() as i64;
        self.fields.clear();
        self.fields.extend(drives.iter().map(|(_, drive)| drive.field_through(t_ns, t_end_ns)));
        // Each fast joint's torque slopes, and the stiffness of the modes to resolve.
        self.stiffness.clear();
        self.damping.clear();
        self.resolved.clear();
        for &j in &self.fast_idx {
            let joint = sc.joint(j + 1);
            let (mut k, mut c, mut resolve) = (joint.stiffness_nm_rad, joint.damping_nm_s_rad, joint.stiffness_nm_rad);
            if let Some(d) = self.drive_of[j] {
                let (drive, spec) = (&drives[d].1, drives[d].1.spec());
                let chain = spec.stiffness_nm_rad();
                k += chain + spec.harness_stiffness_nm_rad;
                c += spec.damping_slope_nm_s_rad(theta_dot[j]);
                resolve += spec.harness_stiffness_nm_rad;
                let s_jj = self.coupling.s[j * self.coupling.h.len() + j];
                // The settling time at the drive's top rate: its chain is least damped moving.
                let settle_ns = (CORNER_SETTLE_TIMES * drive.settle_time_moving_s(s_jj) * 1e9) as i64;
                let after_end = drive.idle_since_ns().is_some_and(|t| t_ns - t < settle_ns);
                let span = &self.fields[d];
                if after_end || drive.corner_near_in(span, t_ns, settle_ns, t_end_ns) || drive.lead_fraction_in(span, t_ns, theta[j]) > NONLINEAR_LEAD {
                    resolve += chain;
                }
            }
            self.stiffness.push(k);
            self.damping.push(c);
            self.resolved.push(resolve);
        }
        let m_inv = self.fast.inertia_inverse();
        let nf = self.fast_idx.len();
        let omega_max = (0..nf).map(|a| (0..nf).map(|b| m_inv[a * nf + b].abs() * self.resolved[b]).sum::<f64>().sqrt()).fold(0.0, f64::max);
        let substeps = ((omega_max * dt_s / OMEGA_H_MAX).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        self.steps_total += 1;
        self.substeps_total += substeps as u64;
        for p in self.drive_torque_peak_nm.iter_mut() {
            *p = 0.0;
        }
        let all_held = self.fields.iter().all(FieldSpan::is_held);
        self.fast_torques.clear();
        self.fast_torques.extend(self.fast_idx.iter().map(|&j| FastTorque { joint: sc.joint(j + 1).clone(), drive: self.drive_of[j] }));
        let (fast_torques, fields, peaks) = (&self.fast_torques, &mut self.fields, &mut self.drive_torque_peak_nm);
        let mut torque = |t: f64, th: &[f64], thd: &[f64], out: &mut [f64], own: bool| {
            let at_ns = if all_held { t_ns } else { t_ns + round_nonneg(t * 1e9) };
            for (((ft, &q), &qd), o) in fast_torques.iter().zip(th).zip(thd).zip(out.iter_mut()) {
                let mut tau = ft.joint.spring_torque_nm(q, qd);
                if let Some(d) = ft.drive {
                    let td = drives[d].1.torque_in(&mut fields[d], at_ns, q, qd);
                    if own {
                        peaks[d] = peaks[d].max(td.abs());
                    }
                    tau += td;
                }
                *o = tau;
            }
        };
        self.fast.integrate(&self.theta0, &self.theta_dot0, dt_s, substeps, &self.stiffness, &self.damping, &mut torque, &mut self.fast_motions[..nf])?;
        for (j, role) in self.roles.iter().enumerate() {
            if let JointRole::Kinematic { theta_ddot, theta_end, theta_dot_end } = *role {
                self.motions[j] = JointMotion { theta_rad: theta_end, theta_dot_rad_s: theta_dot_end, a: theta_ddot, b: 0.0 };
            }
        }
        for (a, &j) in self.fast_idx.iter().enumerate() {
            self.motions[j] = self.fast_motions[a];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::round_nonneg;

    #[test]
    fn round_nonneg_is_round() {
        let mut x: u64 = 13;
        let mut cases = vec![0.0, 0.5, 1.5, 2.5, 0.49999999999999994, 1e8 - 0.5, 4503599627370495.5, 4503599627370495.0];
        for _ in 0..100_000 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            cases.push(u * 1e8);
            cases.push((u * 2e8).round() * 0.5);
        }
        for c in cases {
            assert_eq!(round_nonneg(c), c.round() as i64, "{c}");
        }
    }
}
