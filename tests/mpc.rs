//! The linear MPC on the robot as it really is (issue 26, item 2): on the `hardware` profile's
//! `step_limit_below`, configured as the hardware study configures it (`hardware_scenario`:
//! the PD's searched gains for the fallback PD, the profile's round trip in the model), its QP
//! solves on every tick and holds the limit, without the limit cycle of a model that leaves
//! the round trip out; and its soft limits' penalty is exact there and on the clipped sine.
//! The ideal plant's MPC is `tests/controllers.rs`'s.

use std::path::Path;
use std::sync::{Arc, Mutex};

use ankle_mppi::control::guard::Guarded;
use ankle_mppi::control::kind::settings_of;
use ankle_mppi::control::mpc::{Mpc, MpcSettings, SolveReport};
use ankle_mppi::control::pd::PdSettings;
use ankle_mppi::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickStatus,
};
use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::{Experiment, Setup, scenario_mapping};
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::sim::trace::Trace;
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

/// The MPC, recording what each solve found.
struct Recording {
    mpc: Mpc,
    solves: Arc<Mutex<Vec<SolveReport>>>,
}

impl Controller for Recording {
    fn name(&self) -> &str {
        "mpc"
    }
    fn reset(&mut self, m: &Measurement) {
        self.mpc.reset(m);
    }
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let out = self.mpc.tick(m, r, limits);
        self.solves.lock().unwrap().extend(self.mpc.last_solve());
        out
    }
}

/// A run of the hardware study's scenario `name` (hardware profile): its MPC as the study
/// runs it (its settings, behind the reading guard, on the scenario's robot and mapping).
struct Run {
    scenario: Scenario,
    trace: Trace,
    solves: Vec<SolveReport>,
    rho: f64,
}

fn run_mpc(name: &str) -> Run {
    let (scenario, reference) =
        hardware_scenario(&paths(), name, &hardware_pd(), [300.0, 4.0], true).unwrap();
    let spec = scenario
        .controllers
        .iter()
        .find(|c| c.kind.kind == "mpc")
        .unwrap();
    let settings = settings_of::<MpcSettings>(spec.config.as_ref())
        .unwrap()
        .clone();
    assert_eq!((settings.delay_ticks, settings.bandwidth_hz), (2, 300.0));
    let rho = settings.limit_penalty;
    let mut plant = Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap();
    let file = Path::new(name);
    let geometry = Experiment::check(&mut plant, &scenario, &reference, file).unwrap();
    let mapping = scenario_mapping(&scenario, &paths().weights, &geometry).unwrap();
    let setup = Setup {
        seed: scenario.seed,
        enforce_deadline: false,
    };
    let mut experiment = Experiment::prepare(&mut plant, &scenario, &mapping, setup).unwrap();
    let solves = Arc::new(Mutex::new(Vec::new()));
    let mut mpc = Guarded::new(Box::new(Recording {
        mpc: Mpc::new(settings, Arc::clone(&experiment.ctx.mapping)),
        solves: Arc::clone(&solves),
    }));
    let episode = Experiment::episode(&scenario, &reference, Pacing::AsFastAsPossible);
    let trace = experiment.rig.run(&mut mpc, "mpc", &episode).unwrap();
    let solves = solves.lock().unwrap().clone();
    Run {
        scenario,
        trace,
        solves,
        rho,
    }
}

impl Run {
    /// The true joint angles' largest excursion past the scenario's limits, rad.
    fn violation(&self) -> f64 {
        let limits = self.scenario.limits.unwrap();
        let (lo, hi) = (limits.lower(), limits.upper());
        self.trace
            .q_true
            .iter()
            .flat_map(|q| (0..2).map(move |i| (q[i] - hi[i]).max(lo[i] - q[i])))
            .fold(0.0, f64::max)
    }

    /// Checks that every tick solved with no slack (the hard limits were feasible on every
    /// tick, so the soft problem's answer is the hard one's) and returns the largest
    /// multiplier of a limit row as a fraction of rho: below 1, the penalty is exact.
    fn exactness(&self) -> f64 {
        assert_eq!(self.solves.len(), self.trace.len());
        assert!(self.solves.iter().all(|r| r.solved));
        let slack = self
            .solves
            .iter()
            .map(|r| r.slack_max_rad)
            .fold(0.0, f64::max);
        assert!(slack < 1e-6, "a slack of {slack} rad");
        let multiplier = self.solves.iter().map(|r| r.multiplier_max);
        multiplier.fold(0.0, f64::max) / self.rho
    }
}

#[test]
fn on_the_hardware_robot_the_mpc_solves_every_tick_and_holds_the_limit_below_the_target() {
    let run = run_mpc("step_limit_below");
    let trace = &run.trace;
    let ticks = trace.len();
    let violation = run.violation();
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
    let multiplier = run.exactness();
    println!(
        "hardware step_limit_below, mpc: {} fallback ticks of {ticks}, violation {:.2} mrad, \
         {saturated} saturated ticks of {} after the step, last-second peak-to-peak {:.2} mrad, \
         largest limit multiplier {multiplier:.3} rho",
        trace.fallbacks.total(),
        violation * 1e3,
        ticks - after,
        swing * 1e3
    );
    // Measured: 0 fallback ticks (was 774 with hard limits, a one-tick model and the ideal
    // plant's PD behind it), 2.4 mrad (was 21.0), 1 saturated tick (was 1133), 1.7 mrad
    // peak-to-peak (was 58), multipliers up to 0.07 rho.
    assert!(
        trace.fallbacks.total() * 100 < ticks,
        "{} fallback ticks",
        trace.fallbacks.total()
    );
    assert!(violation <= 0.005, "violation {violation}");
    assert!(
        saturated * 100 < ticks - after,
        "{saturated} saturated ticks"
    );
    assert!(swing < 0.005, "peak-to-peak {swing} over the last second");
    assert!(multiplier < 0.2, "{multiplier}");
}

#[test]
fn on_the_hardware_clipped_sine_the_penalty_is_exact_and_nothing_falls_back() {
    // The largest multipliers of the paper's scenarios: the sine asks 0.1 rad past its limits.
    let run = run_mpc("sine");
    let multiplier = run.exactness();
    println!(
        "hardware sine, mpc: {} fallback ticks, violation {:.2} mrad, largest limit multiplier \
         {multiplier:.3} rho",
        run.trace.fallbacks.total(),
        run.violation() * 1e3
    );
    // Measured: 0.09 rho; 5.6 mrad past the limits, the CBF-filtered PD's 5.3 (both hold their
    // joint estimate: what remains is the network's error on that geometry).
    assert_eq!(run.trace.fallbacks.total(), 0);
    assert!(multiplier < 0.2, "{multiplier}");
    assert!(run.violation() < 0.008, "{}", run.violation());
}
