//! Demo figures for a person to look at (written to `target/plot-demo/`), each checked for its
//! size and for the series it must show; a large figure's render time is printed (timings are
//! measured by `ankle-mppi bench` and the criterion benches, not asserted in tests).

use std::time::Instant;

use super::testutil::{demo_dir, png_size, ramp, step_response, uniform};
use super::*;

/// How many pixels of `image` have the colour `c`, to within 24 per channel (the lines are
/// anti-aliased, so only their core pixels are the colour exactly).
fn count_colour(image: &Image, c: RGBColor) -> usize {
    let near = |a: u8, b: u8| a.abs_diff(b) <= 24;
    image
        .rgb
        .chunks_exact(3)
        .filter(|p| near(p[0], c.0) && near(p[1], c.1) && near(p[2], c.2))
        .count()
}

/// A 2x2 step-response figure at 10 s x 1 kHz (10,000 points per series, four series per
/// panel): it renders at the figure's size with every series drawn; its time is printed.
#[test]
fn four_panels_of_ten_thousand_points_render() {
    let t = ramp(10_000, 1e-3);
    let noise = uniform(10_000, 3);
    let panel = |k: f64| {
        let mppi = step_response(&t, 8.0, 0.2 * k, 40.0, 0.9, 0.0);
        let pd: Vec<f64> = step_response(&t, 8.0, 0.2 * k, 30.0, 0.5, 0.001)
            .iter()
            .zip(&noise)
            .map(|(y, n)| y + 0.004 * (n - 0.5))
            .collect();
        let desired: Vec<f64> = t
            .iter()
            .map(|&t| if t < 8.0 { 0.0 } else { 0.2 * k })
            .collect();
        let limit = vec![0.25 * k; t.len()];
        Panel::lines(vec![
            Series::new("MPPI", t.clone(), mppi, LineStyle::MPPI),
            Series::new("PD", t.clone(), pd, LineStyle::PD),
            Series::new("desired", t.clone(), desired, LineStyle::DESIRED),
            Series::new("limit", t.clone(), limit, LineStyle::JOINT_LIMIT),
        ])
        .x_label("time [s]")
        .y_label("angle [rad]")
        .zoom(Zoom::new((7.9, 8.4)))
    };
    let fig = Figure::new(vec![panel(1.0), panel(-0.5), panel(0.8), panel(-1.0)]);
    let start = Instant::now();
    let image = render_rgb(&fig).unwrap();
    let drawn = start.elapsed();
    render_png(&fig, &demo_dir().join("four_panels_10k.png")).unwrap();
    let elapsed = start.elapsed() - drawn;
    eprintln!(
        "4 panels x 4 series x 10,000 points, {}x{} px: drawn in {drawn:?}, drawn and \
         written as PNG in {elapsed:?}",
        image.width, image.height
    );
    assert_eq!((image.width, image.height), fig.pixel_size());
    // Both controllers are drawn, in their colours, in four panels. The PD, drawn over MPPI,
    // spans each panel's plot width (about 700 px); MPPI shows where it leaves the PD (the
    // insets' rise) and in each legend (measured: about 780 pixels in all).
    for (name, c, least) in [("MPPI", MPPI_BLUE, 4 * 100), ("PD", PD_ORANGE, 4 * 700)] {
        let n = count_colour(&image, c);
        assert!(n > least, "{name}: {n} pixels of its colour");
    }
}

/// Fig. 4/5-like: a step response, pitch and roll, with limits and insets.
fn step_figure(t: &[f64]) -> Figure {
    // Fig. 4/5-like step response, pitch and roll.
    let pitch_mppi = step_response(t, 8.0, 0.2, 45.0, 0.95, 0.0);
    let pitch_pd = step_response(t, 8.0, 0.2, 28.0, 0.55, 0.0);
    let roll_mppi = step_response(t, 8.0, -0.1, 45.0, 0.95, 0.0);
    let roll_pd = step_response(t, 8.0, -0.1, 28.0, 0.55, 0.0012);
    let desired = |v: f64| {
        t.iter()
            .map(|&t| if t < 8.0 { 0.0 } else { v })
            .collect::<Vec<_>>()
    };
    let panel =
        |title: &str, y_label: &str, mppi: Vec<f64>, pd: Vec<f64>, target: f64, limit: f64| {
            Panel::lines(vec![
                Series::new("MPPI (proposed)", t.to_vec(), mppi, LineStyle::MPPI),
                Series::new("PD", t.to_vec(), pd, LineStyle::PD),
                Series::new("desired", t.to_vec(), desired(target), LineStyle::DESIRED),
            ])
            .title(title)
            .x_label("time [s]")
            .y_label(y_label)
            .h_line(RefLine::new(limit, "joint limit", LineStyle::JOINT_LIMIT))
            .zoom(Zoom::new((7.95, 8.4)))
        };
    Figure::new(vec![
        panel(
            "(a) Pitch",
            "pitch angle [rad]",
            pitch_mppi,
            pitch_pd,
            0.2,
            0.22,
        ),
        panel(
            "(b) Roll",
            "roll angle [rad]",
            roll_mppi,
            roll_pd,
            -0.1,
            -0.115,
        ),
    ])
    .title("Step response with joint limits")
}

/// Fig. 8-like: the tick per tick and its distribution.
fn timing_figure() -> Figure {
    // Fig. 8-like computation time: per tick, and its distribution.
    let u = uniform(10_000, 11);
    let compute: Vec<f64> = u
        .iter()
        .enumerate()
        .map(|(i, &u)| {
            let spike = if i % 997 == 0 { 0.45 } else { 0.0 };
            0.58 + 0.08 * u + 0.04 * (i as f64 * 0.01).sin().abs() + spike
        })
        .collect();
    let mean = compute.iter().sum::<f64>() / compute.len() as f64;
    let ticks_s = ramp(10_000, 1e-3);
    let budget = RefLine::new(1.0, "1 ms period (1 kHz)", LineStyle::JOINT_LIMIT);
    let timeout = RefLine::new(0.85, "0.85 ms timeout", LineStyle::dashed(GREY, 2));
    let mean_line = RefLine::new(mean, format!("mean {mean:.3} ms"), LineStyle::DESIRED);
    Figure::new(vec![
        Panel::lines(vec![Series::new(
            "MPPI tick",
            ticks_s,
            compute.clone(),
            LineStyle::solid(MPPI_BLUE, 1),
        )])
        .title("(a) Computation time per tick")
        .x_label("time [s]")
        .y_label("computation time [ms]")
        .y_range((0.0, 1.2))
        .h_line(budget.clone())
        .h_line(timeout.clone())
        .h_line(mean_line.clone()),
        Panel::histogram(compute, 60)
            .title("(b) Distribution")
            .x_label("computation time [ms]")
            .y_label("ticks")
            .x_range((0.5, 1.1))
            .v_line(budget)
            .v_line(timeout)
            .v_line(mean_line),
    ])
}

/// Tick time against N for several T (log-log), and a heatmap with a missing cell.
fn scaling_figure() -> Figure {
    // Scaling: tick time vs rollouts N for several horizons T, log-log.
    let n = [25.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0];
    let styles = [
        (3.0, LineStyle::MPPI.with_marker(Marker::Circle)),
        (10.0, LineStyle::PD.with_marker(Marker::Square)),
        (
            30.0,
            LineStyle::solid(GREEN, 2).with_marker(Marker::Triangle),
        ),
    ];
    let series = styles
        .iter()
        .map(|&(horizon, style)| {
            let y = n
                .iter()
                .map(|&n| 0.02 + 1.0e-3 * n * horizon / 3.0)
                .collect();
            Series::new(format!("T = {horizon}"), n.to_vec(), y, style)
        })
        .collect();
    Figure::new(vec![
        Panel::lines(series)
            .title("Tick time vs rollouts")
            .x_label("rollouts N")
            .y_label("computation time per tick [ms]")
            .log_x()
            .log_y()
            .h_line(RefLine::new(1.0, "1 ms budget", LineStyle::JOINT_LIMIT))
            .legend(LegendPosition::UpperLeft),
        Panel::heatmap(
            n[2..6].iter().map(|n| format!("{n}")).collect(),
            ["T = 3", "T = 5", "T = 10"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            vec![
                vec![0.0021, 0.0014, 0.0011, 0.0009],
                vec![0.0018, 0.0012, 0.00095, 0.0008],
                vec![0.0025, 0.0016, f64::NAN, 0.00088],
            ],
            "roll RMSE [rad]",
        )
        .title("RMSE over N and T")
        .x_label("rollouts N")
        .y_label("horizon"),
    ])
}

/// Fig. 3-like: an estimate against the truth, 2x2.
fn estimation_figure(t: &[f64]) -> Figure {
    // Fig. 3-like: network estimate against ground truth, 2x2 (position, velocity).
    let truth = |f: f64, a: f64| t.iter().map(|&t| a * (f * t).sin()).collect::<Vec<_>>();
    // A smooth estimation error, as a network's is (not white noise).
    let estimate = |v: &[f64], e: f64| {
        v.iter()
            .zip(t)
            .map(|(v, t)| v + e * (5.3 * t).sin() * (0.7 * t).cos())
            .collect::<Vec<_>>()
    };
    let pair = |title: &str, y_label: &str, v: Vec<f64>, e: f64| {
        Panel::lines(vec![
            Series::new("ground truth", t.to_vec(), v.clone(), LineStyle::TRUTH),
            Series::new(
                "NN estimate",
                t.to_vec(),
                estimate(&v, e),
                LineStyle::ESTIMATE,
            ),
        ])
        .title(title)
        .x_label("time [s]")
        .y_label(y_label)
    };
    Figure::new(vec![
        pair("(a) Pitch position", "pitch [rad]", truth(1.3, 0.4), 0.01),
        pair("(b) Roll position", "roll [rad]", truth(2.1, 0.2), 0.01),
        pair(
            "(c) Pitch velocity",
            "pitch velocity [rad/s]",
            truth(1.3, 0.52),
            0.3,
        ),
        pair(
            "(d) Roll velocity",
            "roll velocity [rad/s]",
            truth(2.1, 0.42),
            0.3,
        ),
    ])
}

/// Renders the demo figures to target/plot-demo/ for a person to look at.
#[test]
fn demo_figures() {
    let dir = demo_dir();
    let t = ramp(10_001, 1e-3);
    let step = step_figure(&t);
    render_png(&step, &dir.join("step_demo.png")).unwrap();
    let timing = timing_figure();
    render_png(&timing, &dir.join("timing_demo.png")).unwrap();
    let scaling = scaling_figure();
    render_png(&scaling, &dir.join("scaling_demo.png")).unwrap();
    let estimation = estimation_figure(&t);
    render_png(&estimation, &dir.join("estimation_demo.png")).unwrap();
    // The same at a small size (fonts at their lower bound), three to a row.
    let small = Figure {
        columns: 3,
        panel_size: (420, 280),
        ..estimation.clone()
    };
    render_png(&small, &dir.join("small_demo.png")).unwrap();

    for (name, fig) in [
        ("step_demo.png", &step),
        ("timing_demo.png", &timing),
        ("scaling_demo.png", &scaling),
        ("estimation_demo.png", &estimation),
        ("small_demo.png", &small),
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert_eq!(png_size(&bytes), fig.pixel_size(), "{name}");
    }
    // What each figure must show: the step's two controllers and its limit line, the
    // timing's blue trace, the scaling's three horizons, the estimate beside the truth.
    let shows = |fig: &Figure, colours: &[(&str, RGBColor)]| {
        let image = render_rgb(fig).unwrap();
        for (what, c) in colours {
            let n = count_colour(&image, *c);
            assert!(n > 200, "{what}: {n} pixels of its colour");
        }
    };
    shows(
        &step,
        &[
            ("MPPI", MPPI_BLUE),
            ("PD", PD_ORANGE),
            ("joint limit", LineStyle::JOINT_LIMIT.color),
        ],
    );
    shows(&timing, &[("MPPI tick", MPPI_BLUE)]);
    shows(
        &scaling,
        &[
            ("T = 3", MPPI_BLUE),
            ("T = 10", PD_ORANGE),
            ("T = 30", GREEN),
        ],
    );
    shows(
        &estimation,
        // (The truth is black, as the axes are: only the estimate's colour tells.)
        &[("estimate", LineStyle::ESTIMATE.color)],
    );
}
