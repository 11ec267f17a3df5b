use std::sync::Arc;

use nalgebra::Vector2;

use crate::control::{Command, Controller, JointLimits, JointReference, Measurement, TickFault};
use crate::mapping::Mapping;
use crate::settings::SettingError;

use super::controller::*;
use super::settings::*;
use super::weights::path_integral_weights;
use crate::control::test_support::{DoubleIntegrator, LinearMapping, NonlinearMapping, WORKSPACE};

/// Paper settings without the deadline: the test machine is shared, and a timed-out tick
/// would make these runs depend on load.
pub(super) fn settings() -> MppiSettings {
    MppiSettings {
        deadline_s: f64::INFINITY,
        ..MppiSettings::default()
    }
}

pub(super) fn at(psi: Vector2<f64>) -> Measurement {
    Measurement {
        psi,
        psi_dot: Vector2::zeros(),
    }
}

pub(super) fn reference(q: Vector2<f64>) -> JointReference {
    JointReference {
        q,
        q_dot: Vector2::zeros(),
    }
}

/// The toy plants of the closed-loop tests.
#[derive(Clone, Copy)]
enum Plant {
    /// The 0.03 kg m^2 double integrator driven by the torque (lags psi^d).
    Torque,
    /// An ideal actuator that lands on psi^d: MPPI's rollout model is then exact.
    Kinematic,
}

/// The commands of 50 ticks toward (0.2, 0.1) rad on the torque-driven toy plant, from
/// rest, through the nonlinear toy map.
fn step_commands(s: MppiSettings) -> Vec<Command> {
    let mut mppi = Mppi::new(s, Arc::new(NonlinearMapping)).unwrap();
    let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
    mppi.reset(&plant.measure());
    (0..50)
        .map(|_| {
            let (c, _) = mppi.tick(&plant.measure(), &reference(Vector2::new(0.2, 0.1)), None);
            plant.step(c.torque);
            c
        })
        .collect()
}

/// What a closed-loop run saw.
struct Run {
    /// RMS joint error against `goal` over the second half of the run, rad.
    settled_rms: f64,
    /// Largest limit violation of the true joint state, rad.
    worst_violation: f64,
}

/// Runs `mppi` from rest at psi = 0 toward `target` for `ticks` ticks.
fn closed_loop(
    mppi: &mut Mppi,
    mapping: &dyn Mapping,
    plant_kind: Plant,
    target: Vector2<f64>,
    goal: Vector2<f64>,
    limits: Option<&JointLimits>,
    ticks: usize,
) -> Run {
    let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
    mppi.reset(&plant.measure());
    let (mut worst_violation, mut sum_sq) = (0.0_f64, 0.0);
    for k in 0..ticks {
        let (command, status) = mppi.tick(&plant.measure(), &reference(target), limits);
        assert!(command.torque.iter().all(|t| t.is_finite()));
        assert!(!status.timed_out);
        match plant_kind {
            Plant::Torque => plant.step(command.torque),
            Plant::Kinematic => {
                plant.psi = command.psi_desired;
                plant.psi_dot = command.psi_dot_desired;
            }
        }
        let q = mapping.joint(plant.psi).unwrap();
        if let Some(l) = limits {
            worst_violation = worst_violation.max(l.violation(q));
        }
        if k >= ticks / 2 {
            sum_sq += (q - goal).norm_squared();
        }
    }
    Run {
        settled_rms: (sum_sq / (ticks - ticks / 2) as f64).sqrt(),
        worst_violation,
    }
}

mod sampling;
mod settings;

#[test]
fn converges_to_a_reachable_target() {
    for mapping in [
        Arc::new(LinearMapping) as Arc<dyn Mapping>,
        Arc::new(NonlinearMapping),
    ] {
        let mut mppi = Mppi::new(settings(), mapping.clone()).unwrap();
        let target = Vector2::new(0.25, 0.15);
        let run = closed_loop(
            &mut mppi,
            mapping.as_ref(),
            Plant::Torque,
            target,
            target,
            None,
            1000,
        );
        // 5 mrad: twice the 2.0-2.7 mrad seen over seeds 0-4 on both maps. The settled
        // error is the sampling jitter of N = 200 draws (see `control_weight`); a controller
        // that did not converge would be off by O(0.1) rad.
        assert!(
            run.settled_rms < 5e-3,
            "{}: RMS {} rad",
            mapping.name(),
            run.settled_rms
        );
    }
}

#[test]
fn respects_limits_on_a_step_toward_a_target_outside_them() {
    let mapping = Arc::new(LinearMapping);
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.1, 0.05)).unwrap();
    let target = Vector2::new(0.25, 0.15);
    let corner = limits.upper();
    for (plant, tolerance) in [
        // The rollout model is exact; what is left is the convex combination of weighted
        // rollouts (all inside, the box and the map being convex and linear) plus the tiny
        // weights of violating ones.
        (Plant::Kinematic, 1e-3),
        // The torque-driven plant lags and overshoots psi^d, which the rollouts, starting
        // from the measured psi, do not see: 15 mrad is 1.5x the worst of seeds 0-4
        // (the paper reports ~0.01 rad against its limits).
        (Plant::Torque, 15e-3),
    ] {
        let mut mppi = Mppi::new(settings(), mapping.clone()).unwrap();
        let run = closed_loop(
            &mut mppi,
            mapping.as_ref(),
            plant,
            target,
            corner,
            Some(&limits),
            1000,
        );
        assert!(
            run.worst_violation < tolerance,
            "violation {} rad",
            run.worst_violation
        );
        // It still settles at the corner of the box nearest the target (the 5 mrad of the
        // free step).
        assert!(
            run.settled_rms < 5e-3,
            "RMS to the corner {} rad",
            run.settled_rms
        );
    }
}

#[test]
fn velocity_feedforward_removes_the_lag_behind_a_moving_reference() {
    let mapping = Arc::new(NonlinearMapping);
    let velocity = Vector2::new(0.5, -0.3);
    // RMS joint error over the second half of 600 ticks following q^d = v t.
    let lag = |velocity_feedforward| {
        let s = MppiSettings {
            velocity_feedforward,
            ..settings()
        };
        let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
        let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
        mppi.reset(&plant.measure());
        let mut sum_sq = 0.0;
        for k in 0..600 {
            let t = k as f64 * 1e-3;
            let r = JointReference {
                q: velocity * t,
                q_dot: velocity,
            };
            let (c, _) = mppi.tick(&plant.measure(), &r, None);
            plant.psi = c.psi_desired;
            plant.psi_dot = c.psi_dot_desired;
            if k >= 300 {
                let q = mapping.joint(plant.psi).unwrap();
                sum_sq += (q - velocity * (t + 1e-3)).norm_squared();
            }
        }
        (sum_sq / 300.0).sqrt()
    };
    let (plain, feedforward) = (lag(false), lag(true));
    // R's pull toward u = 0 holds the joints back by several mrad at 0.5 rad/s; centred
    // on u_ref, with the reference previewed along the horizon, the cost no longer pulls
    // and the kinematic plant lands on q^d. Seen: 8.2 mrad vs 1.9 urad.
    assert!(plain > 2e-3, "no lag to remove: {plain} rad");
    assert!(
        feedforward < 0.02 * plain,
        "feedforward {feedforward} rad vs {plain} rad"
    );
}

#[test]
fn velocity_feedforward_leaves_a_still_reference_alone() {
    let run = |velocity_feedforward| {
        step_commands(MppiSettings {
            velocity_feedforward,
            ..settings()
        })
    };
    assert_eq!(run(false), run(true));
}

#[test]
fn same_seed_same_commands_bit_for_bit() {
    let run = |chunk_rollouts, threads| {
        let s = MppiSettings {
            chunk_rollouts,
            threads,
            parallel_min_rollouts: 1,
            ..settings()
        };
        let mut mppi = Mppi::new(s, Arc::new(NonlinearMapping)).unwrap();
        let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
        let mut out = Vec::new();
        // Two episodes: reset must re-seed.
        for _ in 0..2 {
            plant = DoubleIntegrator::at_rest(Vector2::zeros());
            mppi.reset(&plant.measure());
            for _ in 0..50 {
                let (c, _) = mppi.tick(&plant.measure(), &reference(Vector2::new(0.2, 0.1)), None);
                plant.step(c.torque);
                out.push(c);
            }
        }
        let _ = plant;
        out
    };
    let a = run(32, 1);
    assert_eq!(a[..50], a[50..], "reset re-seeds");
    assert_eq!(a, run(32, 1));
    assert_eq!(a, run(7, 1), "the chunk size does not change the result");
    assert_eq!(a, run(7, 3), "nor does the thread count");
    let independent = |chunk_rollouts, threads| {
        step_commands(MppiSettings {
            chunk_rollouts,
            threads,
            parallel_min_rollouts: 1,
            sampling: Sampling::Independent,
            ..settings()
        })
    };
    let b = independent(32, 1);
    assert_ne!(a[..50], b[..], "the sampling scheme matters");
    assert_eq!(b, independent(7, 3), "independent draws too");
    // A horizon read at run time (not one of the unrolled ones) with smooth exploration:
    // chunks of 7 start at odd rollouts, whose mirrors are drawn again after the filter.
    let smooth = |chunk_rollouts, threads| {
        step_commands(MppiSettings {
            chunk_rollouts,
            threads,
            parallel_min_rollouts: 1,
            horizon: 7,
            noise_correlation: 0.5,
            ..settings()
        })
    };
    let c = smooth(128, 1);
    assert_ne!(a[..50], c[..], "the horizon and the filter matter");
    assert_eq!(
        c,
        smooth(7, 1),
        "a run-time horizon with the filter: chunks"
    );
    assert_eq!(c, smooth(7, 3), "and threads");
    let mut other = Mppi::new(
        MppiSettings {
            seed: 1,
            ..settings()
        },
        Arc::new(NonlinearMapping),
    )
    .unwrap();
    other.reset(&at(Vector2::zeros()));
    let (c, _) = other.tick(
        &at(Vector2::zeros()),
        &reference(Vector2::new(0.2, 0.1)),
        None,
    );
    assert_ne!(c, a[0], "another seed gives other draws");
}

#[test]
fn zero_deadline_times_out_with_a_finite_command() {
    let s = MppiSettings {
        deadline_s: 1e-12,
        ..settings()
    };
    let chunk = s.chunk_rollouts;
    assert!(chunk < s.rollouts, "more than one chunk");
    let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
    mppi.reset(&at(Vector2::zeros()));
    let (c, status) = mppi.tick(
        &at(Vector2::zeros()),
        &reference(Vector2::new(0.2, 0.0)),
        None,
    );
    assert!(status.timed_out);
    assert_eq!(
        status.rollouts_evaluated, chunk,
        "one chunk, then the deadline"
    );
    assert_eq!(mppi.last_weights().len(), chunk);
    assert!(
        c.torque
            .iter()
            .chain(c.psi_dot_desired.iter())
            .all(|x| x.is_finite())
    );
    assert!(status.compute_s > 0.0);
}

#[test]
fn rollouts_leaving_the_workspace_get_no_weight() {
    let mut mppi = Mppi::new(settings(), Arc::new(NonlinearMapping)).unwrap();
    // At the edge of the workspace about half the rollouts step outside.
    let m = at(Vector2::new(WORKSPACE, 0.0));
    mppi.reset(&m);
    let (c, status) = mppi.tick(&m, &reference(Vector2::zeros()), None);
    assert!(status.fault.is_none());
    let outside = mppi.last_costs().iter().filter(|s| s.is_infinite()).count();
    assert!(outside > 20 && outside < 180, "{outside} rollouts outside");
    for (s, w) in mppi.last_costs().iter().zip(mppi.last_weights()) {
        if s.is_infinite() {
            assert_eq!(*w, 0.0);
        }
    }
    assert!(c.torque.iter().all(|t| t.is_finite()));

    // Entirely outside: no finite rollout, u kept, estimates NaN, torque still finite.
    let m = at(Vector2::new(2.0, 0.0));
    mppi.reset(&m);
    let (c, status) = mppi.tick(&m, &reference(Vector2::zeros()), None);
    assert!(matches!(status.fault, Some(TickFault::OutsideWorkspace(_))));
    assert!(mppi.nominal_inputs().iter().all(|u| *u == Vector2::zeros()));
    assert_eq!(c.torque, Vector2::zeros());
    assert!(c.q_estimate[0].is_nan());
}

#[test]
fn estimates_come_from_the_mapping() {
    let mut mppi = Mppi::new(settings(), Arc::new(LinearMapping)).unwrap();
    let m = Measurement {
        psi: Vector2::new(0.1, -0.2),
        psi_dot: Vector2::new(1.0, 2.0),
    };
    let (c, _) = mppi.tick(&m, &reference(Vector2::zeros()), None);
    let a = crate::control::test_support::A;
    assert_eq!(c.q_estimate, a * m.psi);
    assert_eq!(c.q_dot_estimate, a * m.psi_dot);
    // psi^d started at the measurement (tick before reset) and moved by u_0 dt.
    assert_eq!(c.psi_desired, m.psi + c.psi_dot_desired * 0.001);
}
