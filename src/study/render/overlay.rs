//! What is drawn over the rendered views: the translucent red wedges where the joint limits
//! forbid the foot, each panel's label (controller, time, joint angles, a value past its
//! limit in red), and the clip's title.
//!
//! A wedge is the region a point of the sole would sweep past a limit, from the exact
//! kinematics ([`AnkleGeometry::foot_point`]) projected with the view's own camera: for pitch,
//! the toe on the camera's side of the sole, swept about the pitch axis from the limit to the
//! end of the joint's range (roll 0, fixed to the shank); for roll, the sole's edge on the
//! camera's side at the end that faces the camera, swept about the roll axis at the current pitch (the roll
//! axis pitches with the foot). Where the foot crosses a limit, it enters the red.

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtGeomBase;
use nalgebra::{Vector2, Vector3};
use plotters::prelude::*;

use super::RenderError;
use super::rig::Projection;
use crate::plant::kinematics::AnkleGeometry;
use crate::report::plot::embedded_font;

/// Forbidden joint intervals, rad: (pitch intervals, roll intervals), and what they are.
#[derive(Debug, Clone, PartialEq)]
pub struct Forbidden {
    /// Pitch intervals (low, high) the foot may not enter.
    pub pitch: Vec<(f64, f64)>,
    /// Roll intervals.
    pub roll: Vec<(f64, f64)>,
    /// The allowed box, (pitch, roll) x (lower, upper), for the labels.
    pub allowed: [[f64; 2]; 2],
}

/// How far past the joint's range a wedge reaches where the limit is the range itself, rad.
const PAST_RANGE: f64 = 0.25;

impl Forbidden {
    /// The scenario's limits (`lower`, `upper`), each up to the end of the joint's range; with
    /// no limits, the joint's range itself and `PAST_RANGE` beyond it.
    pub fn new(geometry: &AnkleGeometry, limits: Option<(Vector2<f64>, Vector2<f64>)>) -> Self {
        let range = geometry.joint_range;
        let mut out = [Vec::new(), Vec::new()];
        let mut allowed = range;
        for j in 0..2 {
            let (lo, hi) = limits.map_or((range[j][0], range[j][1]), |(l, u)| (l[j], u[j]));
            allowed[j] = [lo, hi];
            let end_hi = if hi < range[j][1] {
                range[j][1]
            } else {
                hi + PAST_RANGE
            };
            let end_lo = if lo > range[j][0] {
                range[j][0]
            } else {
                lo - PAST_RANGE
            };
            out[j].push((hi, end_hi));
            out[j].push((end_lo, lo));
        }
        let [pitch, roll] = out;
        Self {
            pitch,
            roll,
            allowed,
        }
    }

    /// Whether joint `j` at `value` is outside its allowed interval by more than the label
    /// shows (0.0005 rad: a value printed as the limit itself is not marked).
    pub fn outside(&self, j: usize, value: f64) -> bool {
        const SHOWN: f64 = 5e-4;
        value < self.allowed[j][0] - SHOWN || value > self.allowed[j][1] + SHOWN
    }
}

/// The sole's box in the foot frame at q = 0: centre and half sizes (geom `sole`).
#[derive(Debug, Clone, Copy)]
pub struct Sole {
    centre: Vector3<f64>,
    half: Vector3<f64>,
}

impl Sole {
    /// Reads the geom `sole`.
    ///
    /// # Errors
    /// A message if the model has no box named `sole`.
    pub fn from_model(model: &MjModel) -> Result<Self, String> {
        let id = model
            .name_to_id(MjtObjBase::mjOBJ_GEOM, "sole")
            .filter(|&id| model.geom_type()[id] == MjtGeomBase::mjGEOM_BOX)
            .ok_or("the model has no box geom named 'sole'")?;
        let mut data = MjData::new(model);
        data.forward();
        Ok(Self {
            centre: Vector3::from(data.geom_xpos()[id]),
            half: Vector3::from(model.geom_size()[id]),
        })
    }
}

/// The wedges' polygons in one view, px.
pub fn wedges(
    geometry: &AnkleGeometry,
    sole: &Sole,
    forbidden: &Forbidden,
    projection: &Projection,
    forward: Vector3<f64>,
    pitch_now: f64,
) -> Vec<Vec<(i32, i32)>> {
    const STEPS: usize = 16;
    // The side of the sole and the end of the foot that face the camera, just outside them.
    let side = if forward.y < 0.0 { 1.0 } else { -1.0 };
    let y_side = sole.centre.y + side * (sole.half.y + 0.002);
    let end = if forward.x > 0.0 { -1.0 } else { 1.0 };
    let x_end = sole.centre.x + end * (sole.half.x + 0.002);
    let px = |p: Vector3<f64>| {
        projection
            .project(&p)
            .map(|(x, y, _)| (x.round() as i32, y.round() as i32))
    };
    let fan = |apex: Vector3<f64>, arc: &dyn Fn(f64) -> Vector3<f64>, (a, b): (f64, f64)| {
        let mut poly = vec![px(apex)?];
        for k in 0..=STEPS {
            poly.push(px(arc(a + (b - a) * k as f64 / STEPS as f64))?);
        }
        Some(poly)
    };
    let mut out = Vec::new();
    let axis_point = |x: f64, y: f64| Vector3::new(x, y, geometry.pitch_anchor.z);
    // A little beyond the toe, so the wedge shows past the foot.
    let toe = Vector3::new(
        1.2 * (sole.centre.x + sole.half.x),
        y_side,
        1.2 * sole.centre.z,
    );
    for &interval in &forbidden.pitch {
        let arc = |p: f64| geometry.foot_point(toe, Vector2::new(p, 0.0));
        out.extend(fan(
            axis_point(geometry.pitch_anchor.x, y_side),
            &arc,
            interval,
        ));
    }
    // Roll: the sole's edge on the camera's side, at the end facing the camera.
    let corner = Vector3::new(x_end, y_side - side * 0.002, sole.centre.z);
    let apex = geometry.foot_point(
        axis_point(x_end, geometry.roll_anchor.y),
        Vector2::new(pitch_now, 0.0),
    );
    for &interval in &forbidden.roll {
        let arc = |r: f64| geometry.foot_point(corner, Vector2::new(pitch_now, r));
        out.extend(fan(apex, &arc, interval));
    }
    out
}

/// The fill of a wedge and the colour of a value past its limit.
pub const LIMIT_RED: RGBColor = RGBColor(205, 30, 30);

fn font_error(e: impl std::fmt::Display) -> RenderError {
    RenderError::Draw(format!("drawing the labels: {e}"))
}

/// One panel's label: the controller's name and the time on the first line, the joint angles
/// on the second, an angle past its limit in red.
#[derive(Debug, Clone)]
pub struct Label<'a> {
    /// The controller's name.
    pub name: &'a str,
    /// The run's time, s.
    pub t: f64,
    /// Joint angles (pitch, roll), rad.
    pub q: Vector2<f64>,
    /// Whether each is past its limit.
    pub outside: [bool; 2],
}

/// The label strip's height for a panel `width` px wide.
pub fn label_px(width: u32) -> u32 {
    (46.0 * scale(width)).round() as u32
}

/// The title strip's height.
pub fn title_px(width: u32) -> u32 {
    (30.0 * scale(width)).round() as u32
}

fn scale(width: u32) -> f64 {
    (f64::from(width) / 320.0).clamp(0.6, 2.5)
}

/// Draws one panel into `buf` (RGB, `width` x (label + view) px): the view below the label
/// strip, the wedges over it, the label.
///
/// # Errors
/// [`RenderError::Draw`] if the text cannot be drawn.
pub fn draw_panel(
    buf: &mut [u8],
    width: u32,
    view_rgb: &[u8],
    view_height: u32,
    wedges: &[Vec<(i32, i32)>],
    label: &Label<'_>,
) -> Result<(), RenderError> {
    let strip = label_px(width);
    let row = 3 * width as usize;
    buf[..strip as usize * row].fill(255);
    buf[strip as usize * row..].copy_from_slice(view_rgb);
    let s = scale(width);
    let root = BitMapBackend::with_buffer(buf, (width, strip + view_height)).into_drawing_area();
    let fill = RGBAColor(LIMIT_RED.0, LIMIT_RED.1, LIMIT_RED.2, 0.33);
    let edge = RGBAColor(LIMIT_RED.0, LIMIT_RED.1, LIMIT_RED.2, 0.85);
    let shift = |p: &(i32, i32)| (p.0, p.1 + strip as i32);
    for poly in wedges {
        let points: Vec<(i32, i32)> = poly.iter().map(shift).collect();
        root.draw(&Polygon::new(points.clone(), fill.filled()))
            .map_err(font_error)?;
        // The limit itself: the wedge's first ray, drawn solid.
        root.draw(&PathElement::new(
            vec![points[0], points[1]],
            edge.stroke_width(1),
        ))
        .map_err(font_error)?;
    }
    let big = embedded_font(17.0 * s).map_err(font_error)?;
    let small = embedded_font(14.0 * s).map_err(font_error)?;
    let pad = (6.0 * s) as i32;
    let black = RGBColor(20, 20, 24);
    root.draw_text(
        label.name,
        &big.clone().color(&black),
        (pad, (3.0 * s) as i32),
    )
    .map_err(font_error)?;
    let time = format!("t = {:.3} s", label.t);
    let (tw, _) = root
        .estimate_text_size(&time, &small.clone().into())
        .map_err(font_error)?;
    root.draw_text(
        &time,
        &small.clone().color(&black),
        (width as i32 - pad - tw as i32, (6.0 * s) as i32),
    )
    .map_err(font_error)?;
    let mut x = pad;
    let y = (25.0 * s) as i32;
    for (j, name) in ["pitch", "roll"].iter().enumerate() {
        // No "-0.000": a value that prints as zero is zero.
        let value = if label.q[j].abs() < 5e-4 {
            0.0
        } else {
            label.q[j]
        };
        let text = format!("{name} {value:+.3} rad");
        let colour = if label.outside[j] { LIMIT_RED } else { black };
        root.draw_text(&text, &small.clone().color(&colour), (x, y))
            .map_err(font_error)?;
        let (w, _) = root
            .estimate_text_size(&text, &small.clone().into())
            .map_err(font_error)?;
        x += w as i32 + (14.0 * s) as i32;
    }
    root.present().map_err(font_error)?;
    Ok(())
}

/// Draws the clip's title into the strip `buf` (RGB, `width` x `height`).
///
/// # Errors
/// [`RenderError::Draw`] if the text cannot be drawn.
pub fn draw_title(
    buf: &mut [u8],
    (width, height): (u32, u32),
    text: &str,
    panel_width: u32,
) -> Result<(), RenderError> {
    buf.fill(255);
    let s = scale(panel_width);
    let root = BitMapBackend::with_buffer(buf, (width, height)).into_drawing_area();
    let font = embedded_font(15.0 * s).map_err(font_error)?;
    root.draw_text(
        text,
        &font.color(&RGBColor(20, 20, 24)),
        ((6.0 * s) as i32, (7.0 * s) as i32),
    )
    .map_err(font_error)?;
    root.present().map_err(font_error)?;
    Ok(())
}
