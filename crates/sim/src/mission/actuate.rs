//! The actuate stage: the flight software's latest commands through the
//! actuator models into the truth loads for the coming step.

use heliotrope_fsw::flight::FswOutput;
use nalgebra::Vector3;

use crate::truth::Truth;

/// The commands held between flight-software cycles.
#[derive(Debug, Clone)]
pub struct Commands {
    /// Rotor torques, wheel order [N m].
    pub wheel_torque_nm: Vec<f64>,
    /// Magnetorquer dipole, B [A m^2].
    pub mtq_dipole_b_am2: Vector3<f64>,
    /// Drive step commands accepted since the start.
    pub array_steps: u64,
}

impl Commands {
    pub fn new(n_wheels: usize) -> Self {
        Commands { wheel_torque_nm: vec![0.0; n_wheels], mtq_dipole_b_am2: Vector3::zeros(), array_steps: 0 }
    }

    /// Latches a flight-software output at `t_ns`; array commands go to the drives at once.
    pub fn latch(&mut self, t_ns: i64, out: &FswOutput, truth: &mut Truth) {
        self.wheel_torque_nm.copy_from_slice(&out.wheel_torque_nm);
        self.mtq_dipole_b_am2 = out.mtq_dipole_b_am2;
        for (j, drive) in truth.hw.array_drives.iter_mut() {
            let cmd = out.array[*j];
            if cmd.issued && drive.command_angle(t_ns, cmd.target_rad) {
                self.array_steps += 1;
            }
        }
    }
}

/// Stiff drives' joint motion at the end of the coming step, to snap to after it.
pub type Snaps = Vec<(usize, f64, f64)>;

/// Sets the truth loads for the step `[t_ns, t_ns + dt_ns]`: wheel motor
/// torques, magnetorquer plus disturbance torque on the bus (`b_b_t` the
/// field in B), and the stiff drives' prescribed joint accelerations; fills
/// `snaps` with each driven joint's angle and rate at the step's end.
pub fn actuate(t_ns: i64, dt_ns: i64, cmd: &Commands, b_b_t: &Vector3<f64>, truth: &mut Truth, snaps: &mut Snaps) {
    let hw = &mut truth.hw;
    for (w, rw) in hw.reaction_wheels.iter_mut().enumerate() {
        truth.loads.wheel_torque[w] = rw.update(t_ns, cmd.wheel_torque_nm[w], truth.state.wheel_speed[w]).total_nm;
    }
    let mtq_torque = match hw.magnetorquers.as_mut() {
        Some(q) => {
            q.command(&cmd.mtq_dipole_b_am2);
            q.torque_b(b_b_t)
        }
        None => Vector3::zeros(),
    };
    truth.loads.torque_b = truth.disturbance_b_nm + mtq_torque;
    let dt_s = dt_ns as f64 * 1e-9;
    snaps.clear();
    for (j, drive) in hw.array_drives.iter_mut() {
        let m0 = drive.rigid_motion(t_ns);
        let m1 = drive.rigid_motion(t_ns + dt_ns);
        truth.loads.prescribed_theta_ddot[*j] = Some((m1.theta_dot_rad_s - m0.theta_dot_rad_s) / dt_s);
        snaps.push((*j, m1.theta_rad, m1.theta_dot_rad_s));
    }
}
