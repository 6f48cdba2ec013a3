//! The actuate stage: the flight software's latest commands through the
//! actuator models into the truth loads for the coming step.

use heliotrope_fsw::flight::FswOutput;
use nalgebra::Vector3;

use crate::faults::Faults;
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

    /// Latches a flight-software output at `t_ns`; array commands go to the
    /// drives at once (`fsw_joint_of` maps each truth joint to the flight software's).
    pub fn latch(&mut self, t_ns: i64, out: &FswOutput, fsw_joint_of: &[Option<usize>], truth: &mut Truth) {
        self.wheel_torque_nm.copy_from_slice(&out.wheel_torque_nm);
        self.mtq_dipole_b_am2 = out.mtq_dipole_b_am2;
        for (j, drive) in truth.hw.array_drives.iter_mut() {
            let Some(f) = fsw_joint_of[*j] else { continue };
            let cmd = out.array[f];
            if cmd.issued && drive.command_angle(t_ns, cmd.target_rad) {
                self.array_steps += 1;
            }
        }
    }
}

/// Sets the truth loads for the step from `t_ns`: wheel motor torques (a
/// failed wheel's motor gives none) and the magnetorquer plus disturbance
/// torque on the bus (`b_b_t` the field in B). The drives act on their
/// joints inside the dynamics step; their `faults` strike here when due.
pub fn actuate(t_ns: i64, cmd: &Commands, b_b_t: &Vector3<f64>, faults: &mut Faults, truth: &mut Truth) {
    faults.strike_drives(t_ns, truth);
    let hw = &mut truth.hw;
    for (w, rw) in hw.reaction_wheels.iter_mut().enumerate() {
        let command = if faults.wheel_failed(w, t_ns) { 0.0 } else { cmd.wheel_torque_nm[w] };
        truth.loads.wheel_torque[w] = rw.update(t_ns, command, truth.state.wheel_speed[w]).total_nm;
    }
    let mtq_torque = match hw.magnetorquers.as_mut() {
        Some(q) => {
            q.command(&cmd.mtq_dipole_b_am2);
            q.torque_b(b_b_t)
        }
        None => Vector3::zeros(),
    };
    truth.loads.torque_b = truth.disturbance_b_nm + mtq_torque;
}
