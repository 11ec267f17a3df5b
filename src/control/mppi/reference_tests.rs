//! One MPPI update against pytorch_mppi's formulas, written out independently here
//! (issue: MPPI as the paper and the reference implementations write it).

use std::sync::Arc;

use nalgebra::Vector2;

use crate::control::{Controller, JointLimits};
use crate::mapping::Mapping;

use super::controller::*;
use super::settings::*;
use crate::control::test_support::NonlinearMapping;

use super::tests::{at, reference, settings};

/// One MPPI update as pytorch_mppi 0.9 (UM-ARM-Lab, `MPPI._command` and
/// `_compute_total_cost_batch`) computes it, written out on its own: the K x T noise array
/// given, `perturbed_action = U + noise`, the rollout cost summed over the states after each
/// step, the perturbation cost `sum(U * (lambda noise Sigma^-1))` (or the paper's Eq. 3 in
/// its place), `omega = exp(-(S - min S) / lambda) / eta`, `U += sum_k omega_k noise_k`.
/// Returns (costs, omega, updated U).
#[allow(clippy::too_many_arguments)]
fn pytorch_mppi_update(
    s: &MppiSettings,
    mapping: &dyn Mapping,
    psi0: Vector2<f64>,
    u: &[Vector2<f64>],
    noise: &[Vec<Vector2<f64>>],
    target: Vector2<f64>,
    limits: &JointLimits,
) -> (Vec<f64>, Vec<f64>, Vec<Vector2<f64>>) {
    let (lambda, nu) = (s.temperature, s.exploration_variance);
    let r = Vector2::from(s.control_weight);
    let costs: Vec<f64> = noise
        .iter()
        .map(|eps| {
            let mut state = psi0;
            let mut rollout = 0.0;
            let mut perturbation = 0.0;
            for (u_t, e) in u.iter().zip(eps) {
                state += (u_t + e) * s.dt;
                let q = mapping.joint(state).unwrap();
                let outside = (0..2).any(|i| q[i] < limits.lower()[i] || q[i] > limits.upper()[i]);
                rollout += s.tracking_weight * (target - q).norm_squared()
                    + if outside { s.limit_penalty } else { 0.0 };
                perturbation += match s.control_cost {
                    // lambda noise Sigma^-1 with Sigma = nu I, dotted with U.
                    ControlCost::Information => u_t.dot(&(e * (lambda / nu))),
                    // Eq. (3) of the paper.
                    ControlCost::Eq3 => {
                        0.5 * (1.0 - 1.0 / nu) * e.component_mul(&r).dot(e)
                            + u_t.component_mul(&r).dot(e)
                            + 0.5 * u_t.component_mul(&r).dot(u_t)
                    }
                };
            }
            rollout + perturbation
        })
        .collect();
    let beta = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let non_zero: Vec<f64> = costs.iter().map(|c| (-(c - beta) / lambda).exp()).collect();
    let eta: f64 = non_zero.iter().sum();
    let omega: Vec<f64> = non_zero.iter().map(|w| w / eta).collect();
    let updated = (0..u.len())
        .map(|t| {
            u[t] + omega
                .iter()
                .zip(noise)
                .map(|(w, e)| e[t] * *w)
                .sum::<Vector2<f64>>()
        })
        .collect();
    (costs, omega, updated)
}

/// pytorch_mppi's `shift_nominal_trajectory`: `U = roll(U, -1)`, then `U[-1] = u_init` (zero);
/// with `Shift::Repeat` the last element keeps the old last value instead.
fn pytorch_mppi_shift(u: &[Vector2<f64>], shift: Shift) -> Vec<Vector2<f64>> {
    let mut rolled: Vec<Vector2<f64>> = u[1..].iter().chain(&u[..1]).copied().collect();
    let last = rolled.len() - 1;
    rolled[last] = match shift {
        Shift::Zero => Vector2::zeros(),
        Shift::Repeat => u[last],
    };
    rolled
}

#[test]
fn one_update_equals_pytorch_mppis_formulas_for_both_cost_forms_and_both_shifts() {
    let psi0 = Vector2::new(0.12, 0.08);
    let target = Vector2::new(0.1, 0.0);
    // An upper pitch limit 1 mrad above the start, which some rollouts cross, so the penalty
    // takes part.
    let pitch0 = NonlinearMapping.joint(psi0).unwrap()[0];
    let limits =
        JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(pitch0 + 1e-3, 0.2)).unwrap();
    let nominal = [
        Vector2::new(1.5, -0.5),
        Vector2::new(0.4, 0.9),
        Vector2::new(-0.7, 0.2),
        Vector2::new(0.3, -1.1),
    ];
    let mut checked = 0;
    for control_cost in [ControlCost::Information, ControlCost::Eq3] {
        for shift in [Shift::Zero, Shift::Repeat] {
            for sampling in [Sampling::Independent, Sampling::Antithetic] {
                for temperature in [0.5, 5.0] {
                    let s = MppiSettings {
                        rollouts: 64,
                        horizon: nominal.len(),
                        temperature,
                        rollout_origin: RolloutOrigin::Measured,
                        control_cost,
                        shift,
                        sampling,
                        seed: 7,
                        ..settings()
                    };
                    let mapping = NonlinearMapping;
                    let mut mppi = Mppi::new(s.clone(), Arc::new(NonlinearMapping)).unwrap();
                    mppi.reset(&at(psi0));
                    mppi.cache.nominal.copy_from_slice(&nominal);
                    let (command, _) = mppi.tick(&at(psi0), &reference(target), Some(&limits));
                    // The noise array the tick drew, K x T.
                    let h = s.horizon;
                    let noise: Vec<Vec<Vector2<f64>>> = (0..s.rollouts)
                        .map(|k| {
                            (0..h)
                                .map(|t| {
                                    Vector2::new(
                                        mppi.cache.perturbation_left[k * h + t],
                                        mppi.cache.perturbation_right[k * h + t],
                                    )
                                })
                                .collect()
                        })
                        .collect();
                    let (costs, omega, updated) =
                        pytorch_mppi_update(&s, &mapping, psi0, &nominal, &noise, target, &limits);
                    assert!(
                        costs.iter().any(|c| *c > s.limit_penalty)
                            && costs.iter().any(|c| *c < s.limit_penalty),
                        "the limit splits the rollouts"
                    );
                    let case =
                        format!("{control_cost:?}, {shift:?}, {sampling:?}, lambda {temperature}");
                    for (k, (ours, theirs)) in mppi.last_costs().iter().zip(&costs).enumerate() {
                        assert!(
                            (ours - theirs).abs() <= 1e-10 * theirs.abs(),
                            "{case}: S_{k} {ours} vs {theirs}"
                        );
                    }
                    for (k, (ours, theirs)) in mppi.last_weights().iter().zip(&omega).enumerate() {
                        assert!(
                            (ours - theirs).abs() < 1e-9,
                            "{case}: w_{k} {ours} vs {theirs}"
                        );
                    }
                    assert!(
                        (command.psi_dot_desired - updated[0]).norm() < 1e-9,
                        "{case}: u_0"
                    );
                    let shifted = pytorch_mppi_shift(&updated, shift);
                    for (t, (ours, theirs)) in
                        mppi.nominal_inputs().iter().zip(&shifted).enumerate()
                    {
                        assert!(
                            (ours - theirs).norm() < 1e-9,
                            "{case}: U_{t} {ours} vs {theirs}"
                        );
                    }
                    // The weights are not degenerate: several rollouts carry the update.
                    let ess = 1.0 / omega.iter().map(|w| w * w).sum::<f64>();
                    assert!(ess > 1.5, "{case}: ESS {ess}");
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 16);
}

#[test]
fn the_papers_symbols_name_their_settings_and_both_names_at_once_are_refused() {
    let table: toml::Table = "lambda = 1.0\nnu = 4.0\nR = [0.05, 0.05]\n"
        .parse()
        .unwrap();
    let s: MppiSettings =
        crate::settings::from_table(&super::with_preset(&table).unwrap()).unwrap();
    assert_eq!(
        (s.temperature, s.exploration_variance, s.control_weight),
        (1.0, 4.0, [0.05, 0.05])
    );
    let both: toml::Table = "lambda = 1.0\ntemperature = 0.1\n".parse().unwrap();
    let err = (super::KIND.parse)(&both).unwrap_err().to_string();
    assert!(
        err.contains("`lambda` and `temperature` are the same setting"),
        "{err}"
    );
}
