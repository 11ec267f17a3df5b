//! [`PlotError`]: why a figure could not be rendered or written.

use crate::report::output::OutputError;

/// A figure could not be rendered or written. Panels are counted from 0.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure has no panels.
    #[error("the figure has no panels")]
    NoPanels,
    /// `columns` is 0.
    #[error("the figure needs at least one column")]
    NoColumns,
    /// The panel size is below 240x160 or above 4000x4000 pixels.
    #[error("panel size {width}x{height} px is outside 240x160 ..= 4000x4000")]
    PanelSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// The whole figure would exceed 25 megapixels (its canvas is drawn at four times that).
    #[error("the figure would be {width}x{height} px, over 25 megapixels")]
    FigureTooLarge {
        /// Figure width.
        width: u32,
        /// Figure height.
        height: u32,
    },
    /// A series has different numbers of x and y values.
    #[error("panel {panel}: series '{series}' has {x_len} x values but {y_len} y values")]
    LengthMismatch {
        /// Panel index.
        panel: usize,
        /// Series label.
        series: String,
        /// Number of x values.
        x_len: usize,
        /// Number of y values.
        y_len: usize,
    },
    /// A band's opacity is not in (0, 1].
    #[error("panel {panel}: band '{band}' has opacity {alpha}, not in (0, 1]")]
    BandOpacity {
        /// Panel index.
        panel: usize,
        /// Band label.
        band: String,
        /// The opacity given.
        alpha: f64,
    },
    /// A fixed range (axis or zoom) is empty, reversed, non-finite or not positive on a log axis.
    #[error("panel {panel}: {what} range ({lo}, {hi}) {reason}")]
    InvalidRange {
        /// Panel index.
        panel: usize,
        /// Which range ("x", "y", "zoom x", "zoom y").
        what: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A histogram with zero bins.
    #[error("panel {panel}: a histogram needs at least one bin")]
    NoBins {
        /// Panel index.
        panel: usize,
    },
    /// Heatmap values do not match its labels.
    #[error(
        "panel {panel}: heatmap row {row} has {got} values, expected {expected} (rows: {rows} values, {labels} labels)"
    )]
    HeatmapShape {
        /// Panel index.
        panel: usize,
        /// The first mismatching row (or the row count, when the rows themselves mismatch).
        row: usize,
        /// Values in that row.
        got: usize,
        /// Column labels.
        expected: usize,
        /// Number of value rows.
        rows: usize,
        /// Number of row labels.
        labels: usize,
    },
    /// The embedded font could not be registered (a corrupt asset).
    #[error("the embedded font assets/fonts/DejaVuSans.ttf could not be loaded")]
    Font,
    /// Writing the PNG failed; the old file, if any, is untouched.
    #[error(transparent)]
    Output(#[from] OutputError),
}
