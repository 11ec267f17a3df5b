//! Fuzz-style tests of the input parsers: thousands of files mutated from the committed
//! ones, from a fixed seed (random keys, values, deleted lines, truncations). Each must be
//! refused with an error or accepted; an accepted scenario then runs every controller for a
//! few ticks without a panic and without a non-finite torque reaching the plant.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::sweep::{Sweep, SweepOverrides};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const VALUES: [&str; 16] = [
    "0",
    "-1",
    "1",
    "1e308",
    "-1e-9",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "3.5",
    "100000",
    "\"x\"",
    "[]",
    "[1.0]",
    "[0.5, 0.5]",
    "true",
];
const KEYS: [&str; 14] = [
    "duration_s",
    "seed",
    "temperature",
    "rollouts",
    "horizon",
    "kp",
    "kd",
    "time_s",
    "delay_ticks",
    "encoder_bits",
    "payload_kg",
    "frequency_hz",
    "zzz",
    "preset",
];

/// One random edit of `text`.
fn mutate(text: &str, rng: &mut StdRng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    match rng.random_range(0..5) {
        // Truncate at a character boundary.
        0 => {
            let mut at = rng.random_range(0..=text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            text[..at].to_string()
        }
        // A number or value replaced.
        1 | 2 => {
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains(" = ") && !lines[i].trim_start().starts_with('#'))
                .collect();
            if candidates.is_empty() {
                return text.to_string();
            }
            let i = candidates[rng.random_range(0..candidates.len())];
            let key = lines[i].split(" = ").next().unwrap_or("k");
            let value = VALUES[rng.random_range(0..VALUES.len())];
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out[i] = format!("{key} = {value}");
            out.join("\n")
        }
        // A key inserted after a random line.
        3 => {
            let at = rng.random_range(0..=lines.len());
            let key = KEYS[rng.random_range(0..KEYS.len())];
            let value = VALUES[rng.random_range(0..VALUES.len())];
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out.insert(at, format!("{key} = {value}"));
            out.join("\n")
        }
        // A line deleted.
        _ => {
            if lines.is_empty() {
                return String::new();
            }
            let at = rng.random_range(0..lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.remove(at);
            out.join("\n")
        }
    }
}

/// Scenario cases.
const CASES: usize = 3000;

#[test]
fn mutated_scenarios_are_refused_or_run_without_panic_or_nan() {
    let mut rng = StdRng::seed_from_u64(20261216);
    let mut plant =
        Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(ankle_mppi::plant::DEFAULT_MODEL))
            .unwrap();
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join(experiment::DEFAULT_WEIGHTS);
    let (mut refused, mut ran, mut failed_cleanly) = (0, 0, 0);
    for case in 0..CASES {
        let (name, base) = ankle_mppi::sim::bundled::SCENARIOS
            [rng.random_range(0..ankle_mppi::sim::bundled::SCENARIOS.len())];
        let mut text = base.to_string();
        let edits = if rng.random_bool(0.7) {
            1
        } else {
            rng.random_range(2..=3)
        };
        for _ in 0..edits {
            text = mutate(&text, &mut rng);
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let Ok((mut sc, reference)) = Scenario::parse(&text, Path::new("fuzz.toml")) else {
                return None;
            };
            // A few ticks are enough to reach every controller and every plant effect.
            sc.duration_s = 0.02;
            sc.weights.get_or_insert(weights.clone());
            Some(experiment::run_scenario(
                &mut plant,
                sc,
                reference,
                Path::new("fuzz.toml"),
                Pacing::AsFastAsPossible,
            ))
        }));
        match outcome {
            Err(_) => panic!("case {case} (from {name}) panicked on:\n{text}"),
            Ok(None) => refused += 1,
            Ok(Some(Err(_))) => failed_cleanly += 1,
            Ok(Some(Ok(run))) => {
                ran += 1;
                for t in &run.traces {
                    assert!(
                        t.torque.iter().flatten().all(|v| v.is_finite()),
                        "case {case}: a non-finite torque reached the plant ({}):\n{text}",
                        t.controller
                    );
                }
            }
        }
    }
    println!(
        "{CASES} mutated scenarios: {refused} refused, {ran} ran, {failed_cleanly} stopped with an error"
    );
    assert!(
        refused > 300 && ran > 200,
        "the mutations exercise both paths"
    );
}

#[test]
fn mutated_sweep_files_and_weights_are_refused_or_accepted_without_panic() {
    let mut rng = StdRng::seed_from_u64(7);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut refused = 0;
    for case in 0..1000 {
        let (name, base) = ankle_mppi::sim::bundled::SWEEPS
            [rng.random_range(0..ankle_mppi::sim::bundled::SWEEPS.len())];
        let text = mutate(base, &mut rng);
        let result = catch_unwind(|| {
            Sweep::parse(&text, "fuzz.toml", &SweepOverrides::default(), &dir).is_err()
        });
        match result {
            Err(_) => panic!("sweep case {case} (from {name}) panicked on:\n{text}"),
            Ok(true) => refused += 1,
            Ok(false) => {}
        }
    }
    assert!(refused > 100, "{refused}");
    // Weights: numbers replaced, truncations.
    let weights = ankle_mppi::mapping::network::BUNDLED_WEIGHTS_JSON;
    let numbers: Vec<(usize, usize)> = {
        let bytes = weights.as_bytes();
        let mut spans = Vec::new();
        let mut i = 0;
        while i < bytes.len() {
            if bytes[i].is_ascii_digit() || bytes[i] == b'-' {
                let start = i;
                while i < bytes.len()
                    && (bytes[i].is_ascii_alphanumeric() || b"-+.".contains(&bytes[i]))
                {
                    i += 1;
                }
                spans.push((start, i));
            } else {
                i += 1;
            }
        }
        spans
    };
    let mut refused = 0;
    for case in 0..1000 {
        let text = if rng.random_bool(0.2) {
            weights[..rng.random_range(0..weights.len())].to_string()
        } else {
            let (a, b) = numbers[rng.random_range(0..numbers.len())];
            let value =
                ["1e308", "-1e308", "0", "1e200", "nan", "\"x\"", "1e-320"][rng.random_range(0..7)];
            format!("{}{value}{}", &weights[..a], &weights[b..])
        };
        match catch_unwind(|| {
            MappingNetwork::from_json_str(&text).map(|n| {
                let q = n.forward(nalgebra::Vector2::new(0.1, -0.1));
                assert!(
                    q.iter().all(|v| v.is_finite()),
                    "an accepted network gives {q:?}"
                );
            })
        }) {
            Err(_) => panic!("weights case {case} panicked"),
            Ok(Err(_)) => refused += 1,
            Ok(Ok(())) => {}
        }
    }
    assert!(refused > 100, "{refused}");
}
