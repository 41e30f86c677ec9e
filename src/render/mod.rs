//! wgpu rendering of snapshots: discs (2D), lit spheres (3D), rods and space-time diagrams (1D),
//! into any texture view, headless to PNG.
//!
//! The same [`Renderer`] serves the interactive window and offscreen images: it draws into any
//! `wgpu::TextureView` of the format it was built for. [`headless`] wraps it with a device of its
//! own and reads the picture back; [`spacetime`] is exact CPU rasterisation and needs no GPU.
//!
//! Conventions: world `y` (2D) and `z` (3D) point up on screen; colours are sRGB bytes; a
//! snapshot's positions are taken modulo the box, as the simulation's periodic box implies.

mod camera;
mod color;
mod colorbar;
mod gpu;
pub mod headless;
pub mod movie;
mod renderer;
pub mod spacetime;

pub use camera::{Camera2d, Camera3d};
pub use color::{ColorBy, ColorRange, ColorScale, Coloring, Palette};
pub use gpu::{Gpu, texture_2d};
pub use renderer::Renderer;

use crate::snapshot::Snapshot;

/// Everything about a picture except the particles: colours, camera, clipping, decorations.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub coloring: Coloring,
    /// sRGB background, also the colour bar panel's.
    pub background: [u8; 3],
    /// A vertical colour bar with labelled ticks in a panel at the right edge. It takes its
    /// width from the scene, and is left out when the image is too small to hold it legibly.
    pub colorbar: bool,
    /// 1D and 2D camera; `None` shows the whole box.
    pub camera2d: Option<Camera2d>,
    /// 3D camera; `None` is [`Camera3d::whole_box`].
    pub camera3d: Option<Camera3d>,
    /// 3D only: draw just the particles whose centres lie in the slab.
    pub slab: Option<Slab>,
    /// 3D only: the edges of the periodic box as lines.
    pub box_outline: bool,
}

impl Default for View {
    fn default() -> Self {
        Self {
            coloring: Coloring::default(),
            background: [18, 18, 24],
            colorbar: true,
            camera2d: None,
            camera3d: None,
            slab: None,
            box_outline: true,
        }
    }
}

/// The particles with `min <= centre[axis] <= max`. Selecting whole particles by their centres,
/// rather than cutting spheres open, keeps a slice through a dense cluster readable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    pub min: f32,
    pub max: f32,
}

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found ({0}); install a GPU driver, or the Debian package \
         `mesa-vulkan-drivers` for software rendering"
    )]
    NoAdapter(#[from] wgpu::RequestAdapterError),
    #[error("the graphics adapter could not create a device: {0}")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    #[error("cannot render the snapshot: {0}")]
    Snapshot(String),
    #[error("invalid view: {0}")]
    View(String),
    #[error(
        "an image of {width}x{height} pixels (after supersampling) is not possible here: each side \
         must be between 1 and {max}; choose a smaller size or supersampling factor"
    )]
    ImageSize { width: u64, height: u64, max: u64 },
    #[error("the supersampling factor must be at least 1, got {0}")]
    Supersample(u32),
    #[error("the render target is {found:?} but the renderer was built for {expected:?}")]
    TargetFormat {
        expected: wgpu::TextureFormat,
        found: wgpu::TextureFormat,
    },
    #[error("reading the image back from the GPU failed: {0}")]
    Readback(String),
    #[error("could not write {path}: {source}")]
    Png {
        path: std::path::PathBuf,
        source: image::ImageError,
    },
    #[error("the built-in font (epaint_default_fonts) could not be parsed")]
    Font,
}

/// Checks what the renderer relies on, so that a malformed snapshot is an error, not a panic.
fn validate(snapshot: &Snapshot) -> Result<(), RenderError> {
    if !(1..=3).contains(&snapshot.dim) {
        return Err(RenderError::Snapshot(format!(
            "the dimension must be 1, 2 or 3, got {}",
            snapshot.dim
        )));
    }
    if !(snapshot.box_len.is_finite() && snapshot.box_len > 0.0) {
        return Err(RenderError::Snapshot(format!(
            "the box length must be positive and finite, got {}",
            snapshot.box_len
        )));
    }
    let n = snapshot.len();
    let lengths = [
        ("velocities", snapshot.velocities.len()),
        ("diameters", snapshot.diameters.len()),
        ("masses", snapshot.masses.len()),
    ];
    for (name, len) in lengths {
        if len != n {
            return Err(RenderError::Snapshot(format!(
                "{n} positions but {len} {name}; every particle needs one of each"
            )));
        }
    }
    Ok(())
}
