//! Commented scenario files to start from: [`template`] writes one for a reference kind
//! (`step`, `spline` or `sine`) with the paper's values, MPPI and the PD, and every other key
//! of the format commented out at its default with its unit (`docs/scenarios.md` is the full
//! reference). The defaults are read from the settings structs, so a template cannot fall
//! behind them.

use std::fmt::Write;

use crate::control::mppi::{MODEL_FILE_KEY, PRESET_KEY, PRESETS};
use crate::control::registry;
use crate::plant::profile::{PROFILE_KEY, PROFILES};
use crate::plant::spec::{ActuatorSpec, DisturbanceSpec, GeometrySpec, MechanismSpec, SensorSpec};
use crate::settings::{Field, Settings, Shape};

/// The reference kinds a template can be written for, as `[reference] kind` names them.
pub const KINDS: [&str; 3] = ["step", "spline", "sine"];

/// The column the comments of the key lines start at.
const COMMENT_COLUMN: usize = 36;

/// A commented scenario file for the reference `kind` ("step", "spline" or "sine"): the paper's
/// experiment of that kind (Figs. 4, 6 and 7) with MPPI and the PD, every optional key written
/// as a `# key = value` line at its default (an example value where the default is none) with
/// its unit and range. It parses as it is, and with every such line uncommented.
///
/// # Errors
/// An unknown kind, naming the valid ones.
///
/// ```
/// let text = ankle_mppi::sim::template::template("sine").unwrap();
/// assert!(text.contains("kind = \"sine\""));
/// assert!(ankle_mppi::sim::template::template("ramp").unwrap_err().contains("step, spline, sine"));
/// ```
pub fn template(kind: &str) -> Result<String, String> {
    let paper = match kind {
        "step" => Paper {
            figure: "Fig. 4",
            what: "a 0.2 rad step in pitch and roll at t = 8 s",
            duration_s: 10.0,
            temperature: 0.1,
            limits: false,
        },
        "spline" => Paper {
            figure: "Fig. 6",
            what: "a cubic-spline move from 0 to 0.2 rad in pitch and roll, 8.0 to 8.5 s",
            duration_s: 10.0,
            temperature: 0.1,
            limits: false,
        },
        "sine" => Paper {
            figure: "Fig. 7",
            what: "0.25 rad, 0.5 Hz sines from t = 8 s, clipped by limits at +/-0.15 rad",
            duration_s: 12.0,
            temperature: 1.0,
            limits: true,
        },
        _ => {
            return Err(format!(
                "unknown scenario kind '{kind}' (one of: {})",
                KINDS.join(", ")
            ));
        }
    };
    let mut out = String::new();
    header(&mut out, kind, &paper);
    top_level(&mut out, kind, &paper);
    reference(&mut out, kind);
    limits(&mut out, kind, &paper);
    controllers(&mut out, &paper);
    plant(&mut out);
    faults(&mut out);
    Ok(out)
}

/// What differs between the paper's three experiments.
struct Paper {
    figure: &'static str,
    what: &'static str,
    duration_s: f64,
    temperature: f64,
    limits: bool,
}

/// A real number as TOML writes it (always with a point or an exponent, `inf` for infinity).
fn real(x: f64) -> String {
    format!("{x:?}")
}

/// A choice as TOML writes it: the name quoted.
fn quoted(name: &str) -> String {
    format!("\"{name}\"")
}

/// One key line: `key = value` (commented out unless `on`), then its comment.
fn key(out: &mut String, on: bool, key: &str, value: &str, note: &str) {
    let code = format!("{}{key} = {value}", if on { "" } else { "# " });
    let pad = COMMENT_COLUMN.saturating_sub(code.len()).max(1);
    writeln!(out, "{code}{:pad$}# {note}", "").expect("writing to a String");
}

/// A nested table's header, commented out.
fn table_header(out: &mut String, name: &str) {
    table(out, false, name, "");
}

/// A table header, commented out unless `on`, with an optional comment.
fn table(out: &mut String, on: bool, name: &str, note: &str) {
    let code = format!("{}{name}", if on { "" } else { "# " });
    if note.is_empty() {
        writeln!(out, "\n{code}").expect("writing to a String");
    } else {
        let pad = COMMENT_COLUMN.saturating_sub(code.len()).max(1);
        writeln!(out, "\n{code}{:pad$}# {note}", "").expect("writing to a String");
    }
}

/// Lines of prose.
fn prose(out: &mut String, lines: &[&str]) {
    for line in lines {
        writeln!(out, "# {line}").expect("writing to a String");
    }
}

fn header(out: &mut String, kind: &str, paper: &Paper) {
    writeln!(
        out,
        "# A `{kind}` scenario: {} (the paper's {}).",
        paper.what, paper.figure
    )
    .expect("writing to a String");
    prose(
        out,
        &[
            "Run it with `ankle-mppi run FILE`; docs/scenarios.md lists every key of the format.",
            "A line `# key = value` is an optional key at its default (or, where the default is",
            "none, an example value): remove the `# ` to set it. Pairs are (pitch, roll) for the",
            "joints and (left, right) for the motors; in [plant] one number may stand for both.",
        ],
    );
    out.push('\n');
}

fn top_level(out: &mut String, kind: &str, paper: &Paper) {
    key(
        out,
        true,
        "name",
        &quoted(&format!("my_{kind}")),
        "required: letters, digits, '_', '-'; results/<name>/",
    );
    key(
        out,
        true,
        "description",
        &quoted(paper.what),
        "one line for people; default \"\"",
    );
    key(
        out,
        true,
        "duration_s",
        &real(paper.duration_s),
        "s, required, > 0: simulated time per controller",
    );
    key(
        out,
        true,
        "seed",
        "1",
        "required, whole number >= 0: seeds every random draw",
    );
    key(
        out,
        true,
        "mapping",
        "\"network\"",
        "default \"network\" (the paper's), or \"exact\"",
    );
    key(
        out,
        false,
        "weights",
        "\"assets/mapping_nn.json\"",
        "path (from the working directory) of the network",
    );
    key(
        out,
        false,
        "robot",
        "\"ankle_fourbar\"",
        "the robot: a name under assets/robots/ or a robot.toml",
    );
    key(
        out,
        false,
        "enforce_deadline",
        "false",
        "true: MPPI's deadline_s binds offline too",
    );
}

fn reference(out: &mut String, kind: &str) {
    table(out, true, "[reference]", "the joint reference q^d(t)");
    key(
        out,
        true,
        "kind",
        &quoted(kind),
        &format!("required: {}", KINDS.join(", ")),
    );
    match kind {
        "step" => {
            key(
                out,
                true,
                "start",
                "[0.0, 0.0]",
                "rad, required: before the step",
            );
            key(
                out,
                true,
                "target",
                "[0.2, 0.2]",
                "rad, required: from the step on",
            );
            key(
                out,
                true,
                "time_s",
                "8.0",
                "s, required: when the step happens",
            );
        }
        "spline" => {
            key(
                out,
                true,
                "knots_s",
                "[8.0, 8.5]",
                "s, required: >= 2 knot times, strictly increasing",
            );
            key(
                out,
                true,
                "pitch",
                "[0.0, 0.2]",
                "rad, required: pitch at the knots (zero slope at the ends)",
            );
            key(
                out,
                true,
                "roll",
                "[0.0, 0.2]",
                "rad, required: roll at the knots",
            );
        }
        _ => {
            key(
                out,
                true,
                "offset",
                "[0.0, 0.0]",
                "rad, required: centre, held before start_s",
            );
            key(out, true, "amplitude", "[0.25, 0.25]", "rad, required");
            key(
                out,
                true,
                "frequency_hz",
                "[0.5, 0.5]",
                "Hz, required, >= 0",
            );
            key(
                out,
                true,
                "start_s",
                "8.0",
                "s, required: when the sine starts",
            );
        }
    }
}

fn limits(out: &mut String, kind: &str, paper: &Paper) {
    let on = paper.limits;
    table(
        out,
        on,
        "[limits]",
        "optional: joint limits, rad (none by default)",
    );
    if kind == "step" {
        prose(
            out,
            &["With these the step is the paper's Fig. 5c-d (which uses temperature = 1.0)."],
        );
    }
    let (lower, upper) = if on {
        ("[-0.15, -0.15]", "[0.15, 0.15]")
    } else {
        ("[-0.3, -0.3]", "[0.15, 0.15]")
    };
    key(
        out,
        on,
        "lower",
        lower,
        "rad (pitch, roll), required in [limits]",
    );
    key(out, on, "upper", upper, "rad (pitch, roll), > lower");
}

/// Every setting of `kind` as a commented line at its default (an example where the default
/// is none), with its descriptor's note; `on` lists settings written uncommented instead, with
/// their values.
fn kind_settings(out: &mut String, kind: &str, on: &[(&str, String)]) {
    let kind = registry::lookup(kind).expect("a built-in kind");
    let mut nested = Vec::new();
    for f in kind.fields {
        if f.shape == crate::settings::Shape::Composite {
            nested.push(f);
            continue;
        }
        if let Some((_, v)) = on.iter().find(|(k, _)| *k == f.name) {
            key(out, true, f.name, v, &field_note(f));
            continue;
        }
        let value = match ((f.default)().to_toml(), f.example) {
            (Some(v), _) => v.to_string(),
            (None, Some(e)) => e.to_string(),
            (None, None) => panic!("{}.{} has no default and no example", kind.kind, f.name),
        };
        key(out, false, f.name, &value, &field_note(f));
    }
    // A nested table's keys under its own header, commented (a header ends the table's keys).
    let config = kind.default_config();
    for table in nested {
        let Some(fields) = config.nested_fields(table.name) else {
            continue;
        };
        table_header(out, &format!("[controller.{}]", table.name));
        for f in fields {
            let value = match ((f.default)().to_toml(), f.example) {
                (Some(v), _) => v.to_string(),
                (None, Some(e)) => e.to_string(),
                (None, None) => continue,
            };
            key(out, false, f.name, &value, &field_note(f));
        }
    }
}

/// A setting's note in the template, from its descriptor: its symbol, unit and range, and
/// "default none" for an optional one.
fn field_note(f: &Field) -> String {
    let mut parts = Vec::new();
    if f.symbol != f.name {
        parts.push(f.symbol.to_string());
    }
    if !f.unit.is_empty() {
        parts.push(f.unit.to_string());
    }
    parts.push(f.expected());
    let mut note = parts.join(", ");
    if f.optional {
        note.push_str("; default none");
    }
    note
}

fn controllers(out: &mut String, paper: &Paper) {
    out.push('\n');
    prose(
        out,
        &[
            "The controllers, run one after the other on the same plant, one table each. Kinds:",
            &registry::kinds().join(", "),
            "(docs/scenarios.md gives every kind's settings). A kind may run twice under two names.",
        ],
    );
    table(
        out,
        true,
        "[[controller]]",
        "the paper's MPPI (MppiSettings)",
    );
    key(out, true, "kind", "\"mppi\"", "required");
    key(
        out,
        false,
        "name",
        "\"mppi\"",
        "default: the kind; unique; letters, digits, '_'",
    );
    let preset_names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
    key(
        out,
        false,
        PRESET_KEY,
        &quoted(preset_names[0]),
        "Algorithm 1 read literally; own keys override",
    );
    key(
        out,
        false,
        MODEL_FILE_KEY,
        "\"results/identify/hardware/model.toml\"",
        "the [model] table `identify` wrote, as [controller.model]",
    );
    kind_settings(out, "mppi", &[("temperature", real(paper.temperature))]);

    table(
        out,
        true,
        "[[controller]]",
        "the paper's PD baseline (PdSettings)",
    );
    key(out, true, "kind", "\"pd\"", "required");
    key(out, false, "name", "\"pd\"", "default: the kind");
    kind_settings(out, "pd", &[]);
}

/// Every single-valued field of a settings table as a commented line at its default (an
/// example where the default is none), with its descriptor's note.
fn field_lines(out: &mut String, fields: &[Field]) {
    for f in fields.iter().filter(|f| f.shape != Shape::Composite) {
        let value = match ((f.default)().to_toml(), f.example) {
            (Some(v), _) => v.to_string(),
            (None, Some(e)) => e.to_string(),
            (None, None) => panic!("`{}` has no default and no example", f.name),
        };
        key(out, false, f.name, &value, &field_note(f));
    }
}

fn plant(out: &mut String) {
    let profiles: Vec<&str> = PROFILES.iter().map(|(n, _)| *n).collect();
    out.push('\n');
    prose(
        out,
        &[
            "Optional: the robot as it really is. Without [plant] the plant is ideal; a profile",
            "sets many keys at once and the keys below override it one by one.",
        ],
    );
    table(out, false, "[plant]", "");
    key(
        out,
        false,
        PROFILE_KEY,
        &quoted(profiles[profiles.len() - 1]),
        &format!(
            "default \"{}\"; one of: {}",
            profiles[0],
            profiles.join(", ")
        ),
    );
    key(
        out,
        false,
        crate::plant::population::UNIT_KEY,
        "0",
        "robot 0..: its own draws of geometry, friction, payload, delay, torque, zeros",
    );
    table(out, false, "[plant.sensor]", "the encoders, per motor");
    field_lines(out, SensorSpec::FIELDS);
    table(out, false, "[plant.actuator]", "the torque, per motor");
    field_lines(out, ActuatorSpec::FIELDS);
    table(out, false, "[plant.mechanism]", "in the MuJoCo model");
    field_lines(out, MechanismSpec::FIELDS);
    table(
        out,
        false,
        "[plant.mechanism.geometry]",
        "errors, mm (left, right)",
    );
    field_lines(out, GeometrySpec::FIELDS);
    table(out, false, "[plant.disturbance]", "torques on the foot");
    field_lines(out, DisturbanceSpec::FIELDS);
    table(
        out,
        false,
        "[[plant.disturbance.push]]",
        "one table per push; none by default",
    );
    key(out, false, "time_s", "9.0", "s, required, >= 0: start");
    key(out, false, "duration_s", "0.05", "s, required, > 0");
    key(
        out,
        false,
        "torque_nm",
        "[2.0, 0.0]",
        "N m (pitch, roll), required, within +/-200",
    );
}

/// `[[faults]]`: one example fault, the other kinds in prose (their keys differ).
fn faults(out: &mut String) {
    table(
        out,
        false,
        "[[faults]]",
        "one table per fault; none by default (src/plant/faults.rs)",
    );
    prose(
        out,
        &[
            "kind: encoder_freeze | encoder_dropout | encoder_jump (size_rad) | torque_loss |",
            "  torque_scale (scale, 0-10) | torque_spike (torque_nm) | mapping_fail (no motor;",
            "  duration_s 0.001 by default). Each controller's fallback: src/control/guard.rs.",
        ],
    );
    key(out, false, "kind", "\"encoder_jump\"", "what goes wrong");
    key(
        out,
        false,
        "motor",
        "\"left\"",
        "left | right | both (default)",
    );
    key(out, false, "start_s", "9.0", "s, required, inside the run");
    key(out, false, "duration_s", "0.05", "s, required, > 0");
    key(
        out,
        false,
        "size_rad",
        "0.02",
        "rad, encoder_jump only, within +/-1",
    );
}
