//! The stepped loop ([`ankle_mppi::sim::stepper`]) behind the Gymnasium environment: one
//! scenario's plant and robot stepped with the torques Python gives ([`Env`]), and many at
//! once across threads ([`VecEnv`]).
//!
//! The observation is what the robot measures and the reference, in this order:
//! `[psi_left, psi_right, psi_dot_left, psi_dot_right, q_d_pitch, q_d_roll, q_dot_d_pitch,
//! q_dot_d_roll]`; the reward is minus the step's cost (MPPI's running cost on the true joint
//! angles after the step); the true joint state goes to `info`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ankle_mppi::control::pool::WorkerPool;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::faults::FaultSpec;
use ankle_mppi::sim::bundled::load_scenario;
use ankle_mppi::sim::stepper::{Observation, StepCost, Stepper};
use nalgebra::Vector2;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{to_toml, value_error};
use crate::signals::{PyMapping, array2, pair};

/// Observation length: motor angles and velocities, the reference and its rate.
pub const OBS: usize = 8;

fn write_obs(o: &Observation, out: &mut [f64]) {
    let m = &o.reading;
    out.copy_from_slice(&[
        m.psi[0],
        m.psi[1],
        m.psi_dot[0],
        m.psi_dot[1],
        o.q_desired[0],
        o.q_desired[1],
        o.q_dot_desired[0],
        o.q_dot_desired[1],
    ]);
}

fn obs_array<'py>(py: Python<'py>, o: &Observation) -> Bound<'py, PyArray1<f64>> {
    let mut v = [0.0; OBS];
    write_obs(o, &mut v);
    PyArray1::from_slice(py, &v)
}

/// The stepper of a scenario as the environment's arguments make it.
#[allow(clippy::too_many_arguments)]
fn build(
    scenario: &Path,
    profile: Option<&str>,
    faults: &[Bound<'_, PyAny>],
    seed: Option<u64>,
    overrides: &[(String, Bound<'_, PyAny>)],
    model: &Path,
    cost: StepCost,
) -> PyResult<Stepper> {
    let (mut sc, reference, path) = load_scenario(scenario, Path::new("scenarios"))
        .map_err(|e| value_error(&anyhow::Error::from(e)))?;
    if let Some(p) = profile {
        sc.set("plant.profile", toml::Value::String(p.to_string()))
            .map_err(|e| PyValueError::new_err(format!("profile: {e}")))?;
    }
    for (key, value) in overrides {
        sc.set(key, to_toml(value)?)
            .map_err(|e| PyValueError::new_err(format!("--set {e}")))?;
    }
    for (i, fault) in faults.iter().enumerate() {
        let toml::Value::Table(table) = to_toml(fault)? else {
            return Err(PyValueError::new_err(format!(
                "faults[{i}] must be a dict (a [[faults]] table: kind, start_s, ...)"
            )));
        };
        let spec = FaultSpec::from_table(table, sc.duration_s)
            .map_err(|e| PyValueError::new_err(format!("faults[{i}]: {e}")))?;
        sc.faults.push(spec);
    }
    if let Some(s) = seed {
        sc.seed = s;
    }
    let plant = Plant::load(model).map_err(|e| value_error(&e.into()))?;
    Stepper::new(plant, sc, reference, &path)
        .map(|s| s.with_cost(cost))
        .map_err(|e| value_error(&e))
}

fn step_error(e: &ankle_mppi::plant::PlantError) -> PyErr {
    PyRuntimeError::new_err(format!("{e} (reset the environment before the next step)"))
}

/// One scenario's plant and robot, stepped from Python (`ankle_mppi.AnkleEnv` wraps it).
#[pyclass(module = "ankle_mppi")]
pub struct Env {
    stepper: Stepper,
    broken: bool,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (scenario, profile=None, faults=Vec::new(), seed=None, overrides=Vec::new(), model=PathBuf::from(ankle_mppi::plant::DEFAULT_MODEL), tracking_weight=None, limit_penalty=None, limit_slope=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: PathBuf,
        profile: Option<String>,
        faults: Vec<Bound<'_, PyAny>>,
        seed: Option<u64>,
        overrides: Vec<(String, Bound<'_, PyAny>)>,
        model: PathBuf,
        tracking_weight: Option<f64>,
        limit_penalty: Option<f64>,
        limit_slope: Option<f64>,
    ) -> PyResult<Self> {
        let d = StepCost::default();
        let cost = StepCost {
            tracking_weight: tracking_weight.unwrap_or(d.tracking_weight),
            limit_penalty: limit_penalty.unwrap_or(d.limit_penalty),
            limit_slope: limit_slope.unwrap_or(d.limit_slope),
        };
        let stepper = build(
            &scenario,
            profile.as_deref(),
            &faults,
            seed,
            &overrides,
            &model,
            cost,
        )?;
        Ok(Self {
            stepper,
            broken: false,
        })
    }

    /// Back to the start pose: `(observation, info)`. With `seed`, the robot's random draws
    /// (sensor noise, disturbances) are seeded anew.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let o = match seed {
            Some(s) => self.stepper.reseed(s).map_err(|e| value_error(&e))?,
            None => self.stepper.reset(),
        };
        self.broken = false;
        let info = info_dict(py, &o, None)?;
        Ok((obs_array(py, &o), info))
    }

    /// One tick with the motor torques `action` (left, right, N m): `(observation, reward,
    /// terminated, truncated, info)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        if self.broken {
            return Err(PyRuntimeError::new_err(
                "the last step failed: reset the environment first",
            ));
        }
        let torque = pair(action, "action")?;
        let s = self.stepper.step(torque).map_err(|e| {
            self.broken = true;
            step_error(&e)
        })?;
        let info = info_dict(py, &s.observation, Some((s.applied, s.saturated)))?;
        Ok((obs_array(py, &s.observation), -s.cost, false, s.done, info))
    }

    /// The motors' torque limits, N m: rows (left, right), columns (lower, upper).
    #[getter]
    fn torque_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let l = self.stepper.plant().torque_limit();
        Array2::from_shape_vec((2, 2), vec![l[0][0], l[0][1], l[1][0], l[1][1]])
            .expect("2 x 2")
            .into_pyarray(py)
    }

    /// The control period, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.stepper.plant().timestep()
    }

    /// The ticks of an episode.
    #[getter]
    fn ticks(&self) -> usize {
        self.stepper.ticks()
    }

    /// The scenario's name.
    #[getter]
    fn scenario(&self) -> String {
        self.stepper.scenario().name.clone()
    }

    /// The joint limits `(lower, upper)` (pitch, roll, rad), or None.
    #[getter]
    #[allow(clippy::type_complexity)]
    fn limits<'py>(
        &self,
        py: Python<'py>,
    ) -> Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        self.stepper
            .scenario()
            .limits
            .as_ref()
            .map(|l| (array2(py, l.lower()), array2(py, l.upper())))
    }

    /// The mapping the scenario's controllers see the joints through.
    #[getter]
    fn mapping(&self) -> PyMapping {
        PyMapping {
            inner: std::sync::Arc::clone(self.stepper.mapping()),
        }
    }

    /// The true pose now: `(psi, q)`, the motor angles (left, right) and the joint angles
    /// (pitch, roll), rad (what `render()` draws).
    #[allow(clippy::type_complexity)]
    fn pose<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let plant = self.stepper.plant();
        (
            array2(py, plant.measure().psi),
            array2(py, plant.joint_truth().q),
        )
    }

    /// The weights of the reward: `(tracking_weight, limit_penalty, limit_slope)`.
    #[getter]
    fn cost_weights(&self) -> (f64, f64, f64) {
        let c = self.stepper.cost();
        (c.tracking_weight, c.limit_penalty, c.limit_slope)
    }
}

fn info_dict<'py>(
    py: Python<'py>,
    o: &Observation,
    applied: Option<(Vector2<f64>, bool)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", o.t)?;
    d.set_item("q_true", array2(py, o.truth.q))?;
    d.set_item("q_dot_true", array2(py, o.truth.q_dot))?;
    d.set_item("psi_true", array2(py, o.psi_true))?;
    if let Some((torque, saturated)) = applied {
        d.set_item("torque", array2(py, torque))?;
        d.set_item("saturated", saturated)?;
    }
    Ok(d)
}

/// Many environments of one scenario, stepped in one call across threads
/// (`ankle_mppi.AnkleVecEnv` wraps it): the environments split into one contiguous share per
/// thread, the shares run on a persistent worker pool (MPPI's, [`WorkerPool`]: no thread
/// spawned per call) with the interpreter released.
#[pyclass(module = "ankle_mppi")]
pub struct VecEnv {
    shares: Vec<Mutex<Share>>,
    pool: WorkerPool,
    num_envs: usize,
    broken: bool,
}

/// One thread's environments and what their last step wrote.
struct Share {
    /// The index of its first environment.
    first: usize,
    steppers: Vec<Stepper>,
    obs: Vec<f64>,
    reward: Vec<f64>,
    done: Vec<bool>,
    q_true: Vec<f64>,
    error: Option<String>,
}

impl Share {
    fn new(first: usize, steppers: Vec<Stepper>) -> Self {
        let n = steppers.len();
        Self {
            first,
            steppers,
            obs: vec![0.0; n * OBS],
            reward: vec![0.0; n],
            done: vec![false; n],
            q_true: vec![0.0; n * 2],
            error: None,
        }
    }

    fn step(&mut self, torques: &[Vector2<f64>]) {
        self.error = None;
        let tau = &torques[self.first..self.first + self.steppers.len()];
        for (i, (st, t)) in self.steppers.iter_mut().zip(tau).enumerate() {
            match st.step(*t) {
                Ok(step) => {
                    write_obs(&step.observation, &mut self.obs[i * OBS..(i + 1) * OBS]);
                    self.reward[i] = -step.cost;
                    self.done[i] = step.done;
                    self.q_true[2 * i] = step.observation.truth.q[0];
                    self.q_true[2 * i + 1] = step.observation.truth.q[1];
                }
                Err(e) => {
                    self.error = Some(format!("environment {}: {e}", self.first + i));
                    return;
                }
            }
        }
    }
}

fn lock(share: &Mutex<Share>) -> std::sync::MutexGuard<'_, Share> {
    share.lock().unwrap_or_else(|p| p.into_inner())
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, profile=None, faults=Vec::new(), seed=None, overrides=Vec::new(), model=PathBuf::from(ankle_mppi::plant::DEFAULT_MODEL), threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: PathBuf,
        num_envs: usize,
        profile: Option<String>,
        faults: Vec<Bound<'_, PyAny>>,
        seed: Option<u64>,
        overrides: Vec<(String, Bound<'_, PyAny>)>,
        model: PathBuf,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let mut steppers = Vec::with_capacity(num_envs);
        for i in 0..num_envs {
            let mut s = build(
                &scenario,
                profile.as_deref(),
                &faults,
                None,
                &overrides,
                &model,
                StepCost::default(),
            )?;
            // Environment i draws from seed + i: each its own noise.
            let base = seed.unwrap_or(s.scenario().seed);
            s.reseed(base.wrapping_add(i as u64))
                .map_err(|e| value_error(&e))?;
            steppers.push(s);
        }
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = threads.unwrap_or(cores).clamp(1, num_envs);
        let per = num_envs.div_ceil(threads);
        let mut shares = Vec::with_capacity(threads);
        let mut rest = steppers.into_iter();
        for k in 0..threads {
            let own: Vec<Stepper> = rest.by_ref().take(per).collect();
            shares.push(Mutex::new(Share::new(k * per, own)));
        }
        Ok(Self {
            pool: WorkerPool::new(shares.len() - 1),
            shares,
            num_envs,
            broken: false,
        })
    }

    /// The number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The threads a step runs on.
    #[getter]
    fn threads(&self) -> usize {
        self.shares.len()
    }

    /// The motors' torque limits, N m, as `Env.torque_limit` (every environment's plant is
    /// the same variant).
    #[getter]
    fn torque_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let first = lock(&self.shares[0]);
        let l = first.steppers[0].plant().torque_limit();
        Array2::from_shape_vec((2, 2), vec![l[0][0], l[0][1], l[1][0], l[1][1]])
            .expect("2 x 2")
            .into_pyarray(py)
    }

    /// Every environment back to its start: the observations, `(num_envs, 8)`.
    fn reset<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let mut obs = vec![0.0; self.num_envs * OBS];
        for share in &self.shares {
            let mut sh = lock(share);
            let first = sh.first;
            for (i, s) in sh.steppers.iter_mut().enumerate() {
                let k = first + i;
                write_obs(&s.reset(), &mut obs[k * OBS..(k + 1) * OBS]);
            }
        }
        self.broken = false;
        Array2::from_shape_vec((self.num_envs, OBS), obs)
            .expect("n x 8")
            .into_pyarray(py)
    }

    /// One tick of every environment with `actions` `(num_envs, 2)` (N m): `(observations
    /// (num_envs, 8), rewards (num_envs,), truncated (num_envs,), q_true (num_envs, 2))`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let n = self.num_envs;
        if self.broken {
            return Err(PyRuntimeError::new_err(
                "the last step failed: reset the environments first",
            ));
        }
        let a = actions.as_array();
        if a.shape() != [n, 2] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, 2), got {:?}",
                a.shape()
            )));
        }
        let torques: Vec<Vector2<f64>> = a
            .rows()
            .into_iter()
            .map(|r| Vector2::new(r[0], r[1]))
            .collect();
        let (shares, pool) = (&self.shares, &self.pool);
        py.detach(|| pool.run(&|k| lock(&shares[k]).step(&torques)));
        let mut obs = Vec::with_capacity(n * OBS);
        let mut reward = Vec::with_capacity(n);
        let mut done = Vec::with_capacity(n);
        let mut q_true = Vec::with_capacity(n * 2);
        for share in &self.shares {
            let sh = lock(share);
            if let Some(e) = &sh.error {
                self.broken = true;
                return Err(PyRuntimeError::new_err(format!(
                    "{e} (reset the environments before the next step)"
                )));
            }
            obs.extend_from_slice(&sh.obs);
            reward.extend_from_slice(&sh.reward);
            done.extend_from_slice(&sh.done);
            q_true.extend_from_slice(&sh.q_true);
        }
        Ok((
            Array2::from_shape_vec((n, OBS), obs)
                .expect("n x 8")
                .into_pyarray(py),
            PyArray1::from_vec(py, reward),
            PyArray1::from_vec(py, done),
            Array2::from_shape_vec((n, 2), q_true)
                .expect("n x 2")
                .into_pyarray(py),
        ))
    }
}
