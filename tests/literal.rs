//! MPPI as Algorithm 1 writes it (`preset = "paper_literal"`: rollouts from the measured psi,
//! independent draws, the zero-fill warm start, the information-theoretic control cost) on the
//! MuJoCo ankle, and the measured causes of our departures from it, kept as code:
//!
//! - the tick of measurement latency that the committed plant has (every MuJoCo reading is of
//!   the state the last step started from) makes the literal MPPI oscillate, while on a plant
//!   read before the step (`[plant.sensor] fresh = true`) it settles as the paper reports;
//! - with the measured origin, the warm start that repeats its last element winds psi^d up
//!   on either plant;
//! - on the latency plant, rollouts from the measured psi run through the limit below.
//!
//! Short runs (the step at 0.3 s), network mapping, deadlines off.

use std::path::Path;
use std::sync::Arc;

use ankle_mppi::control::JointLimits;
use ankle_mppi::control::mppi::{
    ControlCost, Mppi, MppiSettings, RolloutOrigin, Sampling, Shift, with_preset,
};
use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
use ankle_mppi::sim::metrics::{RunMetrics, evaluate};
use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
use nalgebra::Vector2;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn network() -> Arc<dyn Mapping> {
    Arc::new(
        MappingNetwork::load(root().join("assets/mapping_nn.json"))
            .unwrap()
            .with_batch_precision(ankle_mppi::mapping::network::MPPI_BATCH_PRECISION),
    )
}

/// The literal preset's settings at `temperature` (seed 1, no deadline).
fn literal(temperature: f64) -> MppiSettings {
    MppiSettings {
        rollout_origin: RolloutOrigin::Measured,
        sampling: Sampling::Independent,
        shift: Shift::Zero,
        control_cost: ControlCost::Information,
        temperature,
        deadline_s: f64::INFINITY,
        seed: 1,
        ..MppiSettings::default()
    }
}

fn ours(temperature: f64) -> MppiSettings {
    MppiSettings {
        temperature,
        deadline_s: f64::INFINITY,
        seed: 1,
        ..MppiSettings::default()
    }
}

/// A 0.2 rad step at 0.3 s in both joints, run for `duration` s with `settings`, on the plant
/// read before the step (`fresh`) or as committed.
fn run(
    settings: MppiSettings,
    fresh: bool,
    limits: Option<&JointLimits>,
    duration: f64,
) -> RunMetrics {
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.2, 0.2],
        time_s: 0.3,
    })
    .unwrap();
    let table = if fresh {
        "[sensor]\nfresh = true\n"
    } else {
        ""
    };
    let spec = PlantTable::new(table.parse().unwrap())
        .unwrap()
        .spec()
        .clone();
    let mut plant = Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap();
    let mut robot = plant.robot(&spec, 1).unwrap();
    let mut mppi = Mppi::new(settings, network()).unwrap();
    let episode = Episode {
        reference: &reference,
        limits,
        duration_s: duration,
        pacing: Pacing::AsFastAsPossible,
    };
    let trace = run_episode(&mut plant, &mut robot, &mut mppi, "mppi", &episode).unwrap();
    evaluate(&trace, &reference, limits)
}

#[test]
fn the_preset_is_the_literal_settings() {
    let table = with_preset(&"preset = \"paper_literal\"".parse().unwrap()).unwrap();
    let s: MppiSettings = ankle_mppi::settings::from_table(&table).unwrap();
    let l = literal(s.temperature);
    assert_eq!(
        (s.rollout_origin, s.sampling, s.shift, s.control_cost),
        (l.rollout_origin, l.sampling, l.shift, l.control_cost)
    );
}

#[test]
fn without_latency_the_literal_mppi_settles_as_the_paper_reports() {
    let m = run(literal(0.1), true, None, 2.3);
    let settle = m.settling_time_s.expect("it settles");
    let (overshoot, roll_ss) = (m.overshoot_rad.unwrap(), m.roll.steady_state_error_rad);
    println!(
        "literal, no latency: settling {settle:.3} s, overshoot {:.1} mrad, roll steady state {:.3} mrad",
        overshoot * 1e3,
        roll_ss * 1e3
    );
    // The paper: settling about 0.1 s, roll steady state 0.29 mrad (Fig. 4).
    assert!(settle < 0.2, "settling {settle} s");
    assert!(overshoot < 0.08, "overshoot {overshoot} rad");
    assert!(
        (0.1e-3..0.6e-3).contains(&roll_ss),
        "roll steady state {roll_ss} rad"
    );
}

#[test]
fn one_tick_of_latency_makes_the_literal_mppi_oscillate_and_leaves_ours_settled() {
    let literal_late = run(literal(0.1), false, None, 2.3);
    let ours_late = run(ours(0.1), false, None, 2.3);
    println!(
        "with the tick of latency: literal steady state {:.1} mrad, ours {:.3} mrad",
        literal_late.steady_state_error_rad * 1e3,
        ours_late.steady_state_error_rad * 1e3
    );
    assert!(literal_late.settling_time_s.is_none());
    assert!(literal_late.steady_state_error_rad > 0.05);
    assert!(ours_late.settling_time_s.unwrap() < 0.1);
    assert!(ours_late.steady_state_error_rad < 0.1e-3);
}

#[test]
fn the_repeated_last_element_winds_up_from_the_measured_psi_with_or_without_latency() {
    for fresh in [true, false] {
        let repeat = run(
            MppiSettings {
                shift: Shift::Repeat,
                ..literal(0.1)
            },
            fresh,
            None,
            1.3,
        );
        println!(
            "measured origin, repeated last element (fresh reading: {fresh}): overshoot {:.0} mrad, steady state {:.0} mrad",
            repeat.overshoot_rad.unwrap() * 1e3,
            repeat.steady_state_error_rad * 1e3
        );
        // Wound up: the foot swings far past the 0.2 rad step and does not come back.
        assert!(repeat.overshoot_rad.unwrap() > 0.3);
        assert!(repeat.steady_state_error_rad > 0.1);
    }
    // From psi^d the same warm start is harmless.
    let desired = run(
        MppiSettings {
            shift: Shift::Repeat,
            rollout_origin: RolloutOrigin::Desired,
            ..literal(0.1)
        },
        true,
        None,
        1.3,
    );
    assert!(desired.settling_time_s.unwrap() < 0.2);
}

#[test]
fn with_latency_rollouts_from_the_measured_psi_run_through_the_limit_below() {
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.15, 0.15)).unwrap();
    let measured = MppiSettings {
        rollout_origin: RolloutOrigin::Measured,
        ..ours(1.0)
    };
    let late = run(measured.clone(), false, Some(&limits), 1.3);
    let fresh = run(measured, true, Some(&limits), 1.3);
    let desired = run(ours(1.0), false, Some(&limits), 1.3);
    let literal_fresh = run(literal(1.0), true, Some(&limits), 1.3);
    println!(
        "limit below, violation: measured origin {:.1} mrad (latency) / {:.2} mrad (fresh); ours {:.2} mrad; literal, fresh {:.2} mrad",
        late.max_violation_rad * 1e3,
        fresh.max_violation_rad * 1e3,
        desired.max_violation_rad * 1e3,
        literal_fresh.max_violation_rad * 1e3,
    );
    assert!(late.max_violation_rad > 0.03);
    assert!(fresh.max_violation_rad < 5e-3);
    assert!(desired.max_violation_rad < 5e-3);
    assert!(literal_fresh.max_violation_rad < 5e-3);
}
