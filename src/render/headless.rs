//! Offscreen rendering: to an `image::RgbaImage` or a PNG file.
//!
//! ```no_run
//! use clump::render::{View, headless::Headless};
//! # let snapshot = clump::snapshot::Snapshot::default();
//! let mut headless = Headless::new()?; // keep it: device and pipelines are reused
//! headless.render_png(&snapshot, &View::default(), 2048, 2048, 2, "frame.png".as_ref())?;
//! # Ok::<(), clump::render::RenderError>(())
//! ```

use std::path::Path;

use image::RgbaImage;

use super::color::srgb_to_linear;
use super::{Gpu, RenderError, Renderer, View, texture_2d};
use crate::snapshot::Snapshot;

/// sRGB, so blending and supersampling average light rather than encoded values, and the bytes
/// read back are the PNG's.
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A headless device with a renderer for it.
pub struct Headless {
    gpu: Gpu,
    renderer: Renderer,
}

impl Headless {
    pub fn new() -> Result<Self, RenderError> {
        let gpu = Gpu::headless()?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, FORMAT)?;
        Ok(Self { gpu, renderer })
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The snapshot as a `width` x `height` image. With `supersample` k > 1 the scene is drawn at
    /// k times the size and each k x k block averaged (in linear light), which smooths the
    /// spheres' silhouettes and the box lines; discs and rods are anti-aliased already.
    pub fn render_image(
        &mut self,
        snapshot: &Snapshot,
        view: &View,
        width: u32,
        height: u32,
        supersample: u32,
    ) -> Result<RgbaImage, RenderError> {
        if supersample == 0 {
            return Err(RenderError::Supersample(supersample));
        }
        let limits = self.gpu.device.limits();
        let (w, h) = (
            width as u64 * supersample as u64,
            height as u64 * supersample as u64,
        );
        let max = limits.max_texture_dimension_2d as u64;
        if w == 0 || h == 0 || w > max || h > max {
            return Err(RenderError::ImageSize {
                width: w,
                height: h,
                max,
            });
        }
        let (w, h) = (w as u32, h as u32);
        let padded_row = (4 * w).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer_size = padded_row as u64 * h as u64;
        if buffer_size > limits.max_buffer_size {
            return Err(RenderError::Readback(format!(
                "{w}x{h} pixels need {buffer_size} bytes, more than this device's buffer limit of \
                 {}; choose a smaller size or supersampling factor",
                limits.max_buffer_size
            )));
        }

        self.renderer.prepare(snapshot, view)?;
        let device = &self.gpu.device;
        let texture = texture_2d(
            device,
            "clump offscreen",
            [w, h],
            FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let target = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("clump readback"),
            size: buffer_size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("clump offscreen"),
        });
        self.renderer.render(&mut encoder, &target)?;
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(h),
                },
            },
            texture.size(),
        );
        self.gpu.queue.submit([encoder.finish()]);

        let mut pixels = read_buffer(device, &readback, w, h, padded_row)?;
        if supersample > 1 {
            pixels = downsample(&pixels, w, supersample);
        }
        RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::Readback("the readback had the wrong size".into()))
    }

    /// [`render_image`](Self::render_image), then a PNG at `path`.
    pub fn render_png(
        &mut self,
        snapshot: &Snapshot,
        view: &View,
        width: u32,
        height: u32,
        supersample: u32,
        path: &Path,
    ) -> Result<(), RenderError> {
        let image = self.render_image(snapshot, view, width, height, supersample)?;
        image.save(path).map_err(|source| RenderError::Png {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// One PNG with a device of its own; for many frames keep a [`Headless`] instead.
pub fn render_png(
    snapshot: &Snapshot,
    view: &View,
    width: u32,
    height: u32,
    supersample: u32,
    path: &Path,
) -> Result<(), RenderError> {
    Headless::new()?.render_png(snapshot, view, width, height, supersample, path)
}

/// Maps the buffer and copies its rows out without the 256-byte row padding.
fn read_buffer(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    width: u32,
    height: u32,
    padded_row: u32,
) -> Result<Vec<u8>, RenderError> {
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |result| {
        // The receiver outlives the poll below; a failed send could only mean it is gone.
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let row = 4 * width as usize;
    let mut pixels = Vec::with_capacity(row * height as usize);
    {
        let mapped = buffer
            .get_mapped_range(..)
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for chunk in mapped.chunks(padded_row as usize).take(height as usize) {
            pixels.extend_from_slice(&chunk[..row]);
        }
    }
    buffer.unmap();
    Ok(pixels)
}

/// Averages k x k blocks in linear light and encodes the mean back to the nearest sRGB byte.
fn downsample(pixels: &[u8], width: u32, k: u32) -> Vec<u8> {
    let decode: Vec<f32> = (0..=255).map(srgb_to_linear).collect();
    // Byte b is the nearest encoding of a linear value between midpoints[b - 1] and midpoints[b].
    let midpoints: Vec<f32> = decode.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect();
    let k = k as usize;
    let norm = 1.0 / (k * k) as f32;
    let row_bytes = 4 * width as usize;
    let mut out = Vec::with_capacity(pixels.len() / (k * k));
    // Sums for one output row, accumulated over its k input rows in memory order.
    let mut sums = vec![0f32; 4 * width as usize / k];
    for block_row in pixels.chunks_exact(k * row_bytes) {
        sums.fill(0.0);
        for row in block_row.chunks_exact(row_bytes) {
            for (sum, block) in sums.chunks_exact_mut(4).zip(row.chunks_exact(4 * k)) {
                for px in block.chunks_exact(4) {
                    sum[0] += decode[px[0] as usize];
                    sum[1] += decode[px[1] as usize];
                    sum[2] += decode[px[2] as usize];
                    sum[3] += px[3] as f32;
                }
            }
        }
        for sum in sums.chunks_exact(4) {
            for &s in &sum[..3] {
                out.push(midpoints.partition_point(|&m| m < s * norm) as u8);
            }
            out.push((sum[3] * norm).round() as u8);
        }
    }
    out
}
