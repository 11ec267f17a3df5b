//! A bench report for people: the terminal table, the scaling figure, and `bench.json` /
//! `bench.txt` / the PNG in the output folder.

use std::path::Path;

use super::{BenchReport, GridPoint, PERIOD_S, TickStats};
use crate::report::output::write_json_atomic;
use crate::report::plot::{
    self, Figure, LegendPosition, LineStyle, Marker, Panel, RefLine, Series,
};

/// The report as a plain-text table for the terminal.
pub fn table(report: &BenchReport) -> String {
    let mut s = format!(
        "CPU: {} ({} logical CPUs, network kernel {})\n\n",
        report.cpu_model, report.cpus, report.network_kernel
    );
    let p = &report.paper_setting;
    s.push_str(&format!(
        "paper setting (N 200, T 3, network, 1 thread): median {:.1} us, p99 {:.1} us, max {:.1} us ({} ticks, {} timeouts)\n\n",
        p.median_us, p.p99_us, p.max_us, p.ticks, p.timeouts
    ));
    let a = &report.actuator_setting;
    s.push_str(&format!(
        "actuator model (N 200, T 10 x 2 ms, dead time 2 ticks, network, 1 thread): median {:.1} us, p99 {:.1} us, max {:.1} us ({} ticks)\n\n",
        a.median_us, a.p99_us, a.max_us, a.ticks
    ));
    s.push_str(&format!(
        "{:>6} {:>3} {:>11} {:>11} {:>11} {:>15}\n",
        "N", "T", "median_us", "p99_us", "max_us", "steps_per_s"
    ));
    for g in &report.grid {
        s.push_str(&format!(
            "{:>6} {:>3} {:>11.1} {:>11.1} {:>11.1} {:>15.3e}\n",
            g.rollouts,
            g.horizon,
            g.tick.median_us,
            g.tick.p99_us,
            g.tick.max_us,
            g.rollout_steps_per_s
        ));
    }
    let mut counts: Vec<usize> = report
        .max_rollouts_within_budget
        .iter()
        .map(|f| f.threads)
        .collect();
    counts.dedup();
    for threads in counts {
        s.push_str(&format!(
            "\nlargest N within {:.0} us at p99 ({threads} thread{}):",
            report.budget_us,
            if threads == 1 { "" } else { "s" }
        ));
        for f in report
            .max_rollouts_within_budget
            .iter()
            .filter(|f| f.threads == threads)
        {
            s.push_str(&format!(" T {}: {}", f.horizon, f.rollouts));
        }
    }
    if !report.mpc.is_empty() {
        s.push_str("\n\nlinear MPC (Clarabel, condensed QP, 2 ms steps):");
        for p in &report.mpc {
            s.push_str(&format!(
                "\n  H {:>2} ({:>2.0} ms): median {:.1} us, p99 {:.1} us, max {:.1} us",
                p.horizon,
                p.horizon as f64 * p.step_s * 1e3,
                p.tick.median_us,
                p.tick.p99_us,
                p.tick.max_us
            ));
        }
        s.push_str(&format!(
            "\n  longest horizon within {:.0} us at p99: H {}",
            report.budget_us, report.mpc_max_horizon_within_budget
        ));
    }
    let b = &report.breakdown;
    s.push_str(&format!(
        "\n\ntick breakdown (N {}, T {}, mean us): sampling {:.2}, rollout {:.2}, mapping {:.2}, cost {:.2}, weighting {:.2}, other {:.2}, total {:.2}\n",
        b.rollouts,
        b.horizon,
        b.sampling_us,
        b.rollout_us,
        b.mapping_us,
        b.cost_us,
        b.weighting_us,
        b.other_us,
        b.total_us
    ));
    let f = &report.hardware_floor;
    s.push_str(&format!(
        "hardware floor: {:.0} flop per rollout step ({:.0} in the network) x 600 / {:.1} GFLOP/s peak ({:.0} MHz x 2 FMA x {} lanes x 2) = {:.2} us; measured median is {:.1}x that\n",
        f.flops_per_rollout_step,
        f.network_flops_per_point,
        f.peak_gflops,
        f.clock_mhz,
        f.vector_lanes,
        f.paper_setting_floor_us,
        f.paper_setting_over_floor
    ));
    s.push_str(&format!(
        "f32 floor (the network in f32 at {:.1} GFLOP/s, the rest in f64) = {:.2} us; measured median is {:.1}x that\nphase      floor of                                   floor [us]  measured [us]  ratio\n",
        f.peak_gflops_f32, f.paper_setting_floor_f32_us, f.paper_setting_over_floor_f32
    ));
    for p in &f.phases {
        s.push_str(&format!(
            "{:<10} {:<36} ({}) {:>10.2} {:>14.2} {:>6.1}\n",
            p.phase, p.counts, p.precision, p.floor_us, p.measured_us, p.ratio
        ));
    }
    let t = &report.threads;
    for (what, points, crossover) in [
        ("", &t.points, t.crossover_rollouts),
        (
            "paced at 1 kHz, ",
            &t.paced_points,
            t.paced_crossover_rollouts,
        ),
    ] {
        s.push_str(&format!(
            "{what}threads (T {}): N, 1-thread median us, {}-thread median us:",
            t.horizon, t.threads
        ));
        for p in points {
            s.push_str(&format!(
                " {}: {:.0}/{:.0}",
                p.rollouts, p.one_thread_median_us, p.threads_median_us
            ));
        }
        s.push_str(&format!(
            "\n{what}{} threads pay from N = {}\n",
            t.threads,
            crossover.map_or_else(|| "never (in the grid)".to_string(), |n| n.to_string())
        ));
    }
    let n = &report.network;
    s.push_str(&format!(
        "network: single {:.1} ns, with Jacobian {:.1} ns, batch 600 {:.2} ns/point, batch 60,000 {:.2} ns/point\n",
        n.single_ns, n.single_with_jacobian_ns, n.batch_600_ns_per_point, n.batch_60000_ns_per_point
    ));
    if let Some(step) = report.mujoco_step_us {
        s.push_str(&format!("MuJoCo step: {step:.2} us\n"));
    }
    if let Some(e) = &report.episode {
        s.push_str(&format!(
            "10 s closed-loop episode (MPPI, paper setting, MuJoCo): {:.3} s wall (min {:.3}, max {:.3}, {} runs)\n",
            e.wall_s_median, e.wall_s_min, e.wall_s_max, e.repeats
        ));
    }
    s.push_str(&format!("benchmark took {:.1} s", report.bench_seconds));
    s
}

pub(super) const T_COLORS: [plot::RGBColor; 5] = [
    plot::MPPI_BLUE,
    plot::PD_ORANGE,
    plot::GREEN,
    plot::PURPLE,
    plot::GREY,
];

/// The scaling figure: median and p99 tick time against N for every T, log axes, with the
/// 1 ms period and the 0.85 ms budget.
pub fn scaling_figure(report: &BenchReport) -> Figure {
    let mut horizons: Vec<usize> = report.grid.iter().map(|g| g.horizon).collect();
    horizons.dedup();
    let panel = |title: &str, y_label: &str, value: fn(&TickStats) -> f64| {
        let series = horizons
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                let points: Vec<&GridPoint> =
                    report.grid.iter().filter(|g| g.horizon == h).collect();
                Series::new(
                    format!("T = {h}"),
                    points.iter().map(|g| g.rollouts as f64).collect(),
                    points.iter().map(|g| value(&g.tick)).collect(),
                    LineStyle::solid(T_COLORS[i % T_COLORS.len()], 2).with_marker(Marker::Circle),
                )
            })
            .collect();
        Panel::lines(series)
            .title(title)
            .x_label("rollouts N")
            .y_label(y_label)
            .log_x()
            .log_y()
            .h_line(RefLine::new(
                PERIOD_S * 1e6,
                "1 ms period",
                LineStyle::JOINT_LIMIT,
            ))
            .h_line(RefLine::new(
                report.budget_us,
                "0.85 ms budget",
                LineStyle::dashed(plot::GREY, 2),
            ))
            .legend(LegendPosition::UpperLeft)
    };
    Figure::new(vec![
        panel("(a) median tick", "tick time [us]", |t| t.median_us),
        panel("(b) 99th percentile tick", "tick time [us]", |t| t.p99_us),
    ])
    .columns(2)
    .title(format!(
        "MPPI tick time, network mapping, one thread ({})",
        report.cpu_model
    ))
}

/// Writes `bench.json` and `scaling.png` into `dir`.
///
/// # Errors
/// If a file cannot be written.
pub fn write(report: &BenchReport, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_json_atomic(&dir.join("bench.json"), report)?;
    crate::report::output::write_atomic(&dir.join("bench.txt"), (table(report) + "\n").as_bytes())?;
    crate::study::figures::save(&scaling_figure(report), &dir.join("scaling.png"))?;
    Ok(())
}
