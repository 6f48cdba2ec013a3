//! Numerical stiffness, checked at validation: every time constant and mode
//! of the models against the step that advances it, with the limit in the
//! message.
//!
//! A [`Mode`] names the field that sets it, its time scale, how it is
//! advanced and so the longest step that follows it. [`modes`] lists the
//! modes of every model; to cover a new model, add a function that returns
//! its modes and call it from there. [`check`] reports each mode its step
//! cannot follow, at the mode's path.
//!
//! Not listed, because they are advanced exactly whatever the step: the
//! wheel motor lag (exact exponential update, `heliotrope_hw::wheel`), the
//! sensors' Gauss-Markov noise processes (exact discretisation) and
//! kinematic array drives (prescribed on their profile).

use heliotrope_hw::{DriveModel, HwSpec, ReactionWheel, WheelSpec};
use heliotrope_model::config::Problems;
use heliotrope_model::{lumped_inertia, Poses, Spacecraft};

use crate::joints::{MAX_SUBSTEPS, OMEGA_H_MAX};
use crate::scenario::{Draft, Rates, MAX_DYNAMICS_HZ};

/// The scheduled step that advances a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// `rates.dynamics_hz`: RK4 of the multibody, and every load held over it.
    Dynamics,
    /// `rates.fsw_hz`: the flight-software cycle (commands held over it).
    Fsw,
}

impl Step {
    fn key(self) -> &'static str {
        match self {
            Step::Dynamics => "rates.dynamics_hz",
            Step::Fsw => "rates.fsw_hz",
        }
    }

    fn seconds(self, rates: &Rates) -> f64 {
        let ns = match self {
            Step::Dynamics => rates.dynamics_ns,
            Step::Fsw => rates.fsw_ns,
        };
        ns as f64 / 1e9
    }
}

/// One time scale of a model and the longest step that follows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// The field that sets the mode (full path from the scenario root).
    pub path: String,
    /// What the mode is, with its formula and value.
    pub what: String,
    /// Longest step that follows it [s].
    pub max_step_s: f64,
    /// Why that limit.
    pub rule: &'static str,
    pub step: Step,
}

impl Mode {
    /// A decay with time constant `tau_s` whose load is evaluated at the
    /// start of each step and held (explicit Euler on that mode): it decays
    /// without overshooting zero while the step is at most `tau_s`, and is
    /// unstable beyond `2 tau_s`.
    pub fn held_decay(path: String, what: String, tau_s: f64, step: Step) -> Self {
        Mode { path, what: format!("{what} = {tau_s:.3e} s"), max_step_s: tau_s, rule: "a load held over a step overshoots (and beyond twice this, diverges) when the step exceeds its time constant", step }
    }

    /// As [`Mode::held_decay`] for a mode whose overshoot stays bounded
    /// (a smoothed saturation): only the stability limit `2 tau_s` applies.
    pub fn held_bounded(path: String, what: String, tau_s: f64, step: Step) -> Self {
        Mode { path, what: format!("{what} = {tau_s:.3e} s"), max_step_s: 2.0 * tau_s, rule: "a load held over a step oscillates step to step when the step exceeds twice its time constant", step }
    }

    /// An oscillation at `omega_rad_s` integrated by RK4: stable while
    /// `omega dt < 2.83`; half of that keeps the artificial damping below
    /// 2 % per period.
    pub fn rk4_oscillation(path: String, what: String, omega_rad_s: f64, step: Step) -> Self {
        Mode { path, what: format!("{what} = {omega_rad_s:.3e} rad/s"), max_step_s: 1.41 / omega_rad_s, rule: "RK4 follows an oscillation while omega x step <= 1.41 (half its stability limit 2.83)", step }
    }

    /// A sampled feedback loop of natural frequency `omega_rad_s`: a
    /// zero-order-hold loop keeps its designed damping while
    /// `omega T <= 0.5` (at least 12 samples per period).
    pub fn sampled_loop(path: String, what: String, omega_rad_s: f64, step: Step) -> Self {
        Mode { path, what: format!("{what} = {omega_rad_s:.3e} rad/s"), max_step_s: 0.5 / omega_rad_s, rule: "a sampled loop keeps its designed damping while omega x period <= 0.5", step }
    }

    /// A joint mode (flexible hinge, compliant drive chain) of rate
    /// `rate_rad_s` (the larger of `sqrt(k / I)` and `c / I`), sub-stepped
    /// each base step with `rate h <= OMEGA_H_MAX` up to `MAX_SUBSTEPS`
    /// ([`crate::joints`]): followed while the step needs no more sub-steps.
    pub fn substepped(path: String, what: String, rate_rad_s: f64, step: Step) -> Self {
        let max_step_s = OMEGA_H_MAX * MAX_SUBSTEPS as f64 / rate_rad_s;
        Mode { path, what: format!("{what} = {rate_rad_s:.3e} rad/s"), max_step_s, rule: "the joints are sub-stepped with rate x sub-step <= 0.5, at most 2000 sub-steps per step", step }
    }

    /// Motion at `rate_rad_s` integrated by RK4: accurate while each step
    /// turns by at most 0.5 rad.
    pub fn rk4_rotation(path: String, what: String, rate_rad_s: f64, step: Step) -> Self {
        Mode { path, what: format!("{what} = {rate_rad_s:.3e} rad/s"), max_step_s: 0.5 / rate_rad_s, rule: "RK4 integrates a rotation accurately while each step turns by at most 0.5 rad", step }
    }
}

/// Every mode of the scenario's models (those whose sections read cleanly).
pub fn modes(d: &Draft<'_>) -> Vec<Mode> {
    let mut v = Vec::new();
    if let Some(sc) = d.spacecraft {
        v.extend(wheel_modes(sc, d.hw));
        v.extend(joint_modes(sc, d.hw));
        v.extend(nutation_mode(sc, d.hw));
        if let Some(init) = d.initial {
            let w = init.omega_b_rad_s.norm();
            if w > 0.0 {
                v.push(Mode::rk4_rotation("initial.omega_b_deg_s".into(), "initial body rate".into(), w, Step::Dynamics));
            }
        }
    }
    if let Some(cfg) = d.fsw_config {
        let g = cfg.control.gains;
        let (omega, key) = if g.integral_rad_s > g.natural_frequency_rad_s { (g.integral_rad_s, "integral_frequency_hz") } else { (g.natural_frequency_rad_s, "natural_frequency_hz") };
        v.push(Mode::sampled_loop(format!("fsw.control.{key}"), "attitude control loop frequency".into(), omega, Step::Fsw));
    }
    v
}

/// The drive spec of each spacecraft wheel (its `[[hw.reaction_wheel]]`
/// entry, else the defaults) with the entry's path.
fn wheel_specs<'a>(sc: &'a Spacecraft, hw: &'a HwSpec) -> impl Iterator<Item = (usize, &'a heliotrope_model::Wheel, WheelSpec, Option<String>)> + 'a {
    sc.wheels.iter().enumerate().map(move |(i, w)| match hw.reaction_wheels.iter().position(|x| x.name == w.name) {
        Some(k) => (i, w, hw.reaction_wheels[k].clone(), Some(hw.path_of("reaction_wheel", k))),
        None => (i, w, WheelSpec::default(), None),
    })
}

/// Wheel friction and speed limit, each a load held over the dynamics step.
fn wheel_modes(sc: &Spacecraft, hw: &HwSpec) -> Vec<Mode> {
    let mut v = Vec::new();
    for (i, w, spec, hw_path) in wheel_specs(sc, hw) {
        let j = w.spin_inertia_kg_m2;
        let j_path = format!("spacecraft.wheel[{i}].spin_inertia_kg_m2");
        // Name the drive's field when the scenario sets it, else the rotor inertia.
        let field = |key: &str| hw_path.as_ref().map_or(j_path.clone(), |p| format!("{p}.{key}"));
        let c = spec.viscous_friction_nm_s_rad;
        if c > 0.0 {
            let what = format!("wheel '{}' friction time constant J / c = {j:.3e} kg m^2 / {c:.3e} N m s/rad ({j_path})", w.name);
            v.push(Mode::held_decay(field("viscous_friction_nm_s_rad"), what, j / c, Step::Dynamics));
        }
        let (tc, ws) = (spec.coulomb_friction_nm, spec.coulomb_smoothing_rad_s);
        if tc > 0.0 {
            let what = format!("wheel '{}' Coulomb friction time constant near zero speed J w_s / T_c = {j:.3e} kg m^2 x {ws:.3e} rad/s / {tc:.3e} N m ({j_path})", w.name);
            v.push(Mode::held_bounded(field("coulomb_smoothing_rad_s"), what, j * ws / tc, Step::Dynamics));
        }
        let w_max = ReactionWheel::new(spec.clone(), j).max_speed_rad_s();
        let what = format!("wheel '{}' time from rest to its speed limit at full torque J w_max / T_max = {j:.3e} kg m^2 x {w_max:.3e} rad/s / {:.3e} N m ({j_path})", w.name, spec.max_torque_nm);
        v.push(Mode::held_decay(field("max_torque_nm"), what, j * w_max / spec.max_torque_nm, Step::Dynamics));
    }
    v
}

/// Each flexible hinge and compliant drive chain: its stiffness and damping
/// (spring-damper plus, for a driven joint, the drive chain and harness
/// stiffness and its damping slope at rest) against the inertia about its
/// axis of everything outboard of it (plus the drive's reflected rotor), at
/// the rest angles.
fn joint_modes(sc: &Spacecraft, hw: &HwSpec) -> Vec<Mode> {
    let theta: Vec<f64> = (1..sc.bodies.len()).map(|k| sc.joint(k).rest_angle_rad).collect();
    let mut poses = Poses::new(sc);
    poses.update(sc, &theta);
    let outboard = |k: usize, i: usize| {
        let mut b = i;
        while b != k {
            match sc.bodies[b].joint.as_ref() {
                Some(j) => b = j.parent,
                None => return false,
            }
        }
        true
    };
    let mut v = Vec::new();
    for k in 1..sc.bodies.len() {
        let joint = sc.joint(k);
        let name = &sc.bodies[k].name;
        let drive = hw.array_drives.iter().enumerate().find(|(_, (_, d))| d.joint == *name && d.drive_model == DriveModel::Compliant);
        let (mut stiffness, mut damping, mut inertia) = (joint.stiffness_nm_rad, joint.damping_nm_s_rad, 0.0);
        if let Some((_, (_, d))) = drive {
            stiffness += d.stiffness_nm_rad() + d.harness_stiffness_nm_rad;
            damping += d.damping_slope_nm_s_rad(0.0);
            inertia += d.reflected_inertia_kg_m2();
        }
        if stiffness <= 0.0 && damping <= 0.0 {
            continue;
        }
        let (e, p) = (poses.bodies[k].axis_b, poses.bodies[k].joint_b_m);
        for i in (k..sc.bodies.len()).filter(|&i| outboard(k, i)) {
            let b = &poses.bodies[i];
            inertia += e.dot(&(b.inertia_b_kg_m2 * e)) + sc.bodies[i].mass_kg * e.cross(&(b.com_b_m - p)).norm_squared();
        }
        let (omega, rate) = ((stiffness / inertia).sqrt(), damping / inertia);
        let path = match drive {
            Some((i, _)) => hw.path_of("array_drive", i),
            None if omega >= rate => format!("spacecraft.body[{k}].joint.stiffness_nm_rad"),
            None => format!("spacecraft.body[{k}].joint.damping_nm_s_rad"),
        };
        let what = format!("joint '{name}' mode, max(sqrt(k / I), c / I) with k = {stiffness:.3e} N m/rad, c = {damping:.3e} N m s/rad, I = {inertia:.3e} kg m^2");
        v.push(Mode::substepped(path, what, omega.max(rate), Step::Dynamics));
    }
    v
}

/// Gyroscopic nutation of the whole craft with every wheel at its speed
/// limit: `omega = sum J_i w_max_i / I_min`, integrated by RK4.
fn nutation_mode(sc: &Spacecraft, hw: &HwSpec) -> Option<Mode> {
    let h: f64 = wheel_specs(sc, hw).map(|(_, w, spec, _)| w.spin_inertia_kg_m2 * ReactionWheel::new(spec, w.spin_inertia_kg_m2).max_speed_rad_s()).sum();
    let mut poses = Poses::new(sc);
    poses.update(sc, &vec![0.0; sc.n_joints()]);
    let i_min = lumped_inertia(sc, &poses).inertia_b_kg_m2.symmetric_eigenvalues().min();
    (h > 0.0 && i_min > 0.0).then(|| {
        let what = format!("nutation frequency with the wheels at their speed limits, sum J w_max / I_min = {h:.3e} N m s / {i_min:.3e} kg m^2");
        Mode::rk4_oscillation("spacecraft.wheel".into(), what, h / i_min, Step::Dynamics)
    })
}

/// Reports every mode its step cannot follow.
pub fn check(modes: &[Mode], rates: &Rates, errs: &mut Problems) {
    for m in modes {
        let dt = m.step.seconds(rates);
        if dt <= m.max_step_s {
            continue;
        }
        let need_hz = (1.0 / m.max_step_s).ceil();
        let remedy = if m.step == Step::Dynamics && need_hz > MAX_DYNAMICS_HZ {
            format!("that needs more than {} at its limit of {MAX_DYNAMICS_HZ} Hz: change this parameter", m.step.key())
        } else {
            format!("raise {} to at least {need_hz} Hz or change this parameter", m.step.key())
        };
        errs.push(m.path.clone(), format!("{}: {}, so the step must be at most {:.3e} s, but it is {dt} s; {remedy}", m.what, m.rule, m.max_step_s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rates(dynamics_ns: i64, fsw_ns: i64) -> Rates {
        Rates { dynamics_ns, fsw_ns, telemetry_ns: 1_000_000_000, environment_ns: 1_000_000_000 }
    }

    #[test]
    fn limits_follow_each_rule() {
        assert_eq!(Mode::held_decay("a".into(), "tau".into(), 0.02, Step::Dynamics).max_step_s, 0.02);
        assert_eq!(Mode::held_bounded("a".into(), "tau".into(), 0.02, Step::Dynamics).max_step_s, 0.04);
        assert!((Mode::rk4_oscillation("a".into(), "w".into(), 10.0, Step::Dynamics).max_step_s - 0.141).abs() < 1e-12);
        assert!((Mode::sampled_loop("a".into(), "w".into(), 0.5, Step::Fsw).max_step_s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_mode_faster_than_its_step_is_reported_with_the_rate_it_needs() {
        let modes = [
            Mode::held_decay("hw.x".into(), "friction".into(), 0.02, Step::Dynamics),
            Mode::sampled_loop("fsw.y".into(), "loop".into(), 0.5, Step::Fsw),
            Mode::held_decay("hw.z".into(), "spin-up".into(), 1e-6, Step::Dynamics),
        ];
        let mut errs = Problems::default();
        check(&modes, &rates(100_000_000, 100_000_000), &mut errs);
        let p = errs.as_slice();
        assert_eq!(p.len(), 2, "{p:?}");
        assert_eq!(p[0].path, "hw.x");
        assert!(p[0].message.contains("at least 50 Hz") && p[0].message.contains("it is 0.1 s"), "{}", p[0].message);
        assert_eq!(p[1].path, "hw.z");
        assert!(p[1].message.contains("limit of 1000 Hz: change this parameter"), "{}", p[1].message);
        // The loop is followed at 10 Hz but not at 0.5 Hz.
        let mut errs = Problems::default();
        check(&modes[1..2], &rates(100_000_000, 2_000_000_000), &mut errs);
        assert!(errs.as_slice()[0].message.contains("raise rates.fsw_hz to at least 1 Hz"), "{:?}", errs.as_slice());
    }
}
