//! The linear MPC on the robot as it really is (issue 26, item 2): on the `hardware` profile's
//! `step_limit_below`, configured as the hardware study configures it (`hardware_scenario`:
//! the PD's searched gains for the fallback PD, the profile's round trip in the model), its QP
//! solves on every tick and holds the limit, without the limit cycle of a model that leaves
//! the round trip out. The ideal plant's MPC is `tests/controllers.rs`'s.

use std::path::Path;

use ankle_mppi::control::pd::PdSettings;
use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::run_scenario;
use ankle_mppi::study::hardware::hardware_scenario;
use ankle_mppi::study::paths::Paths;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn paths() -> Paths {
    Paths {
        model: root().join(ankle_mppi::plant::DEFAULT_MODEL),
        weights: root().join("assets/mapping_nn.json"),
        scenarios: root().join("scenarios"),
        results: std::env::temp_dir(),
    }
}

/// The PD gains the project's tuning rule found on the hardware robot, as committed.
fn hardware_pd() -> PdSettings {
    let path = root().join("results/hardware/pd_tuning/best.json");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let pair = |v: &serde_json::Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    PdSettings {
        kp: pair(&json["best"]["kp"]),
        kd: pair(&json["best"]["kd"]),
    }
}

#[test]
fn on_the_hardware_robot_the_mpc_solves_every_tick_and_holds_the_limit_below_the_target() {
    let pd = hardware_pd();
    let (mut scenario, reference) =
        hardware_scenario(&paths(), "step_limit_below", &pd, [300.0, 4.0], true).unwrap();
    scenario.controllers.retain(|c| c.kind.kind == "mpc");
    assert_eq!(scenario.controllers.len(), 1);
    let limits = scenario.limits.unwrap();
    let mut plant = Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap();
    let run = run_scenario(
        &mut plant,
        scenario,
        reference,
        Path::new("step_limit_below.toml"),
        Pacing::AsFastAsPossible,
    )
    .unwrap();
    let trace = &run.traces[0];
    let ticks = trace.len();
    // The true joint angles' largest excursion past a limit.
    let (lo, hi) = (limits.lower(), limits.upper());
    let violation = trace
        .q_true
        .iter()
        .flat_map(|q| (0..2).map(move |i| (q[i] - hi[i]).max(lo[i] - q[i])))
        .fold(0.0, f64::max);
    // After the step (8 s): ticks with a torque cut at a motor limit, and the foot's
    // peak-to-peak motion over the last second (a limit cycle shows there).
    let after = trace.t.iter().position(|&t| t >= 8.0).unwrap();
    let saturated = trace.saturated[after..].iter().filter(|&&s| s).count();
    let last = &trace.q_true[ticks - 1000..];
    let swing = (0..2)
        .map(|i| {
            let (a, b) = last
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), q| (a.min(q[i]), b.max(q[i])));
            b - a
        })
        .fold(0.0, f64::max);
    println!(
        "hardware step_limit_below, mpc: {} fallback ticks of {ticks}, violation {:.2} mrad, {saturated} \
         saturated ticks of {} after the step, last-second peak-to-peak {:.2} mrad",
        trace.fallback_ticks,
        violation * 1e3,
        ticks - after,
        swing * 1e3
    );
    // Measured: 0 fallback ticks (was 774 with hard limits, a one-tick model and the ideal
    // plant's PD behind it), 2.4 mrad (was 21.0), 1 saturated tick (was 1133), 1.7 mrad
    // peak-to-peak (was 58).
    assert!(
        trace.fallback_ticks * 100 < ticks,
        "{} fallback ticks",
        trace.fallback_ticks
    );
    assert!(violation <= 0.005, "violation {violation}");
    assert!(
        saturated * 100 < ticks - after,
        "{saturated} saturated ticks"
    );
    assert!(swing < 0.005, "peak-to-peak {swing} over the last second");
}
