//! `ankle-mppi render`: its arguments and the call into [`ankle_mppi::study::render`].

use std::path::{Path, PathBuf};

use ankle_mppi::study::render::{CameraSettings, ClipRequest, ClipSettings};

use crate::cli::common::{RobotArgs, bar};

/// The arguments of `ankle-mppi render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// A scenario file or the name of a committed scenario (as for `run`).
    scenario: PathBuf,
    /// The run's trace (default: runs/<name>/trace.csv if it exists, else
    /// results/<name>/trace.csv).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// The GIF to write (default runs/<name>.gif).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Start of the window, s of the run (default: the reference's event).
    #[arg(long, requires = "to")]
    from: Option<f64>,
    /// End of the window, s (default: a second after the event).
    #[arg(long, requires = "from")]
    to: Option<f64>,
    /// Slow motion: the clip plays this many times slower than the run.
    #[arg(long, default_value_t = ClipSettings::default().slow_motion)]
    slow_motion: f64,
    /// Frames per second of the clip.
    #[arg(long, default_value_t = ClipSettings::default().fps)]
    fps: f64,
    /// Size of each controller's view, WIDTHxHEIGHT px.
    #[arg(long, default_value = "320x320", value_parser = parse_size)]
    size: (u32, u32),
    /// Panels per row (default 3).
    #[arg(long)]
    columns: Option<usize>,
    /// Camera azimuth, degrees (0 looks along +x, forward).
    #[arg(long, default_value_t = CameraSettings::default().azimuth_deg, allow_negative_numbers = true)]
    azimuth: f64,
    /// Camera elevation, degrees (negative looks down).
    #[arg(long, default_value_t = CameraSettings::default().elevation_deg, allow_negative_numbers = true)]
    elevation: f64,
    /// Camera distance from the look-at point, m.
    #[arg(long, default_value_t = CameraSettings::default().distance_m)]
    distance: f64,
    /// The controllers to show, by name (default: all of the scenario's).
    #[arg(long, value_delimiter = ',')]
    controllers: Option<Vec<String>>,
    #[command(flatten)]
    robot: RobotArgs,
}

/// `ankle-mppi render`: resolves the scenario and its trace, then hands over to
/// [`ankle_mppi::study::render`].
pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let (scenario, reference, _) =
        ankle_mppi::sim::bundled::load_scenario(&a.scenario, Path::new("scenarios"))?;
    let name = scenario.name.clone();
    let trace = ankle_mppi::study::render::find_trace(&name, a.trace)?;
    let settings = ClipSettings {
        window_s: a.from.zip(a.to),
        slow_motion: a.slow_motion,
        fps: a.fps,
        panel_px: a.size,
        columns: a.columns,
        camera: CameraSettings {
            azimuth_deg: a.azimuth,
            elevation_deg: a.elevation,
            distance_m: a.distance,
            ..CameraSettings::default()
        },
        controllers: a.controllers,
    };
    let request = ClipRequest {
        scenario,
        event_s: reference.event_time(),
        trace: trace.clone(),
        out: a
            .out
            .unwrap_or_else(|| Path::new("runs").join(format!("{name}.gif"))),
        model: a.robot.path()?,
        settings,
    };
    let prepared = ankle_mppi::study::render::prepare(request)?;
    let (w, h) = prepared.size_px();
    eprintln!(
        "{} frames of {w}x{h} px from {}",
        prepared.times().len(),
        trace.display()
    );
    let progress = bar(prepared.times().len() as u64, "render");
    let report = ankle_mppi::study::render::render(prepared, &mut |done, _| {
        progress.set_position(done as u64)
    });
    progress.finish_and_clear();
    let report = report?;
    eprintln!(
        "wrote {} ({:.3} .. {:.3} s of the run, {} frames, {:.2} MB) in {:.1} s ({:.1} s drawing)",
        report.out.display(),
        report.window_s.0,
        report.window_s.1,
        report.frames,
        report.bytes as f64 / 1e6,
        report.seconds,
        report.render_seconds
    );
    Ok(())
}

/// `WIDTHxHEIGHT` in pixels.
fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{text}' must be WIDTHxHEIGHT in pixels, e.g. 320x320");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    ))
}
