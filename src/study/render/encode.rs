//! An animated GIF of RGB frames, small enough for a README: one global palette of 255
//! colours, a few fixed ones that must survive exactly (the toe marker's green, the labels'
//! black and red, white) and the rest learned (NeuQuant) from the first and last frames, index
//! 255 transparent; each pixel takes the nearest palette colour; each
//! frame after the first stores only the rectangle that changed, with the unchanged pixels
//! inside it transparent over the previous frame, so the still stand and floor cost nothing.
//! Frame delays are whole centiseconds (GIF's unit) that add up to the frame rate's times.

use std::collections::HashMap;

use color_quant::NeuQuant;

use super::RenderError;

/// The palette index that means "unchanged" in every frame after the first.
const TRANSPARENT: u8 = 255;

/// Colours kept exactly: white, the labels' black and red (`overlay`), and the toe marker's
/// green as MuJoCo draws it (emissive, so the same under any light; the render tests look
/// for it in the decoded clip).
const FIXED: [[u8; 3]; 4] = [[255, 255, 255], [20, 20, 24], [205, 30, 30], [58, 255, 114]];

/// Builds the GIF frame by frame in memory.
pub struct GifBuilder {
    width: u16,
    height: u16,
    fps: f64,
    encoder: Option<gif::Encoder<Vec<u8>>>,
    palette: Vec<[u8; 3]>,
    cache: HashMap<[u8; 3], u8>,
    previous: Vec<u8>,
    frames: usize,
}

impl std::fmt::Debug for GifBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifBuilder")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("frames", &self.frames)
            .finish()
    }
}

fn gif_error(e: impl std::fmt::Display) -> RenderError {
    RenderError::Draw(format!("GIF encoding: {e}"))
}

impl GifBuilder {
    /// A clip of `width` x `height` px at `fps`; `palette_from` (the first and last frames,
    /// say) trains the palette.
    ///
    /// # Errors
    /// [`RenderError::Draw`] if the size does not fit GIF's 16-bit fields.
    pub fn new(
        (width, height): (u32, u32),
        fps: f64,
        palette_from: &[&[u8]],
    ) -> Result<Self, RenderError> {
        let w = u16::try_from(width).map_err(gif_error)?;
        let h = u16::try_from(height).map_err(gif_error)?;
        // NeuQuant wants RGBA; every 3rd pixel of the sample frames is plenty.
        let mut sample = Vec::new();
        for frame in palette_from {
            for px in frame.chunks_exact(3).step_by(3) {
                sample.extend_from_slice(&[px[0], px[1], px[2], 255]);
            }
        }
        let learned = NeuQuant::new(10, 255 - FIXED.len(), &sample).color_map_rgb();
        let mut palette: Vec<[u8; 3]> = FIXED.to_vec();
        palette.extend(learned.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        let mut table: Vec<u8> = palette.iter().flatten().copied().collect();
        table.resize(256 * 3, 0);
        let mut encoder = gif::Encoder::new(Vec::new(), w, h, &table).map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(Self {
            width: w,
            height: h,
            fps,
            encoder: Some(encoder),
            palette,
            cache: HashMap::new(),
            previous: Vec::new(),
            frames: 0,
        })
    }

    /// The nearest palette colour (squared RGB distance), remembered per colour.
    fn index(&mut self, px: [u8; 3]) -> u8 {
        let palette = &self.palette;
        *self.cache.entry(px).or_insert_with(|| {
            let d = |c: &[u8; 3]| -> i32 {
                (0..3)
                    .map(|i| (i32::from(c[i]) - i32::from(px[i])).pow(2))
                    .sum()
            };
            (0..palette.len())
                .min_by_key(|&i| d(&palette[i]))
                .unwrap_or(0) as u8
        })
    }

    /// Appends one frame (RGB rows from the top, the clip's size).
    ///
    /// # Errors
    /// [`RenderError::Draw`] for a frame of the wrong size or an encoder failure.
    pub fn push(&mut self, rgb: &[u8]) -> Result<(), RenderError> {
        let (w, h) = (usize::from(self.width), usize::from(self.height));
        if rgb.len() != w * h * 3 {
            return Err(gif_error(format!(
                "a frame of {} bytes, expected {w}x{h}x3",
                rgb.len()
            )));
        }
        let indexed: Vec<u8> = rgb
            .chunks_exact(3)
            .map(|p| self.index([p[0], p[1], p[2]]))
            .collect();
        let k = self.frames;
        let delay = ((100.0 * (k + 1) as f64 / self.fps).round()
            - (100.0 * k as f64 / self.fps).round()) as u16;
        let mut frame = if self.previous.is_empty() {
            gif::Frame {
                width: self.width,
                height: self.height,
                buffer: indexed.clone().into(),
                ..gif::Frame::default()
            }
        } else {
            // The rectangle of changed pixels; unchanged ones inside it transparent.
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            for y in 0..h {
                for x in 0..w {
                    if indexed[y * w + x] != self.previous[y * w + x] {
                        (x0, y0) = (x0.min(x), y0.min(y));
                        (x1, y1) = (x1.max(x + 1), y1.max(y + 1));
                    }
                }
            }
            if x0 >= x1 {
                (x0, y0, x1, y1) = (0, 0, 1, 1);
            }
            let mut buffer = Vec::with_capacity((x1 - x0) * (y1 - y0));
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = y * w + x;
                    buffer.push(if indexed[i] == self.previous[i] {
                        TRANSPARENT
                    } else {
                        indexed[i]
                    });
                }
            }
            gif::Frame {
                left: x0 as u16,
                top: y0 as u16,
                width: (x1 - x0) as u16,
                height: (y1 - y0) as u16,
                transparent: Some(TRANSPARENT),
                buffer: buffer.into(),
                ..gif::Frame::default()
            }
        };
        frame.delay = delay;
        frame.dispose = gif::DisposalMethod::Keep;
        self.encoder
            .as_mut()
            .expect("not finished")
            .write_frame(&frame)
            .map_err(gif_error)?;
        self.previous = indexed;
        self.frames += 1;
        Ok(())
    }

    /// The GIF's bytes.
    ///
    /// # Errors
    /// [`RenderError::Draw`] if the encoder fails to finish.
    pub fn finish(mut self) -> Result<Vec<u8>, RenderError> {
        let encoder = self.encoder.take().expect("not finished");
        encoder.into_inner().map_err(gif_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decodes a GIF into full RGB frames (the disposal is always Keep).
    pub(crate) fn decode(bytes: &[u8]) -> (u32, u32, Vec<Vec<u8>>, Vec<u16>) {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(bytes).unwrap();
        let (w, h) = (u32::from(decoder.width()), u32::from(decoder.height()));
        let mut canvas = vec![0u8; (w * h * 3) as usize];
        let (mut frames, mut delays) = (Vec::new(), Vec::new());
        while let Some(f) = decoder.read_next_frame().unwrap() {
            for y in 0..usize::from(f.height) {
                for x in 0..usize::from(f.width) {
                    let s = 4 * (y * usize::from(f.width) + x);
                    if f.buffer[s + 3] == 0 {
                        continue;
                    }
                    let d = 3 * ((y + usize::from(f.top)) * w as usize + x + usize::from(f.left));
                    canvas[d..d + 3].copy_from_slice(&f.buffer[s..s + 3]);
                }
            }
            frames.push(canvas.clone());
            delays.push(f.delay);
        }
        (w, h, frames, delays)
    }

    #[test]
    fn frames_round_trip_through_the_palette_and_delays_sum_to_the_frame_rate() {
        let (w, h) = (40u32, 30u32);
        let frame = |shift: usize| -> Vec<u8> {
            (0..w * h)
                .flat_map(|i| {
                    let x = (i % w) as usize;
                    if (x + shift) % 20 < 10 {
                        [200u8, 30, 30]
                    } else {
                        [20u8, 20, 220]
                    }
                })
                .collect()
        };
        let frames: Vec<Vec<u8>> = (0..30).map(|k| frame(k % 3)).collect();
        let mut gif = GifBuilder::new((w, h), 30.0, &[&frames[0], &frames[1]]).unwrap();
        for f in &frames {
            gif.push(f).unwrap();
        }
        let bytes = gif.finish().unwrap();
        let (dw, dh, decoded, delays) = decode(&bytes);
        assert_eq!((dw, dh, decoded.len()), (w, h, 30));
        assert_eq!(
            delays.iter().map(|&d| u32::from(d)).sum::<u32>(),
            100,
            "1 s at 30 fps"
        );
        for (a, b) in frames.iter().zip(&decoded) {
            let worst = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
            assert!(
                worst <= 8,
                "two colours survive the palette to within {worst}"
            );
        }
        assert!(
            GifBuilder::new((w, h), 30.0, &[&frames[0]])
                .unwrap()
                .push(&[0; 3])
                .is_err()
        );
    }
}
