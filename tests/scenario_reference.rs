//! `docs/scenarios.md` against the parser: every key the parser accepts is documented, every
//! documented key is the parser's, the doc's examples parse, and so do the templates of
//! `ankle_mppi::sim::template`.
//!
//! The parser's keys are not listed here: they come from the parser itself. serde's refusal of
//! an unknown key lists the fields it expected ("unknown field `zzz`, expected one of `a`,
//! `b`"), so a file with a bogus key in a table gives that table's keys; the reference kinds
//! come the same way from an unknown `kind`, the controller kinds from the registry, and the
//! few keys read before serde sees a table from the constants beside the code that reads them
//! (`registry::COMMON_KEYS`, `mppi::PRESET_KEY`, `plant::profile::PROFILE_KEY`). The `[plant]`
//! sub-tables are found by trying a bogus key in each key of a table.

use std::collections::BTreeSet;
use std::path::Path;

use ankle_mppi::control::mppi::{MODEL_FILE_KEY, PRESET_KEY, PRESETS};
use ankle_mppi::control::registry::{self, COMMON_KEYS};
use ankle_mppi::plant::profile::PROFILE_KEY;
use ankle_mppi::plant::spec::{
    ActuatorSpec, DisturbanceSpec, GeometrySpec, MechanismSpec, PlantSpec, SensorSpec,
};
use ankle_mppi::settings::{Field, Settings, Shape, Value};
use ankle_mppi::sim::reference::ReferenceSpec;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::sim::template::{KINDS, template};

/// A key no table has.
const BOGUS: &str = "zzz_not_a_key";

const HEAD: &str = "name = \"t\"\nduration_s = 1.0\nseed = 1\n";
const STEP: &str =
    "[reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.2, 0.2]\ntime_s = 0.3\n";

type Keys = BTreeSet<String>;

/// A scenario: `top` among the top-level keys, then `reference`, a PD and `rest`.
fn file(top: &str, reference: &str, rest: &str) -> String {
    format!("{HEAD}{top}\n{reference}\n[[controller]]\nkind = \"pd\"\n\n{rest}\n")
}

fn parse(text: &str) -> Result<Scenario, String> {
    Scenario::parse(text, Path::new("test.toml"))
        .map(|(s, _)| s)
        .map_err(|e| e.to_string())
}

fn doc() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenarios.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The names between backticks in `s`.
fn backticked(s: &str) -> Keys {
    s.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// The names serde lists after `what` in the parser's refusal of `text`, e.g. after
/// "unknown field `zzz_not_a_key`, expected " (up to the end of that line).
fn listed_after(text: &str, what: &str) -> Keys {
    let err = parse(text).expect_err("the parser must refuse this");
    let at = err
        .find(what)
        .unwrap_or_else(|| panic!("{err:?} does not say {what:?}; the file was\n{text}"));
    let rest = err[at + what.len()..].lines().next().unwrap_or("");
    let keys = backticked(rest);
    assert!(!keys.is_empty(), "{err:?} lists nothing after {what:?}");
    keys
}

/// The keys serde expected in the table where `text` has the bogus key.
fn expected_keys(text: &str) -> Keys {
    listed_after(text, &format!("unknown field `{BOGUS}`, expected "))
}

fn set(keys: &[&str]) -> Keys {
    keys.iter().map(|k| k.to_string()).collect()
}

/// The doc's headings (the text after the `#`s), outside code blocks, with their line index.
fn headings(doc: &str) -> Vec<(usize, String)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, line) in doc.lines().enumerate() {
        if line.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push((i, line.trim_start_matches('#').trim().to_string()));
        }
    }
    out
}

/// The lines of the section under the one heading `title`, up to the next heading.
fn section<'a>(doc: &'a str, title: &str) -> Vec<&'a str> {
    let hs = headings(doc);
    let found: Vec<usize> = (0..hs.len()).filter(|&i| hs[i].1 == title).collect();
    assert_eq!(
        found.len(),
        1,
        "docs/scenarios.md needs one heading {title:?}"
    );
    let start = hs[found[0]].0 + 1;
    let end = hs.get(found[0] + 1).map_or(usize::MAX, |h| h.0);
    doc.lines().skip(start).take(end - start).collect()
}

/// The rows of the markdown tables in the section `title`, as cells; every row has as many
/// non-empty cells as the table's header.
fn rows(doc: &str, title: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut width = 0;
    for line in section(doc, title) {
        let Some(inner) = line.trim().strip_prefix('|') else {
            continue;
        };
        let cells: Vec<String> = inner
            .trim_end_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_string())
            .collect();
        if !cells[0].starts_with('`') {
            // The header row (and the `|---|` row after it).
            if !cells[0].starts_with('-') {
                width = cells.len();
            }
            continue;
        }
        assert_eq!(cells.len(), width, "{title}: the row {line:?}");
        assert!(cells.iter().all(|c| !c.is_empty()), "{title}: {line:?}");
        out.push(cells);
    }
    out
}

/// The keys in the first column of the tables in the section `title`.
fn doc_keys(doc: &str, title: &str) -> Keys {
    let keys: Vec<String> = rows(doc, title)
        .iter()
        .map(|cells| backticked(&cells[0]).into_iter().next().expect("a key"))
        .collect();
    let unique: Keys = keys.iter().cloned().collect();
    assert_eq!(unique.len(), keys.len(), "{title}: a key listed twice");
    assert!(!unique.is_empty(), "{title}: no keys");
    unique
}

/// The section of a `kind = "..."` table.
fn kind_title(kind: &str) -> String {
    format!("`kind = \"{kind}\"`")
}

/// The keys of "Refused keys" whose "where" cell is `place`.
fn refused(doc: &str, place: &str) -> Keys {
    rows(doc, "Refused keys")
        .iter()
        .filter(|cells| cells[1] == place)
        .map(|cells| backticked(&cells[0]).into_iter().next().expect("a key"))
        .collect()
}

/// The reference kinds, from the parser's refusal of an unknown one.
fn reference_kinds() -> Keys {
    let text = file("", &format!("[reference]\nkind = \"{BOGUS}\"\n"), "");
    listed_after(&text, &format!("unknown variant `{BOGUS}`, expected "))
}

/// Every `[plant]` table below `path` (as a header, `[plant.sensor]` or
/// `[[plant.disturbance.push]]`) with its keys: a key is a table if a bogus key in it is
/// refused as an unknown field, an array of tables if that is so written `[[...]]`.
fn plant_tables(header: &str, path: &str, out: &mut Vec<(String, Keys)>) {
    let keys = expected_keys(&file("", STEP, &format!("{header}\n{BOGUS} = 1\n")));
    out.push((header.to_string(), keys.clone()));
    for k in keys {
        let sub = format!("{path}.{k}");
        for h in [format!("[{sub}]"), format!("[[{sub}]]")] {
            let refusal = parse(&file("", STEP, &format!("{h}\n{BOGUS} = 1\n")))
                .expect_err("a bogus key is refused");
            if refusal.contains(&format!("unknown field `{BOGUS}`")) {
                plant_tables(&h, &sub, out);
                break;
            }
        }
    }
}

/// The default column of a section's table against the settings' descriptors: where the
/// cell holds a literal (backticked, the last one if several, e.g. "the PD's, `[1500.0,
/// 1500.0]`"), it reads as the descriptor's default; "none" stands for an absent one.
fn defaults_agree(doc: &str, title: &str, fields: &[Field], problems: &mut Vec<String>) {
    for cells in rows(doc, title) {
        let key = backticked(&cells[0]).into_iter().next().expect("a key");
        let Some(f) = fields
            .iter()
            .find(|f| f.name == key && f.shape != Shape::Composite)
        else {
            continue;
        };
        let default = (f.default)();
        let cell = &cells[2];
        let literals: Vec<&str> = cell.split('`').skip(1).step_by(2).collect();
        let agrees = match literals.last() {
            Some(text) => f.parse_text(text.trim_matches('"')).ok() == Some(default),
            None => cell.starts_with("none") && default == Value::Absent,
        };
        if !agrees {
            problems.push(format!(
                "{title}: `{key}`'s documented default {cell:?} is not its descriptor's {default}"
            ));
        }
    }
}

/// `parser` against `documented`, a line for each difference.
fn compare(table: &str, parser: &Keys, documented: &Keys, problems: &mut Vec<String>) {
    let missing: Vec<&String> = parser.difference(documented).collect();
    let extra: Vec<&String> = documented.difference(parser).collect();
    if !missing.is_empty() {
        problems.push(format!(
            "{table}: the parser's {missing:?} are not documented"
        ));
    }
    if !extra.is_empty() {
        problems.push(format!(
            "{table}: documented {extra:?} are not the parser's"
        ));
    }
}

#[test]
fn the_doc_lists_exactly_the_parsers_keys() {
    let doc = doc();
    let mut problems = Vec::new();

    // Keys serde knows only to refuse them are listed apart, under "Refused keys".
    let top = expected_keys(&file(&format!("{BOGUS} = 1"), STEP, ""));
    let refused_at_top = refused(&doc, "top level");
    assert!(refused_at_top.is_subset(&top), "{refused_at_top:?}");
    compare(
        "top level",
        &top.difference(&refused_at_top).cloned().collect(),
        &doc_keys(&doc, "Top level"),
        &mut problems,
    );

    let tag = listed_after(&file("", "[reference]\n", ""), "missing field ");
    compare(
        "[reference]",
        &tag,
        &doc_keys(&doc, "`[reference]`"),
        &mut problems,
    );
    let kinds = reference_kinds();
    assert!(kinds.len() >= 3, "{kinds:?}");
    for kind in &kinds {
        let text = file(
            "",
            &format!("[reference]\nkind = \"{kind}\"\n{BOGUS} = 1\n"),
            "",
        );
        compare(
            &format!("[reference] kind = \"{kind}\""),
            &expected_keys(&text),
            &doc_keys(&doc, &kind_title(kind)),
            &mut problems,
        );
    }

    let limits = expected_keys(&file("", STEP, &format!("[limits]\n{BOGUS} = 1\n")));
    compare(
        "[limits]",
        &limits,
        &doc_keys(&doc, "`[limits]`"),
        &mut problems,
    );

    compare(
        "[[controller]]",
        &set(&COMMON_KEYS),
        &doc_keys(&doc, "`[[controller]]`"),
        &mut problems,
    );
    let refused_in_controller = refused(&doc, "`[[controller]]`");
    let controller_kinds: Keys = registry::kinds().iter().map(|k| k.to_string()).collect();
    for kind in &controller_kinds {
        // A kind's keys are its settings' descriptors; a kind that takes a preset reads
        // `preset` before its settings are.
        let entry = registry::lookup(kind).expect("a registered kind");
        let mut parser: Keys = entry.fields.iter().map(|f| f.name.to_string()).collect();
        let mut with_preset = toml::Table::new();
        with_preset.insert(
            PRESET_KEY.into(),
            toml::Value::String(PRESETS[0].0.to_string()),
        );
        if (entry.parse)(&with_preset).is_ok() {
            parser.insert(PRESET_KEY.to_string());
        }
        // ... and one that reads a model file reads `model_file` before its settings too.
        let mut with_model = toml::Table::new();
        with_model.insert(MODEL_FILE_KEY.into(), "no/such/file.toml".into());
        if let Err(ankle_mppi::settings::SettingError::Other(e)) = (entry.parse)(&with_model)
            && e.contains(MODEL_FILE_KEY)
        {
            parser.insert(MODEL_FILE_KEY.to_string());
        }
        let title = kind_title(kind);
        compare(
            &format!("[[controller]] kind = \"{kind}\""),
            &parser.difference(&refused_in_controller).cloned().collect(),
            &doc_keys(&doc, &title),
            &mut problems,
        );
        defaults_agree(&doc, &title, entry.fields, &mut problems);
        let text = section(&doc, &title).join(" ");
        for f in entry.fields {
            for alias in f.aliases {
                if !text.contains(&format!("`{alias}` for `{}`", f.name)) {
                    problems.push(format!(
                        "{title}: the alias `{alias}` of `{}` is not documented",
                        f.name
                    ));
                }
            }
        }
    }

    // Every `kind = "..."` section is a kind of the parser's.
    let sections: Keys = headings(&doc)
        .into_iter()
        .filter_map(|(_, h)| {
            h.strip_prefix("`kind = \"")
                .and_then(|r| r.strip_suffix("\"`"))
                .map(str::to_string)
        })
        .collect();
    let all_kinds: Keys = kinds.union(&controller_kinds).cloned().collect();
    compare("kind sections", &all_kinds, &sections, &mut problems);

    let mut plant = Vec::new();
    plant_tables("[plant]", "plant", &mut plant);
    let found: Vec<String> = plant.iter().map(|(h, _)| h.clone()).collect();
    for table in [
        "[plant.sensor]",
        "[plant.actuator]",
        "[plant.mechanism]",
        "[plant.mechanism.geometry]",
        "[plant.disturbance]",
        "[[plant.disturbance.push]]",
    ] {
        assert!(
            found.iter().any(|f| f == table),
            "{table} not found, only {found:?}"
        );
    }
    // Every `[plant]` table's descriptors are the parser's keys, and its documented defaults
    // are theirs.
    for (header, fields) in [
        ("[plant]", PlantSpec::FIELDS),
        ("[plant.sensor]", SensorSpec::FIELDS),
        ("[plant.actuator]", ActuatorSpec::FIELDS),
        ("[plant.mechanism]", MechanismSpec::FIELDS),
        ("[plant.mechanism.geometry]", GeometrySpec::FIELDS),
        ("[plant.disturbance]", DisturbanceSpec::FIELDS),
    ] {
        let parser = &plant
            .iter()
            .find(|(h, _)| h == header)
            .expect("found above")
            .1;
        let described: Keys = fields.iter().map(|f| f.name.to_string()).collect();
        compare(
            &format!("{header} (descriptors)"),
            parser,
            &described,
            &mut problems,
        );
        defaults_agree(&doc, &format!("`{header}`"), fields, &mut problems);
    }
    for (header, mut keys) in plant {
        if header == "[plant]" {
            keys.insert(PROFILE_KEY.to_string());
            keys.insert(ankle_mppi::plant::population::UNIT_KEY.to_string());
        }
        compare(
            &header,
            &keys,
            &doc_keys(&doc, &format!("`{header}`")),
            &mut problems,
        );
    }
    let plant_sections = headings(&doc)
        .into_iter()
        .filter(|(_, h)| h.starts_with("`[plant") || h.starts_with("`[[plant"))
        .count();
    assert_eq!(
        plant_sections,
        found.len(),
        "a [plant] section the parser does not have"
    );

    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
}

#[test]
fn the_refused_keys_are_refused() {
    let doc = doc();
    let top = refused(&doc, "top level");
    assert!(!top.is_empty());
    for key in &top {
        let err = parse(&file(&format!("{key} = 1"), STEP, "")).expect_err(key);
        assert!(err.contains("old form"), "{key}: {err}");
    }
    let in_controller = refused(&doc, "`[[controller]]`");
    assert!(in_controller.contains("seed"));
    for kind in registry::kinds() {
        for key in &in_controller {
            let text = file(
                "",
                STEP,
                &format!("[[controller]]\nkind = \"{kind}\"\n{key} = 1\n"),
            );
            let err = parse(&text).expect_err(key);
            assert!(err.contains(&format!("`{key}`")), "{kind}.{key}: {err}");
        }
    }
}

/// The first ```toml block of the section `title`.
fn example(doc: &str, title: &str) -> String {
    let lines = section(doc, title);
    let start = lines
        .iter()
        .position(|l| l.trim() == "```toml")
        .unwrap_or_else(|| panic!("{title}: no ```toml block"));
    let len = lines[start + 1..]
        .iter()
        .position(|l| l.trim() == "```")
        .expect("a closed block");
    lines[start + 1..start + 1 + len].join("\n")
}

fn reference_kind(s: &Scenario) -> &'static str {
    match s.reference {
        ReferenceSpec::Step { .. } => "step",
        ReferenceSpec::Spline { .. } => "spline",
        ReferenceSpec::Sine { .. } => "sine",
    }
}

#[test]
fn the_docs_examples_parse() {
    let doc = doc();
    for (title, kind) in [("Step", "step"), ("Spline", "spline"), ("Sine", "sine")] {
        let text = example(&doc, title);
        let s = parse(&text).unwrap_or_else(|e| panic!("the {title} example: {e}\n{text}"));
        assert_eq!(reference_kind(&s), kind, "{title}");
        assert!(s.controllers.len() >= 2, "{title}");
    }
    // What the examples show off is what the parser made of them.
    let step = parse(&example(&doc, "Step")).unwrap();
    // The preset's four choices, as the parser made them.
    assert_eq!(
        step.controllers[1].get("rollout_origin"),
        Some(Value::Choice("measured"))
    );
    assert_eq!(
        step.controllers[1].get("control_cost"),
        Some(Value::Choice("information"))
    );
    let spline = parse(&example(&doc, "Spline")).unwrap();
    assert_eq!(spline.plant.profile_name(), "hardware");
    assert_eq!(spline.plant.spec().actuator.delay_ticks, 2);
    let sine = parse(&example(&doc, "Sine")).unwrap();
    assert!(sine.limits.is_some());
    assert_eq!(sine.plant.spec().disturbance.push.len(), 1);
}

/// The template with every commented-out key line (`# key = ...`, `# [table]`) switched on.
fn uncommented(text: &str) -> String {
    text.lines()
        .map(|line| match line.strip_prefix("# ") {
            Some(rest)
                if rest.starts_with('[')
                    || rest.split_once(" = ").is_some_and(|(k, _)| {
                        !k.is_empty()
                            && k.chars()
                                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                    }) =>
            {
                rest
            }
            _ => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_template_parses_for_each_reference_kind_and_an_unknown_kind_is_named() {
    assert_eq!(
        set(&KINDS),
        reference_kinds(),
        "a template for each reference kind"
    );
    for kind in KINDS {
        let text = template(kind).unwrap();
        let s = parse(&text).unwrap_or_else(|e| panic!("the {kind} template: {e}\n{text}"));
        assert_eq!(reference_kind(&s), kind);
        let kinds: Vec<&str> = s.controllers.iter().map(|c| c.kind.kind).collect();
        assert_eq!(kinds, ["mppi", "pd"], "{kind}");
        assert!(
            s.plant.spec().is_ideal(),
            "{kind}: the ideal plant unless asked"
        );
        assert_eq!(
            s.limits.is_some(),
            kind == "sine",
            "{kind}: the paper's limits"
        );
        // Commented: more comment lines than key lines.
        let comments = text.lines().filter(|l| l.starts_with('#')).count();
        assert!(comments > 60, "{kind}: {comments} comment lines");
    }
    let err = template("ramp").unwrap_err();
    assert!(err.contains("'ramp'"), "{err}");
    for kind in KINDS {
        assert!(err.contains(kind), "{err}");
    }
}

#[test]
fn a_template_with_every_key_switched_on_parses_and_has_every_documented_key() {
    let doc = doc();
    for kind in KINDS {
        let text = uncommented(&template(kind).unwrap());
        let s = parse(&text).unwrap_or_else(|e| panic!("{kind}, uncommented: {e}\n{text}"));
        assert!(s.plant.spec().sensor.encoder_bits.is_some(), "{kind}");
        assert_eq!(s.plant.profile_name(), "hardware");
        let table: toml::Table = text.parse().unwrap();
        let keys_of = |t: &toml::Table| -> Keys { t.keys().cloned().collect() };
        let mut missing = Vec::new();
        let mut check = |what: &str, have: Keys, documented: Keys| {
            let lacking: Vec<String> = documented.difference(&have).cloned().collect();
            if !lacking.is_empty() {
                missing.push(format!("{what}: {lacking:?}"));
            }
        };
        check("top level", keys_of(&table), doc_keys(&doc, "Top level"));
        let reference = table["reference"].as_table().unwrap();
        let mut reference_doc = doc_keys(&doc, &kind_title(kind));
        reference_doc.extend(doc_keys(&doc, "`[reference]`"));
        check("[reference]", keys_of(reference), reference_doc);
        check(
            "[limits]",
            keys_of(table["limits"].as_table().unwrap()),
            doc_keys(&doc, "`[limits]`"),
        );
        let controllers = table["controller"].as_array().unwrap();
        for (c, ckind) in controllers.iter().zip(["mppi", "pd"]) {
            let mut documented = doc_keys(&doc, &kind_title(ckind));
            documented.extend(doc_keys(&doc, "`[[controller]]`"));
            check(ckind, keys_of(c.as_table().unwrap()), documented);
        }
        let plant = table["plant"].as_table().unwrap();
        check("[plant]", keys_of(plant), doc_keys(&doc, "`[plant]`"));
        for (name, path) in [
            ("[plant.sensor]", vec!["sensor"]),
            ("[plant.actuator]", vec!["actuator"]),
            ("[plant.mechanism]", vec!["mechanism"]),
            ("[plant.mechanism.geometry]", vec!["mechanism", "geometry"]),
            ("[plant.disturbance]", vec!["disturbance"]),
        ] {
            let mut t = plant;
            for p in path {
                t = t[p].as_table().unwrap();
            }
            check(name, keys_of(t), doc_keys(&doc, &format!("`{name}`")));
        }
        let push = plant["disturbance"]["push"].as_array().unwrap()[0]
            .as_table()
            .unwrap();
        check(
            "[[plant.disturbance.push]]",
            keys_of(push),
            doc_keys(&doc, "`[[plant.disturbance.push]]`"),
        );
        assert!(missing.is_empty(), "the {kind} template lacks {missing:?}");
    }
}
