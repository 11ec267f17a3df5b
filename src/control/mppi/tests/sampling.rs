//! The sampling schemes (mirrored pairs, smooth exploration), the weights of Eq. 4 under
//! extreme costs, the adaptive temperature and the shift of the plan.

use super::*;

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
