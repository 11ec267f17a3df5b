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
fn antithetic_pairs_mirror_each_other_across_chunks() {
    for chunk_rollouts in [32, 7] {
        let s = MppiSettings {
            chunk_rollouts,
            ..settings()
        };
        let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
        mppi.reset(&at(Vector2::zeros()));
        let (mut sum_sq, mut count) = (0.0, 0);
        for _ in 0..20 {
            mppi.tick(
                &at(Vector2::zeros()),
                &reference(Vector2::new(0.1, 0.0)),
                None,
            );
            let (c, horizon) = (&mppi.cache, mppi.settings.horizon);
            for du in [&c.perturbation_left, &c.perturbation_right] {
                for (first, second) in du
                    .chunks_exact(horizon)
                    .step_by(2)
                    .zip(du.chunks_exact(horizon).skip(1).step_by(2))
                {
                    for h in 0..horizon {
                        assert_eq!(second[h], -first[h], "chunks of {chunk_rollouts}");
                    }
                }
                sum_sq += du.iter().map(|d| d * d).sum::<f64>();
                count += du.len();
            }
        }
        // Each draw is still N(0, 9): 24,000 draws, half of them independent, estimate the
        // variance within ~1.3% (one standard error); 6% is over four of them.
        let variance = sum_sq / count as f64;
        assert!((variance - 9.0).abs() < 0.54, "variance {variance}");
    }
}

#[test]
fn an_unpaired_last_rollout_stays_out_of_the_update() {
    // At rest on the target with an exact model, paired draws leave u at zero; an
    // unpaired draw would not: it moves u on the first tick and, held at rest over 50
    // ticks, up to 0.4 rad/s at N = 201 and 6.6 rad/s with a deadline after 7 rollouts.
    // Enough pairs that the rest point holds
    // (with 3 pairs the rounding of the rest pose grows; see `Sampling`).
    let mapping = Arc::new(LinearMapping);
    let target = Vector2::new(0.1, 0.05);
    let psi = crate::control::test_support::A.try_inverse().unwrap() * target;
    for (rollouts, chunk_rollouts, deadline_s) in [
        (201, 32, f64::INFINITY),
        (400, 201, 1e-12),
        (201, 201, f64::INFINITY),
    ] {
        let s = MppiSettings {
            rollouts,
            chunk_rollouts,
            deadline_s,
            ..settings()
        };
        let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
        mppi.reset(&at(psi));
        for _ in 0..20 {
            let (c, status) = mppi.tick(&at(psi), &reference(target), None);
            // 1e-6 rad/s: rounding of the rest pose (seen 2.5e-9), far below the unpaired
            // draw's 0.4-7 rad/s.
            assert!(
                c.psi_dot_desired.abs().max() < 1e-6,
                "N {rollouts}, chunks of {chunk_rollouts}: u0 {}",
                c.psi_dot_desired
            );
            // The odd count was evaluated; the even prefix was used.
            assert_eq!(status.rollouts_evaluated % 2, 1);
            assert_eq!(mppi.last_weights().len(), status.rollouts_evaluated - 1);
        }
    }
}

#[test]
fn antithetic_pairs_cancel_the_sampling_jitter_at_rest() {
    let mapping = Arc::new(LinearMapping);
    let target = Vector2::new(0.1, 0.05);
    let jitter = |sampling, plant| {
        let s = MppiSettings {
            sampling,
            ..settings()
        };
        let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
        closed_loop(
            &mut mppi,
            mapping.as_ref(),
            plant,
            target,
            target,
            None,
            1000,
        )
        .settled_rms
    };
    for plant in [Plant::Kinematic, Plant::Torque] {
        let independent = jitter(Sampling::Independent, plant);
        let antithetic = jitter(Sampling::Antithetic, plant);
        // Independent draws leave a random update of ~ sigma / sqrt(N_eff) in u each tick
        // (seen: 1.3-1.4 mrad RMS in q on both plants); mirrored pairs cancel its even part
        // exactly, and at rest on the target the odd part vanishes too: seen 4e-13 rad, i.e.
        // rounding. (On MuJoCo gravity keeps a slope, and 0.04 mrad remains.)
        assert!(
            antithetic < 0.01 * independent,
            "antithetic {antithetic} rad vs independent {independent} rad"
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
fn weights_are_finite_and_normalised_when_every_rollout_violates() {
    let mapping = Arc::new(LinearMapping);
    let mut mppi = Mppi::new(settings(), mapping).unwrap();
    // Limits far from psi = 0: every state of every rollout is outside.
    let limits = JointLimits::new(Vector2::new(1.0, 1.0), Vector2::new(2.0, 2.0)).unwrap();
    mppi.reset(&at(Vector2::zeros()));
    let (command, status) = mppi.tick(
        &at(Vector2::zeros()),
        &reference(Vector2::new(1.5, 1.5)),
        Some(&limits),
    );
    assert!(status.fault.is_none());
    assert!(command.torque.iter().all(|t| t.is_finite()));
    assert!(mppi.last_costs().iter().all(|&s| s >= 3e6));
    let w = mppi.last_weights();
    assert_eq!(w.len(), 200);
    assert!(w.iter().all(|w| w.is_finite() && *w >= 0.0));
    // 1e-12: the rounding of a sum of 200 terms in [0, 1].
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn weights_survive_huge_and_non_finite_costs() {
    let mut w = [0.0; 5];
    let costs = [1e12, 1e12 + 0.05, f64::NAN, f64::INFINITY, 2e12];
    assert_eq!(path_integral_weights(&costs, 0.1, &mut w), 3);
    assert!(w.iter().all(|w| w.is_finite()));
    assert_eq!((w[2], w[3], w[4]), (0.0, 0.0, 0.0));
    // exp(-0.5) between the two near-best rollouts; 1e-4 relative because ulp(1e12) is
    // 1.2e-4 and enters the exponent divided by lambda = 0.1.
    assert!((w[1] / w[0] - (-0.5_f64).exp()).abs() < 1e-3);
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);

    let none = [f64::NAN, f64::INFINITY];
    let mut w = [0.5; 2];
    assert_eq!(path_integral_weights(&none, 0.1, &mut w), 0);
    assert_eq!(w, [0.0, 0.0]);
}

#[test]
fn a_constant_cost_shift_leaves_the_update_unchanged() {
    // Eq. (4) is invariant to S_n -> S_n + c; check it on the weights directly ...
    let costs: Vec<f64> = (0..50)
        .map(|i| (i as f64 * 0.37).sin().abs() * 3.0)
        .collect();
    let shifted: Vec<f64> = costs.iter().map(|s| s + 1e6).collect();
    let (mut w, mut w_shifted) = (vec![0.0; 50], vec![0.0; 50]);
    path_integral_weights(&costs, 0.1, &mut w);
    path_integral_weights(&shifted, 0.1, &mut w_shifted);
    for (a, b) in w.iter().zip(&w_shifted) {
        // ulp(1e6) = 1.2e-10, amplified 10x by 1/lambda in the exponent.
        assert!((a - b).abs() < 1e-8, "{a} vs {b}");
    }

    // ... and end to end: limits that every rollout state violates add exactly
    // T * 1e6 to every S_n, so the command equals the one computed without limits.
    let mapping = Arc::new(LinearMapping);
    let limits = JointLimits::new(Vector2::new(1.0, 1.0), Vector2::new(2.0, 2.0)).unwrap();
    let mut free = Mppi::new(settings(), mapping.clone()).unwrap();
    let mut boxed = Mppi::new(settings(), mapping).unwrap();
    let m = at(Vector2::new(0.01, -0.02));
    free.reset(&m);
    boxed.reset(&m);
    for _ in 0..5 {
        let r = reference(Vector2::new(0.2, 0.1));
        let (a, _) = free.tick(&m, &r, None);
        let (b, _) = boxed.tick(&m, &r, Some(&limits));
        // 1e-6 rad/s: the shift costs ~1e-9 relative precision in the weights (above),
        // times perturbations of a few rad/s, accumulated over 5 ticks.
        assert!((a.psi_dot_desired - b.psi_dot_desired).abs().max() < 1e-6);
    }
}

#[test]
fn validation_names_the_field() {
    let cases: [(&str, MppiSettings); 12] = [
        (
            "rollouts",
            MppiSettings {
                rollouts: 0,
                ..settings()
            },
        ),
        (
            "horizon",
            MppiSettings {
                horizon: 0,
                ..settings()
            },
        ),
        (
            "chunk_rollouts",
            MppiSettings {
                chunk_rollouts: 0,
                ..settings()
            },
        ),
        (
            "dt",
            MppiSettings {
                dt: -0.001,
                ..settings()
            },
        ),
        (
            "dt",
            MppiSettings {
                dt: f64::NAN,
                ..settings()
            },
        ),
        (
            "exploration_variance",
            MppiSettings {
                exploration_variance: 0.0,
                ..settings()
            },
        ),
        (
            "temperature",
            MppiSettings {
                temperature: f64::NAN,
                ..settings()
            },
        ),
        (
            "tracking_weight",
            MppiSettings {
                tracking_weight: -1.0,
                ..settings()
            },
        ),
        (
            "limit_penalty",
            MppiSettings {
                limit_penalty: f64::NAN,
                ..settings()
            },
        ),
        (
            "control_weight",
            MppiSettings {
                control_weight: [0.0, -1.0],
                ..settings()
            },
        ),
        (
            "deadline_s",
            MppiSettings {
                deadline_s: f64::NAN,
                ..settings()
            },
        ),
        (
            "max_position_lead",
            MppiSettings {
                max_position_lead: Some(0.0),
                ..settings()
            },
        ),
    ];
    for (name, s) in cases {
        let err = s.validate().unwrap_err();
        let SettingError::Invalid { path, .. } = &err else {
            panic!("{err}")
        };
        assert_eq!(path, name);
        assert!(err.to_string().contains(name));
        assert!(Mppi::new(s, Arc::new(LinearMapping)).is_err());
    }
    assert!(MppiSettings::default().validate().is_ok());
}

#[test]
fn settings_load_from_toml_with_paper_defaults() {
    let table: toml::Table = "temperature = 1.0\ndeadline_s = inf".parse().unwrap();
    let s: MppiSettings = crate::settings::from_table(&table).unwrap();
    assert_eq!(s.temperature, 1.0);
    assert_eq!(s.deadline_s, f64::INFINITY);
    assert_eq!(
        (s.rollouts, s.horizon, s.exploration_variance),
        (200, 3, 9.0)
    );
    let typo: toml::Table = "rolouts = 10".parse().unwrap();
    assert!(crate::settings::from_table::<MppiSettings>(&typo).is_err());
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

#[test]
fn a_tick_too_large_for_memory_is_refused_before_anything_is_allocated() {
    let s = MppiSettings {
        rollouts: 2_000_001,
        horizon: 2,
        ..MppiSettings::default()
    };
    let SettingError::Invalid { path, .. } = s.validate().unwrap_err() else {
        panic!()
    };
    assert_eq!(path, "rollouts");
    let at_bound = MppiSettings {
        rollouts: MAX_ROLLOUT_STEPS / 20,
        horizon: 20,
        ..MppiSettings::default()
    };
    assert!(at_bound.validate().is_ok());
}

#[test]
fn smooth_exploration_correlates_consecutive_steps_and_keeps_the_variance() {
    let rho = 0.8;
    let s = MppiSettings {
        horizon: 5,
        rollouts: 400,
        noise_correlation: rho,
        ..settings()
    };
    let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
    mppi.reset(&at(Vector2::zeros()));
    let (mut sq, mut cross, mut n, mut pairs) = (0.0, 0.0, 0usize, 0usize);
    for _ in 0..10 {
        mppi.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(0.1, 0.0)),
            None,
        );
        let c = &mppi.cache;
        for du in [&c.perturbation_left, &c.perturbation_right] {
            for seq in du.chunks_exact(5) {
                for h in 0..5 {
                    sq += seq[h] * seq[h];
                    n += 1;
                    if h > 0 {
                        cross += seq[h] * seq[h - 1];
                        pairs += 1;
                    }
                }
            }
        }
    }
    let (variance, lag1) = (sq / n as f64, cross / pairs as f64 / 9.0);
    // 20,000 draws (half mirrored): the variance within a few percent of nu = 9, the lag-1
    // correlation within a few hundredths of rho.
    assert!((variance / 9.0 - 1.0).abs() < 0.06, "variance {variance}");
    assert!((lag1 - rho).abs() < 0.04, "lag-1 correlation {lag1}");
}

#[test]
fn the_adaptive_temperature_steers_the_effective_sample_size_to_its_target() {
    for target in [0.05, 0.3] {
        let s = MppiSettings {
            ess_target: target,
            temperature_rate: 0.2,
            ..settings()
        };
        let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
        mppi.reset(&at(Vector2::zeros()));
        let mut last = Vec::new();
        for k in 0..400 {
            mppi.tick(
                &at(Vector2::zeros()),
                &reference(Vector2::new(0.1, 0.05)),
                None,
            );
            if k >= 300 {
                let w = &mppi.cache.weights[..mppi.used];
                last.push(1.0 / w.iter().map(|w| w * w).sum::<f64>() / w.len() as f64);
            }
        }
        let mean = last.iter().sum::<f64>() / last.len() as f64;
        assert!(
            (mean / target - 1.0).abs() < 0.25,
            "target {target}: ESS/N {mean}"
        );
        assert!(mppi.temperature != 0.1, "lambda moved");
    }
    // Off (the default): lambda stays the setting's.
    let mut mppi = Mppi::new(settings(), Arc::new(LinearMapping)).unwrap();
    mppi.reset(&at(Vector2::zeros()));
    mppi.tick(
        &at(Vector2::zeros()),
        &reference(Vector2::new(0.1, 0.0)),
        None,
    );
    assert_eq!(mppi.temperature, 0.1);
}

#[test]
fn the_paper_literal_preset_sets_the_four_choices_and_a_table_overrides_it() {
    let table: toml::Table = "preset = \"paper_literal\"\nshift = \"repeat\"\ntemperature = 1.0\n"
        .parse()
        .unwrap();
    let expanded = super::with_preset(&table).unwrap();
    let s: MppiSettings = crate::settings::from_table(&expanded).unwrap();
    assert_eq!(s.rollout_origin, RolloutOrigin::Measured);
    assert_eq!(s.sampling, Sampling::Independent);
    assert_eq!(s.control_cost, ControlCost::Information);
    assert_eq!(s.shift, Shift::Repeat, "the table's own key wins");
    assert_eq!(s.temperature, 1.0);
    let bad: toml::Table = "preset = \"williams\"".parse().unwrap();
    let err = (super::KIND.parse)(&bad).unwrap_err().to_string();
    assert!(
        err.contains("williams") && err.contains("paper_literal"),
        "{err}"
    );
}

#[test]
fn the_zero_shift_empties_the_last_step_and_the_information_cost_is_lambda_u_sigma_inv_du() {
    for shift in [Shift::Repeat, Shift::Zero] {
        let s = MppiSettings {
            shift,
            ..settings()
        };
        let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
        mppi.reset(&at(Vector2::zeros()));
        mppi.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(0.1, 0.0)),
            None,
        );
        let c = &mppi.cache.nominal;
        let h = c.len();
        match shift {
            Shift::Zero => assert_eq!(c[h - 1], Vector2::zeros()),
            Shift::Repeat => assert_eq!(c[h - 1], c[h - 2]),
        }
    }
    // The information form: with the nominal u and the draws fixed, two rollouts' costs
    // differ from Eq. (3)'s by exactly the terms that form leaves out.
    let base = MppiSettings {
        sampling: Sampling::Independent,
        ..settings()
    };
    let costs = |cost: ControlCost| {
        let mut mppi = Mppi::new(
            MppiSettings {
                control_cost: cost,
                ..base.clone()
            },
            Arc::new(LinearMapping),
        )
        .unwrap();
        mppi.reset(&at(Vector2::zeros()));
        // A fixed non-zero nominal sequence, the same for both forms (the tick's costs are
        // computed on it before the update).
        let nominal = vec![
            Vector2::new(0.3, -0.2),
            Vector2::new(0.1, 0.4),
            Vector2::new(-0.2, 0.1),
        ];
        mppi.cache.nominal.copy_from_slice(&nominal);
        mppi.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(0.1, 0.0)),
            None,
        );
        (
            nominal,
            mppi.cache.costs.clone(),
            mppi.cache.perturbation_left.clone(),
            mppi.cache.perturbation_right.clone(),
        )
    };
    let (u, eq3, dl, dr) = costs(ControlCost::Eq3);
    let (u2, info, dl2, dr2) = costs(ControlCost::Information);
    assert_eq!(
        (u.clone(), dl.clone(), dr.clone()),
        (u2, dl2, dr2),
        "same nominal and draws"
    );
    let (t, nu, r) = (
        base.temperature,
        base.exploration_variance,
        base.control_weight[0],
    );
    for n in 0..8 {
        let mut expected = eq3[n];
        for h in 0..base.horizon {
            let (a, b) = (dl[n * base.horizon + h], dr[n * base.horizon + h]);
            let eq3_control = r
                * (0.5 * (1.0 - 1.0 / nu) * (a * a + b * b)
                    + u[h][0] * a
                    + u[h][1] * b
                    + 0.5 * (u[h][0] * u[h][0] + u[h][1] * u[h][1]));
            let information = t / nu * (u[h][0] * a + u[h][1] * b);
            expected += information - eq3_control;
        }
        assert!(
            (info[n] - expected).abs() < 1e-9 * (1.0 + expected.abs()),
            "{n}: {} vs {expected}",
            info[n]
        );
    }
}
