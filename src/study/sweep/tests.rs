use std::path::Path;

use crate::control::JointLimits;
use crate::settings::Value;
use crate::sim::reference::{Reference, ReferenceSpec};
use crate::sim::trace::Trace;

use super::DEFAULT_PLOT_METRICS;
use super::axes::{Axis, num};
use super::file::{Sweep, SweepOverrides};
use super::grid::{GridInputs, Shard};
use super::metrics::sweep_metrics;
use super::plots::fmt_value;
use super::rows::stat_columns;
use super::summary::{Group, best_settings_text};

#[test]
fn shards_parse_and_partition_the_grid() {
    assert_eq!("2/8".parse::<Shard>(), Ok(Shard { k: 2, m: 8 }));
    for bad in ["0/4", "5/4", "1", "a/b", "1/0"] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    let m = 3;
    for i in 0..10 {
        let owners = (1..=m).filter(|&k| Shard { k, m }.contains(i)).count();
        assert_eq!(owners, 1, "each point in exactly one shard");
    }
}

#[test]
fn cells_read_back_to_the_same_number() {
    for v in [
        0.0,
        0.034,
        1e-12,
        2.0792661674482627e-14,
        123.5,
        1e9,
        -3.25e-7,
    ] {
        assert_eq!(num(v).parse::<f64>().unwrap(), v, "{}", num(v));
    }
    assert_eq!(num(0.05), "0.05");
    assert_eq!(num(2.5e-11), "2.5e-11");
}

/// A step to 0.2 rad at 0.5 s that the joint follows to `level`, plus a 5 ms chatter of
/// amplitude `a` in pitch during the last second.
fn limited_trace(level: f64, a: f64) -> (Trace, Reference) {
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.2, 0.0],
        time_s: 0.5,
    })
    .unwrap();
    let mut trace = Trace::with_capacity("test", 2500);
    for i in 0..2500 {
        let t = i as f64 * 1e-3;
        let mut q = if t < 0.5 {
            0.0
        } else {
            level * (1.0 - (-(t - 0.5) / 0.01).exp())
        };
        if t >= 1.5 {
            q += a * (std::f64::consts::TAU * t / 0.005).sin();
        }
        trace.t.push(t);
        trace.q_desired.push(reference.at(t).0.into());
        trace.q_true.push([q, 0.0]);
        trace.q_dot_true.push([0.0, 0.0]);
    }
    (trace, reference)
}

#[test]
fn vibration_is_the_chatter_not_the_offset() {
    let limits = JointLimits::new(
        nalgebra::Vector2::new(-0.3, -0.3),
        nalgebra::Vector2::new(0.15, 0.15),
    )
    .unwrap();
    let (quiet, r) = limited_trace(0.147, 0.0);
    let m = sweep_metrics(&quiet, &r, Some(&limits));
    assert!(m.vibration_rad < 1e-9, "{}", m.vibration_rad);
    // 3 mrad short of the clipped target (0.15).
    assert!((m.steady_state_error_feasible_rad - 0.003).abs() < 1e-6);
    // 0.147 (1 - exp(-t/10 ms)) enters the 4 mrad band (2% of the 0.2 rad step) around
    // 0.147 at 10 ms ln(147/4) = 36 ms; one sample of slack.
    let expected = 0.01 * (0.147_f64 / 0.004).ln();
    assert!((m.settling_final_s.unwrap() - expected).abs() < 1.5e-3);

    let (chatter, r) = limited_trace(0.147, 1e-3);
    let m = sweep_metrics(&chatter, &r, Some(&limits));
    // RMS of a sine is a / sqrt(2); the 27-sample moving average leaves up to 2 samples of
    // a 5-sample period in the mean, hence 10%.
    let rms = 1e-3 / 2.0_f64.sqrt();
    assert!(
        (m.vibration_rad - rms).abs() < 0.1 * rms,
        "{}",
        m.vibration_rad
    );

    // A chatter wider than the band: never settles.
    let (loud, r) = limited_trace(0.147, 6e-3);
    assert_eq!(
        sweep_metrics(&loud, &r, Some(&limits)).settling_final_s,
        None
    );
}

#[test]
fn the_grid_runs_pd_first_then_the_last_axis_fastest_and_seeds_innermost() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = r#"
name = "g"
scenarios = ["step"]
seeds = [7, 8]
controllers = ["mppi", "pd"]
[axes.mppi]
temperature = [0.1, 1.0]
rollouts = [10, 20]
"#;
    let s = Sweep::parse(text, "g.toml", &SweepOverrides::default(), &dir).unwrap();
    // Without `controllers` every baseline of the scenario runs: the PD family and the MPC too.
    let all = Sweep::parse(
        &text.replace("controllers = [\"mppi\", \"pd\"]\n", ""),
        "g.toml",
        &SweepOverrides::default(),
        &dir,
    )
    .unwrap();
    assert_eq!(all.points().len(), s.points().len() + 4);
    // A selection without the swept controller, or with a name the scenario lacks, is refused.
    for (bad, needle) in [
        ("[\"pd\"]", "leaves out 'mppi'"),
        ("[\"mppi\", \"lqr\"]", "no controller named 'lqr'"),
    ] {
        let err = Sweep::parse(
            &text.replace("[\"mppi\", \"pd\"]", bad),
            "g.toml",
            &SweepOverrides::default(),
            &dir,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains(needle), "{err}");
    }
    let key: Vec<String> = s
        .points()
        .iter()
        .map(|p| match p.swept_settings() {
            None => p.controller_name().to_string(),
            Some(m) => format!(
                "{} {} {}",
                Axis::mppi("temperature").cell(m),
                Axis::mppi("rollouts").cell(m),
                p.seed.unwrap()
            ),
        })
        .collect();
    assert_eq!(
        key,
        [
            "pd", "0.1 10 7", "0.1 10 8", "0.1 20 7", "0.1 20 8", "1 10 7", "1 10 8", "1 20 7",
            "1 20 8"
        ]
    );
    let set = |s: &Sweep, key: &str, value: toml::Value| {
        let mut other = s.clone();
        let c = &mut other.scenarios[0].scenario.controllers[0];
        assert_eq!(c.name, "mppi");
        *c = c.with_setting(key, &value).unwrap();
        other
    };
    let inputs = GridInputs::read(
        &s,
        Path::new(crate::plant::DEFAULT_MODEL),
        Path::new(crate::sim::experiment::DEFAULT_WEIGHTS),
    )
    .unwrap();
    let hash = |s: &Sweep| s.grid_hash(&inputs);
    // A point in a message names its seed as a number, or says it has none (not
    // "seed Some(7)").
    let points = s.points();
    assert_eq!(
        super::run::point_label(&s, &points[1]),
        "grid point 1 (step mppi seed 7)"
    );
    assert_eq!(
        super::run::point_label(&s, &points[0]),
        "grid point 0 (step pd, no seed)"
    );
    let other = set(&s, "kp", toml::Value::Float(2001.0));
    assert_ne!(hash(&s), hash(&other), "the hash sees every setting");
    let other = set(&s, "sampling", "independent".into());
    assert_ne!(hash(&s), hash(&other), "and the sampling scheme");
    // And the model's and the weights' contents (not their paths).
    let mut edited = inputs.clone();
    edited.weights[0].as_mut().unwrap().fnv1a64 = "0".repeat(16);
    assert_ne!(hash(&s), s.grid_hash(&edited), "and the weights");
    let mut moved = inputs.clone();
    moved.model.path = "elsewhere.xml".into();
    assert_eq!(hash(&s), s.grid_hash(&moved), "but not where they are");
}

#[test]
fn sampling_values_are_names_outside_and_inside() {
    use crate::control::mppi::{MppiSettings, SAMPLING_NAMES, Sampling};
    use crate::settings::Value;
    let a = Axis::mppi("sampling");
    assert!(a.is_categorical() && !a.is_count());
    assert_eq!(
        Axis::all(&crate::control::mppi::KIND).last(),
        Some(&a),
        "varies fastest"
    );
    for (i, (name, scheme)) in SAMPLING_NAMES
        .into_iter()
        .zip([Sampling::Antithetic, Sampling::Independent])
        .enumerate()
    {
        // The names are the scenario files' spelling.
        let table: toml::Table = format!("sampling = \"{name}\"").parse().unwrap();
        let parsed: MppiSettings = crate::settings::from_table(&table).unwrap();
        assert_eq!(parsed.sampling, scheme);
        let v = a.parse_value(name).unwrap();
        assert_eq!(v, Value::Choice(name));
        assert_eq!(a.value_label(&v), name);
        assert_eq!(a.position(&v), i as f64, "its place on a plot's scale");
        assert_eq!(a.position_label(i as f64), name);
        let c = crate::control::registry::ControllerSpec::default_of("mppi")
            .with(a.name(), v)
            .unwrap();
        assert_eq!(a.cell(c.config.as_ref()), name);
    }
    assert_eq!(MppiSettings::default().sampling, Sampling::Antithetic);
    let err = a.parse_value("0").unwrap_err();
    assert!(err.contains("antithetic, independent"), "{err}");
    assert_eq!(a.position_label(2.0), "2");
    // Numeric axes.
    let (n, lambda) = (Axis::mppi("rollouts"), Axis::mppi("temperature"));
    assert_eq!(n.parse_value("200"), Ok(Value::Count(200)));
    assert!(n.parse_value("200.5").is_err(), "a count is whole");
    assert_eq!(n.value_label(&Value::Count(200)), "200");
    assert_eq!(lambda.value_label(&Value::Real(0.3)), "0.3");
    assert_eq!(lambda.value_names(), None);
    assert_eq!(
        Axis::named(&crate::control::mppi::KIND, "lambda"),
        Some(lambda)
    );
}

#[test]
fn every_sweepable_setting_is_a_setting_of_its_kind_and_its_cell_reads_the_defaults() {
    // Each listed name is a key the kind's settings table accepts (a typo would be refused
    // here, not in a user's sweep), and the effective table holds a value for it.
    for kind in crate::control::registry::BUILTIN {
        let defaults = kind.default_config();
        for a in Axis::all(kind) {
            let c = crate::control::registry::ControllerSpec::default_of(kind.kind);
            // Every axis takes its own default back.
            let v = (a.field().default)();
            c.with(a.name(), v)
                .unwrap_or_else(|e| panic!("{}: {e}", a.name()));
            assert!(
                !a.cell(defaults.as_ref()).is_empty(),
                "{kind:?}.{}",
                a.name()
            );
        }
    }
    // The sweep columns: MPPI's defaults as before the registry held them, then the variants'
    // (white noise, fixed lambda).
    let d = crate::control::mppi::KIND.default_config();
    let cells: Vec<String> = Axis::all(&crate::control::mppi::KIND)
        .iter()
        .map(|a| a.cell(d.as_ref()))
        .collect();
    assert_eq!(
        cells,
        [
            "0.1",
            "200",
            "3",
            "9",
            "0.06",
            "1000",
            "1000000",
            "2000",
            "20",
            "0",
            "0",
            "repeat",
            "eq3",
            "desired",
            "antithetic"
        ]
    );
}

#[test]
fn plot_metrics_absent_are_the_defaults_and_an_empty_list_plots_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = "name = \"p\"\nscenarios = [\"step\"]\n[axes.mppi]\ntemperature = [0.1, 1.0]\n";
    let parse = |t: &str| Sweep::parse(t, "p.toml", &SweepOverrides::default(), &dir).unwrap();
    assert_eq!(
        parse(text).plot_metrics,
        DEFAULT_PLOT_METRICS.map(String::from).to_vec()
    );
    assert!(
        parse(&format!("{text}[plot]\nmetrics = []\n"))
            .plot_metrics
            .is_empty()
    );
    assert_eq!(
        parse(&format!("{text}[plot]\nmetrics = [\"rmse_rad\"]\n")).plot_metrics,
        ["rmse_rad"]
    );
}

#[test]
fn titles_print_zero_below_display_precision() {
    assert_eq!(fmt_value(Some(2.08e-11)), "0");
    assert_eq!(fmt_value(Some(0.0123)), "0.0123");
    assert_eq!(fmt_value(Some(12.34)), "12.3");
    assert_eq!(fmt_value(Some(2.5e6)), "2.50e6");
}

#[test]
fn a_sweep_ends_with_the_best_setting_per_metric_and_the_baselines_beside_it() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = "name = \"b\"\nscenarios = [\"step\"]\ncontrollers = [\"mppi\", \"pd\"]\n\
                [axes.mppi]\ntemperature = [0.1, 1.0]\n[plot]\nmetrics = [\"vibration_rad\"]\n";
    let s = Sweep::parse(text, "b.toml", &SweepOverrides::default(), &dir).unwrap();
    let stats = stat_columns();
    let at = stats.iter().position(|c| *c == "vibration_rad").unwrap();
    let group = |controller: &str, temperature: f64, vibration: f64| {
        let mut mean = vec![None; stats.len()];
        mean[at] = Some(vibration);
        let settings = Axis::all(s.kind)
            .into_iter()
            .enumerate()
            .map(|(i, a)| match i {
                0 if controller != "pd" => (a, Value::Real(temperature)),
                _ => (a, Value::Absent),
            })
            .collect();
        Group {
            scenario: "step".into(),
            controller: controller.into(),
            variant: Vec::new(),
            settings,
            seeds: 1,
            diverged: 0,
            degraded: 0,
            mean: mean.clone(),
            std: mean.clone(),
            max: mean,
        }
    };
    let groups = [
        group("mppi", 0.1, 2e-3),
        group("mppi", 1.0, 0.5e-3),
        group("pd", 0.0, 3e-14),
    ];
    let out = best_settings_text(&s, &groups);
    assert!(
        out.contains("vibration, high-pass RMS [mrad]: best 0.500 (temperature = 1); pd 0"),
        "{out}"
    );
}
