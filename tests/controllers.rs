//! The baselines a controls reviewer asks for, on the MuJoCo plant with the committed network:
//! the PD with a clipped or a rate-limited reference, the PD behind a CBF filter, and linear
//! MPC on Clarabel, at a joint limit below the target and on the limit-clipped sine.

use std::path::Path;

use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::{ScenarioRun, run_scenario};
use ankle_mppi::sim::scenario::Scenario;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

const CONTROLLERS: &str = "[[controller]]\nkind = \"pd\"\n[[controller]]\nkind = \"pd_clip\"\n\
[[controller]]\nkind = \"pd_ramp\"\n[[controller]]\nkind = \"pd_cbf\"\n[[controller]]\nkind = \"mpc\"\n";

/// A short run: the event at 0.3 s, `reference` and `limits` TOML tables.
fn run(name: &str, duration_s: f64, body: &str) -> ScenarioRun {
    let text = format!(
        "name = \"{name}\"\nduration_s = {duration_s}\nseed = 1\nweights = \"{}\"\n{body}\n{CONTROLLERS}",
        root().join("assets/mapping_nn.json").display()
    );
    let (scenario, reference) = Scenario::parse(&text, Path::new("t.toml")).unwrap();
    let mut plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    run_scenario(
        &mut plant,
        scenario,
        reference,
        Path::new("t.toml"),
        Pacing::AsFastAsPossible,
    )
    .unwrap()
}

fn limit_below() -> ScenarioRun {
    run(
        "limit_below",
        1.0,
        "[reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.2, 0.2]\ntime_s = 0.3\n\
         [limits]\nlower = [-0.3, -0.3]\nupper = [0.15, 0.15]",
    )
}

fn sine() -> ScenarioRun {
    run(
        "sine",
        2.5,
        "[reference]\nkind = \"sine\"\noffset = [0.0, 0.0]\namplitude = [0.25, 0.25]\n\
         frequency_hz = [0.5, 0.5]\nstart_s = 0.3\n[limits]\nlower = [-0.15, -0.15]\nupper = [0.15, 0.15]",
    )
}

fn violation(run: &ScenarioRun, controller: &str) -> f64 {
    let i = run
        .traces
        .iter()
        .position(|t| t.controller == controller)
        .unwrap();
    run.metrics[i].max_violation_rad
}

/// The largest amount by which the controller's own joint estimate left the limits.
fn estimate_violation(run: &ScenarioRun, controller: &str, bound: f64) -> f64 {
    let t = run
        .traces
        .iter()
        .find(|t| t.controller == controller)
        .unwrap();
    t.q_estimate
        .iter()
        .flat_map(|q| q.iter().map(|v| v.abs() - bound))
        .fold(0.0, f64::max)
}

#[test]
fn the_limit_aware_baselines_hold_the_limits_the_plain_pd_crosses() {
    for (run, bound) in [(limit_below(), 0.15), (sine(), 0.15)] {
        let name = &run.scenario.name;
        let v = |c| violation(&run, c);
        println!(
            "{name}: violation pd {:.2} mrad, pd_clip {:.2}, pd_ramp {:.2}, pd_cbf {:.2}, mpc {:.2}",
            v("pd") * 1e3,
            v("pd_clip") * 1e3,
            v("pd_ramp") * 1e3,
            v("pd_cbf") * 1e3,
            v("mpc") * 1e3
        );
        // The PD that knows no limits runs tens of mrad through them.
        assert!(v("pd") > 0.03, "{name}: {}", v("pd"));
        // Clipping the reference: its own overshoot is what is left (0.4 mrad at the step,
        // 1.7 mrad on the sine measured).
        assert!(v("pd_clip") < 0.0025, "{name}: {}", v("pd_clip"));
        // The CBF filter: within 1 mrad (0.36 measured: the network's estimate error, since
        // the filter holds the estimate on the limit).
        assert!(v("pd_cbf") < 0.001, "{name}: {}", v("pd_cbf"));
        assert!(estimate_violation(&run, "pd_cbf", bound) < 1e-4, "{name}");
        // The MPC's hard limits hold on its own prediction, so its estimate stays inside up to
        // the model's error over one tick (a few micro-radians), the truth within the
        // network's error.
        let est = estimate_violation(&run, "mpc", bound);
        assert!(
            est < 1e-4,
            "{name}: the MPC's estimate {est} beyond the limit"
        );
        assert!(v("mpc") < 0.001, "{name}: {}", v("mpc"));
    }
}

#[test]
fn on_the_unconstrained_step_the_baselines_settle_and_the_ramp_overshoots_less() {
    let step = run(
        "step",
        1.0,
        "[reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.2, 0.2]\ntime_s = 0.3",
    );
    let m = |c: &str| {
        let i = step.traces.iter().position(|t| t.controller == c).unwrap();
        step.metrics[i].clone()
    };
    for c in ["pd", "pd_clip", "pd_ramp", "pd_cbf", "mpc"] {
        let s = m(c).settling_time_s;
        println!(
            "{c}: settling {s:?} s, overshoot {:?} rad",
            m(c).overshoot_rad
        );
        assert!(s.is_some_and(|s| s < 0.3), "{c} settles: {s:?}");
    }
    // Without limits the clipped and the filtered PD are the PD, bit for bit.
    let pd = &step.traces[0];
    for c in [1, 3] {
        assert_eq!(
            step.traces[c].q_true, pd.q_true,
            "{}",
            step.traces[c].controller
        );
    }
    // The ramped reference overshoots less than the step the plain PD chases.
    assert!(m("pd_ramp").overshoot_rad.unwrap() < m("pd").overshoot_rad.unwrap());
}
