//! One view of the ankle in a pose, drawn by MuJoCo's own renderer offscreen (`mujoco-rs`'
//! `MjRenderer`: an EGL pbuffer context, Mesa's software rasteriser where there is no GPU).

use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;

use super::RenderError;
use super::options::CameraSettings;
use super::rig::{Projection, Rig};
use super::trace::Pose;
use crate::plant::RobotNames;

/// A rendered view: RGB rows top to bottom, the depth along the view axis (m) where asked
/// for, and the camera that drew it.
#[derive(Debug, Clone)]
pub struct View {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// RGB, 3 bytes per pixel, rows from the top.
    pub rgb: Vec<u8>,
    /// Depth per pixel, m (only from a [`Panel`] built with depth).
    pub depth: Option<Vec<f32>>,
    /// The camera, to project world points into this picture.
    pub projection: Projection,
}

impl View {
    /// The colour of pixel (column `x`, row `y`).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// An offscreen renderer of the ankle model with its own `MjData`, posed from a trace.
pub struct Panel {
    renderer: MjRenderer,
    data: MjData<Arc<MjModel>>,
    rig: Rig,
    width: u32,
    height: u32,
}

impl std::fmt::Debug for Panel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Panel")
            .field("width", &self.width)
            .field("height", &self.height)
            .finish()
    }
}

impl Panel {
    /// Opens the offscreen context and the scene for `model`, `width` x `height` px (at most
    /// the model's `offwidth` x `offheight`), seen from `camera`; with `depth`, each view also
    /// carries its depth image.
    ///
    /// # Errors
    /// [`RenderError::Unavailable`] when no EGL display opens (no libEGL, no device), saying
    /// what to install; [`RenderError::Model`] for a model without the ankle's joints.
    pub fn new(
        model: Arc<MjModel>,
        size: (u32, u32),
        camera: &CameraSettings,
        depth: bool,
    ) -> Result<Self, RenderError> {
        Self::for_robot(model, &RobotNames::default(), size, camera, depth)
    }

    /// [`Panel::new`] for a robot whose objects `names` names.
    ///
    /// # Errors
    /// As [`Panel::new`].
    pub fn for_robot(
        model: Arc<MjModel>,
        names: &RobotNames,
        (width, height): (u32, u32),
        camera: &CameraSettings,
        depth: bool,
    ) -> Result<Self, RenderError> {
        let rig = Rig::named(&model, names).map_err(RenderError::Model)?;
        let mut cam = MjvCamera::new_free(&model);
        cam.azimuth = camera.azimuth_deg;
        cam.elevation = camera.elevation_deg;
        cam.distance = camera.distance_m;
        cam.lookat = camera.lookat_m;
        let renderer = MjRenderer::builder()
            .width(width)
            .height(height)
            .rgb(true)
            .depth(depth)
            .camera(cam)
            .build(&model)
            .map_err(|e| RenderError::unavailable(&e.to_string()))?;
        let data = MjData::new(model);
        Ok(Self {
            renderer,
            data,
            rig,
            width,
            height,
        })
    }

    /// Draws the ankle in `pose`.
    ///
    /// # Errors
    /// [`RenderError::Draw`] if MuJoCo's renderer fails.
    pub fn render(&mut self, pose: &Pose) -> Result<View, RenderError> {
        self.rig.set(&mut self.data, pose);
        self.renderer
            .sync_data(&mut self.data)
            .map_err(|e| RenderError::Draw(e.to_string()))?;
        self.renderer
            .render()
            .map_err(|e| RenderError::Draw(e.to_string()))?;
        let rgb = self
            .renderer
            .rgb_flat()
            .ok_or_else(|| RenderError::Draw("RGB rendering is off".into()))?
            .to_vec();
        let depth = self.renderer.depth_flat().map(<[f32]>::to_vec);
        let projection = Projection::new(self.renderer.scene().camera(), self.width, self.height);
        Ok(View {
            width: self.width,
            height: self.height,
            rgb,
            depth,
            projection,
        })
    }

    /// The data of the last pose (positions of every body, site and geom).
    pub fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }
}
