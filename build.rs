//! Bakes the MuJoCo library directory into every binary of this package as an rpath, so
//! `ankle-mppi`, the tests and the benches find `libmujoco.so` without `LD_LIBRARY_PATH`;
//! and the git commit of the sources into `ANKLE_MPPI_GIT_COMMIT`, for the provenance records
//! of the outputs (`report::provenance`). Outside a git checkout of this package, or without
//! git, the commit is left unset: the build never fails on it.
use std::path::Path;
use std::process::Command;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    git_commit();
}

/// Runs git in the package's folder; its trimmed output if it succeeds.
fn git(args: &[&str]) -> Option<String> {
    let dir = std::env::var("CARGO_MANIFEST_DIR").ok()?;
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The sources a commit describes here: what the binary is built from.
const SOURCES: [&str; 6] = [
    "src",
    "assets",
    "scenarios",
    "build.rs",
    "Cargo.toml",
    "Cargo.lock",
];

/// Sets `ANKLE_MPPI_GIT_COMMIT` to `HEAD`'s hash, with `-dirty` when a tracked source differs
/// from it, and asks cargo to run this again when `HEAD` moves or a source changes.
fn git_commit() {
    let Ok(manifest) = std::env::var("CARGO_MANIFEST_DIR") else {
        return;
    };
    // Only this package's own checkout: not a repository that happens to hold a copy of it.
    let top = git(&["rev-parse", "--show-toplevel"]);
    let same = |a: &str, b: &str| {
        let canon = |p: &str| Path::new(p).canonicalize().ok();
        canon(a).is_some() && canon(a) == canon(b)
    };
    let Some(commit) = top
        .filter(|top| same(top, &manifest))
        .and_then(|_| git(&["rev-parse", "HEAD"]))
    else {
        return;
    };
    // Watch only files that exist: cargo reruns a script whose watched file is missing on
    // every build.
    let mut watched = vec![git(&[
        "rev-parse",
        "--path-format=absolute",
        "--git-path",
        "HEAD",
    ])];
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        let path = git(&["rev-parse", "--path-format=absolute", "--git-path", &branch]);
        watched.push(path);
    }
    // A commit to a packed branch writes no watched ref, but it does append to HEAD's log.
    for path in ["packed-refs", "logs/HEAD"] {
        watched.push(git(&[
            "rev-parse",
            "--path-format=absolute",
            "--git-path",
            path,
        ]));
    }
    for path in watched.into_iter().flatten() {
        if Path::new(&path).exists() {
            println!("cargo::rerun-if-changed={path}");
        }
    }
    for source in SOURCES {
        if Path::new(&manifest).join(source).exists() {
            println!("cargo::rerun-if-changed={source}");
        }
    }
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend(SOURCES);
    let dirty = git(&status).is_some_and(|s| !s.is_empty());
    let suffix = if dirty { "-dirty" } else { "" };
    println!("cargo::rustc-env=ANKLE_MPPI_GIT_COMMIT={commit}{suffix}");
}
