//! The interface every actuation controller implements (the "actuation controller" box of the
//! paper's Fig. 1): measured actuator state in, actuator torque out.
//!
//! A controller sees what a real robot measures, the actuator angles and velocities
//! (psi, psi_dot), never the true joint angles; it reaches the joint space through a
//! [`Mapping`](crate::mapping::Mapping). Each control tick it returns a [`Command`] (the
//! torque and the intermediate signals worth logging) and a [`TickStatus`] (how the tick went).
//!
//! Torque saturation at the motor limit is the plant's job: controllers return the torque their
//! control law asks for, unclipped.
//!
//! | module | owns |
//! |---|---|
//! | [`mppi`] | the MPPI actuation controller (Algorithm 1, Eqs. 3-6) |
//! | [`pd`] | the Jacobian-transpose PD baseline (Eq. 9) |
//! | [`pd_shaped`] | the PD towards a clipped (`pd_clip`) or rate-limited (`pd_ramp`) reference |
//! | [`pd_cbf`] | the PD behind a control-barrier-function filter on the joint limits |
//! | [`mpc`] | linear MPC as a QP, solved every tick with Clarabel |
//! | [`joint_model`] | the joint-space double integrator and disturbance observer the CBF and the MPC share |
//! | [`pool`] | the persistent worker pool MPPI's rollouts run on |
//! | [`guard`] | the fallback when the reading is lost, every registry-built controller behind it |
//! | [`kind`] | what a controller kind provides: its settings' descriptors, a typed configuration, how it is built |
//! | [`registry`] | every controller kind a scenario may name, and a scenario's controller (`ControllerSpec`) |
//!
//! Imports [`crate::types`], [`mod@crate::settings`] and the [`Mapping`](crate::mapping::Mapping)
//! trait, nothing above.

pub mod guard;
pub mod joint_model;
pub mod kind;
pub mod mpc;
pub mod mppi;
pub mod pd;
pub mod pd_cbf;
pub mod pd_shaped;
pub mod pool;
pub mod registry;

use nalgebra::Vector2;

use crate::types::OutsideWorkspace;

pub use crate::types::{JointLimits, JointReference, LimitsError, Measurement};

/// What a controller asks of the actuators at one tick, with the signals worth logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Actuator torque tau in N m, (left, right), before the plant's saturation.
    pub torque: Vector2<f64>,
    /// Desired actuator angles psi^d in radians. NaN for a controller with no actuator-space
    /// reference (the Jacobian-transpose PD).
    pub psi_desired: Vector2<f64>,
    /// Desired actuator velocities psi_dot^d in rad/s. NaN as for `psi_desired`.
    pub psi_dot_desired: Vector2<f64>,
    /// The controller's estimate of the joint angles, q = f(psi) from the mapping at the
    /// measured psi; NaN if the mapping could not evaluate it.
    pub q_estimate: Vector2<f64>,
    /// The controller's estimate of the joint velocities, q_dot = J psi_dot; NaN as above.
    pub q_dot_estimate: Vector2<f64>,
}

/// How one control tick went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickStatus {
    /// Wall time of the tick in seconds, measured with [`std::time::Instant`] from the call to
    /// its return.
    pub compute_s: f64,
    /// The tick hit its deadline and stopped evaluating rollouts early (MPPI only).
    pub timed_out: bool,
    /// Rollouts whose cost was evaluated this tick (0 for controllers without rollouts).
    pub rollouts_evaluated: usize,
    /// Something that made this tick's command less than the control law intends, if any.
    pub fault: Option<TickFault>,
}

impl TickStatus {
    /// The status of a tick without rollouts or deadline that started at `start`.
    pub fn direct(start: std::time::Instant, fault: Option<TickFault>) -> Self {
        Self {
            compute_s: start.elapsed().as_secs_f64(),
            timed_out: false,
            rollouts_evaluated: 0,
            fault,
        }
    }
}

/// A degraded tick: the command is still finite, but reduced or held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TickFault {
    /// The mapping could not evaluate the measured actuator angles. The PD outputs zero torque;
    /// MPPI still optimises (its rollouts may reach the workspace) but has no joint estimate.
    OutsideWorkspace(OutsideWorkspace),
    /// Every evaluated MPPI rollout had a non-finite cost (it left the mapping's workspace), so
    /// the nominal input sequence was kept unchanged this tick.
    NoFiniteRollout,
    /// The MPC's QP solver reported no solution (a numerical failure or its iteration limit:
    /// the joint limits are soft, so the QP is always feasible); the tick fell back to the
    /// clipped-reference PD with the MPC's `fallback_kp`, `fallback_kd`.
    SolverFailed,
    /// A motor's reading was lost (not finite): the tick ran on its last good angle with zero
    /// velocity ([`guard`]).
    ReadingHeld,
    /// A motor's reading was lost before any good one: zero torque ([`guard`]).
    ReadingLost,
}

/// An actuation controller: measured actuator state and a joint reference in, torque out.
pub trait Controller: Send {
    /// A short name for reports ("mppi", "pd").
    fn name(&self) -> &str;

    /// Start a new episode at the measured state: clear internal state and re-seed any random
    /// number generator, so that episodes are reproducible.
    fn reset(&mut self, m: &Measurement);

    /// One control tick. `limits` are the joint limits to respect this tick, if any
    /// (controllers that cannot respect limits ignore them).
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus);

    /// One control tick on a held reading: a motor's reading was lost and `m` holds its last
    /// good angle with zero velocity ([`guard`]). By default the control law runs on it as on
    /// any reading; a controller with a better fallback overrides this (MPPI holds its plan).
    fn tick_held(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        self.tick(m, r, limits)
    }
}

/// The toy mappings ([`crate::mapping::test_support`]) and a toy plant, shared by the
/// controllers' unit tests.
#[cfg(test)]
pub(crate) mod test_support {
    use nalgebra::Vector2;

    pub use crate::mapping::test_support::{A, LinearMapping, NonlinearMapping, WORKSPACE};

    /// A double integrator per actuator, I psi_ddot = tau, stepped by semi-implicit Euler:
    /// the simplest plant a torque controller can be closed around.
    pub struct DoubleIntegrator {
        /// Reflected inertia in kg m^2 (the ankle motors' 0.03).
        pub inertia: f64,
        pub dt: f64,
        pub psi: Vector2<f64>,
        pub psi_dot: Vector2<f64>,
    }

    impl DoubleIntegrator {
        pub fn at_rest(psi: Vector2<f64>) -> Self {
            Self {
                inertia: 0.03,
                dt: 0.001,
                psi,
                psi_dot: Vector2::zeros(),
            }
        }
        pub fn measure(&self) -> super::Measurement {
            super::Measurement {
                psi: self.psi,
                psi_dot: self.psi_dot,
            }
        }
        pub fn step(&mut self, torque: Vector2<f64>) {
            self.psi_dot += torque / self.inertia * self.dt;
            self.psi += self.psi_dot * self.dt;
        }
    }
}
