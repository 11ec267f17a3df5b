//! The checks of a figure's data before anything is drawn.

use super::error::PlotError;
use super::figure::{Figure, Panel, PanelKind};

pub(super) fn validate(fig: &Figure) -> Result<(), PlotError> {
    if fig.panels.is_empty() {
        return Err(PlotError::NoPanels);
    }
    if fig.columns == 0 {
        return Err(PlotError::NoColumns);
    }
    let (width, height) = fig.panel_size;
    if !(240..=4000).contains(&width) || !(160..=4000).contains(&height) {
        return Err(PlotError::PanelSize { width, height });
    }
    let (width, height) = fig.pixel_size();
    if u64::from(width) * u64::from(height) > 25_000_000 {
        return Err(PlotError::FigureTooLarge { width, height });
    }
    for (i, panel) in fig.panels.iter().enumerate() {
        validate_panel(i, panel)?;
    }
    Ok(())
}

pub(super) fn validate_panel(panel_index: usize, panel: &Panel) -> Result<(), PlotError> {
    let check = |what, range: Option<(f64, f64)>, log: bool| match range {
        Some((lo, hi)) => {
            let reason = if !(lo.is_finite() && hi.is_finite()) {
                Some("is not finite")
            } else if lo >= hi {
                Some("is empty or reversed")
            } else if log && lo <= 0.0 {
                Some("is not positive on a log axis")
            } else {
                None
            };
            match reason {
                Some(reason) => Err(PlotError::InvalidRange {
                    panel: panel_index,
                    what,
                    lo,
                    hi,
                    reason,
                }),
                None => Ok(()),
            }
        }
        None => Ok(()),
    };
    check("x", panel.x_range, panel.log_x)?;
    check("y", panel.y_range, panel.log_y)?;
    if let Some(zoom) = &panel.zoom {
        check("zoom x", Some(zoom.x_range), panel.log_x)?;
        check("zoom y", zoom.y_range, panel.log_y)?;
    }
    match &panel.kind {
        PanelKind::Lines { series } => {
            for s in series {
                if s.x.len() != s.y.len() {
                    return Err(PlotError::LengthMismatch {
                        panel: panel_index,
                        series: s.label.clone(),
                        x_len: s.x.len(),
                        y_len: s.y.len(),
                    });
                }
            }
            for b in &panel.bands {
                if let Some(y_len) = [b.lo.len(), b.hi.len()]
                    .into_iter()
                    .find(|&n| n != b.x.len())
                {
                    return Err(PlotError::LengthMismatch {
                        panel: panel_index,
                        series: format!("band '{}'", b.label),
                        x_len: b.x.len(),
                        y_len,
                    });
                }
                if !(b.alpha > 0.0 && b.alpha <= 1.0) {
                    return Err(PlotError::BandOpacity {
                        panel: panel_index,
                        band: b.label.clone(),
                        alpha: b.alpha,
                    });
                }
            }
        }
        PanelKind::Histogram { bins, .. } => {
            if *bins == 0 {
                return Err(PlotError::NoBins { panel: panel_index });
            }
        }
        PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            ..
        } => {
            let shape_error = |row, got| PlotError::HeatmapShape {
                panel: panel_index,
                row,
                got,
                expected: x_labels.len(),
                rows: values.len(),
                labels: y_labels.len(),
            };
            if values.len() != y_labels.len() {
                return Err(shape_error(values.len(), 0));
            }
            if let Some((row, r)) = values
                .iter()
                .enumerate()
                .find(|(_, r)| r.len() != x_labels.len())
            {
                return Err(shape_error(row, r.len()));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::testutil::lines_panel;
    use crate::report::plot::{LineStyle, Series, Zoom, render_rgb};

    #[test]
    fn invalid_data_are_errors() {
        let bad_len = Panel::lines(vec![Series::new(
            "s",
            vec![1.0, 2.0],
            vec![1.0],
            LineStyle::MPPI,
        )]);
        assert!(matches!(
            render_rgb(&Figure::new(vec![bad_len])),
            Err(PlotError::LengthMismatch {
                x_len: 2,
                y_len: 1,
                ..
            })
        ));
        for panel in [
            lines_panel().x_range((1.0, 1.0)),
            lines_panel().y_range((0.0, f64::NAN)),
            lines_panel().x_range((0.0, 10.0)).log_x(),
            lines_panel().zoom(Zoom::new((3.0, 2.0))),
        ] {
            let err = render_rgb(&Figure::new(vec![panel])).unwrap_err();
            assert!(matches!(err, PlotError::InvalidRange { .. }), "{err}");
        }
        assert!(matches!(
            render_rgb(&Figure::new(vec![])),
            Err(PlotError::NoPanels)
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![lines_panel()]).columns(0)),
            Err(PlotError::NoColumns)
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![lines_panel()]).panel_size((10, 10))),
            Err(PlotError::PanelSize { .. })
        ));
        let many = Figure::new(vec![lines_panel(); 64]).panel_size((4000, 4000));
        assert!(matches!(
            render_rgb(&many),
            Err(PlotError::FigureTooLarge { .. })
        ));
        assert!(matches!(
            render_rgb(&Figure::new(vec![Panel::histogram(vec![1.0], 0)])),
            Err(PlotError::NoBins { .. })
        ));
        let ragged = Panel::heatmap(
            vec!["a".into(), "b".into()],
            vec!["r".into()],
            vec![vec![1.0]],
            "",
        );
        assert!(matches!(
            render_rgb(&Figure::new(vec![ragged])),
            Err(PlotError::HeatmapShape {
                row: 0,
                got: 1,
                expected: 2,
                ..
            })
        ));
    }
}
