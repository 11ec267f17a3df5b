//! SIGINT stops a sweep cleanly: the finished rows are kept and the command fails with a
//! message that says so. Its own test binary: the signal's flag is process-wide.

use std::path::PathBuf;

use ankle_mppi::study::sweep::{self, RunOptions, Sweep, SweepOverrides};

const SCENARIO: &str = r#"
name = "short"
duration_s = 0.6
seed = 1
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.2
[[controller]]
kind = "mppi"
"#;

#[test]
fn sigint_stops_a_sweep_and_keeps_its_finished_rows() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("short.toml"), SCENARIO).unwrap();
    let text = "name = \"i\"\nscenarios = [\"short\"]\nseeds = [1, 2, 3, 4, 5, 6, 7, 8]\n\
                [axes.mppi]\nrollouts = [200, 1000, 3000]\n";
    let s = Sweep::parse(text, "i.toml", &SweepOverrides::default(), dir.path()).unwrap();
    let mut o = RunOptions::new("i");
    o.model = root.join("assets/ankle_fourbar.xml");
    o.weights = root.join("assets/mapping_nn.json");
    o.out_dir = dir.path().join("out");
    o.jobs = 1;
    ankle_mppi::sim::interrupt::install();
    let mut sent = false;
    let err = sweep::run(&s, &o, &mut |p| {
        // After the third finished run, as a user's Ctrl-C would.
        if p.done >= 3 && !sent {
            sent = true;
            // SAFETY: raising a signal whose handler only sets a flag.
            unsafe {
                libc::raise(libc::SIGINT);
            }
        }
    })
    .unwrap_err();
    assert!(ankle_mppi::sim::interrupt::interrupted());
    let text = format!("{err:#}");
    assert!(text.contains("interrupted by a signal"), "{text}");
    assert!(text.contains("finished runs kept"), "{text}");
    let (_, rows) = sweep::read_csv(&o.out_dir.join("sweep.csv")).unwrap();
    assert!(
        rows.len() >= 3 && rows.len() < s.points().len(),
        "{} of {} rows kept",
        rows.len(),
        s.points().len()
    );
    assert!(!o.out_dir.join(ankle_mppi::report::lock::LOCK_FILE).exists());
}
