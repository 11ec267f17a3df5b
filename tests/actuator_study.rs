//! The actuator study's scenario files (`scenarios/actuator/`) carry the gains the project's
//! tuning rule found on the hardware robot (`results/hardware/*_tuning/best.json`), and name
//! the models `identify` wrote.

use std::path::Path;

use ankle_mppi::control::kind::settings_of;
use ankle_mppi::control::mppi::MppiSettings;
use ankle_mppi::settings::Value;
use ankle_mppi::sim::scenario::Scenario;

fn json(path: &str) -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn pair(v: &serde_json::Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

#[test]
fn the_study_runs_the_tuned_gains_and_the_identified_models() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let pd = json("results/hardware/pd_tuning/best.json");
    let mppi = json("results/hardware/mppi_tuning/best.json");
    let (pd_kp, pd_kd) = (pair(&pd["best"]["kp"]), pair(&pd["best"]["kd"]));
    let (kp, kd) = (mppi["kp"].as_f64().unwrap(), mppi["kd"].as_f64().unwrap());
    // The files name the model by a path relative to the repository's root.
    std::env::set_current_dir(root).unwrap();
    for name in ankle_mppi::study::actuator::SCENARIOS {
        let (s, _) = Scenario::load(root.join("scenarios").join(format!("{name}.toml")))
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert_eq!(s.plant.profile_name(), "hardware", "{name}");
        let mut mppis = 0;
        for c in &s.controllers {
            if let Some(m) = settings_of::<MppiSettings>(c.config.as_ref()) {
                mppis += 1;
                assert_eq!((m.kp, m.kd), (kp, kd), "{name}.{}", c.name);
            } else if ["pd", "pd_cbf"].contains(&c.kind.kind) {
                assert_eq!(c.get("kp"), Some(Value::Pair(pd_kp)), "{name}.{}", c.name);
                assert_eq!(c.get("kd"), Some(Value::Pair(pd_kd)), "{name}.{}", c.name);
            }
        }
        assert_eq!(
            mppis, 3,
            "{name}: the committed, the actuator-model and the shielded MPPI"
        );
    }
}
