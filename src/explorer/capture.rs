//! Reading a texture back into an image: for the window's own screenshot and for PNG export with
//! the window's device (the renderer's headless module keeps its readback private and owns a
//! device of its own).

use image::RgbaImage;

/// A texture that can be drawn into, copied into and copied out.
pub fn offscreen_texture(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    label: &str,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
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
