//! `ankle-mppi render`: an animated GIF of a run, drawn by MuJoCo, every controller side by
//! side.
//!
//! The clip replays a run's `trace.csv` ([`trace`]): at each frame's time every controller's
//! logged motor and joint angles are put into the model as they are, without simulating
//! ([`rig`]: the rods' ball joints turned to join crank tip and foot ball point), and MuJoCo's
//! renderer draws the view offscreen (`panel`: EGL, Mesa's software rasteriser where there
//! is no GPU). Over each view go the translucent wedges where the joint limits forbid the foot
//! and the label (controller, time, joint angles), and the frames become a GIF (`encode`).
//! The model's looks (`assets/ankle_fourbar.xml`: stand, floor, lights, materials) are
//! visual-only and change no dynamics.
//!
//! Rendering needs the `render` feature (on by default) and, at run time, an EGL library
//! (`libEGL.so.1` with a driver, e.g. Mesa's `libEGL_mesa`); EGL is loaded when the first
//! clip is drawn, so neither is needed to build or to run anything else. Without them the
//! command says what is missing ([`RenderError::Unavailable`]).
//!
//! Settings ([`options::ClipSettings`]) are checked before any work starts: the window
//! against the run, the rates, the sizes against the model's offscreen buffer.

#[cfg(feature = "render")]
mod encode;
pub mod options;
#[cfg(feature = "render")]
pub mod overlay;
#[cfg(feature = "render")]
pub mod panel;
pub mod rig;
pub mod trace;

use std::path::{Path, PathBuf};

use crate::plant::Plant;
use crate::sim::scenario::Scenario;

pub use options::{CameraSettings, ClipSettings};
pub use trace::{Pose, TracePoses};

/// What to install where rendering is not available.
pub const HOW_TO_GET_EGL: &str = "offscreen rendering needs an EGL library with a driver: on \
    Debian or Ubuntu `apt-get install libegl1 libegl-mesa0` (Mesa's software EGL, no GPU \
    needed); `MUJOCO_GL=egl` and `EGL_PLATFORM=surfaceless` may help where a display server is \
    expected";

/// Errors of a clip. Settings and inputs are refused before anything is drawn.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A setting out of its range.
    #[error("{what} {value}: {rule}")]
    Invalid {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: String,
        /// The rule it breaks.
        rule: String,
    },
    /// The trace cannot be read or lacks what the clip needs.
    #[error("{}: {problem}", path.display())]
    Trace {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The model lacks the ankle's joints, sites or geoms.
    #[error("the model: {0}")]
    Model(String),
    /// Rendering is not possible in this build or on this machine.
    #[error("rendering is not available: {reason}")]
    Unavailable {
        /// Why, and what to install or enable.
        reason: String,
    },
    /// Drawing or encoding failed.
    #[error("rendering failed: {0}")]
    Draw(String),
    /// The clip could not be written (the earlier file is untouched).
    #[error(transparent)]
    Output(#[from] crate::report::output::OutputError),
}

impl RenderError {
    /// Rendering is unavailable because `cause`; says what to install.
    pub fn unavailable(cause: &str) -> Self {
        Self::Unavailable {
            reason: format!("{cause}; {HOW_TO_GET_EGL}"),
        }
    }
}

/// What to render.
#[derive(Debug, Clone)]
pub struct ClipRequest {
    /// The scenario the trace is a run of (its controllers, limits and event).
    pub scenario: Scenario,
    /// The reference's event time, s (the default window starts there).
    pub event_s: f64,
    /// The run's `trace.csv`.
    pub trace: PathBuf,
    /// The GIF to write.
    pub out: PathBuf,
    /// The MJCF model to draw.
    pub model: PathBuf,
    /// How.
    pub settings: ClipSettings,
}

/// What was rendered, and how long it took.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipReport {
    /// The file written.
    pub out: PathBuf,
    /// The window of the run shown, s.
    pub window_s: (f64, f64),
    /// Frames.
    pub frames: usize,
    /// The clip's size, px.
    pub size_px: (u32, u32),
    /// The GIF's size, bytes.
    pub bytes: usize,
    /// Wall time of the whole clip, s.
    pub seconds: f64,
    /// Of which MuJoCo's drawing of the views, s.
    pub render_seconds: f64,
}

/// A request checked against its inputs: everything is known to fit before drawing starts.
#[derive(Debug)]
// Without the `render` feature nothing draws from it.
#[cfg_attr(not(feature = "render"), allow(dead_code))]
pub struct Prepared {
    request: ClipRequest,
    plant: Plant,
    /// The controllers shown: (trace name, label).
    panels: Vec<(String, String)>,
    poses: TracePoses,
    window: (f64, f64),
    times: Vec<f64>,
    size: (u32, u32),
}

impl Prepared {
    /// The run's times the frames show.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The clip's size, px.
    pub fn size_px(&self) -> (u32, u32) {
        self.size
    }
}

/// The trace `render` replays for scenario `name`: `given`, else `runs/<name>/trace.csv` if
/// it exists, else the committed `results/<name>/trace.csv`.
///
/// # Errors
/// [`RenderError::Trace`] if there is none, saying how to make one.
pub fn find_trace(name: &str, given: Option<PathBuf>) -> Result<PathBuf, RenderError> {
    let trace = given.unwrap_or_else(|| {
        let mine = Path::new("runs").join(name).join("trace.csv");
        if mine.is_file() {
            mine
        } else {
            Path::new("results").join(name).join("trace.csv")
        }
    });
    if !trace.is_file() {
        return Err(RenderError::Trace {
            path: trace,
            problem: format!(
                "no such trace of '{name}': run it first (`ankle-mppi run {name}`) or name one \
                 with --trace"
            ),
        });
    }
    Ok(trace)
}

/// Checks a request: the settings, the model, the controllers (by name, against the
/// scenario's, each once), the trace (every column read, its times a run of the scenario's,
/// its angles those of a valid run: [`TracePoses::check_run`]), the window against the run,
/// the frame count and the clip's size.
///
/// # Errors
/// The first problem found, naming it ([`RenderError`]), before anything is drawn.
pub fn prepare(request: ClipRequest) -> Result<Prepared, RenderError> {
    let plant = Plant::load(&request.model).map_err(|e| RenderError::Model(e.to_string()))?;
    let global = &plant.model().vis().global;
    let offscreen = (global.offwidth as u32, global.offheight as u32);
    let s = &request.settings;
    s.validate(offscreen)?;
    let all = &request.scenario.controllers;
    let names: Vec<String> = match &s.controllers {
        None => all.iter().map(|c| c.name.clone()).collect(),
        Some(list) => list.clone(),
    };
    let mut panels = Vec::new();
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            return Err(RenderError::Invalid {
                what: "controller",
                value: format!("'{name}'"),
                rule: "is named twice: each panel shows one controller, name each once".into(),
            });
        }
        let Some(c) = all.iter().find(|c| &c.name == name) else {
            return Err(RenderError::Invalid {
                what: "controller",
                value: name.clone(),
                rule: format!(
                    "is not one of the scenario's ({})",
                    request.scenario.controller_names()
                ),
            });
        };
        panels.push((
            c.name.clone(),
            crate::study::figures::controller_label(c, all),
        ));
    }
    if panels.is_empty() {
        return Err(RenderError::Invalid {
            what: "controllers",
            value: "none".into(),
            rule: "name at least one".into(),
        });
    }
    let poses = TracePoses::read(&request.trace, &names)?;
    poses.check_run(
        plant.valid_joint_angles(),
        request.scenario.duration_s,
        plant.timestep(),
    )?;
    let window = s.window(request.event_s, poses.end_s())?;
    let times = s.frame_times(window)?;
    #[cfg(feature = "render")]
    let (label, title) = (
        overlay::label_px(s.panel_px.0),
        overlay::title_px(s.panel_px.0),
    );
    #[cfg(not(feature = "render"))]
    let (label, title) = (0, 0);
    let size = s.clip_px(panels.len(), label, title)?;
    Ok(Prepared {
        request,
        plant,
        panels,
        poses,
        window,
        times,
        size,
    })
}

/// Renders a prepared clip and writes the GIF atomically (an interrupted write leaves the
/// earlier file as it was); `progress` gets (frames done, frames).
///
/// # Errors
/// [`RenderError::Unavailable`] without the `render` feature or an EGL display;
/// [`RenderError::Draw`] or [`RenderError::Output`].
pub fn render(
    prepared: Prepared,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ClipReport, RenderError> {
    #[cfg(feature = "render")]
    {
        clip::render(prepared, progress)
    }
    #[cfg(not(feature = "render"))]
    {
        let _ = (prepared, progress);
        Err(RenderError::Unavailable {
            reason: "this binary was built without the `render` feature (rebuild with \
                     `cargo build --release --features render`)"
                .into(),
        })
    }
}

#[cfg(feature = "render")]
mod clip;

/// The clip `reproduce` makes: `step_limit_below` (the paper's main claim: MPPI holds the limit
/// below the target, the PD baselines cross it), 50 ms before the step to 250 ms after, at 10x
/// slow motion, 30 fps, into `<results>/step_limit_below/clip.gif`.
pub const REPRODUCE_SCENARIO: &str = "step_limit_below";

/// The settings of `reproduce`'s clip.
pub fn reproduce_settings(event_s: f64) -> ClipSettings {
    ClipSettings {
        window_s: Some((event_s - 0.05, event_s + 0.25)),
        slow_motion: 10.0,
        ..ClipSettings::default()
    }
}

/// `reproduce`'s clip of [`REPRODUCE_SCENARIO`] from the run it just wrote under `results`.
/// Where rendering is unavailable it logs why and returns `Ok(None)`: the rest of the
/// reproduction does not depend on it.
///
/// # Errors
/// A scenario or trace that cannot be read, a failed drawing or write.
pub fn reproduce_clip(
    scenarios: &Path,
    model: &Path,
    results: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Option<ClipReport>> {
    let file = scenarios.join(format!("{REPRODUCE_SCENARIO}.toml"));
    if !file.is_file() {
        log(&format!("clip skipped: no {}", file.display()));
        return Ok(None);
    }
    let (scenario, reference) = Scenario::load(&file)?;
    let dir = results.join(REPRODUCE_SCENARIO);
    let request = ClipRequest {
        event_s: reference.event_time(),
        settings: reproduce_settings(reference.event_time()),
        scenario,
        trace: dir.join("trace.csv"),
        out: dir.join("clip.gif"),
        model: model.to_path_buf(),
    };
    match render(prepare(request)?, &mut |_, _| {}) {
        Ok(report) => {
            log(&format!(
                "clip -> {} ({} frames, {}x{} px, {:.1} MB, {:.1} s)",
                report.out.display(),
                report.frames,
                report.size_px.0,
                report.size_px.1,
                report.bytes as f64 / 1e6,
                report.seconds
            ));
            Ok(Some(report))
        }
        Err(RenderError::Unavailable { reason }) => {
            log(&format!("clip of {REPRODUCE_SCENARIO} skipped: {reason}"));
            Ok(None)
        }
        Err(e) => Err(e.into()),
    }
}
