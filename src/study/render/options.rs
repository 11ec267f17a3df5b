//! What a clip shows and how: its time window, slow motion, frame rate, panel size and camera,
//! checked in one place before any work starts.

use super::RenderError;

/// Where the free camera looks from: MuJoCo's orbit (azimuth, elevation, distance) about a
/// look-at point, in the shank frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSettings {
    /// Azimuth of the viewing direction, degrees (MuJoCo's convention: 0 looks along +x, 90
    /// along +y). Default -60: from behind and to the left, so that the rods, the cranks and
    /// the foot's left side face the camera.
    pub azimuth_deg: f64,
    /// Elevation, degrees (negative looks down). Default -15.
    pub elevation_deg: f64,
    /// Distance from the look-at point, m. Default 0.56.
    pub distance_m: f64,
    /// The look-at point, m. Default (0.03, 0, 0.04): above the ankle centre, so that foot and cranks are in view.
    pub lookat_m: [f64; 3],
}

impl Default for CameraSettings {
    fn default() -> Self {
        Self {
            azimuth_deg: -60.0,
            elevation_deg: -15.0,
            distance_m: 0.56,
            lookat_m: [0.03, 0.0, 0.04],
        }
    }
}

/// Largest number of frames of one clip (2 minutes at 30 fps).
pub const MAX_FRAMES: usize = 3600;
/// Smallest panel side, px: below it the labels do not fit.
pub const MIN_PANEL_PX: u32 = 160;
/// Largest width or height of the whole clip, px.
pub const MAX_CLIP_PX: u32 = 4096;

/// The settings of a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipSettings {
    /// The time window of the run to show, s; `None`: the reference's event and the second
    /// after it (clipped to the run's end).
    pub window_s: Option<(f64, f64)>,
    /// Slow motion: the clip plays `slow_motion` times slower than real time. Default 4 (a
    /// step settles in about 0.1 s; at 4x a second of the run plays in 4 s).
    pub slow_motion: f64,
    /// Frames per second of the clip. Default 30.
    pub fps: f64,
    /// Size of one controller's panel (the 3D view, without its label strip), px. Default
    /// 320 x 320.
    pub panel_px: (u32, u32),
    /// Panels per row; `None`: three (or fewer, with fewer controllers).
    pub columns: Option<usize>,
    /// The camera.
    pub camera: CameraSettings,
    /// The controllers to show, by name, in this order; `None`: every controller of the
    /// scenario.
    pub controllers: Option<Vec<String>>,
}

impl Default for ClipSettings {
    fn default() -> Self {
        Self {
            window_s: None,
            slow_motion: 4.0,
            fps: 30.0,
            panel_px: (320, 320),
            columns: None,
            camera: CameraSettings::default(),
            controllers: None,
        }
    }
}

fn invalid(what: &'static str, value: impl std::fmt::Display, rule: String) -> RenderError {
    RenderError::Invalid {
        what,
        value: value.to_string(),
        rule,
    }
}

impl ClipSettings {
    /// Checks every setting that does not need the trace: the rates, the sizes (against the
    /// model's offscreen buffer, `offwidth` x `offheight`), the camera.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] naming the setting, its value and the rule.
    pub fn validate(&self, offscreen_px: (u32, u32)) -> Result<(), RenderError> {
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= 60.0) {
            return Err(invalid(
                "fps",
                self.fps,
                "must be 1 to 60 frames per second".into(),
            ));
        }
        if !(self.slow_motion.is_finite() && (0.1..=100.0).contains(&self.slow_motion)) {
            return Err(invalid(
                "slow motion",
                self.slow_motion,
                "must be 0.1 to 100 (1 is real time)".into(),
            ));
        }
        let (w, h) = self.panel_px;
        let (ow, oh) = offscreen_px;
        if w < MIN_PANEL_PX || h < MIN_PANEL_PX || w > ow || h > oh {
            return Err(invalid(
                "panel size",
                format!("{w}x{h}"),
                format!(
                    "must be {MIN_PANEL_PX}x{MIN_PANEL_PX} to {ow}x{oh} px (the model's \
                     offscreen buffer, <visual><global offwidth offheight>)"
                ),
            ));
        }
        if self.columns == Some(0) {
            return Err(invalid("columns", 0, "must be at least 1".into()));
        }
        let c = &self.camera;
        let finite = c.azimuth_deg.is_finite()
            && c.elevation_deg.is_finite()
            && c.lookat_m.iter().all(|x| x.is_finite());
        if !finite || !(-90.0..=90.0).contains(&c.elevation_deg) {
            return Err(invalid(
                "camera",
                format!(
                    "azimuth {} elevation {} look-at {:?}",
                    c.azimuth_deg, c.elevation_deg, c.lookat_m
                ),
                "angles must be finite and the elevation -90 to 90 degrees".into(),
            ));
        }
        if !(c.distance_m.is_finite() && (0.05..=10.0).contains(&c.distance_m)) {
            return Err(invalid(
                "camera distance",
                c.distance_m,
                "must be 0.05 to 10 m".into(),
            ));
        }
        Ok(())
    }

    /// The window to show, checked against the run: `[t0, t1]` inside `[0, end_s]`, `t1 > t0`;
    /// the default is `[event, min(event + 1, end)]`.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] for a window outside the run or empty.
    pub fn window(&self, event_s: f64, end_s: f64) -> Result<(f64, f64), RenderError> {
        let (t0, t1) = self
            .window_s
            .unwrap_or((event_s.min(end_s), (event_s + 1.0).min(end_s)));
        let ok = t0.is_finite() && t1.is_finite() && t0 >= 0.0 && t1 <= end_s + 1e-9 && t1 > t0;
        if !ok {
            return Err(invalid(
                "window",
                format!("{t0} .. {t1} s"),
                format!("must lie inside the run, 0 .. {end_s} s, and end after it starts"),
            ));
        }
        Ok((t0, t1))
    }

    /// The run's time shown by each frame of `window`: `t0 + k / (fps * slow_motion)`.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] if the clip would have more than [`MAX_FRAMES`] frames.
    pub fn frame_times(&self, (t0, t1): (f64, f64)) -> Result<Vec<f64>, RenderError> {
        let step = 1.0 / (self.fps * self.slow_motion);
        let n = ((t1 - t0) / step + 1e-9).floor() as usize + 1;
        if n > MAX_FRAMES {
            return Err(invalid(
                "window",
                format!(
                    "{t0} .. {t1} s at {}x slow motion and {} fps",
                    self.slow_motion, self.fps
                ),
                format!("gives {n} frames; at most {MAX_FRAMES}: shorten it or lower the rates"),
            ));
        }
        Ok((0..n).map(|k| t0 + k as f64 * step).collect())
    }

    /// The panels per row for `panels` controllers.
    pub fn columns_for(&self, panels: usize) -> usize {
        self.columns.unwrap_or(3).min(panels).max(1)
    }

    /// The whole clip's size for `panels` controllers with `label_px` of label strip above
    /// each panel and `title_px` above all.
    ///
    /// # Errors
    /// [`RenderError::Invalid`] if it exceeds [`MAX_CLIP_PX`] either way.
    pub fn clip_px(
        &self,
        panels: usize,
        label_px: u32,
        title_px: u32,
    ) -> Result<(u32, u32), RenderError> {
        let cols = self.columns_for(panels);
        let rows = panels.div_ceil(cols);
        let w = cols as u64 * u64::from(self.panel_px.0);
        let h = u64::from(title_px) + rows as u64 * u64::from(self.panel_px.1 + label_px);
        if w > u64::from(MAX_CLIP_PX) || h > u64::from(MAX_CLIP_PX) {
            return Err(invalid(
                "clip size",
                format!("{w}x{h}"),
                format!(
                    "must be at most {MAX_CLIP_PX} px either way: fewer columns, smaller panels \
                     or fewer --controllers"
                ),
            ));
        }
        Ok((w as u32, h as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_refused_naming_the_setting() {
        let off = (1920, 1080);
        assert!(ClipSettings::default().validate(off).is_ok());
        let with = |f: &dyn Fn(&mut ClipSettings)| {
            let mut s = ClipSettings::default();
            f(&mut s);
            s.validate(off).unwrap_err().to_string()
        };
        assert!(with(&|s| s.fps = 0.0).contains("fps"));
        assert!(with(&|s| s.fps = f64::NAN).contains("fps"));
        assert!(with(&|s| s.slow_motion = 0.0).contains("slow motion"));
        assert!(with(&|s| s.panel_px = (100_000, 320)).contains("panel size"));
        assert!(with(&|s| s.panel_px = (10, 10)).contains("panel size"));
        assert!(with(&|s| s.columns = Some(0)).contains("columns"));
        assert!(with(&|s| s.camera.distance_m = -1.0).contains("camera distance"));
        assert!(with(&|s| s.camera.elevation_deg = 120.0).contains("camera"));
    }

    #[test]
    fn the_window_defaults_to_the_event_and_the_second_after_and_must_lie_in_the_run() {
        let s = ClipSettings::default();
        assert_eq!(s.window(8.0, 10.0).unwrap(), (8.0, 9.0));
        assert_eq!(s.window(9.5, 10.0).unwrap(), (9.5, 10.0));
        let outside = ClipSettings {
            window_s: Some((9.0, 12.0)),
            ..ClipSettings::default()
        };
        assert!(
            outside
                .window(8.0, 10.0)
                .unwrap_err()
                .to_string()
                .contains("0 .. 10 s")
        );
        let empty = ClipSettings {
            window_s: Some((9.0, 9.0)),
            ..ClipSettings::default()
        };
        assert!(empty.window(8.0, 10.0).is_err());
    }

    #[test]
    fn frames_step_by_one_over_fps_times_slow_motion_and_are_bounded() {
        let s = ClipSettings {
            fps: 30.0,
            slow_motion: 1.0,
            ..ClipSettings::default()
        };
        let t = s.frame_times((8.0, 10.0)).unwrap();
        assert_eq!(t.len(), 61, "2 s at 30 fps, both ends");
        assert!((t[1] - t[0] - 1.0 / 30.0).abs() < 1e-12);
        assert!((t[60] - 10.0).abs() < 1e-9);
        let long = ClipSettings {
            slow_motion: 100.0,
            ..s
        };
        assert!(
            long.frame_times((0.0, 10.0))
                .unwrap_err()
                .to_string()
                .contains("frames")
        );
    }
}
