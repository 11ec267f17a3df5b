//! The 1 kHz closed loop: measure, control, saturate, step.
//!
//! Every millisecond of simulated time the loop reads what the robot measures (actuator angles
//! and velocities, through the robot's sensor stage), asks the controller for torques, passes
//! them through the actuator stage, saturates them at the motor limits, applies the
//! disturbance torques on the foot and steps MuJoCo once. The true joint state is logged
//! beside it for evaluation; the controller never sees it.

use std::time::{Duration, Instant};

use nalgebra::Vector2;

use crate::control::{Controller, JointLimits, JointReference};
use crate::plant::robot::Robot;
use crate::plant::{Plant, PlantError};
use crate::sim::reference::Reference;
use crate::sim::trace::{RealtimeReport, Trace};

/// How to pace the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// As fast as the machine goes (the default: faster than real time).
    #[default]
    AsFastAsPossible,
    /// On the wall clock: each tick starts one timestep after the last (a real-time
    /// deployment's view; the simulator steps in the same loop). The loop waits for each
    /// slot by spinning on its absolute start time.
    RealTime,
    /// On the wall clock as [`Pacing::RealTime`], but the loop sleeps on each slot's absolute
    /// start (`clock_nanosleep` with `TIMER_ABSTIME`) until [`SPIN_MARGIN_S`] before it and
    /// spins only the rest: the wait for a `SCHED_FIFO` thread, which the kernel throttles
    /// when it spins (`sched_rt_runtime_us`: 950 ms of every second by default).
    RealTimeSleeping,
}

/// How long before its slot a sleeping wait ([`Pacing::RealTimeSleeping`]) wakes to spin, s.
pub const SPIN_MARGIN_S: f64 = 50e-6;

impl Pacing {
    /// Whether the loop runs on the wall clock.
    pub fn is_realtime(self) -> bool {
        self != Self::AsFastAsPossible
    }
}

/// CLOCK_MONOTONIC now, the clock [`Instant`] reads on Linux.
fn monotonic_now() -> libc::timespec {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid timespec to write to.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts
}

/// Sleeps until `origin + offset_s` on CLOCK_MONOTONIC (an absolute deadline: no drift).
fn sleep_until(origin: libc::timespec, offset_s: f64) {
    if offset_s <= 0.0 {
        return;
    }
    let ns = origin.tv_nsec + (offset_s * 1e9) as libc::c_long;
    let target = libc::timespec {
        tv_sec: origin.tv_sec + ns / 1_000_000_000,
        tv_nsec: ns % 1_000_000_000,
    };
    // SAFETY: valid timespecs; an interrupted sleep (EINTR) returns early, and the spin after
    // it covers the rest.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &target,
            std::ptr::null_mut(),
        );
    }
}

/// What an episode asks of the loop: the reference to track, the limits to respect, how long
/// and how paced.
#[derive(Debug, Clone, Copy)]
pub struct Episode<'a> {
    /// The joint reference q^d(t).
    pub reference: &'a Reference,
    /// The joint limits handed to the controller, if any.
    pub limits: Option<&'a JointLimits>,
    /// Simulated time, s.
    pub duration_s: f64,
    /// As fast as possible, or on the wall clock.
    pub pacing: Pacing,
}

/// Runs one episode from rest at qpos0 for `duration_s` of simulated time. Each tick the
/// controller sees what the robot's sensor stage makes of MuJoCo's encoders, and its torque
/// passes the actuator stage before the plant saturates and applies it ([`Robot`]); the true
/// joint state goes to the trace for evaluation only. With [`Pacing::RealTime`] tick k starts
/// at k dt on the wall clock (a late tick is not skipped: the next ones run at once until the
/// loop is back on its schedule) and the trace carries a [`RealtimeReport`].
///
/// # Errors
/// [`PlantError`] if the simulation diverges, a signal stops the run, or the controller
/// returns a torque that is not finite (nothing non-finite reaches the plant).
pub fn run_episode(
    plant: &mut Plant,
    robot: &mut Robot,
    controller: &mut dyn Controller,
    name: &str,
    episode: &Episode<'_>,
) -> Result<Trace, PlantError> {
    let Episode {
        reference,
        limits,
        duration_s,
        pacing,
    } = *episode;
    plant.reset();
    robot.reset();
    let dt = plant.timestep();
    let ticks = (duration_s / dt).round() as usize;
    let mut trace = Trace::with_capacity(name, ticks);
    let disturbed = robot.spec().disturbance.is_active();
    let fresh = robot.spec().sensor.fresh;
    if disturbed {
        trace.external_torque.reserve(ticks);
    }
    let realtime = pacing.is_realtime();
    let sleeping = pacing == Pacing::RealTimeSleeping;
    let (mut lateness, mut ends) = if realtime {
        (Vec::with_capacity(ticks), Vec::with_capacity(ticks))
    } else {
        (Vec::new(), Vec::new())
    };
    let start = Instant::now();
    let origin = monotonic_now();
    for k in 0..ticks {
        let due = start + Duration::from_secs_f64(k as f64 * dt);
        if realtime {
            if sleeping {
                sleep_until(origin, k as f64 * dt - SPIN_MARGIN_S);
            }
            let mut now = Instant::now();
            while now < due {
                std::hint::spin_loop();
                now = Instant::now();
            }
            lateness.push((now - due).as_secs_f64());
        }
        let t = k as f64 * dt;
        if crate::sim::interrupt::interrupted() {
            return Err(PlantError::Interrupted { time: t });
        }
        let truth_psi = plant.measure();
        let m = robot.sense(truth_psi);
        if k == 0 {
            // A new episode starts from what the first tick measures.
            controller.reset(&m);
        }
        let (q_d, q_dot_d) = reference.at(t);
        let r = JointReference {
            q: q_d,
            q_dot: q_dot_d,
        };
        let (cmd, status) = controller.tick(&m, &r, limits);
        if !(cmd.torque[0].is_finite() && cmd.torque[1].is_finite()) {
            return Err(PlantError::NonFiniteCommand {
                controller: name.to_string(),
                tick: k as u64,
                time: t,
                left: cmd.torque[0],
                right: cmd.torque[1],
            });
        }
        let (asked, applied, tau) = apply_torque(plant, robot, cmd.torque, k, disturbed);
        if let Some(tau) = tau {
            trace.external_torque.push(tau.into());
        }
        let truth = plant.joint_truth();
        trace.t.push(t);
        trace.q_desired.push(q_d.into());
        trace.q_dot_desired.push(q_dot_d.into());
        trace.q_true.push(truth.q.into());
        trace.q_dot_true.push(truth.q_dot.into());
        trace.q_estimate.push(cmd.q_estimate.into());
        trace.psi.push(m.psi.into());
        trace.psi_true.push(truth_psi.psi.into());
        trace.psi_dot.push(m.psi_dot.into());
        trace.psi_desired.push(cmd.psi_desired.into());
        trace.torque.push(applied.into());
        trace
            .saturated
            .push(robot.speed_limited() || applied != asked);
        trace.compute_s.push(status.compute_s);
        trace.timed_out.push(status.timed_out);
        if let Some(fault) = &status.fault {
            trace.fallbacks.count(fault);
        }
        advance(plant, fresh)?;
        if realtime {
            ends.push(due.elapsed().as_secs_f64());
        }
        trace.loop_closure_error_m = trace.loop_closure_error_m.max(plant.check_loop_gap()?);
    }
    if realtime {
        let timeouts = trace.timed_out.iter().filter(|&&t| t).count();
        trace.realtime = Some(RealtimeReport::from_ticks(&lateness, &ends, dt, timeouts));
    }
    Ok(trace)
}

/// One tick's torque into the plant: through the robot's actuator stage and the plant's
/// saturation, and (`disturbed`) the robot's disturbance of tick `k`. Returns the torque
/// asked of the motors, the torque applied and the disturbance. [`run_episode`] and the
/// outside-driven [`Stepper`](crate::sim::stepper::Stepper) share it.
#[inline]
pub(crate) fn apply_torque(
    plant: &mut Plant,
    robot: &mut Robot,
    torque: Vector2<f64>,
    k: usize,
    disturbed: bool,
) -> (Vector2<f64>, Vector2<f64>, Option<Vector2<f64>>) {
    let asked = robot.actuate(torque, plant.motor_velocity());
    let applied = plant.set_torque(asked);
    let tau = disturbed.then(|| robot.disturbance(k));
    if let Some(tau) = tau {
        plant.set_external_torque(tau);
    }
    (asked, applied, tau)
}

/// One MuJoCo step, with the sensors read after it (`fresh`) or, as a sampled drive reads
/// them, before it.
///
/// # Errors
/// A diverging simulation.
#[inline]
pub(crate) fn advance(plant: &mut Plant, fresh: bool) -> Result<(), PlantError> {
    if fresh {
        plant.step_fresh()
    } else {
        plant.step()
    }
}
