//! The two seams of the testbed, exercised from outside the crate, on the MuJoCo plant:
//!
//! - a controller kind registered from this test crate (one `ControllerKind`, one `register`
//!   call, no edit of the library) runs through `run_scenario` and a sweep beside the
//!   built-in ones;
//! - the robot interface: a sensor offset and a torque scale configured in a scenario's
//!   `[plant]` table change what the controller sees and what the motors get, and nothing else.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use ankle_mppi::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use ankle_mppi::control::registry;
use ankle_mppi::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickStatus,
};
use ankle_mppi::mapping::Mapping;
use ankle_mppi::plant::Plant;
use ankle_mppi::settings::{Settings, field};
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::{ScenarioRun, run_scenario};
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::sweep::{self, RunOptions, Sweep, SweepOverrides};
use nalgebra::Vector2;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A joint-space spring through the Jacobian transpose with a damper on the motors: the
/// smallest controller that holds the ankle, with one setting.
struct Toy {
    gain: f64,
    mapping: Arc<dyn Mapping>,
}

ankle_mppi::settings! {
    /// The toy's one setting, with its descriptor (range, symbol, sweepable) beside it.
    #[derive(Debug, Clone, PartialEq)]
    pub struct ToySettings {
        /// Joint stiffness, N m/rad.
        pub gain: f64 = 500.0 => field().symbol("k").unit("N m/rad").positive().sweep(),
    }
}

impl KindSettings for ToySettings {
    fn kind() -> &'static ControllerKind {
        &TOY
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(Toy {
            gain: self.gain,
            mapping: Arc::clone(&ctx.mapping),
        }))
    }
}

impl Controller for Toy {
    fn name(&self) -> &str {
        "toy"
    }

    fn reset(&mut self, _: &Measurement) {}

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        _: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let (q, jac) = self
            .mapping
            .joint_and_jacobian(m.psi)
            .unwrap_or((Vector2::zeros(), nalgebra::Matrix2::zeros()));
        let torque = jac.transpose() * (self.gain * (r.q - q)) - 2.0 * m.psi_dot;
        let nan = Vector2::repeat(f64::NAN);
        let command = Command {
            torque,
            psi_desired: nan,
            psi_dot_desired: nan,
            q_estimate: q,
            q_dot_estimate: jac * m.psi_dot,
        };
        let status = TickStatus {
            compute_s: start.elapsed().as_secs_f64(),
            timed_out: false,
            rollouts_evaluated: 0,
            fault: None,
        };
        (command, status)
    }
}

/// The whole plug-in: `Toy`, its settings with their descriptors and how they build it,
/// this, and one `registry::register(&TOY)`. Its settings are sweepable by their
/// descriptors: `[axes.toy] gain = [...]`.
static TOY: ControllerKind = ControllerKind {
    kind: "toy",
    label: "Toy",
    colour: [44, 160, 44],
    seeded: false,
    parse: parse_config::<ToySettings>,
    fields: ToySettings::FIELDS,
};

fn register_toy() {
    // Tests share the process: the first registers, the others find it there.
    match registry::register(&TOY) {
        Ok(()) | Err(registry::RegistryError::Duplicate(_)) => {}
    }
}

/// A 0.6 s step scenario (event at 0.2 s) on the exact map, with `extra` TOML appended.
fn scenario_text(name: &str, extra: &str) -> String {
    format!(
        r#"
name = "{name}"
duration_s = 0.6
seed = 1
mapping = "exact"
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.1, 0.1]
time_s = 0.2
{extra}
"#
    )
}

fn run(text: &str) -> ScenarioRun {
    let (scenario, reference) = Scenario::parse(text, Path::new("plugin.toml")).unwrap();
    let mut plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    run_scenario(
        &mut plant,
        scenario,
        reference,
        Path::new("plugin.toml"),
        Pacing::AsFastAsPossible,
    )
    .unwrap()
}

#[test]
fn a_controller_registered_outside_the_crate_runs_in_a_scenario_and_a_sweep() {
    register_toy();
    let text = scenario_text(
        "toy_step",
        "[[controller]]\nkind = \"toy\"\ngain = 800.0\n[[controller]]\nkind = \"pd\"\n",
    );
    let run = run(&text);
    let names: Vec<&str> = run.traces.iter().map(|t| t.controller.as_str()).collect();
    assert_eq!(names, ["toy", "pd"]);
    // The toy holds the ankle and follows the step (a soft spring: within 20 mrad at the end).
    let last = run.traces[0].q_true.last().unwrap();
    assert!(
        (last[0] - 0.1).abs() < 0.02 && (last[1] - 0.1).abs() < 0.02,
        "{last:?}"
    );
    assert!(run.metrics[0].rmse_rad.is_finite());
    // Its settings are checked by its own kind, through the scenario's one path.
    let bad = text.replace("gain = 800.0", "gain = -1.0");
    let err = Scenario::parse(&bad, Path::new("plugin.toml")).unwrap_err();
    assert!(err.to_string().contains("gain"), "{err}");
    let typo = text.replace("gain = 800.0", "gian = 800.0");
    let err = Scenario::parse(&typo, Path::new("plugin.toml")).unwrap_err();
    assert!(err.to_string().contains("gian"), "{err}");

    // A two-point sweep of the toy's own setting, by path; PD runs once beside it.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("toy_step.toml"), &text).unwrap();
    let sweep_text =
        "name = \"toy\"\nscenarios = [\"toy_step\"]\n[axes.toy]\ngain = [400.0, 1200.0]\n";
    let s = Sweep::parse(
        sweep_text,
        "toy.toml",
        &SweepOverrides::default(),
        dir.path(),
    )
    .unwrap();
    let points: Vec<(String, bool)> = s
        .points()
        .iter()
        .map(|p| (p.controller_name().to_string(), p.swept))
        .collect();
    assert_eq!(
        points,
        [
            ("pd".to_string(), false),
            ("toy".to_string(), true),
            ("toy".to_string(), true)
        ]
    );
    // A value the toy's kind refuses is refused when the sweep is read, naming the path.
    let bad = sweep_text.replace("400.0", "-4.0");
    let err = Sweep::parse(&bad, "toy.toml", &SweepOverrides::default(), dir.path()).unwrap_err();
    assert!(err.to_string().contains("toy.gain"), "{err}");
    let typo = sweep_text.replace("gain", "gian");
    let err = Sweep::parse(&typo, "toy.toml", &SweepOverrides::default(), dir.path()).unwrap_err();
    assert!(
        err.to_string()
            .contains("'gian' is not a sweepable setting of kind 'toy' (one of: gain)"),
        "{err}"
    );
    let mut opts = RunOptions::new("toy");
    opts.model = root().join("assets/ankle_fourbar.xml");
    opts.weights = root().join("assets/mapping_nn.json");
    opts.out_dir = dir.path().join("out");
    opts.jobs = 1;
    let outcome = sweep::run(&s, &opts, &mut |_| {}).unwrap();
    assert_eq!(outcome.ran, 3);
    let (header, rows) = sweep::read_csv(&outcome.csv).unwrap();
    let col = header.iter().position(|c| c == "controller").unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r[col].as_str()).collect();
    assert_eq!(names, ["pd", "toy", "toy"]);
    // The settings columns are the toy's: one, `gain`, empty for the PD baseline.
    let gain = header.iter().position(|c| c == "gain").unwrap();
    let gains: Vec<&str> = rows.iter().map(|r| r[gain].as_str()).collect();
    assert_eq!(gains, ["", "400", "1200"]);
    // Different gains, different runs.
    let rmse = header.iter().position(|c| c == "rmse_rad").unwrap();
    assert_ne!(rows[1][rmse], rows[2][rmse]);
}

#[test]
fn the_robot_stages_change_what_the_controller_sees_and_what_the_motors_get() {
    let pd = "[[controller]]\nkind = \"pd\"\n";
    let ideal = run(&scenario_text("ideal", pd));
    let offset = [0.004, -0.002];
    let biased = run(&scenario_text(
        "biased",
        &format!(
            "{pd}[plant.sensor]\noffset_rad = [{}, {}]\n",
            offset[0], offset[1]
        ),
    ));
    let (a, b) = (&ideal.traces[0], &biased.traces[0]);
    // Without effects the controller sees MuJoCo's encoders exactly.
    assert!(a.psi.iter().zip(&a.psi_true).all(|(m, t)| m == t));
    // With the offset it sees the truth plus the offset, every tick (1e-15: one addition).
    for (m, t) in b.psi.iter().zip(&b.psi_true) {
        for i in 0..2 {
            assert!((m[i] - t[i] - offset[i]).abs() < 1e-15);
        }
    }
    // Fooled by the offset, the PD settles its estimate on the target and the true foot off
    // it: the steady joint error grows from ~0 to about J * offset (a few mrad).
    let err = |tr: &ankle_mppi::sim::trace::Trace| {
        let q = tr.q_true.last().unwrap();
        ((q[0] - 0.1).powi(2) + (q[1] - 0.1).powi(2)).sqrt()
    };
    let est = b.q_estimate.last().unwrap();
    assert!(
        (est[0] - 0.1).abs() < 1e-3 && (est[1] - 0.1).abs() < 1e-3,
        "{est:?}"
    );
    assert!(err(a) < 5e-4, "ideal: {}", err(a));
    assert!(err(b) > 1e-3 && err(b) < 1e-2, "biased: {}", err(b));

    // A unit torque scale is the identity, bit for bit.
    let unit = run(&scenario_text(
        "unit",
        &format!("{pd}[plant.actuator]\ntorque_scale = [1.0, 1.0]\n"),
    ));
    assert_eq!(unit.traces[0].q_true, a.q_true);
    let weak = run(&scenario_text(
        "weak",
        &format!("{pd}[plant.actuator]\ntorque_scale = 0.5\n"),
    ));
    let w = &weak.traces[0];
    // Half the torque is half the PD's effective gains: a different response (at the step
    // the command saturates the motors either way, and the lower damping lets the weak run
    // move further in the first 20 ms).
    assert_ne!(w.q_true, a.q_true);
    // The logged torque is what reached the motors. Starting 5 mrad off the rest pose, the
    // first tick's command (the same state in both runs, so the same command, well inside the
    // motor limit) is halved on its way.
    let off = |t: String| t.replace("start = [0.0, 0.0]", "start = [0.005, 0.005]");
    let a0 = run(&off(scenario_text("ideal0", pd)));
    let w0 = run(&off(scenario_text(
        "weak0",
        &format!("{pd}[plant.actuator]\ntorque_scale = 0.5\n"),
    )));
    let (ta, tw) = (a0.traces[0].torque[0], w0.traces[0].torque[0]);
    assert!(
        ta.iter().any(|t| t.abs() > 0.5) && ta.iter().all(|t| t.abs() < 40.0),
        "{ta:?}"
    );
    for j in 0..2 {
        assert_eq!(tw[j], 0.5 * ta[j]);
    }
}
