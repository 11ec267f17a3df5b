//! `ankle-mppi bench` on a tiny grid: the report has every key the README and the issue name,
//! and the files are written. No timing is asserted (the machine may be shared).

use ankle_mppi::study::bench::{self, BenchSettings};

#[test]
fn a_tiny_bench_writes_the_report_with_its_keys() {
    let settings = BenchSettings {
        rollouts: vec![20, 40],
        horizons: vec![1, 3],
        min_ticks: 3,
        max_ticks: 5,
        seconds_per_point: 0.0,
        seconds_per_search_point: 0.0,
        paper_min_ticks: 5,
        paper_seconds: 0.0,
        breakdown_ticks: 5,
        paced_ticks: 5,
        episode_repeats: 1,
        mpc_horizons: vec![3],
        ..BenchSettings::default()
    };
    let mut lines = 0;
    let report = bench::run(&settings, &mut |_| lines += 1).unwrap();
    assert!(lines > 0);
    assert_eq!(report.grid.len(), 4);
    assert_eq!(report.threads.points.len(), 2);
    let dir = tempfile::tempdir().unwrap();
    bench::write(&report, dir.path()).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap())
            .unwrap();
    for key in [
        "cpu_model",
        "paper_setting_median_us",
        "paper_setting_p99_us",
        "max_rollouts_t3_within_budget",
        "max_rollouts_within_budget",
        "grid",
        "breakdown",
        "hardware_floor",
        "threads",
        "network",
        "mujoco_step_us",
        "episode",
        "mpc",
        "mpc_max_horizon_within_budget",
    ] {
        assert!(json.get(key).is_some(), "bench.json lacks {key}");
    }
    assert!(json["paper_setting_median_us"].as_f64().unwrap() > 0.0);
    // The largest-N search is capped at the largest N of the grid.
    assert!(json["max_rollouts_t3_within_budget"].as_u64().unwrap() <= 40);
    assert!(dir.path().join("scaling.png").metadata().unwrap().len() > 1000);
    assert_eq!(report.mpc.len(), 1);
    assert!(report.mpc[0].tick.median_us > 0.0);
    let table = bench::table(&report);
    assert!(table.contains("median_us") && table.contains(&report.cpu_model));
    assert!(table.contains("linear MPC"), "{table}");
    // The floors: f32 beside f64, each phase against its own; the paced thread comparison;
    // the budget search on one and two threads.
    assert!(
        table.contains("f32 floor") && table.contains("mapping"),
        "{table}"
    );
    let f = &json["hardware_floor"];
    assert_eq!(f["phases"].as_array().unwrap().len(), 5);
    assert!(
        f["paper_setting_floor_f32_us"].as_f64().unwrap()
            < f["paper_setting_floor_us"].as_f64().unwrap()
    );
    assert_eq!(report.threads.paced_points.len(), 2);
    assert!(table.contains("paced at 1 kHz"), "{table}");
    let threads: Vec<u64> = json["max_rollouts_within_budget"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["threads"].as_u64().unwrap())
        .collect();
    assert!(
        threads.contains(&1) && threads.contains(&(settings.threads as u64)),
        "{threads:?}"
    );
}
