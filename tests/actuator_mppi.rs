//! MPPI with the actuator loop in its rollouts (`rollout_model = "actuator"`) on the MuJoCo
//! plant under the `hardware` profile: the Smith predictor against what the plant then does,
//! the limits the kinematic rollout runs through, and the settings' rules.

use std::path::Path;
use std::sync::{Arc, Mutex};

use ankle_mppi::control::kind::settings_of;
use ankle_mppi::control::mppi::{ActuatorModel, Mppi, MppiSettings, RolloutModel, RolloutOrigin};
use ankle_mppi::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickStatus,
};
use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::network::{MPPI_BATCH_PRECISION, MappingNetwork};
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::plant::spec::Pair;
use ankle_mppi::settings::{SettingError, Value};
use ankle_mppi::sim::episode::{Episode, Pacing};
use ankle_mppi::sim::experiment::Rig;
use ankle_mppi::sim::metrics::evaluate;
use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
use nalgebra::Vector2;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn network() -> Arc<dyn Mapping> {
    Arc::new(
        MappingNetwork::load(root().join("assets/mapping_nn.json"))
            .unwrap()
            .with_batch_precision(MPPI_BATCH_PRECISION),
    )
}

/// A model of the hardware profile's robot as a datasheet and a bench test would give it (not
/// read from the simulator): the rotor's inertia with the linkage's share, 0.55 N m of
/// friction, 2 ticks of dead time (the reading's tick and the bus's), a 300 Hz torque loop,
/// 45 N m and 25 rad/s.
fn model() -> ActuatorModel {
    ActuatorModel {
        inertia_kgm2: Pair::both(0.0355),
        coulomb_nm: Pair::both(0.55),
        delay_ticks: 2,
        bandwidth_hz: Some(300.0),
        no_load_speed_rad_s: Some(25.0),
        ..ActuatorModel::default()
    }
}

/// The actuator-model MPPI at the hardware profile's tuned actuator gains.
fn actuator_mppi(seed: u64) -> MppiSettings {
    MppiSettings {
        rollout_model: RolloutModel::Actuator,
        rollout_origin: RolloutOrigin::Predicted,
        horizon: 10,
        rollout_dt_s: Some(0.002),
        temperature: 3.0,
        exploration_variance: 3.0,
        kp: 300.0,
        kd: 4.0,
        model: model(),
        deadline_s: f64::INFINITY,
        seed,
        ..MppiSettings::default()
    }
}

fn step(time_s: f64) -> Reference {
    Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.2, 0.2],
        time_s,
    })
    .unwrap()
}

/// Records, before each tick, MPPI's prediction of the motors' angles D + 1 ticks after the
/// state its reading describes.
struct Recorder {
    inner: Mppi,
    predictions: Arc<Mutex<Vec<Vector2<f64>>>>,
}

impl Controller for Recorder {
    fn name(&self) -> &str {
        "recorder"
    }
    fn reset(&mut self, m: &Measurement) {
        self.inner.reset(m);
    }
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let (psi, _) = self.inner.predicted_state(m).expect("the actuator model");
        self.predictions.lock().unwrap().push(psi);
        self.inner.tick(m, r, limits)
    }
}

#[test]
fn the_prediction_over_the_dead_time_follows_the_plant() {
    let mut plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    let spec = PlantTable::profile("hardware").unwrap().spec().clone();
    let mut rig = Rig::new(&mut plant, &spec, 1).unwrap();
    let predictions = Arc::new(Mutex::new(Vec::new()));
    let mut controller = Recorder {
        inner: Mppi::new(actuator_mppi(1), network()).unwrap(),
        predictions: Arc::clone(&predictions),
    };
    let reference = step(0.2);
    let episode = Episode {
        reference: &reference,
        limits: None,
        duration_s: 0.6,
        pacing: Pacing::AsFastAsPossible,
    };
    let trace = rig.run(&mut controller, "mppi", &episode).unwrap();
    let predictions = predictions.lock().unwrap();
    // The reading of tick k describes the state whose true motor angles the trace logs at k;
    // the prediction is of the state D + 1 = 3 ticks later. Against it: the reading taken as
    // the state then (what a rollout from the measured psi assumes).
    // The readings are zeroed with the foot level (`calibrate_zero`), the true angles are
    // not: the constant between the two, taken at rest before the step, is no error.
    let delay = 3;
    let zero = Vector2::from(trace.psi_true[100]) - Vector2::from(trace.psi[100]);
    let (mut predicted, mut stale, mut worst) = (0.0_f64, 0.0_f64, 0.0_f64);
    let ticks = trace.t.len() - delay;
    for k in 1..ticks {
        let later = Vector2::from(trace.psi_true[k + delay]) - zero;
        let e = (predictions[k] - later).abs().max();
        let s = (Vector2::from(trace.psi[k]) - later).abs().max();
        predicted += e * e;

        stale += s * s;
        worst = worst.max(e);
    }
    let (predicted, stale) = (
        (predicted / ticks as f64).sqrt(),
        (stale / ticks as f64).sqrt(),
    );
    println!("prediction {predicted} rad RMS, worst {worst}; stale reading {stale} rad RMS");
    // Measured: 0.30 mrad RMS and 2.0 mrad at worst, through the step (the encoder's 0.38 mrad
    // count, its zero's error, the backlash and the torque-constant errors are not in the
    // model), against 7.0 mrad RMS (38 mrad at worst) for the reading taken as the state 3
    // ticks on.
    assert!(predicted < 0.001, "prediction error {predicted} rad RMS");
    assert!(worst < 0.005, "worst prediction error {worst} rad");
    assert!(
        predicted < stale / 3.0,
        "prediction {predicted} against the stale reading {stale}"
    );
}

#[test]
fn with_the_actuator_loop_modelled_mppi_holds_a_limit_the_kinematic_rollout_runs_through() {
    let mut plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    let spec = PlantTable::profile("hardware").unwrap().spec().clone();
    let mut rig = Rig::new(&mut plant, &spec, 1).unwrap();
    let reference = step(0.2);
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.15, 0.15)).unwrap();
    let episode = Episode {
        reference: &reference,
        limits: Some(&limits),
        duration_s: 0.8,
        pacing: Pacing::AsFastAsPossible,
    };
    let kinematic = MppiSettings {
        temperature: 1.0,
        kp: 300.0,
        kd: 4.0,
        deadline_s: f64::INFINITY,
        seed: 1,
        ..MppiSettings::default()
    };
    let mut old = Mppi::new(kinematic, network()).unwrap();
    let trace = rig.run(&mut old, "mppi", &episode).unwrap();
    let old = evaluate(&trace, &reference, Some(&limits));
    for seed in [1, 2] {
        let mut new = Mppi::new(actuator_mppi(seed), network()).unwrap();
        let trace = rig.run(&mut new, "mppi", &episode).unwrap();
        let new = evaluate(&trace, &reference, Some(&limits));
        // Measured (seeds 1-3, 2 s runs): 0.1-0.2 mrad against 40 mrad.
        assert!(new.max_violation_rad < 0.002, "seed {seed}: {new:?}");
        // It still goes as far as the limit lets it: it settles at the clipped target (measured
        // 57 ms on seed 1) within the 0.3 s after the step.
        assert!(
            new.settling_feasible_s.is_some_and(|t| t < 0.2),
            "seed {seed}: {new:?}"
        );
    }
    assert!(old.max_violation_rad > 0.02, "{old:?}");
}

#[test]
fn the_settings_refuse_what_does_not_fit_together() {
    let kind = &ankle_mppi::control::mppi::KIND;
    let parse = |text: &str| (kind.parse)(&text.parse::<toml::Table>().unwrap());
    let err = |text: &str| match parse(text) {
        Err(SettingError::Invalid { path, .. }) => path,
        other => panic!("{text}: {other:?}"),
    };
    assert_eq!(err("rollout_model = \"actuator\""), "rollout_origin");
    assert_eq!(err("rollout_origin = \"predicted\""), "rollout_origin");
    assert_eq!(err("rollout_dt_s = 0.0015"), "rollout_dt_s");
    assert!(parse("rollout_dt_s = 0.004").is_ok());
    assert!(
        parse(
            "rollout_model = \"actuator\"\nrollout_origin = \"predicted\"\n[model]\ndelay_ticks = 2"
        )
        .is_ok()
    );
    let Err(SettingError::Invalid { path, .. }) = parse(
        "rollout_model = \"actuator\"\nrollout_origin = \"predicted\"\n[model]\ndelay_ticks = -1",
    ) else {
        panic!("a negative dead time");
    };
    assert!(path.contains("delay_ticks"), "{path}");
    // A model file that is not there is named.
    let Err(SettingError::Other(message)) = parse("model_file = \"no/such/model.toml\"") else {
        panic!("a missing model file");
    };
    assert!(message.contains("no/such/model.toml"), "{message}");
}

#[test]
fn a_model_file_reads_as_its_table_and_the_table_overrides_it() {
    let dir = std::env::temp_dir().join(format!("ankle-mppi-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("model.toml");
    std::fs::write(
        &file,
        "[model]\ninertia_kgm2 = [0.036, 0.035]\ndelay_ticks = 2\nbandwidth_hz = 300.0\n\n[fit]\nresidual = 1.0\n",
    )
    .unwrap();
    let kind = &ankle_mppi::control::mppi::KIND;
    let parse = |text: &str| (kind.parse)(&text.parse::<toml::Table>().unwrap()).unwrap();
    let head = "rollout_model = \"actuator\"\nrollout_origin = \"predicted\"\n";
    let from_file = parse(&format!(
        "{head}model_file = {:?}\n",
        file.to_str().unwrap()
    ));
    let by_hand = parse(&format!(
        "{head}[model]\ninertia_kgm2 = [0.036, 0.035]\ndelay_ticks = 2\nbandwidth_hz = 300.0\n"
    ));
    assert!(from_file.same_as(by_hand.as_ref()));
    let overridden = parse(&format!(
        "{head}model_file = {:?}\n[model]\ndelay_ticks = 3\n",
        file.to_str().unwrap()
    ));
    assert!(!overridden.same_as(by_hand.as_ref()));
    let s = settings_of::<MppiSettings>(overridden.as_ref()).unwrap();
    assert_eq!(s.model.delay_ticks, 3);
    assert_eq!(s.model.inertia_kgm2, Pair([0.036, 0.035]));
    // A key of the nested table is set by its path, as `--set` and a study give it.
    let spec = ankle_mppi::control::registry::ControllerSpec::default_of("mppi");
    let deeper = spec
        .with_setting("model.delay_ticks", &toml::Value::Integer(3))
        .unwrap();
    let s = settings_of::<MppiSettings>(deeper.config.as_ref()).unwrap();
    assert_eq!(s.model.delay_ticks, 3);
    let err = spec
        .with_setting("model.delay", &toml::Value::Integer(3))
        .unwrap_err()
        .to_string();
    assert!(err.contains("delay"), "{err}");
    let err = spec
        .with_setting("model.delay_ticks", &toml::Value::Integer(-1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("model.delay_ticks"), "{err}");
    // The rollouts' settings stay settable one by one.
    let longer = by_hand.with("rollout_dt_s", Value::Real(0.004)).unwrap();
    assert_eq!(longer.get("rollout_dt_s"), Some(Value::Real(0.004)));
    std::fs::remove_dir_all(&dir).unwrap();
}
