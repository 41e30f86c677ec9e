//! Reading a texture back into an image: for the window's own screenshot and for PNG export with
//! the window's device (the renderer's headless module keeps its readback private and owns a
//! device of its own).

use std::path::Path;

use image::RgbaImage;

use crate::render::{Renderer, View, texture_2d};
use crate::snapshot::Snapshot;

/// The format of exported pictures: sRGB, as headless images are.
pub const EXPORT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Writes a picture drawn by [`render_image`] to `path` as PNG: the explorer's PNG export.
pub fn save_png(image: &RgbaImage, path: &Path) -> Result<(), String> {
    image
        .save(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Draws `snapshot` as `view` says at `size` pixels with `renderer` (made for
/// [`EXPORT_FORMAT`] on `device`) and reads the picture back: an exported PNG or a frame of a
/// recording.
pub fn render_image(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    renderer: &mut Renderer,
    snapshot: &Snapshot,
    view: &View,
    [width, height]: [u32; 2],
) -> Result<RgbaImage, String> {
    let max = device.limits().max_texture_dimension_2d;
    if width == 0 || height == 0 || width > max || height > max {
        return Err(format!(
            "an image of {width}x{height} is not possible here; each side must be 1 to {max}"
        ));
    }
    renderer
        .prepare(snapshot, view)
        .map_err(|e| e.to_string())?;
    let texture = offscreen_texture(device, EXPORT_FORMAT, width, height, "clump export");
    let target = texture.create_view(&wgpu::TextureViewDescriptor::default());
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("clump export"),
    });
    renderer
        .render(&mut encoder, &target)
        .map_err(|e| e.to_string())?;
    let buffer = record_readback(device, &mut encoder, &texture);
    queue.submit([encoder.finish()]);
    finish_readback(device, &buffer, &texture)
}

/// A texture that can be drawn into, copied into and copied out.
pub fn offscreen_texture(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    label: &str,
) -> wgpu::Texture {
    texture_2d(
        device,
        label,
        [width, height],
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
    )
}

/// A buffer for [`finish_readback`], with the copy of `texture` into it recorded in `encoder`.
pub fn record_readback(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> wgpu::Buffer {
    let padded_row = padded_row(texture.width());
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("clump explorer readback"),
        size: padded_row as u64 * texture.height() as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(texture.height()),
            },
        },
        texture.size(),
    );
    buffer
}

fn padded_row(width: u32) -> u32 {
    (4 * width).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
}

/// Waits for the copy recorded by [`record_readback`] (submitted since) and returns the pixels
/// as RGBA, whichever of the 8-bit RGBA or BGRA formats the texture had.
pub fn finish_readback(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    texture: &wgpu::Texture,
) -> Result<RgbaImage, String> {
    let (width, height) = (texture.width(), texture.height());
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |result| {
        // The receiver waits below; it can only be gone if this thread is.
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    receiver
        .recv()
        .map_err(|e| e.to_string())?
        .map_err(|e| e.to_string())?;
    let row = 4 * width as usize;
    let mut pixels = Vec::with_capacity(row * height as usize);
    {
        let mapped = buffer.get_mapped_range(..).map_err(|e| e.to_string())?;
        for chunk in mapped
            .chunks(padded_row(width) as usize)
            .take(height as usize)
        {
            pixels.extend_from_slice(&chunk[..row]);
        }
    }
    buffer.unmap();
    if matches!(
        texture.format(),
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    ) {
        for px in pixels.chunks_exact_mut(4) {
            px.swap(0, 2);
        }
    }
    // Surfaces may leave alpha undefined; a screenshot is opaque.
    for px in pixels.chunks_exact_mut(4) {
        px[3] = 255;
    }
    RgbaImage::from_raw(width, height, pixels)
        .ok_or_else(|| "the readback had the wrong size".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_png_export_writes_a_picture_of_the_size_asked() {
        // Like the integration tests (tests/common): without an adapter one line and a skip,
        // except under CI, where the adapter's packages are installed and must work.
        let gpu = match crate::render::Gpu::headless() {
            Ok(gpu) => gpu,
            Err(crate::render::RenderError::NoAdapter(_))
                if !std::env::var("CI")
                    .is_ok_and(|v| !v.is_empty() && v != "0" && v != "false") =>
            {
                use std::io::Write as _;
                let _ = writeln!(
                    std::io::stderr(),
                    "SKIPPING the PNG export test: no graphics adapter; install the Debian \
                     packages mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri"
                );
                return;
            }
            Err(e) => panic!("{e} (CI is set, so a missing adapter is a failure)"),
        };
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, EXPORT_FORMAT).unwrap();
        // Four large discs in a box of 10.
        let snapshot = Snapshot {
            time: 1.0,
            dim: 2,
            box_len: 10.0,
            positions: vec![
                [2.5, 2.5, 0.0],
                [7.5, 2.5, 0.0],
                [2.5, 7.5, 0.0],
                [7.5, 7.5, 0.0],
            ],
            velocities: vec![[1.0, 0.0, 0.0]; 4],
            diameters: vec![3.0; 4],
            masses: vec![1.0, 2.0, 3.0, 4.0],
        };
        let dir = std::env::temp_dir().join(format!("clump-export-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scene.png");
        let view = View::default();
        let export = |renderer: &mut Renderer, path: &Path, size| {
            render_image(&gpu.device, &gpu.queue, renderer, &snapshot, &view, size)
                .and_then(|image| save_png(&image, path))
        };
        export(&mut renderer, &path, [320, 200]).unwrap();
        let image = image::open(&path).expect("a PNG").to_rgba8();
        assert_eq!(image.dimensions(), (320, 200));
        let background = view.background;
        let lit = image
            .pixels()
            .filter(|p| (0..3).any(|k| p.0[k].abs_diff(background[k]) > 30))
            .count();
        // The discs cover 4 · π 1.5² / 100 of the box, which is 200 pixels high.
        assert!(lit > 200 * 200 / 4, "{lit} pixels drawn");
        let err = export(&mut renderer, &path, [0, 10]).unwrap_err();
        assert!(err.contains("0x10"), "{err}");
        let err = export(&mut renderer, &dir.join("missing/scene.png"), [64, 64]).unwrap_err();
        assert!(err.starts_with("cannot write"), "{err}");
    }
}
