//! The paper's colours and how a curve is stroked: [`LineStyle`] and its [`Marker`].

use super::RGBColor;

/// The proposed controller's colour (matplotlib's tab:blue).
pub const MPPI_BLUE: RGBColor = RGBColor(31, 119, 180);
/// The PD baseline's colour (tab:orange).
pub const PD_ORANGE: RGBColor = RGBColor(255, 127, 14);
/// Joint limits (tab:red).
pub const LIMIT_RED: RGBColor = RGBColor(214, 39, 40);
/// A third data colour (tab:green), e.g. a third horizon T in a scaling plot.
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
/// A fourth data colour (tab:purple).
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
/// Black, for desired trajectories and ground truth.
pub const BLACK: RGBColor = RGBColor(0, 0, 0);
/// Mid grey, for secondary annotations.
pub const GREY: RGBColor = RGBColor(110, 110, 110);

/// A marker drawn at every data point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// No marker (the default).
    #[default]
    None,
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A filled triangle, point up.
    Triangle,
}

/// How a series or reference line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineStyle {
    /// Stroke colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Width in pixels at an 800x500 panel (scaled with the panel); 0 draws markers only.
    pub width: u32,
    /// Marker at each data point.
    pub marker: Marker,
}

impl LineStyle {
    /// The proposed MPPI controller: solid blue.
    pub const MPPI: Self = Self::solid(MPPI_BLUE, 2);
    /// The PD baseline: solid orange.
    pub const PD: Self = Self::solid(PD_ORANGE, 2);
    /// The desired (commanded) joint position: black dashed.
    pub const DESIRED: Self = Self::dashed(BLACK, 2);
    /// A joint limit: red dashed.
    pub const JOINT_LIMIT: Self = Self::dashed(LIMIT_RED, 2);
    /// The start and end of an injected fault: grey dashed.
    pub const FAULT: Self = Self::dashed(GREY, 2);
    /// Ground truth (Fig. 3): solid black, drawn wider so the estimate on top stays visible.
    pub const TRUTH: Self = Self::solid(BLACK, 3);
    /// An estimate compared with the truth (Fig. 3): dashed blue.
    pub const ESTIMATE: Self = Self::dashed(MPPI_BLUE, 2);

    /// A solid line of `color` and `width` pixels.
    pub const fn solid(color: RGBColor, width: u32) -> Self {
        Self {
            color,
            dashed: false,
            width,
            marker: Marker::None,
        }
    }

    /// A dashed line of `color` and `width` pixels.
    pub const fn dashed(color: RGBColor, width: u32) -> Self {
        Self {
            color,
            dashed: true,
            width,
            marker: Marker::None,
        }
    }

    /// The same style with markers at the data points.
    pub const fn with_marker(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }
}
