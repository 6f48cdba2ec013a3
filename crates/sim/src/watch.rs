//! The run watching its own state: once per dynamics step the truth state
//! (attitude, body rate, joints, wheels, orbit) and the flight software's
//! estimate are checked against physical bounds, so a diverged integration
//! stops with a [`Divergence`] (time, which state, likely cause) instead of
//! finishing with metrics of 1e29 deg/s or NaN.
//!
//! Bounds and their reasons:
//! * every state finite;
//! * body rate and joint rates below [`MAX_BODY_RATE_DEG_S`]: no small
//!   spacecraft's structure, arrays or actuators survive 1000 deg/s
//!   (agile buses slew at a few deg/s, tip-off rates are tens of deg/s);
//! * wheel speeds within [`WHEEL_OVERSPEED_FACTOR`] times their speed limit:
//!   the drive gives no torque beyond the limit and bus motion moves the
//!   relative speed by a few rad/s, so only a diverged integration reaches
//!   twice the limit (beyond a rotor's burst margin);
//! * the orbit radius above the Earth's surface.

use heliotrope_env::orbit::EARTH_RADIUS_M;
use heliotrope_fsw::Telemetry as FswTelemetry;

use crate::truth::Truth;

/// Largest body or joint rate a run may reach [deg/s].
pub const MAX_BODY_RATE_DEG_S: f64 = 1000.0;
/// Largest wheel speed, as a multiple of the wheel's speed limit.
pub const WHEEL_OVERSPEED_FACTOR: f64 = 2.0;

/// Why and when a run stopped as diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Simulated time of the check that failed [s].
    pub t_s: f64,
    /// The state that left its bounds (`body rate`, `wheel 'rw1' speed`, ...).
    pub state: String,
    /// Its value, in the unit the message names.
    pub value: f64,
    /// The bound it crossed and the likely cause.
    pub cause: String,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the run diverged at t = {} s: {} = {} ({})", self.t_s, self.state, self.value, self.cause)
    }
}

const DYNAMICS_CAUSE: &str = "likely a mode faster than the dynamics step (wheel friction or spin inertia against rates.dynamics_hz), control gains too high for rates.fsw_hz, or disturbance torques beyond what the wheels can hold (plate areas and offsets, residual dipole)";

/// The checker, with each wheel's speed bound.
#[derive(Debug, Clone)]
pub struct Watch {
    wheel_names: Vec<String>,
    max_wheel_rad_s: Vec<f64>,
}

impl Watch {
    pub fn new(truth: &Truth) -> Self {
        Watch {
            wheel_names: truth.sc.wheels.iter().map(|w| w.name.clone()).collect(),
            max_wheel_rad_s: truth.hw.reaction_wheels.iter().map(|w| WHEEL_OVERSPEED_FACTOR * w.max_speed_rad_s()).collect(),
        }
    }

    /// Checks the truth state and the flight software's output at `t_ns`.
    pub fn check(&self, t_ns: i64, truth: &Truth, fsw: &FswTelemetry) -> Result<(), Divergence> {
        let stop = |state: String, value: f64, cause: String| Err(Divergence { t_s: t_ns as f64 * 1e-9, state, value, cause });
        let s = &truth.state;
        if let Some(x) = s.q_bi.iter().chain(s.omega_b.iter()).find(|x| !x.is_finite()) {
            return stop("attitude or body rate".into(), *x, format!("non-finite; {DYNAMICS_CAUSE}"));
        }
        let rate = s.omega_b.norm().to_degrees();
        if rate > MAX_BODY_RATE_DEG_S {
            return stop("body rate [deg/s]".into(), rate, format!("above {MAX_BODY_RATE_DEG_S} deg/s, beyond any small spacecraft; {DYNAMICS_CAUSE}"));
        }
        for (j, (th, thd)) in s.theta.iter().zip(&s.theta_dot).enumerate() {
            if !th.is_finite() || !(thd.abs().to_degrees() <= MAX_BODY_RATE_DEG_S) {
                return stop(format!("joint {j} rate [deg/s]"), thd.to_degrees(), format!("non-finite or above {MAX_BODY_RATE_DEG_S} deg/s; {DYNAMICS_CAUSE}"));
            }
        }
        for (w, (speed, max)) in s.wheel_speed.iter().zip(&self.max_wheel_rad_s).enumerate() {
            if !(speed.abs() <= *max) {
                let cause = format!("beyond {WHEEL_OVERSPEED_FACTOR} x the wheel's speed limit, which its drive cannot push it past; likely wheel friction or spin inertia too small for rates.dynamics_hz");
                return stop(format!("wheel '{}' speed [rad/s]", self.wheel_names[w]), *speed, cause);
            }
        }
        let r = truth.r_gcrf_m.norm();
        if !(r > EARTH_RADIUS_M) {
            return stop("orbit radius [m]".into(), r, "non-finite or below the Earth's surface: the orbit decayed".into());
        }
        let estimate = fsw.q_bi_est.iter().chain(fsw.attitude_3sigma_b_rad.iter()).chain(fsw.wheel_momentum_b_nms.iter()).chain(fsw.torque_cmd_b_nm.iter()).chain(fsw.mtq_torque_b_nm.iter());
        if let Some(x) = estimate.copied().find(|x| !x.is_finite()) {
            return stop("flight-software estimate or command".into(), x, "non-finite: the attitude filter or the control law diverged (check [fsw.nav] noise settings against the sensors)".into());
        }
        Ok(())
    }
}

/// A dynamics step that failed from a state that passed [`Watch::check`]:
/// the mass matrix was positive definite at the start (preflight), so its
/// failure within the step means the state left the finite range there.
pub fn integration_failed(t_ns: i64, truth: &Truth, e: &heliotrope_dynamics::DynamicsError) -> Divergence {
    Divergence {
        t_s: t_ns as f64 * 1e-9,
        state: "body rate at the step's start [deg/s]".into(),
        value: truth.state.omega_b.norm().to_degrees(),
        cause: format!("the dynamics step failed ({e}); {DYNAMICS_CAUSE}"),
    }
}

/// The first non-finite summary metric, as a divergence at `t_s` (metrics
/// that are undefined for the run, such as a pointing error without any
/// payload operation, are NaN and allowed).
pub fn check_summary(t_s: f64, summary: &[(&'static str, f64)]) -> Result<(), Divergence> {
    match summary.iter().find(|(_, v)| v.is_infinite()) {
        Some((k, v)) => Err(Divergence { t_s, state: format!("summary metric {k}"), value: *v, cause: "infinite: a model overflowed".into() }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_infinite_metric_is_a_divergence_and_nan_is_undefined() {
        assert!(check_summary(1.0, &[("a", 1.0), ("b", f64::NAN)]).is_ok());
        let d = check_summary(2.0, &[("a", 1.0), ("energy_generated_wh", f64::INFINITY)]).unwrap_err();
        assert_eq!(d.state, "summary metric energy_generated_wh");
        assert!(d.to_string().starts_with("the run diverged at t = 2 s"));
    }
}
