//! The rendered clips (`ankle-mppi render`, `study::render`): a picture shows the foot where
//! the exact kinematics put it, identical states give identical pictures, a change of pose
//! changes the picture only where the mechanism moved, and a clip's frame at time t shows the
//! trace's angles at t.
//!
//! These tests draw with MuJoCo's renderer over EGL (Mesa's software EGL needs no GPU). Where
//! no EGL display opens they say so loudly and pass, unless `ANKLE_MPPI_REQUIRE_RENDER=1`
//! (then they fail): a machine without libEGL still runs the rest of the suite.
#![cfg(feature = "render")]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ankle_mppi::plant::Plant;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::render::panel::{Panel, View};
use ankle_mppi::study::render::rig::marker_at_rest;
use ankle_mppi::study::render::{
    CameraSettings, ClipRequest, ClipSettings, Pose, RenderError, overlay, prepare, render,
};
use mujoco_rs::prelude::MjModel;
use nalgebra::{Vector2, Vector3};

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ankle_fourbar.xml")
}

/// The model, or (for the motion test) the same model with no shadows, so that every pixel
/// that changes is on a moving part itself.
fn model(shadows: bool) -> Arc<MjModel> {
    let xml = std::fs::read_to_string(model_path()).unwrap();
    let xml = if shadows {
        xml
    } else {
        xml.replace("castshadow=\"true\"", "castshadow=\"false\"")
    };
    Plant::from_xml_str(&xml).unwrap().model_arc()
}

/// A panel, or `None` (said loudly) where this machine cannot render.
fn panel(model: Arc<MjModel>, size: (u32, u32), depth: bool) -> Option<Panel> {
    match Panel::new(model, size, &CameraSettings::default(), depth) {
        Ok(p) => Some(p),
        Err(RenderError::Unavailable { reason }) => {
            let required = std::env::var("ANKLE_MPPI_REQUIRE_RENDER").is_ok_and(|v| v == "1");
            assert!(!required, "ANKLE_MPPI_REQUIRE_RENDER=1 but {reason}");
            eprintln!(
                "\n*** SKIPPED: this machine cannot render offscreen: {reason} ***\n\
                 *** (set ANKLE_MPPI_REQUIRE_RENDER=1 to make this a failure) ***\n"
            );
            None
        }
        Err(e) => panic!("{e}"),
    }
}

fn pose(geometry: &AnkleGeometry, pitch: f64, roll: f64) -> Pose {
    let q = Vector2::new(pitch, roll);
    Pose {
        psi: geometry.inverse(q).unwrap(),
        q,
    }
}

/// The toe marker's green: emissive, so it stays green under any light.
fn is_marker(px: [u8; 3]) -> bool {
    let [r, g, b] = px.map(i32::from);
    g > 150 && g > r + 60 && g > b + 60
}

/// The pixel under a projected point.
fn at(view: &View, (x, y): (f64, f64)) -> (u32, u32) {
    assert!(
        x >= 0.0 && y >= 0.0 && x < f64::from(view.width) && y < f64::from(view.height),
        "({x}, {y}) is outside the picture"
    );
    (x as u32, y as u32)
}

#[test]
fn the_picture_shows_the_toe_marker_where_the_exact_kinematics_put_it() {
    let m = model(true);
    let geometry = AnkleGeometry::from_model(&m).unwrap();
    let (marker, radius) = marker_at_rest(&m).unwrap();
    let Some(mut panel) = panel(Arc::clone(&m), (320, 320), true) else {
        return;
    };
    for (pitch, roll) in [
        (0.0, 0.0),
        (0.3, 0.1),
        (-0.5, -0.2),
        (0.15, 0.3),
        (0.45, -0.3),
    ] {
        let p = pose(&geometry, pitch, roll);
        let view = panel.render(&p).unwrap();
        let world = geometry.foot_point(marker, p.q);
        let (x, y, z) = view.projection.project(&world).unwrap();
        let (px, py) = at(&view, (x, y));
        assert!(
            is_marker(view.pixel(px, py)),
            "q ({pitch}, {roll}): pixel ({px}, {py}) is {:?}, not the marker",
            view.pixel(px, py)
        );
        // The depth there is the sphere's near surface: the centre's depth less the radius
        // (to 1.5 mm: the depth buffer's precision and the pixel's offset from the centre).
        let depth = f64::from(view.depth.as_ref().unwrap()[(py * view.width + px) as usize]);
        assert!(
            (depth - (z - radius)).abs() < 1.5e-3,
            "q ({pitch}, {roll}): depth {depth:.4} m at the marker, expected {:.4} m",
            z - radius
        );
        // The check can fail: 0.12 rad more pitch moves the toe (13 cm from the axis) by
        // 16 mm, twice the marker's radius, and the same pixel no longer shows it.
        let moved = panel.render(&pose(&geometry, pitch + 0.12, roll)).unwrap();
        assert!(
            !is_marker(moved.pixel(px, py)),
            "q ({pitch}, {roll}): the marker is still at ({px}, {py}) after 0.12 rad of pitch"
        );
    }
}

#[test]
fn identical_states_give_identical_pictures_and_a_move_changes_only_the_moving_parts() {
    let m = model(false);
    let geometry = AnkleGeometry::from_model(&m).unwrap();
    let (marker, _) = marker_at_rest(&m).unwrap();
    let Some(mut panel) = panel(Arc::clone(&m), (320, 320), false) else {
        return;
    };
    let (a, b) = (pose(&geometry, 0.0, 0.0), pose(&geometry, 0.3, -0.2));
    let first = panel.render(&a).unwrap();
    let moved = panel.render(&b).unwrap();
    let again = panel.render(&a).unwrap();
    assert_eq!(first.rgb, again.rgb, "the same state, the same picture");
    assert_ne!(first.rgb, moved.rgb);

    // Everything that moves: the sole's and the bracket's corners, the cranks and the rods,
    // at both poses, projected; the changed pixels must lie inside their box (3 px margin for
    // anti-aliasing and the capsules' radii).
    let mut points: Vec<Vector3<f64>> = Vec::new();
    for p in [&a, &b] {
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let sole = Vector3::new(0.035 + sx * 0.11, sy * 0.05, -0.055 + sz * 0.0225);
                    let bracket = Vector3::new(-0.015 + sx * 0.03, sy * 0.04, -0.02 + sz * 0.02);
                    points.push(geometry.foot_point(sole, p.q));
                    points.push(geometry.foot_point(bracket, p.q));
                }
            }
        }
        for leg in 0..2 {
            let tip = geometry.crank_tip(leg, p.psi[leg]);
            let pivot = geometry.legs[leg].pivot;
            for r in [
                Vector3::new(0.01, 0.01, 0.01),
                Vector3::new(-0.01, -0.01, -0.01),
            ] {
                points.extend([tip + r, pivot + r, geometry.foot_ball(leg, p.q) + r]);
            }
        }
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in &points {
        let (x, y, _) = first.projection.project(p).unwrap();
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    let (x0, y0, x1, y1) = (x0 - 3.0, y0 - 3.0, x1 + 3.0, y1 + 3.0);
    let mut changed = 0;
    for y in 0..first.height {
        for x in 0..first.width {
            if first.pixel(x, y) != moved.pixel(x, y) {
                changed += 1;
                let (fx, fy) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
                assert!(
                    fx >= x0 && fx <= x1 && fy >= y0 && fy <= y1,
                    "pixel ({x}, {y}) changed outside the moving parts' box \
                     ({x0:.0}..{x1:.0}, {y0:.0}..{y1:.0})"
                );
            }
        }
    }
    assert!(changed > 2000, "only {changed} pixels changed");
    // And where the toe was and went, the picture changed.
    for p in [&a, &b] {
        let (x, y, _) = first
            .projection
            .project(&geometry.foot_point(marker, p.q))
            .unwrap();
        let (px, py) = at(&first, (x, y));
        assert_ne!(
            first.pixel(px, py),
            moved.pixel(px, py),
            "at the toe of {:?}",
            p.q
        );
    }
}

/// A scenario with two controllers and no limits, and its trace: `a` holds still for 0.1 s
/// then pitches to 0.3 rad over 0.1 s, `b` rolls to -0.2 rad.
fn scenario_and_trace(dir: &Path, geometry: &AnkleGeometry) -> (Scenario, PathBuf) {
    let text = "name = \"tiny\"\nduration_s = 0.2\nseed = 1\n[reference]\nkind = \"step\"\n\
                start = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.1\n\
                [[controller]]\nkind = \"pd\"\nname = \"a\"\n\
                [[controller]]\nkind = \"pd\"\nname = \"b\"\n";
    let (scenario, _) = Scenario::parse(text, Path::new("tiny.toml")).unwrap();
    let mut csv = String::from(
        "t_s,a_pitch_true_rad,a_roll_true_rad,a_psi_left_rad,a_psi_right_rad,\
         b_pitch_true_rad,b_roll_true_rad,b_psi_left_rad,b_psi_right_rad\n",
    );
    for k in 0..=200 {
        let t = k as f64 * 1e-3;
        let s = ((t - 0.1) / 0.1).clamp(0.0, 1.0);
        let mut row = format!("{t:.3}");
        for q in [Vector2::new(0.3 * s, 0.0), Vector2::new(0.0, -0.2 * s)] {
            let psi = geometry.inverse(q).unwrap();
            row.push_str(&format!(
                ",{:.6},{:.6},{:.6},{:.6}",
                q[0], q[1], psi[0], psi[1]
            ));
        }
        csv.push_str(&row);
        csv.push('\n');
    }
    let trace = dir.join("trace.csv");
    std::fs::write(&trace, csv).unwrap();
    (scenario, trace)
}

fn decode(path: &Path) -> (u32, Vec<Vec<u8>>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (u32::from(decoder.width()), u32::from(decoder.height()));
    let mut canvas = vec![0u8; (w * h * 3) as usize];
    let mut frames = Vec::new();
    while let Some(f) = decoder.read_next_frame().unwrap() {
        let fw = usize::from(f.width);
        for y in 0..usize::from(f.height) {
            for x in 0..fw {
                let s = 4 * (y * fw + x);
                if f.buffer[s + 3] != 0 {
                    let d = 3 * ((y + usize::from(f.top)) * w as usize + x + usize::from(f.left));
                    canvas[d..d + 3].copy_from_slice(&f.buffer[s..s + 3]);
                }
            }
        }
        frames.push(canvas.clone());
    }
    (w, frames)
}

#[test]
fn a_clip_frame_shows_each_controller_at_the_traces_angles_at_its_time() {
    let m = model(true);
    let geometry = AnkleGeometry::from_model(&m).unwrap();
    let (marker, _) = marker_at_rest(&m).unwrap();
    // The projection of a panel: the camera does not depend on the pose.
    let Some(mut probe) = panel(Arc::clone(&m), (240, 240), false) else {
        return;
    };
    let projection = probe.render(&pose(&geometry, 0.0, 0.0)).unwrap().projection;
    let dir = tempfile::tempdir().unwrap();
    let (scenario, trace) = scenario_and_trace(dir.path(), &geometry);
    let settings = ClipSettings {
        window_s: Some((0.0, 0.2)),
        slow_motion: 1.0,
        fps: 20.0,
        panel_px: (240, 240),
        ..ClipSettings::default()
    };
    let out = dir.path().join("clip.gif");
    let request = ClipRequest {
        scenario,
        event_s: 0.1,
        trace,
        out: out.clone(),
        model: model_path(),
        settings,
    };
    let prepared = prepare(request).unwrap();
    let times = prepared.times().to_vec();
    assert_eq!(times.len(), 5, "0, 0.05, .., 0.2 s");
    let report = render(prepared, &mut |_, _| {}).unwrap();
    let (w, frames) = decode(&out);
    assert_eq!((w, frames.len()), (report.size_px.0, 5));
    let top = overlay::title_px(240) + overlay::label_px(240);
    let view_of = |frame: &[u8], k: usize| -> Vec<u8> {
        let mut v = Vec::new();
        for y in top..top + 240 {
            let start = 3 * (y * w + k as u32 * 240) as usize;
            v.extend_from_slice(&frame[start..start + 3 * 240]);
        }
        v
    };
    for (f, &t) in times.iter().enumerate() {
        let s = ((t - 0.1) / 0.1).clamp(0.0, 1.0);
        for (k, q) in [Vector2::new(0.3 * s, 0.0), Vector2::new(0.0, -0.2 * s)]
            .iter()
            .enumerate()
        {
            let (x, y, _) = projection
                .project(&geometry.foot_point(marker, *q))
                .unwrap();
            let (px, py) = (k as u32 * 240 + x as u32, top + y as u32);
            let i = 3 * (py * w + px) as usize;
            let colour = [frames[f][i], frames[f][i + 1], frames[f][i + 2]];
            assert!(
                is_marker(colour),
                "frame {f} (t {t} s), panel {k}: {colour:?} at the marker"
            );
        }
    }
    // Frames 0 and 1 (t 0 and 0.05 s) show the same still state: the views are identical
    // (the labels' time differs); later frames moved.
    for k in 0..2 {
        assert_eq!(view_of(&frames[0], k), view_of(&frames[1], k), "panel {k}");
        assert_ne!(view_of(&frames[1], k), view_of(&frames[4], k), "panel {k}");
    }
    assert_ne!(frames[0], frames[1], "the time label changed");
}

#[test]
fn bad_requests_are_refused_before_anything_is_drawn() {
    let geometry = AnkleGeometry::from_model(&model(true)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (scenario, trace) = scenario_and_trace(dir.path(), &geometry);
    let out = dir.path().join("clip.gif");
    let attempt = |f: &dyn Fn(&mut ClipRequest)| {
        let mut request = ClipRequest {
            scenario: scenario.clone(),
            event_s: 0.1,
            trace: trace.clone(),
            out: out.clone(),
            model: model_path(),
            settings: ClipSettings::default(),
        };
        f(&mut request);
        prepare(request).unwrap_err().to_string()
    };
    let e = attempt(&|r| r.settings.window_s = Some((0.1, 5.0)));
    assert!(e.contains("window") && e.contains("0 .. 0.2 s"), "{e}");
    let e = attempt(&|r| r.settings.fps = 0.0);
    assert!(e.contains("fps"), "{e}");
    let e = attempt(&|r| r.settings.panel_px = (50_000, 50_000));
    assert!(e.contains("panel size") && e.contains("1920x1080"), "{e}");
    let e = attempt(&|r| r.settings.controllers = Some(vec!["mppi".into()]));
    assert!(e.contains("mppi") && e.contains("a, b"), "{e}");
    let e = attempt(&|r| r.trace = dir.path().join("none.csv"));
    assert!(e.contains("none.csv"), "{e}");
    assert!(!out.exists(), "nothing was written");
}
