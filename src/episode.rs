//! The 1 kHz closed loop: measure, control, saturate, step.
//!
//! Every millisecond of simulated time the loop reads what the robot measures (actuator angles
//! and velocities), asks the controller for torques, saturates them at the motor limits and
//! steps MuJoCo once. The true joint state is logged beside it for evaluation; the controller
//! never sees it.

use std::time::{Duration, Instant};

use crate::controller::{Controller, JointLimits, JointReference};
use crate::plant::{Plant, PlantError};
use crate::reference::Reference;

/// Everything logged in one run, one entry per tick (struct of arrays, pre-allocated so the
/// loop does not allocate).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// The controller's name.
    pub controller: String,
    /// Simulated time at the tick, s.
    pub t: Vec<f64>,
    /// Desired joint angles (pitch, roll), rad.
    pub q_desired: Vec<[f64; 2]>,
    /// Desired joint velocities, rad/s.
    pub q_dot_desired: Vec<[f64; 2]>,
    /// True joint angles from MuJoCo, rad (evaluation only).
    pub q_true: Vec<[f64; 2]>,
    /// True joint velocities, rad/s.
    pub q_dot_true: Vec<[f64; 2]>,
    /// The controller's joint estimate through its mapping, rad.
    pub q_estimate: Vec<[f64; 2]>,
    /// Measured actuator angles (left, right), rad.
    pub psi: Vec<[f64; 2]>,
    /// Measured actuator velocities, rad/s.
    pub psi_dot: Vec<[f64; 2]>,
    /// Desired actuator angles (NaN for the PD baseline), rad.
    pub psi_desired: Vec<[f64; 2]>,
    /// Torques applied after saturation, N m.
    pub torque: Vec<[f64; 2]>,
    /// Measured compute time of the tick, s.
    pub compute_s: Vec<f64>,
    /// Whether the tick hit the controller's deadline.
    pub timed_out: Vec<bool>,
    /// Largest loop-closure error of the plant during the run, m.
    pub loop_closure_error_m: f64,
}

impl Trace {
    /// An empty trace with room for `ticks` entries.
    pub fn with_capacity(controller: &str, ticks: usize) -> Self {
        Self {
            controller: controller.to_string(),
            t: Vec::with_capacity(ticks),
            q_desired: Vec::with_capacity(ticks),
            q_dot_desired: Vec::with_capacity(ticks),
            q_true: Vec::with_capacity(ticks),
            q_dot_true: Vec::with_capacity(ticks),
            q_estimate: Vec::with_capacity(ticks),
            psi: Vec::with_capacity(ticks),
            psi_dot: Vec::with_capacity(ticks),
            psi_desired: Vec::with_capacity(ticks),
            torque: Vec::with_capacity(ticks),
            compute_s: Vec::with_capacity(ticks),
            timed_out: Vec::with_capacity(ticks),
            loop_closure_error_m: 0.0,
        }
    }

    /// Number of ticks logged.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// How to pace the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// As fast as the machine goes (the default: faster than real time).
    #[default]
    AsFastAsPossible,
    /// On the wall clock: each tick starts one timestep after the last (a real-time
    /// deployment's view; the simulator steps in the same loop).
    RealTime,
}

/// Runs one episode from rest at qpos0 for `duration_s` of simulated time.
///
/// # Errors
/// [`PlantError`] if the simulation diverges.
pub fn run_episode(
    plant: &mut Plant,
    controller: &mut dyn Controller,
    reference: &Reference,
    limits: Option<&JointLimits>,
    duration_s: f64,
    pacing: Pacing,
) -> Result<Trace, PlantError> {
    plant.reset();
    let dt = plant.timestep();
    let ticks = (duration_s / dt).round() as usize;
    let mut trace = Trace::with_capacity(controller.name(), ticks);
    controller.reset(&plant.measure());
    let start = Instant::now();
    for k in 0..ticks {
        if pacing == Pacing::RealTime {
            let due = start + Duration::from_secs_f64(k as f64 * dt);
            while Instant::now() < due {
                std::hint::spin_loop();
            }
        }
        let t = k as f64 * dt;
        let m = plant.measure();
        let (q_d, q_dot_d) = reference.at(t);
        let r = JointReference {
            q: q_d,
            q_dot: q_dot_d,
        };
        let (cmd, status) = controller.tick(&m, &r, limits);
        let applied = plant.set_torque(cmd.torque);
        let truth = plant.joint_truth();
        trace.t.push(t);
        trace.q_desired.push(q_d.into());
        trace.q_dot_desired.push(q_dot_d.into());
        trace.q_true.push(truth.q.into());
        trace.q_dot_true.push(truth.q_dot.into());
        trace.q_estimate.push(cmd.q_estimate.into());
        trace.psi.push(m.psi.into());
        trace.psi_dot.push(m.psi_dot.into());
        trace.psi_desired.push(cmd.psi_desired.into());
        trace.torque.push(applied.into());
        trace.compute_s.push(status.compute_s);
        trace.timed_out.push(status.timed_out);
        plant.step()?;
        trace.loop_closure_error_m = trace.loop_closure_error_m.max(plant.loop_closure_error());
    }
    Ok(trace)
}
