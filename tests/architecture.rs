//! `docs/architecture.md`'s floor table against the code: every top-level module of
//! `src/lib.rs` is a floor of the table and every floor of the library is a module, and every
//! path a file under `src/` names (`crate::x`, `ankle_mppi::x`, a `super::` chain that climbs
//! to the crate root) runs to its own floor or one below it.
//!
//! The table is read, not copied here, so the page and the code cannot drift apart: the rows
//! between `<!-- floors:begin -->` and `<!-- floors:end -->` are the floors from the bottom
//! up, the first cell of each the module's name in backticks, the last row the binary
//! (`src/main.rs` and `src/cli/`, which name the library as `ankle_mppi::`).
//!
//! Only files are read: no MuJoCo, no build of the library is needed at run time. Comments,
//! doc comments and the insides of string and character literals are blanked before the
//! paths are looked for, so a doc example or an error message that spells `crate::x` is no
//! import. The file tree is taken as the module tree (no file uses `#[path]`), with inline
//! `mod name { ... }` blocks tracked so that `super::` inside them resolves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The page that holds the floor table.
const DOC: &str = "docs/architecture.md";
/// The markers around the table in that page (HTML comments: invisible when rendered).
const BEGIN: &str = "<!-- floors:begin -->";
const END: &str = "<!-- floors:end -->";
/// The binary's floor, the top one: `src/main.rs` and `src/cli/`.
const BINARY: &str = "cli";
/// How the binary (and a doc example) names the library.
const LIBRARY: &str = "ankle_mppi";
/// The header of the table's column that lists, per floor, the floors below it.
const MAY_IMPORT: &str = "may import";

/// The floors of the table, bottom first.
#[derive(Debug)]
struct Floors {
    /// Module names, index = floor (0 the bottom).
    modules: Vec<String>,
    /// Per floor, the module names in backticks in its "may import" cell.
    may_import: Vec<BTreeSet<String>>,
}

impl Floors {
    fn floor(&self, module: &str) -> Option<usize> {
        self.modules.iter().position(|m| m == module)
    }

    /// "types < math < ... < cli", for messages.
    fn order(&self) -> String {
        self.modules.join(" < ")
    }

    /// "`mapping` (floor 5 of 9)".
    fn describe(&self, module: &str) -> String {
        match self.floor(module) {
            Some(f) => format!("`{module}` (floor {} of {})", f + 1, self.modules.len()),
            None => format!("`{module}` (no floor)"),
        }
    }
}

/// The text between backticks in `s`.
fn backticked(s: &str) -> Vec<String> {
    s.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// The cells of a Markdown table row (`| a | b |`), trimmed.
fn cells(row: &str) -> Vec<String> {
    let inner = row.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(|c| c.trim().to_string()).collect()
}

/// Reads the floor table of `doc`.
///
/// # Errors
/// A message saying what is missing or malformed: the markers, the header, a first cell that
/// is not one name in backticks, a name twice, or the binary's row not last.
fn parse_floors(doc: &str) -> Result<Floors, String> {
    let start = doc
        .find(BEGIN)
        .ok_or_else(|| format!("{DOC} has no `{BEGIN}` marker before its floor table"))?;
    let end = doc[start..]
        .find(END)
        .map(|e| start + e)
        .ok_or_else(|| format!("{DOC} has no `{END}` marker after its floor table"))?;
    let rows: Vec<&str> = doc[start + BEGIN.len()..end]
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with('|'))
        .collect();
    let [header, separator, body @ ..] = rows.as_slice() else {
        return Err(format!(
            "{DOC}: the floor table needs a header and a separator row"
        ));
    };
    if !cells(separator)
        .iter()
        .all(|c| c.chars().all(|ch| "-: ".contains(ch)))
    {
        return Err(format!(
            "{DOC}: the floor table's second row must be `|---|...`"
        ));
    }
    let header = cells(header);
    let may = header
        .iter()
        .position(|c| c.eq_ignore_ascii_case(MAY_IMPORT))
        .ok_or_else(|| format!("{DOC}: the floor table needs a column `{MAY_IMPORT}`"))?;
    let mut floors = Floors {
        modules: Vec::new(),
        may_import: Vec::new(),
    };
    for row in body {
        let c = cells(row);
        let names = backticked(&c[0]);
        let [name] = names.as_slice() else {
            return Err(format!(
                "{DOC}: a floor row's first cell must be one module name in backticks, got {:?}",
                c[0]
            ));
        };
        if floors.floor(name).is_some() {
            return Err(format!("{DOC}: the floor `{name}` is in the table twice"));
        }
        floors.modules.push(name.clone());
        let listed = c.get(may).map(|cell| backticked(cell)).unwrap_or_default();
        floors.may_import.push(listed.into_iter().collect());
    }
    match floors.modules.last() {
        Some(last) if last == BINARY => Ok(floors),
        _ => Err(format!(
            "{DOC}: the floor table's last row must be the binary, `{BINARY}` (its rows: {})",
            floors.modules.join(", ")
        )),
    }
}

/// The table against `src/lib.rs`'s modules, and each row's "may import" cell against the
/// rows below it.
fn check_table(floors: &Floors, declared: &BTreeSet<String>) -> Vec<String> {
    let mut problems = Vec::new();
    let library: BTreeSet<String> = floors
        .modules
        .iter()
        .filter(|m| *m != BINARY)
        .cloned()
        .collect();
    for m in declared.difference(&library) {
        problems.push(format!(
            "src/lib.rs declares `mod {m};`, which is no floor of {DOC} (floors: {})",
            floors.order()
        ));
    }
    for m in library.difference(declared) {
        problems.push(format!(
            "{DOC} has a floor `{m}`, which src/lib.rs does not declare (it declares: {})",
            declared.iter().cloned().collect::<Vec<_>>().join(", ")
        ));
    }
    let modules: BTreeSet<&String> = floors.modules.iter().collect();
    for (f, listed) in floors.may_import.iter().enumerate() {
        // Only the table's names count: other backticked text in the cell is prose.
        let listed: BTreeSet<&String> = listed.iter().filter(|n| modules.contains(n)).collect();
        let below: BTreeSet<&String> = floors.modules[..f].iter().collect();
        if listed != below {
            problems.push(format!(
                "{DOC}: the `{MAY_IMPORT}` cell of `{}` lists {:?}, but the floors below it are {:?}",
                floors.modules[f], listed, below
            ));
        }
    }
    problems
}

/// `src` with every comment (doc comments too) and the inside of every string and character
/// literal replaced by spaces; newlines stay, so line numbers still match.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let n = c.len();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, from: usize, to: usize| {
        for &ch in &c[from..to.min(n)] {
            out.push(if ch == '\n' { '\n' } else { ' ' });
        }
    };
    let is_ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < n {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        let after_ident = i > 0 && is_ident(c[i - 1]);
        if ch == '/' && next == Some('/') {
            let end = (i..n).find(|&j| c[j] == '\n').unwrap_or(n);
            blank(&mut out, i, end);
            i = end;
        } else if ch == '/' && next == Some('*') {
            // Block comments nest in Rust.
            let (mut depth, mut j) = (0usize, i);
            while j < n {
                if c[j] == '/' && c.get(j + 1) == Some(&'*') {
                    depth += 1;
                    j += 2;
                } else if c[j] == '*' && c.get(j + 1) == Some(&'/') {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if !after_ident && let Some(end) = raw_string_end(&c, i) {
            blank(&mut out, i, end);
            i = end;
        } else if ch == '"' {
            let mut j = i + 1;
            while j < n && c[j] != '"' {
                j += if c[j] == '\\' { 2 } else { 1 };
            }
            blank(&mut out, i, j + 1);
            i = j + 1;
        } else if ch == '\'' && next == Some('\\') {
            // An escaped character literal: '\n', '\'', '\u{1F600}'.
            let mut j = i + 3;
            while j < n && c[j] != '\'' {
                j += 1;
            }
            blank(&mut out, i, j + 1);
            i = j + 1;
        } else if ch == '\'' && c.get(i + 2) == Some(&'\'') {
            blank(&mut out, i, i + 3);
            i += 3;
        } else {
            // Code, a lifetime or a label included.
            out.push(ch);
            i += 1;
        }
    }
    out
}

/// Where the raw string literal starting at `i` ends (`r"..."`, `br#"..."#`, `cr##"..."##`),
/// if one starts there; `r#ident` is a raw identifier, not a string.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    let mut j = i;
    if matches!(c.get(j), Some('b' | 'c')) {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = c[j..].iter().take_while(|&&ch| ch == '#').count();
    j += hashes;
    if c.get(j) != Some(&'"') {
        return None;
    }
    j += 1;
    while j < c.len() {
        if c[j] == '"'
            && c[j + 1..]
                .iter()
                .take(hashes)
                .filter(|&&h| h == '#')
                .count()
                == hashes
        {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(c.len())
}

/// A token of code: an identifier or number, `::`, or one other character; with its line
/// (1-based).
#[derive(Debug, Clone, PartialEq)]
struct Token {
    text: String,
    line: usize,
}

fn tokens(code: &str) -> Vec<Token> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch.is_alphanumeric() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(Token {
                text: c[start..i].iter().collect(),
                line,
            });
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            out.push(Token {
                text: "::".into(),
                line,
            });
            i += 2;
        } else {
            out.push(Token {
                text: ch.to_string(),
                line,
            });
            i += 1;
        }
    }
    out
}

fn is_ident(t: &str) -> bool {
    t.starts_with(|ch: char| ch.is_alphabetic() || ch == '_')
}

/// How a path starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Root {
    /// `crate::`: the crate the file belongs to.
    Crate,
    /// `ankle_mppi::`: the library.
    Library,
}

/// A path that names a top-level module: its line, how it starts and the module.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Reference {
    line: usize,
    root: Root,
    top: String,
}

/// The top-level modules named by the path whose first segment after the root is at token
/// `j`: one (`crate::plant::Plant`) or the first segment of each item of a group
/// (`crate::{plant::Plant, sim::run}`).
fn tops_at(t: &[Token], j: usize) -> Vec<(usize, String)> {
    match t.get(j) {
        Some(tok) if tok.text == "{" => {
            let (mut k, mut depth, mut expect) = (j + 1, 1usize, true);
            let mut out = Vec::new();
            while k < t.len() && depth > 0 {
                match t[k].text.as_str() {
                    "{" => depth += 1,
                    "}" => depth -= 1,
                    "," if depth == 1 => expect = true,
                    s if expect && depth == 1 && is_ident(s) => {
                        // `self` in a group is the root itself, no module.
                        if s != "self" {
                            out.push((t[k].line, s.to_string()));
                        }
                        expect = false;
                    }
                    _ => {}
                }
                k += 1;
            }
            out
        }
        Some(tok) if is_ident(&tok.text) => vec![(tok.line, tok.text.clone())],
        _ => Vec::new(),
    }
}

/// Every path in `code` (comments and literals already blanked) that names a top-level
/// module. `module_path` is the file's place in the module tree (`["plant", "robot"]` for
/// `src/plant/robot.rs`): a `super::` chain that climbs out of it names a top-level module
/// as `crate::` does.
fn references(code: &str, module_path: &[String]) -> Vec<Reference> {
    let t = tokens(code);
    let mut out = Vec::new();
    // Inline modules open at the current brace depth: (depth of their body).
    let mut inline: Vec<usize> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < t.len() {
        let text = t[i].text.as_str();
        let prev = if i > 0 { t[i - 1].text.as_str() } else { "" };
        let path_start = prev != "::" && prev != "$";
        let then_path = t.get(i + 1).is_some_and(|n| n.text == "::");
        match text {
            "{" => depth += 1,
            "}" => {
                depth = depth.saturating_sub(1);
                if inline.last() == Some(&(depth + 1)) {
                    inline.pop();
                }
            }
            "mod"
                if t.get(i + 1).is_some_and(|n| is_ident(&n.text))
                    && t.get(i + 2).is_some_and(|n| n.text == "{") =>
            {
                inline.push(depth + 1);
            }
            "crate" | LIBRARY if path_start && then_path => {
                let root = if text == "crate" {
                    Root::Crate
                } else {
                    Root::Library
                };
                for (line, top) in tops_at(&t, i + 2) {
                    out.push(Reference { line, root, top });
                }
            }
            "super" if path_start && then_path => {
                let mut k = i;
                let mut ups = 0;
                while t.get(k).is_some_and(|x| x.text == "super")
                    && t.get(k + 1).is_some_and(|x| x.text == "::")
                {
                    ups += 1;
                    k += 2;
                }
                // Inside the top-level module the chain stays on its floor; only a chain
                // that reaches the crate root names another module.
                if ups >= module_path.len() + inline.len() {
                    for (line, top) in tops_at(&t, k) {
                        out.push(Reference {
                            line,
                            root: Root::Crate,
                            top,
                        });
                    }
                }
                i = k;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// The modules `src/lib.rs` declares at its top level (`pub mod x;`, `mod x;`).
fn declared_modules(lib: &str) -> BTreeSet<String> {
    let t = tokens(&code_only(lib));
    let mut out = BTreeSet::new();
    let mut depth = 0usize;
    for (i, tok) in t.iter().enumerate() {
        match tok.text.as_str() {
            "{" => depth += 1,
            "}" => depth = depth.saturating_sub(1),
            "mod" if depth == 0 => {
                if let (Some(name), Some(semi)) = (t.get(i + 1), t.get(i + 2))
                    && is_ident(&name.text)
                    && semi.text == ";"
                {
                    out.insert(name.text.clone());
                }
            }
            _ => {}
        }
    }
    out
}

/// Where a file sits: its crate (library or binary) and its module path.
#[derive(Debug)]
struct Place {
    binary: bool,
    /// The module path, `["plant", "robot"]` for `src/plant/robot.rs`; empty for a crate root.
    path: Vec<String>,
}

/// The place of a file given by its path under `src/` (`plant/robot.rs`).
fn place(rel: &str) -> Place {
    let mut path: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(str::to_string)
        .collect();
    if path.last().is_some_and(|l| l == "mod") {
        path.pop();
    }
    let binary = path.first().is_some_and(|p| p == "main" || p == BINARY);
    if path.len() == 1 && (path[0] == "lib" || path[0] == "main") {
        path.clear();
    }
    Place { binary, path }
}

/// What one file names: every problem found (`problems`) and, for the report of what each
/// floor uses, the (from, to) pairs of floors (`uses`).
#[derive(Debug, Default)]
struct FileCheck {
    problems: Vec<String>,
    uses: BTreeSet<(String, String)>,
}

/// The `#[macro_export]` macros of the library with the top-level module that defines each:
/// Rust puts such a macro at the crate root (`crate::settings!`, `crate::choice_type!`), so a
/// path to it counts as a path to its module.
fn exported_macros(files: &[(String, String)]) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for (rel, src) in files {
        let place = place(rel);
        let Some(module) = place.path.first().filter(|_| !place.binary) else {
            continue;
        };
        let mut exported = false;
        for line in src.lines().map(str::trim) {
            if line.starts_with("#[macro_export]") {
                exported = true;
            } else if let Some(rest) = line.strip_prefix("macro_rules!").filter(|_| exported) {
                let name: String = rest
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                out.insert(name, module.clone());
                exported = false;
            } else if !line.starts_with("#[") && !line.starts_with("//") {
                exported = false;
            }
        }
    }
    out
}

/// Checks the file `rel` (its path under `src/`) with text `src` against the floors;
/// `macros` are the exported macros with their modules ([`exported_macros`]).
fn check_source(
    floors: &Floors,
    macros: &BTreeMap<String, String>,
    rel: &str,
    src: &str,
) -> FileCheck {
    let place = place(rel);
    let shown = format!("src/{rel}");
    let lines: Vec<&str> = src.lines().collect();
    let mut out = FileCheck::default();
    let top_floor = floors.modules.len() - 1;
    // The floor of the file: the binary's, the library root's (the floor below the binary's:
    // lib.rs only declares the modules), or its top-level module's.
    let (own, own_floor) = if place.binary {
        (BINARY.to_string(), top_floor)
    } else if place.path.is_empty() {
        ("lib.rs".to_string(), top_floor.saturating_sub(1))
    } else {
        let own = place.path[0].clone();
        let Some(f) = floors.floor(&own).filter(|&f| f != top_floor) else {
            out.problems.push(format!(
                "{shown} belongs to the module `{own}`, which is no floor of the library in {DOC} \
                 (floors: {})",
                floors.order()
            ));
            return out;
        };
        (own, f)
    };
    for r in references(&code_only(src), &place.path) {
        // In the binary, `crate::` is the binary's own (`crate::cli`, `crate::bar`).
        if place.binary && r.root == Root::Crate {
            continue;
        }
        let import = lines.get(r.line - 1).map_or("", |l| l.trim());
        let mut r = r;
        if let Some(module) = macros.get(&r.top).filter(|_| r.root == Root::Crate) {
            r.top = module.clone();
        }
        let target = floors.floor(&r.top).filter(|&f| f != top_floor);
        let Some(to) = target else {
            out.problems.push(format!(
                "{shown}:{}: `{import}` names `{}`, which is no floor of the library in {DOC} \
                 (floors: {})",
                r.line,
                r.top,
                floors.order()
            ));
            continue;
        };
        if r.top != own {
            out.uses.insert((own.clone(), r.top.clone()));
        }
        if to > own_floor {
            out.problems.push(format!(
                "{shown}:{}: `{import}` runs upward: it names {}, above its own {}; a module may \
                 name only its own floor and those below it ({DOC}: {})",
                r.line,
                floors.describe(&r.top),
                floors.describe(&own),
                floors.order()
            ));
        }
    }
    out
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a readable folder entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn the_floors() -> Floors {
    parse_floors(&read(&root().join(DOC))).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_floor_table_names_every_module_of_lib_rs_and_nothing_else() {
    let floors = the_floors();
    let declared = declared_modules(&read(&root().join("src/lib.rs")));
    let problems = check_table(&floors, &declared);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn every_path_in_src_runs_to_its_own_floor_or_one_below() {
    let floors = the_floors();
    let src = root().join("src");
    let mut problems = Vec::new();
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let files: Vec<(String, String)> = rust_files(&src)
        .iter()
        .map(|file| {
            let rel = file
                .strip_prefix(&src)
                .expect("under src/")
                .to_string_lossy()
                .replace('\\', "/");
            (rel, read(file))
        })
        .collect();
    let macros = exported_macros(&files);
    assert!(
        macros.get("settings").is_some_and(|m| m == "settings"),
        "the settings! block is found: {macros:?}"
    );
    for (rel, text) in &files {
        let check = check_source(&floors, &macros, rel, text);
        problems.extend(check.problems);
        for (from, to) in check.uses {
            uses.entry(from).or_default().insert(to);
        }
    }
    // What each floor names today (`cargo test --test architecture -- --nocapture`): the
    // measured picture beside the table's rule.
    eprintln!("what each floor names today (bottom first):");
    for m in &floors.modules {
        let named: Vec<&str> = uses
            .get(m)
            .map(|s| {
                let mut v: Vec<&String> = s.iter().collect();
                v.sort_by_key(|t| floors.floor(t));
                v.into_iter().map(String::as_str).collect()
            })
            .unwrap_or_default();
        eprintln!("  {m:<8} {}", named.join(", "));
    }
    assert!(
        problems.is_empty(),
        "{} path(s) break the floors of {DOC} (bottom first: {}):\n{}",
        problems.len(),
        floors.order(),
        problems.join("\n")
    );
}

// The checks above must be able to fail: a tiny table and tiny sources with imports that run
// upward, in every form the walker knows, fed to the same functions.

const TINY: &str = "Prose before the table.

<!-- floors:begin -->
| module | folder | owns | may import |
|---|---|---|---|
| `low` | `src/low/` | the bottom | nothing of ours |
| `high` | `src/high/` | the top of the library | `low` |
| `cli` | `src/main.rs`, `src/cli/` | the binary | `low`, `high`, as `ankle_mppi::` |
<!-- floors:end -->
";

#[test]
fn an_upward_path_is_reported_with_its_file_line_import_and_floors() {
    let floors = parse_floors(TINY).unwrap();
    assert_eq!(floors.modules, ["low", "high", "cli"]);
    let src = r#"//! `crate::high` in a doc comment is no import.
use crate::low::Thing;
/* crate::high in a block comment, /* nested */ crate::high */
const S: &str = "crate::high::in_a_string";
const R: &str = r"crate::high";
fn f<'a>(x: &'a str) -> char { crate::high::g(); '"' }
use crate::{low::Y, high::Z};
use super::super::high::W;
pub(crate) fn g() {}
mod tests {
    use super::super::Sibling;
}
"#;
    let check = check_source(&floors, &BTreeMap::new(), "low/a.rs", src);
    let lines: Vec<&str> = check
        .problems
        .iter()
        .map(|p| p.split(": ").next().unwrap())
        .collect();
    assert_eq!(
        lines,
        ["src/low/a.rs:6", "src/low/a.rs:7", "src/low/a.rs:8"],
        "{:#?}",
        check.problems
    );
    let first = &check.problems[0];
    for part in [
        "crate::high::g()",
        "`high` (floor 2 of 3)",
        "`low` (floor 1 of 3)",
        "low < high < cli",
    ] {
        assert!(first.contains(part), "{first:?} lacks {part:?}");
    }
    // Downward and sideways paths pass, and the binary names the library freely.
    let ok = "use crate::low::X;\nfn f() { super::Sibling::new(); }\n";
    assert!(
        check_source(&floors, &BTreeMap::new(), "high/b.rs", ok)
            .problems
            .is_empty()
    );
    let main = "mod cli;\nuse ankle_mppi::high::Run;\nuse crate::cli::Args;\n";
    let check = check_source(&floors, &BTreeMap::new(), "main.rs", main);
    assert!(check.problems.is_empty(), "{:?}", check.problems);
    // A name that is no floor is reported too.
    let check = check_source(
        &floors,
        &BTreeMap::new(),
        "cli/x.rs",
        "use ankle_mppi::nowhere::Y;\n",
    );
    assert!(
        check.problems[0].contains("`nowhere`"),
        "{:?}",
        check.problems
    );
}

#[test]
fn a_table_out_of_step_with_lib_rs_is_reported() {
    let floors = parse_floors(TINY).unwrap();
    let lib = "//! mod in_a_doc;\npub mod low;\nmod high;\n#[cfg(test)]\nmod extra;\n";
    let declared = declared_modules(lib);
    assert_eq!(declared, ["extra", "high", "low"].map(String::from).into());
    let problems = check_table(&floors, &declared);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("`mod extra;`"), "{problems:?}");
    let wrong = TINY.replace(
        "| the top of the library | `low` |",
        "| the top | nothing |",
    );
    let problems = check_table(&parse_floors(&wrong).unwrap(), &declared_modules(lib));
    assert!(
        problems
            .iter()
            .any(|p| p.contains("`may import` cell of `high`")),
        "{problems:?}"
    );
    let no_binary = TINY.replace("| `cli` |", "| `bin` |");
    assert!(parse_floors(&no_binary).unwrap_err().contains("last row"));
}
