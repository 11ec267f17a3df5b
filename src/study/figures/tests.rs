use std::path::Path;

use super::*;
use crate::report::plot::{MPPI_BLUE, PD_ORANGE, PanelKind};
use crate::sim::scenario::Scenario;

fn run_of(controllers: &str) -> ScenarioRun {
    let text = format!(
        "name = \"t\"\nduration_s = 1.0\nseed = 1\n[reference]\nkind = \"step\"\n\
         start = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.5\n{controllers}"
    );
    run_of_text(&text)
}

fn run_of_text(text: &str) -> ScenarioRun {
    let (scenario, reference) = Scenario::parse(text, Path::new("t.toml")).unwrap();
    ScenarioRun {
        scenario,
        reference,
        traces: Vec::new(),
        metrics: Vec::new(),
        deadline_enforced: false,
        inputs: crate::sim::provenance::RunInputs {
            scenario_file: "t.toml".into(),
            model: crate::report::provenance::InputFile::of("m.xml", b""),
            weights: None,
            robot: None,
        },
    }
}

#[test]
fn controllers_are_drawn_by_kind_colour_and_told_apart_by_name() {
    let paper = run_of("[[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n");
    let styles = controller_styles(&paper);
    assert_eq!(
        styles,
        [
            (LineStyle::MPPI, "MPPI".to_string()),
            (LineStyle::PD, "PD".to_string())
        ],
        "the paper's colours and labels"
    );
    let two = run_of(
        "[[controller]]\nkind = \"mppi\"\nname = \"mppi_l01\"\n\
         [[controller]]\nkind = \"mppi\"\nname = \"mppi_l1\"\n[[controller]]\nkind = \"pd\"\n",
    );
    let styles = controller_styles(&two);
    let labels: Vec<&str> = styles.iter().map(|(_, l)| l.as_str()).collect();
    assert_eq!(labels, ["mppi_l01", "mppi_l1", "PD"]);
    let colours: Vec<_> = styles.iter().map(|(s, _)| s.color).collect();
    assert_eq!(colours[0], MPPI_BLUE);
    assert_eq!(colours[2], PD_ORANGE);
    assert!(
        colours[1] != MPPI_BLUE && colours[1] != PD_ORANGE,
        "a second MPPI gets a colour of its own"
    );
}

/// The four controllers of the merge tests.
const FOUR: &str = "[[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n\
                    [[controller]]\nkind = \"pd_clip\"\n[[controller]]\nkind = \"pd_cbf\"\n";

/// `run` with one trace per controller over its duration at 1 kHz: the desired path from
/// its reference, each joint's `q_true` from `paths[i](t)`.
fn with_traces(mut run: ScenarioRun, paths: &[&dyn Fn(f64) -> f64]) -> ScenarioRun {
    let n = (run.scenario.duration_s * 1e3).round() as usize;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let desired: Vec<[f64; 2]> = t
        .iter()
        .map(|&t| {
            let q = run.reference.at(t).0;
            [q[0], q[1]]
        })
        .collect();
    run.traces = run
        .scenario
        .controllers
        .iter()
        .zip(paths)
        .map(|(c, f)| crate::sim::trace::Trace {
            controller: c.name.clone(),
            t: t.clone(),
            q_desired: desired.clone(),
            q_true: t.iter().map(|&t| [f(t), f(t)]).collect(),
            ..Default::default()
        })
        .collect();
    run
}

fn labels(fig: &Figure, panel: usize) -> Vec<String> {
    match &fig.panels[panel].kind {
        crate::report::plot::PanelKind::Lines { series } => {
            series.iter().map(|s| s.label.clone()).collect()
        }
        other => panic!("not a line panel: {other:?}"),
    }
}

#[test]
fn identical_traces_are_one_line_with_their_labels_joined() {
    let rise = |t: f64| {
        if t < 0.5 {
            0.0
        } else {
            0.1 * (1.0 - (-(t - 0.5) * 40.0).exp())
        }
    };
    let mppi = |t: f64| rise(t) + 1e-3 * (t * 90.0).sin();
    // The PD, the clipped PD bit for bit, the CBF's within rounding (1e-15 rad).
    let cbf = |t: f64| rise(t) + 1e-15;
    let run = with_traces(run_of(FOUR), &[&mppi, &rise, &rise, &cbf]);
    let fig = response_figure(&run, None);
    for panel in 0..2 {
        assert_eq!(
            labels(&fig, panel),
            ["MPPI", "PD = PD, clipped ref. = PD + CBF", "desired"],
            "panel {panel}"
        );
    }
    // The clipped PD 1 urad off in the plotted span: a line of its own.
    let off = |t: f64| rise(t) + if t > 0.7 { 1e-6 } else { 0.0 };
    let run = with_traces(run_of(FOUR), &[&mppi, &rise, &off, &cbf]);
    assert_eq!(
        labels(&response_figure(&run, None), 0),
        ["MPPI", "PD = PD + CBF", "PD, clipped ref.", "desired"]
    );
    // The merged line keeps the first member's style (the PD's orange).
    let PanelKind::Lines { series } = &fig.panels[0].kind else {
        unreachable!()
    };
    assert_eq!(series[1].style, LineStyle::PD);
}

#[test]
fn groups_of_identical_samples_keep_their_order() {
    let a = vec![0.0, 1.0];
    let b = vec![0.0, 2.0];
    let groups = identical_groups(&[a.clone(), b.clone(), a.clone(), b, vec![0.0]]);
    assert_eq!(groups, [vec![0, 2], vec![1, 3], vec![4]]);
    assert_eq!(identical_groups(&[]), Vec::<Vec<usize>>::new());
}

/// A 0.25 rad, 0.5 Hz sine from 0.5 s in both joints, limits at +/-0.15 rad.
const SINE: &str = "name = \"s\"\nduration_s = 3.0\nseed = 1\n[reference]\nkind = \"sine\"\n\
                    offset = [0.0, 0.0]\namplitude = [0.25, 0.25]\nfrequency_hz = [0.5, 0.5]\n\
                    start_s = 0.5\n[limits]\nlower = [-0.15, -0.15]\nupper = [0.15, 0.15]\n\
                    [[controller]]\nkind = \"mppi\"\n[[controller]]\nkind = \"pd\"\n";

#[test]
fn the_limits_are_drawn_beneath_the_traces_and_a_sine_zooms_on_its_first_limit() {
    let clipped = |t: f64| {
        let q = if t < 0.5 {
            0.0
        } else {
            0.25 * (std::f64::consts::PI * (t - 0.5)).sin()
        };
        q.clamp(-0.148, 0.148)
    };
    let free = |t: f64| {
        if t < 0.5 {
            0.0
        } else {
            0.25 * (std::f64::consts::PI * (t - 0.5)).sin()
        }
    };
    let run = with_traces(run_of_text(SINE), &[&clipped, &free]);
    let fig = response_figure(&run, None);
    for panel in &fig.panels {
        let limits: Vec<&RefLine> = panel.h_lines.iter().collect();
        assert_eq!(limits.len(), 2, "both limits in view");
        assert!(
            limits
                .iter()
                .all(|l| !l.over && l.style == LineStyle::JOINT_LIMIT),
            "joint limits are drawn beneath the traces"
        );
        // The desired path passes 0.15 rad at 0.5 + asin(0.6) / pi = 0.705 s and comes
        // back at 1.295 s: the inset holds that visit, to whole tenths, and the limit.
        let zoom = panel.zoom.as_ref().expect("a sine's inset");
        assert_eq!(zoom.x_range, (0.5, 1.5));
        let (lo, hi) = zoom.y_range.unwrap();
        assert!(lo < 0.148 && 0.15 < hi && hi < 0.25, "{lo}..{hi}");
    }
}

#[test]
fn a_spread_is_a_band_beneath_its_controller_with_the_seeds_in_the_legend() {
    let rise = |t: f64| if t < 0.5 { 0.0 } else { 0.1 };
    let run = with_traces(run_of(FOUR), &[&rise, &rise, &rise, &rise]);
    let n = run.traces[0].t.len();
    let spread = Spread {
        seeds: (1..=10).collect(),
        t: run.traces[0].t.clone(),
        bands: vec![crate::sim::spread::ControllerBand {
            controller: "mppi".into(),
            lo: vec![[-0.01, -0.02]; n],
            hi: vec![[0.01, 0.02]; n],
        }],
        metrics: Vec::new(),
    };
    // All four drawn as one line; the band is MPPI's and says so.
    let fig = response_figure(&run, Some(&spread));
    assert_eq!(
        labels(&fig, 0)[0],
        "MPPI = PD = PD, clipped ref. = PD + CBF"
    );
    for (k, panel) in fig.panels.iter().enumerate() {
        assert_eq!(panel.bands.len(), 1);
        let band = &panel.bands[0];
        assert_eq!(band.color, MPPI_BLUE);
        assert_eq!(band.label, "MPPI: 5-95 % over 10 seeds");
        assert_eq!(band.hi[0], [0.01, 0.02][k]);
    }
    assert!(response_figure(&run, None).panels[0].bands.is_empty());
}
