//! The frame loop: each frame's time, every controller's pose, its view, wedges and label,
//! the panels on one canvas, the canvas into the GIF.

use std::time::Instant;

use nalgebra::Vector3;

use super::encode::GifBuilder;
use super::overlay::{self, Forbidden, Label, Sole};
use super::panel::Panel;
use super::{ClipReport, Prepared, RenderError};
use crate::report::output::write_atomic;

/// The camera's viewing direction for an orbit at `azimuth`, `elevation` (degrees), as
/// MuJoCo's free camera has it.
pub(super) fn forward(azimuth_deg: f64, elevation_deg: f64) -> Vector3<f64> {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

/// Renders every frame of `p` and writes the GIF.
pub(super) fn render(
    p: Prepared,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ClipReport, RenderError> {
    let start = Instant::now();
    let s = &p.request.settings;
    let model = p.plant.model_arc();
    let geometry = p
        .plant
        .geometry()
        .map_err(|e| RenderError::Model(e.to_string()))?;
    let sole = Sole::from_model(&model).map_err(RenderError::Model)?;
    let limits = p.request.scenario.limits.map(|l| (l.lower(), l.upper()));
    let forbidden = Forbidden::new(&geometry, limits);
    let look = forward(s.camera.azimuth_deg, s.camera.elevation_deg);
    let mut panel = Panel::for_robot(model, p.plant.names(), s.panel_px, &s.camera, false)?;

    let (pw, ph) = s.panel_px;
    let (w, h) = p.size;
    let strip = overlay::label_px(pw);
    let title_h = overlay::title_px(pw);
    let cols = s.columns_for(p.panels.len());
    let title = format!(
        "{}: {:.0}x slow motion; red: where the joint limits forbid the foot",
        p.request.scenario.name, s.slow_motion
    );
    let mut title_buf = vec![0u8; (w * title_h * 3) as usize];
    overlay::draw_title(&mut title_buf, (w, title_h), &title, pw)?;

    let mut render_seconds = 0.0;
    let mut tile = vec![0u8; (pw * (strip + ph) * 3) as usize];
    let mut compose = |t: f64| -> Result<Vec<u8>, RenderError> {
        let mut canvas = vec![255u8; (w * h * 3) as usize];
        canvas[..title_buf.len()].copy_from_slice(&title_buf);
        for (k, (_, label)) in p.panels.iter().enumerate() {
            let pose = p.poses.pose(k, t);
            let drawn = Instant::now();
            let view = panel.render(&pose)?;
            render_seconds += drawn.elapsed().as_secs_f64();
            let polys = overlay::wedges(
                &geometry,
                &sole,
                &forbidden,
                &view.projection,
                look,
                pose.q[0],
            );
            let text = Label {
                name: label,
                t,
                q: pose.q,
                outside: [
                    forbidden.outside(0, pose.q[0]),
                    forbidden.outside(1, pose.q[1]),
                ],
            };
            overlay::draw_panel(&mut tile, pw, &view.rgb, ph, &polys, &text)?;
            let (x0, y0) = (
                (k % cols) as u32 * pw,
                title_h + (k / cols) as u32 * (strip + ph),
            );
            let row = (pw * 3) as usize;
            for y in 0..(strip + ph) {
                let d = (((y0 + y) * w + x0) * 3) as usize;
                canvas[d..d + row].copy_from_slice(&tile[y as usize * row..(y as usize + 1) * row]);
            }
        }
        Ok(canvas)
    };
    // The palette from the first and the last frame (the still start and the end pose);
    // then the frames are drawn and encoded one at a time.
    let times = &p.times;
    let first = compose(times[0])?;
    let last = compose(times[times.len() - 1])?;
    let mut gif = GifBuilder::new((w, h), s.fps, &[&first, &last])?;
    gif.push(&first)?;
    progress(1, times.len());
    for (f, &t) in times.iter().enumerate().skip(1) {
        if f + 1 == times.len() {
            gif.push(&last)?;
        } else {
            gif.push(&compose(t)?)?;
        }
        progress(f + 1, times.len());
    }
    let bytes = gif.finish()?;
    write_atomic(&p.request.out, &bytes)?;
    Ok(ClipReport {
        out: p.request.out.clone(),
        window_s: p.window,
        frames: p.times.len(),
        size_px: (w, h),
        bytes: bytes.len(),
        seconds: start.elapsed().as_secs_f64(),
        render_seconds,
    })
}
