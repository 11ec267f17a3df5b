//! The labelled diagram of the mechanism, drawn from the compiled model's geometry.

use std::path::Path;

use crate::report::plot::{Figure, LineStyle, Panel, Series};

use super::save;

/// One labelled polyline of the mechanism diagram, projected on (axis `ax`, z).
fn seg(
    series: &mut Vec<Series>,
    ax: usize,
    label: String,
    pts: Vec<nalgebra::Vector3<f64>>,
    color: crate::report::plot::RGBColor,
    dashed: bool,
) {
    let style = if dashed {
        LineStyle::dashed(color, 3)
    } else {
        LineStyle::solid(color, 4)
    };
    let label = if dashed { String::new() } else { label };
    series.push(Series::new(
        label,
        pts.iter().map(|p| p[ax]).collect(),
        pts.iter().map(|p| p[2]).collect(),
        style,
    ));
}

/// A labelled diagram of the mechanism, drawn from the compiled model's geometry: side view
/// (x-z) and rear view (y-z), at rest (solid) and at pitch 0.3, roll 0.2 rad (dashed).
///
/// # Errors
/// If a leg's pose cannot be assembled (it always can at these angles).
pub fn mechanism_figure(
    geometry: &crate::plant::kinematics::AnkleGeometry,
    foot_boxes: &[([f64; 3], [f64; 3])],
    model_file: &str,
) -> Result<Figure, crate::plant::kinematics::KinematicsError> {
    use crate::report::plot::{BLACK, GREEN, GREY, LIMIT_RED, MPPI_BLUE, PD_ORANGE};
    use nalgebra::{Vector2, Vector3};
    let poses = [
        (Vector2::new(0.0, 0.0), false),
        (Vector2::new(0.3, 0.2), true),
    ];
    let mut panels = Vec::new();
    for (view, (ax, ax_label), letter) in [
        ("side view", (0usize, "x (forward) [m]"), 'a'),
        ("rear view", (1usize, "y (left) [m]"), 'b'),
    ] {
        let mut series = Vec::new();
        seg(
            &mut series,
            ax,
            "shank".into(),
            vec![Vector3::new(0.0, 0.0, 0.03), Vector3::new(0.0, 0.0, 0.32)],
            GREY,
            false,
        );
        for (q, dashed) in poses {
            let psi = geometry.inverse(q)?;
            for (i, (name, color)) in [("left", MPPI_BLUE), ("right", PD_ORANGE)]
                .into_iter()
                .enumerate()
            {
                let leg = &geometry.legs[i];
                let tip = geometry.crank_tip(i, psi[i]);
                let ball = geometry.foot_ball(i, q);
                seg(
                    &mut series,
                    ax,
                    format!("{name} crank (motor_{name})"),
                    vec![leg.pivot, tip],
                    color,
                    dashed,
                );
                seg(
                    &mut series,
                    ax,
                    format!("{name} rod"),
                    vec![tip, ball],
                    BLACK,
                    dashed,
                );
            }
            // The foot's boxes (sole, bracket) in this view: their corners at this pose.
            for (b, &(centre, half)) in foot_boxes.iter().enumerate() {
                let (centre, half) = (Vector3::from(centre), Vector3::from(half));
                let corners: Vec<Vector3<f64>> = [
                    (-1.0, -1.0),
                    (1.0, -1.0),
                    (1.0, 1.0),
                    (-1.0, 1.0),
                    (-1.0, -1.0),
                ]
                .iter()
                .map(|&(u, v)| {
                    let mut d = Vector3::zeros();
                    d[ax] = u * half[ax];
                    d[2] = v * half[2];
                    geometry.foot_point(centre + d, q)
                })
                .collect();
                let label = if b == 0 { "foot" } else { "" };
                seg(&mut series, ax, label.into(), corners, GREEN, dashed);
            }
            let balls: Vec<Vector3<f64>> = (0..2).map(|i| geometry.foot_ball(i, q)).collect();
            if !dashed {
                series.push(Series::new(
                    "ball joints on the foot",
                    balls.iter().map(|p| p[ax]).collect(),
                    balls.iter().map(|p| p[2]).collect(),
                    LineStyle::solid(BLACK, 0).with_marker(crate::report::plot::Marker::Square),
                ));
            }
        }
        let pivots: Vec<Vector3<f64>> = geometry.legs.iter().map(|l| l.pivot).collect();
        series.push(Series::new(
            "motor axes",
            pivots.iter().map(|p| p[ax]).collect(),
            pivots.iter().map(|p| p[2]).collect(),
            LineStyle::solid(GREY, 0).with_marker(crate::report::plot::Marker::Circle),
        ));
        seg(
            &mut series,
            ax,
            "ankle centre O (pitch and roll axes)".into(),
            vec![geometry.pitch_anchor, geometry.pitch_anchor],
            LIMIT_RED,
            false,
        );
        if let Some(last) = series.last_mut() {
            last.style =
                LineStyle::solid(LIMIT_RED, 0).with_marker(crate::report::plot::Marker::Circle);
        }
        panels.push(
            Panel::lines(series)
                .title(format!(
                    "({letter}) {view}: at rest (solid), pitch 0.3 and roll 0.2 rad (dashed)"
                ))
                .x_label(ax_label)
                .y_label("z (up) [m]")
                .x_range((-0.16, 0.16))
                .y_range((-0.12, 0.33)),
        );
    }
    Ok(Figure::new(panels)
        .columns(2)
        .panel_size((800, 900))
        .title(format!(
            "The parallel ankle of {model_file}, drawn from the compiled model"
        )))
}

/// Draws [`mechanism_figure`] for a plant's model into `path`.
///
/// # Errors
/// If the model lacks the `sole` geom or the ankle's joints, or the file cannot be written.
pub fn save_mechanism(plant: &crate::plant::Plant, path: &Path) -> anyhow::Result<()> {
    let model = plant.model();
    let geometry = plant.geometry()?;
    let mut boxes = Vec::new();
    for name in ["sole", "ankle_bracket"] {
        let id = model
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, name)
            .ok_or_else(|| anyhow::anyhow!("the model has no geom named '{name}'"))?;
        boxes.push((model.geom_pos()[id], model.geom_size()[id]));
    }
    // Today's ankle is named as its committed figure always named it, wherever it was loaded
    // from; another robot by its model file.
    let manifest = plant.manifest();
    let model_file = if manifest.is_default() {
        crate::plant::DEFAULT_MODEL.to_string()
    } else {
        manifest.model.display().to_string()
    };
    let fig = mechanism_figure(&geometry, &boxes, &model_file)?;
    save(&fig, path)?;
    Ok(())
}
