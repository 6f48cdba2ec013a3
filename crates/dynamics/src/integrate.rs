//! Time integration of the multibody state under constant applied loads:
//! fixed-step classical RK4 (quaternion renormalised after each step) and
//! adaptive DOP853 (Hairer's 8(5,3) pair, from the `ode_solvers` crate).

use std::cell::{Cell, RefCell};

use heliotrope_model::attitude::quat_rate;
use nalgebra::Vector4;
use ode_solvers::{DVector, Dop853, OutputType, System};

use crate::forward::{Accelerations, DynamicsError, Multibody};
use crate::loads::Loads;
use crate::state::State;

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical 4th-order Runge-Kutta with a fixed step `dt_s`.
    Rk4 { dt_s: f64 },
    /// Adaptive Dormand-Prince 8(5,3) with relative and absolute tolerances.
    Dop853 { rtol: f64, atol: f64 },
}

/// What [`propagate`] should do besides reaching the final time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropagateOptions {
    pub method: Method,
    /// Number of equally spaced samples to return, including both ends (0: none, else at least 2).
    pub samples: usize,
}

/// Integration failures.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    #[error("invalid integration setting: {0}")]
    Setting(String),
    #[error("DOP853 failed: {0}")]
    Solver(String),
    /// The caller's `keep_going` returned false (e.g. Ctrl-C).
    #[error("stopped at t = {t_s} s")]
    Stopped { t_s: f64 },
    /// A fixed step left the state non-finite: the step is unstable for the craft's fastest mode.
    #[error("the state became non-finite in the RK4 step ending at t = {t_s:.3} s (dt_s = {dt_s} s): the step is unstable for the craft's fastest mode (a stiff joint: take a smaller dt_s, or method \"dop853\"), or the state overflows (rates beyond any spacecraft)")]
    Diverged { t_s: f64, dt_s: f64 },
}

/// Steps between two calls of `keep_going` in [`propagate_until`].
const CALL_EVERY_STEPS: u64 = 1000;

/// Writes the state derivative of packed `y` into `dy`.
pub(crate) fn derivative(mb: &mut Multibody, loads: &Loads, scratch: &mut (State, Accelerations), y: &[f64], dy: &mut [f64]) -> Result<(), DynamicsError> {
    let (state, acc) = scratch;
    state.unpack_from(y);
    let q_raw = state.q_bi;
    // The DCM needs a unit quaternion; the kinematics use the raw one so that
    // the integrator sees a smooth vector field.
    state.q_bi = q_raw / q_raw.norm();
    mb.prescribed_dynamics_into(state, loads, acc)?;
    let n = state.theta.len();
    dy[0..4].copy_from_slice(quat_rate(&q_raw, &state.omega_b).as_slice());
    dy[4..7].copy_from_slice(acc.omega_dot_b.as_slice());
    dy[7..10].copy_from_slice(state.v_i.as_slice());
    dy[10..13].copy_from_slice(acc.a_i.as_slice());
    dy[13..13 + n].copy_from_slice(&state.theta_dot);
    dy[13 + n..13 + 2 * n].copy_from_slice(&acc.theta_ddot);
    dy[13 + 2 * n..].copy_from_slice(&acc.wheel_accel);
    Ok(())
}

fn scratch_for(mb: &Multibody) -> (State, Accelerations) {
    let sc = mb.spacecraft();
    (
        State::rest(sc),
        Accelerations::zeros(sc),
    )
}

fn normalise_quaternion(y: &mut [f64]) {
    let q = Vector4::new(y[0], y[1], y[2], y[3]);
    let q = q / q.norm();
    y[0..4].copy_from_slice(q.as_slice());
}

/// Fixed-step RK4 integrator with preallocated stages.
pub struct Rk4 {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    scratch: (State, Accelerations),
    /// The loads of the step, with the stage values of prescribed joints.
    stage_loads: Option<Loads>,
}

impl Rk4 {
    pub fn new(mb: &Multibody) -> Self {
        let n = State::packed_len(mb.spacecraft());
        Rk4 { k: std::array::from_fn(|_| vec![0.0; n]), tmp: vec![0.0; n], scratch: scratch_for(mb), stage_loads: None }
    }

    /// Advances packed `y` by `dt_s` under constant `loads`; renormalises the quaternion.
    pub fn step(&mut self, mb: &mut Multibody, loads: &Loads, y: &mut [f64], dt_s: f64) -> Result<(), DynamicsError> {
        self.step_profiled(mb, loads, &[], y, dt_s)
    }

    /// As [`Self::step`], with each joint `j` whose `profile[j]` is
    /// `Some((a, b))` prescribed `theta_ddot = a + b t` (t from the step's
    /// start; RK4 integrates it exactly); other joints as in `loads`.
    pub fn step_profiled(&mut self, mb: &mut Multibody, loads: &Loads, profile: &[Option<(f64, f64)>], y: &mut [f64], dt_s: f64) -> Result<(), DynamicsError> {
        let stage = self.stage_loads.get_or_insert_with(|| loads.clone());
        stage.clone_from(loads);
        if !profile.is_empty() {
            stage.prescribed_theta_ddot.resize(mb.spacecraft().n_joints(), None);
        }
        let set = |stage: &mut Loads, t: f64| {
            for (p, prof) in stage.prescribed_theta_ddot.iter_mut().zip(profile) {
                if let Some((a, b)) = prof {
                    *p = Some(a + b * t);
                }
            }
        };
        let [k1, k2, k3, k4] = &mut self.k;
        set(stage, 0.0);
        derivative(mb, stage, &mut self.scratch, y, k1)?;
        set(stage, 0.5 * dt_s);
        for (t, (yi, ki)) in self.tmp.iter_mut().zip(y.iter().zip(k1.iter())) {
            *t = yi + 0.5 * dt_s * ki;
        }
        derivative(mb, stage, &mut self.scratch, &self.tmp, k2)?;
        for (t, (yi, ki)) in self.tmp.iter_mut().zip(y.iter().zip(k2.iter())) {
            *t = yi + 0.5 * dt_s * ki;
        }
        derivative(mb, stage, &mut self.scratch, &self.tmp, k3)?;
        set(stage, dt_s);
        for (t, (yi, ki)) in self.tmp.iter_mut().zip(y.iter().zip(k3.iter())) {
            *t = yi + dt_s * ki;
        }
        derivative(mb, stage, &mut self.scratch, &self.tmp, k4)?;
        for i in 0..y.len() {
            y[i] += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        normalise_quaternion(y);
        Ok(())
    }
}

/// The system handed to `ode_solvers` (its callback takes `&self`).
struct Ode<'a> {
    mb: RefCell<&'a mut Multibody>,
    loads: &'a Loads,
    scratch: RefCell<(State, Accelerations)>,
    error: &'a RefCell<Option<DynamicsError>>,
    keep_going: &'a mut (dyn FnMut(f64) -> bool + 'a),
    steps: u64,
    stopped_at: &'a Cell<Option<f64>>,
}

impl System<f64, DVector<f64>> for Ode<'_> {
    fn system(&self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let mut mb = self.mb.borrow_mut();
        if let Err(e) = derivative(&mut mb, self.loads, &mut self.scratch.borrow_mut(), y.as_slice(), dy.as_mut_slice()) {
            dy.fill(0.0);
            self.error.borrow_mut().get_or_insert(e);
        }
    }

    fn solout(&mut self, t: f64, _y: &DVector<f64>, _dy: &DVector<f64>) -> bool {
        self.steps += 1;
        if self.steps % CALL_EVERY_STEPS == 0 && !(self.keep_going)(t) {
            self.stopped_at.set(Some(t));
        }
        self.error.borrow().is_some() || self.stopped_at.get().is_some()
    }
}

/// Integrates `state` for `duration_s` under constant `loads`. Returns the
/// final state and, if asked, `samples` equally spaced `(t_s, state)` pairs.
pub fn propagate(mb: &mut Multibody, state: &State, loads: &Loads, duration_s: f64, opts: PropagateOptions) -> Result<(State, Vec<(f64, State)>), IntegrationError> {
    propagate_until(mb, state, loads, duration_s, opts, &mut |_| true)
}

/// Most samples [`propagate`] returns (each is a whole state).
pub const MAX_SAMPLES: usize = 1_000_000;

/// As [`propagate`], calling `keep_going(t_s)` every [`CALL_EVERY_STEPS`]
/// steps; when it returns false the integration stops with
/// [`IntegrationError::Stopped`].
pub fn propagate_until(mb: &mut Multibody, state: &State, loads: &Loads, duration_s: f64, opts: PropagateOptions, keep_going: &mut dyn FnMut(f64) -> bool) -> Result<(State, Vec<(f64, State)>), IntegrationError> {
    if opts.samples > MAX_SAMPLES {
        return Err(IntegrationError::Setting(format!("samples must be at most {MAX_SAMPLES}, found {}", opts.samples)));
    }
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(IntegrationError::Setting(format!("duration_s must be finite and >= 0, found {duration_s}")));
    }
    let n = State::packed_len(mb.spacecraft());
    let mut y = vec![0.0; n];
    state.pack(&mut y);
    normalise_quaternion(&mut y);
    let mut out_state = state.clone();
    let sample_times: Vec<f64> = match opts.samples {
        0 => Vec::new(),
        1 => return Err(IntegrationError::Setting("samples must be 0 or at least 2 (both ends are included)".into())),
        s => (0..s).map(|i| duration_s * i as f64 / (s - 1) as f64).collect(),
    };
    let mut samples = Vec::with_capacity(sample_times.len());
    let mut record = |t: f64, y: &[f64]| {
        let mut s = out_state.clone();
        s.unpack_from(y);
        samples.push((t, s));
    };
    match opts.method {
        Method::Rk4 { dt_s } => {
            if !(dt_s.is_finite() && dt_s > 0.0) {
                return Err(IntegrationError::Setting(format!("dt_s must be finite and > 0, found {dt_s}")));
            }
            // A craft degenerate at the initial state says so here; after it, a singular mass matrix
            // within a step is the step's instability (below).
            mb.forward_dynamics(state, loads)?;
            let mut rk = Rk4::new(mb);
            let mut t = 0.0;
            let mut next = 0;
            let steps = (duration_s / dt_s).ceil() as u64;
            for i in 0..=steps {
                while next < sample_times.len() && sample_times[next] <= t + 1e-9 * dt_s {
                    record(sample_times[next], &y);
                    next += 1;
                }
                if i == steps {
                    break;
                }
                if i % CALL_EVERY_STEPS == 0 && i > 0 && !keep_going(t) {
                    return Err(IntegrationError::Stopped { t_s: t });
                }
                let h = (duration_s - t).min(dt_s);
                let t1 = if i + 1 == steps { duration_s } else { t + h };
                match rk.step(mb, loads, &mut y, h) {
                    Ok(()) if y.iter().all(|x| x.is_finite()) => {}
                    // Unstable: the state overflows, or a stage's does and its mass matrix with it.
                    Ok(()) | Err(DynamicsError::SingularMassMatrix) => return Err(IntegrationError::Diverged { t_s: t1, dt_s }),
                }
                t = t1;
            }
        }
        Method::Dop853 { rtol, atol } => {
            if !(rtol > 0.0 && atol > 0.0 && rtol.is_finite() && atol.is_finite()) {
                return Err(IntegrationError::Setting(format!("rtol and atol must be positive, found {rtol}, {atol}")));
            }
            // One solver run per sample interval (the crate's dense output is
            // not used): each run restarts from the exact end of the previous one.
            let mut bounds = sample_times.clone();
            if bounds.is_empty() {
                bounds = vec![0.0, duration_s];
            }
            if !sample_times.is_empty() {
                record(0.0, &y);
            }
            for w in bounds.windows(2) {
                let (t0, t1) = (w[0], w[1]);
                if t1 > t0 {
                    let error = RefCell::new(None);
                    let stopped_at = Cell::new(None);
                    let ode = Ode { scratch: RefCell::new(scratch_for(mb)), mb: RefCell::new(&mut *mb), loads, error: &error, keep_going: &mut *keep_going, steps: 0, stopped_at: &stopped_at };
                    let mut solver = Dop853::from_param(ode, t0, t1, t1 - t0, DVector::from_column_slice(&y), rtol, atol, 0.9, 0.0, 0.333, 6.0, t1 - t0, 0.0, u32::MAX, 1000, OutputType::Sparse);
                    let res = solver.integrate();
                    let last = solver.results().get().1.last().map(|v| v.as_slice().to_vec());
                    drop(solver);
                    if let Some(e) = error.into_inner() {
                        return Err(e.into());
                    }
                    if let Some(t_s) = stopped_at.get() {
                        return Err(IntegrationError::Stopped { t_s });
                    }
                    res.map_err(|e| IntegrationError::Solver(format!("{e:?}")))?;
                    y.copy_from_slice(&last.expect("the solver records the end point"));
                    normalise_quaternion(&mut y);
                }
                if !sample_times.is_empty() {
                    record(t1, &y);
                }
            }
            normalise_quaternion(&mut y);
        }
    }
    out_state.unpack_from(&y);
    Ok((out_state, samples))
}
