//! Reaction-wheel drive electronics and bearing friction.
//!
//! Per call (at the dynamics rate, torque held constant until the next call):
//! 1. the torque command is clipped to `+-max_torque_nm` and quantised to
//!    `command_lsb_nm`;
//! 2. the motor torque follows the previous command through a first-order
//!    lag `motor_time_constant_s` (exact exponential update over the elapsed time);
//! 3. speed limit: at `|omega| >= omega_max` the drive gives no torque that
//!    would increase `|omega|` (back-EMF / firmware limit), so the speed
//!    settles at the limit minus what friction takes;
//! 4. friction `-(c omega + T_c tanh(omega / omega_s))` (viscous plus
//!    Coulomb, smoothed over `coulomb_smoothing_rad_s` so the constant-load
//!    integrator sees no discontinuity at zero speed).
//!
//! The net torque goes into `Loads::wheel_torque` (on the rotor, reaction on the bus).

use heliotrope_model::config::{Fields, Problems};

use crate::spec::{self, Range};

/// Wheel drive parameters; `name` is the spacecraft model's wheel name.
/// Defaults are 20-100 mNms microsatellite-wheel class: 20 mN m, 6000 rpm,
/// 0.1 mN m Coulomb and 1e-7 N m s viscous friction, 12-bit torque command,
/// 20 ms motor lag.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelSpec {
    pub name: String,
    /// Motor torque limit [N m] (default 0.02).
    pub max_torque_nm: f64,
    /// Speed limit relative to the bus [rpm] (default 6000).
    pub max_speed_rpm: f64,
    /// Optional momentum limit [N m s]; with the rotor inertia it gives a
    /// second speed limit, the lower one applies.
    pub max_momentum_nms: Option<f64>,
    /// Viscous friction coefficient [N m s/rad] (default 1e-7).
    pub viscous_friction_nm_s_rad: f64,
    /// Coulomb friction [N m] (default 1e-4).
    pub coulomb_friction_nm: f64,
    /// Speed over which Coulomb friction reaches 76 % (tanh 1) [rad/s] (default 0.05).
    pub coulomb_smoothing_rad_s: f64,
    /// Command quantisation [N m]; 0 disables (default 1e-5).
    pub command_lsb_nm: f64,
    /// Motor torque lag time constant [s]; 0 is instantaneous (default 0.02).
    pub motor_time_constant_s: f64,
}

impl Default for WheelSpec {
    fn default() -> Self {
        WheelSpec {
            name: String::new(),
            max_torque_nm: 0.02,
            max_speed_rpm: 6000.0,
            max_momentum_nms: None,
            viscous_friction_nm_s_rad: 1e-7,
            coulomb_friction_nm: 1e-4,
            coulomb_smoothing_rad_s: 0.05,
            command_lsb_nm: 1e-5,
            motor_time_constant_s: 0.02,
        }
    }
}

impl WheelSpec {
    pub fn read(t: &mut Fields<'_>, errs: &mut Problems) -> Self {
        let d = WheelSpec::default();
        WheelSpec {
            name: t.name("name", errs).unwrap_or_default().to_string(),
            max_torque_nm: spec::num(t, "max_torque_nm", d.max_torque_nm, Range::Positive, errs),
            // 1e6 rpm is ten times the fastest flywheels.
            max_speed_rpm: spec::num(t, "max_speed_rpm", d.max_speed_rpm, Range::PositiveAtMost(1e6), errs),
            max_momentum_nms: t.opt_f64("max_momentum_nms", errs).filter(|h| {
                let ok = *h > 0.0;
                if !ok {
                    errs.push(t.key_path("max_momentum_nms"), format!("must be > 0, found {h}"));
                }
                ok
            }),
            viscous_friction_nm_s_rad: spec::num(t, "viscous_friction_nm_s_rad", d.viscous_friction_nm_s_rad, Range::NonNegative, errs),
            coulomb_friction_nm: spec::num(t, "coulomb_friction_nm", d.coulomb_friction_nm, Range::NonNegative, errs),
            coulomb_smoothing_rad_s: spec::num(t, "coulomb_smoothing_rad_s", d.coulomb_smoothing_rad_s, Range::Positive, errs),
            command_lsb_nm: spec::num(t, "command_lsb_nm", d.command_lsb_nm, Range::NonNegative, errs),
            motor_time_constant_s: spec::num(t, "motor_time_constant_s", d.motor_time_constant_s, Range::NonNegative, errs),
        }
    }
}

/// One evaluation of the wheel drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelTorque {
    /// Motor torque to hold over the coming interval [N m]: the mean of the
    /// lagged motor torque under the new command over an interval as long as
    /// the previous one (a zero-order hold that keeps the lag's timing), after
    /// the speed limit.
    pub motor_nm: f64,
    /// The lagged motor torque at the call time [N m].
    pub motor_state_nm: f64,
    /// Friction torque on the rotor [N m].
    pub friction_nm: f64,
    /// `motor_nm + friction_nm`: the value for `Loads::wheel_torque`.
    pub total_nm: f64,
}

#[derive(Debug, Clone)]
pub struct ReactionWheel {
    spec: WheelSpec,
    max_speed_rad_s: f64,
    motor_nm: f64,
    held_command_nm: f64,
    last_t_ns: Option<i64>,
    /// Length of the previous call interval [s] (the assumed next one).
    last_dt_s: f64,
}

impl ReactionWheel {
    /// `spin_inertia_kg_m2`: the rotor's spin inertia from the spacecraft model.
    pub fn new(spec: WheelSpec, spin_inertia_kg_m2: f64) -> Self {
        let w_speed = spec.max_speed_rpm * std::f64::consts::TAU / 60.0;
        let w_mom = spec.max_momentum_nms.map_or(f64::INFINITY, |h| h / spin_inertia_kg_m2);
        ReactionWheel { max_speed_rad_s: w_speed.min(w_mom), motor_nm: 0.0, held_command_nm: 0.0, last_t_ns: None, last_dt_s: 0.0, spec }
    }

    pub fn spec(&self) -> &WheelSpec {
        &self.spec
    }

    /// The effective speed limit [rad/s].
    pub fn max_speed_rad_s(&self) -> f64 {
        self.max_speed_rad_s
    }

    /// The command as the electronics apply it (clipped, quantised).
    pub fn quantise(&self, command_nm: f64) -> f64 {
        let c = command_nm.clamp(-self.spec.max_torque_nm, self.spec.max_torque_nm);
        let q = self.spec.command_lsb_nm;
        if q > 0.0 {
            ((c / q).round() * q).clamp(-self.spec.max_torque_nm, self.spec.max_torque_nm)
        } else {
            c
        }
    }

    /// Friction torque on the rotor at relative speed `omega` [N m].
    pub fn friction_nm(&self, omega_rad_s: f64) -> f64 {
        -(self.spec.viscous_friction_nm_s_rad * omega_rad_s + self.spec.coulomb_friction_nm * crate::smooth_sign(omega_rad_s / self.spec.coulomb_smoothing_rad_s))
    }

    /// Advances the motor lag to `t_ns` under the previously held command,
    /// then latches `command_nm` and returns the torques for the coming
    /// interval. Returning the lagged state at `t_ns` instead would delay every
    /// command by a whole call period (0.1 s at 10 Hz against a 20 ms lag).
    pub fn update(&mut self, t_ns: i64, command_nm: f64, wheel_speed_rad_s: f64) -> WheelTorque {
        let dt = spec::ns_to_s(self.last_t_ns.map_or(0, |l| (t_ns - l).max(0)));
        self.last_t_ns = Some(t_ns);
        if dt > 0.0 {
            self.last_dt_s = dt;
        }
        let tau = self.spec.motor_time_constant_s;
        let decay = if tau > 0.0 { (-dt / tau).exp() } else { 0.0 };
        if tau > 0.0 {
            self.motor_nm += (self.held_command_nm - self.motor_nm) * (1.0 - decay);
        }
        let command = self.quantise(command_nm);
        self.held_command_nm = command;
        let mean = if tau <= 0.0 {
            self.motor_nm = command;
            command
        } else if self.last_dt_s > 0.0 {
            // (1/h) \int_0^h [c + (m - c) e^{-t/tau}] dt
            let h = self.last_dt_s;
            // h is this call's interval dt, unless dt is zero (h is then the last non-zero one).
            let decay_h = if h == dt { decay } else { (-h / tau).exp() };
            command + (self.motor_nm - command) * tau / h * (1.0 - decay_h)
        } else {
            self.motor_nm
        };
        let w = wheel_speed_rad_s;
        let motor = if w.abs() >= self.max_speed_rad_s && mean * w > 0.0 { 0.0 } else { mean };
        let friction = self.friction_nm(w);
        WheelTorque { motor_nm: motor, motor_state_nm: self.motor_nm, friction_nm: friction, total_nm: motor + friction }
    }
}
