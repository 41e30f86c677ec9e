//! The GPU renderer: pipelines, per-frame uploads and the render pass.

use std::borrow::Cow;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

use super::camera::{Camera2d, Camera3d};
use super::color::{ColorScale, Palette, srgb_to_linear};
use super::colorbar::{self, Font};
use super::{RenderError, Slab, View, texture_2d, validate};
use crate::snapshot::Snapshot;

const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
const DISC_WGSL: &str = include_str!("../../shaders/disc.wgsl");
const SPHERE_WGSL: &str = include_str!("../../shaders/sphere.wgsl");
const LINE_WGSL: &str = include_str!("../../shaders/line.wgsl");
const OVERLAY_WGSL: &str = include_str!("../../shaders/overlay.wgsl");

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Rods fill this share of a 1D strip's height on either side of its middle.
const ROD_HALF_HEIGHT: f32 = 0.6;
const FLAG_RODS: u32 = 1;
const FLAG_ENCODE_SRGB: u32 = 2;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Instance {
    center: [f32; 3],
    radius: f32,
    color: [u8; 4],
}

/// Mirrors `Globals` in `shaders/common.wgsl`, padded to its 16-byte-aligned size.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Globals {
    view: [[f32; 4]; 4],
    proj: [[f32; 4]; 4],
    line_color: [f32; 4],
    px: [f32; 2],
    box_len: f32,
    rod_half_height: f32,
    flags: u32,
    _pad: [u32; 3],
}

/// What [`Renderer::prepare`] decided and [`Renderer::render`] needs once the target size is
/// known.
struct Frame {
    dim: usize,
    box_len: f32,
    camera2d: Camera2d,
    camera3d: Camera3d,
    /// Radius around the box centre that holds everything drawn, for the depth range.
    scene_radius: f32,
    legend: Legend,
    colorbar: bool,
    box_outline: bool,
}

/// Everything the colour bar's pixels depend on besides its size, so that it is redrawn only
/// when one of them changes.
#[derive(Clone, PartialEq)]
struct Legend {
    scale: ColorScale,
    palette: Palette,
    title: &'static str,
    background: [u8; 3],
}

struct Panel {
    legend: Legend,
    texture: wgpu::Texture,
    bind_group: wgpu::BindGroup,
}

/// Draws snapshots into texture views of one format.
///
/// Per frame: [`prepare`](Self::prepare) with the snapshot and view, then
/// [`render`](Self::render) into the target, which clears it first. Anything else (an egui
/// pass, say) can draw over the result afterwards in its own pass with `LoadOp::Load`.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    format: wgpu::TextureFormat,
    globals: wgpu::Buffer,
    globals_bind_group: wgpu::BindGroup,
    panel_layout: wgpu::BindGroupLayout,
    disc_pipeline: wgpu::RenderPipeline,
    sphere_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    overlay_pipeline: wgpu::RenderPipeline,
    instances: wgpu::Buffer,
    instance_count: u32,
    box_lines: wgpu::Buffer,
    font: Font,
    frame: Option<Frame>,
    depth: Option<wgpu::Texture>,
    panel: Option<Panel>,
    staging: Vec<Instance>,
}

impl Renderer {
    /// Pipelines for targets of `format` (sRGB or not; colours come out the same), single-sampled.
    /// The device and queue are cheap handles and are kept.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let font = Font::new()?;
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("clump globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("clump globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let globals_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("clump globals"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let panel_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("clump colour bar"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("clump scene"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let overlay_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("clump colour bar"),
            bind_group_layouts: &[Some(&globals_layout), Some(&panel_layout)],
            immediate_size: 0,
        });
        let instance_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<Instance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Unorm8x4],
        };
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<[f32; 3]>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let builder = PipelineBuilder { device, format };
        let disc_pipeline = builder.build(PipelineSpec {
            label: "clump discs",
            layout: &scene_layout,
            source: DISC_WGSL,
            topology: wgpu::PrimitiveTopology::TriangleStrip,
            buffers: &[Some(instance_layout.clone())],
            // Coverage blends each disc's rim over the background; hard discs never overlap.
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            depth: None,
        });
        let sphere_pipeline = builder.build(PipelineSpec {
            label: "clump spheres",
            layout: &scene_layout,
            source: SPHERE_WGSL,
            topology: wgpu::PrimitiveTopology::TriangleStrip,
            buffers: &[Some(instance_layout)],
            blend: None,
            depth: Some((true, wgpu::CompareFunction::Less)),
        });
        let line_pipeline = builder.build(PipelineSpec {
            label: "clump box outline",
            layout: &scene_layout,
            source: LINE_WGSL,
            topology: wgpu::PrimitiveTopology::LineList,
            buffers: &[Some(line_layout)],
            blend: None,
            depth: Some((false, wgpu::CompareFunction::LessEqual)),
        });
        let overlay_pipeline = builder.build(PipelineSpec {
            label: "clump colour bar",
            layout: &overlay_layout,
            source: OVERLAY_WGSL,
            topology: wgpu::PrimitiveTopology::TriangleList,
            buffers: &[],
            blend: None,
            depth: None,
        });
        let instances = instance_buffer(device, 1024);
        let box_lines = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("clump box outline"),
            size: size_of::<[[f32; 3]; 24]>() as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            device: device.clone(),
            queue: queue.clone(),
            format,
            globals,
            globals_bind_group,
            panel_layout,
            disc_pipeline,
            sphere_pipeline,
            line_pipeline,
            overlay_pipeline,
            instances,
            instance_count: 0,
            box_lines,
            font,
            frame: None,
            depth: None,
            panel: None,
            staging: Vec::new(),
        })
    }

    /// Colours the particles and uploads them; returns the colour range used (the data's extent
    /// for [`super::ColorRange::Auto`]), e.g. for a legend drawn elsewhere.
    pub fn prepare(&mut self, snapshot: &Snapshot, view: &View) -> Result<ColorScale, RenderError> {
        validate(snapshot)?;
        validate_view(view)?;
        let dim = snapshot.dim;
        let box_len = snapshot.box_len as f32;
        let values = view.coloring.values(snapshot);
        let scale = view.coloring.scale(&values);
        let palette = view.coloring.palette;
        let slab = if dim == 3 { view.slab } else { None };

        self.staging.clear();
        let mut max_radius = 0f32;
        for (i, p) in snapshot.positions.iter().enumerate() {
            if slab.is_some_and(|s: Slab| !(s.min..=s.max).contains(&p[s.axis])) {
                continue;
            }
            let radius = snapshot.diameters[i].abs() / 2.0;
            max_radius = max_radius.max(radius);
            let [r, g, b] = palette.eval(scale.fraction(values[i] as f64));
            let color = [r, g, b, 255];
            let mut center = [0f32; 3];
            for axis in 0..dim {
                center[axis] = p[axis].rem_euclid(box_len);
            }
            if dim == 3 {
                self.staging.push(Instance {
                    center,
                    radius,
                    color,
                });
            } else {
                push_periodic_images(&mut self.staging, center, radius, color, box_len, dim);
            }
        }
        self.upload_instances();
        if dim == 3 {
            let edges = cube_edges(box_len);
            self.queue
                .write_buffer(&self.box_lines, 0, bytemuck::cast_slice(&edges));
        }

        self.frame = Some(Frame {
            dim,
            box_len,
            camera2d: view
                .camera2d
                .unwrap_or_else(|| Camera2d::whole_box(snapshot.box_len)),
            camera3d: view
                .camera3d
                .unwrap_or_else(|| Camera3d::whole_box(snapshot.box_len)),
            scene_radius: box_len * 3f32.sqrt() / 2.0 + max_radius,
            legend: Legend {
                scale,
                palette,
                title: view.coloring.by.label(),
                background: view.background,
            },
            colorbar: view.colorbar,
            box_outline: view.box_outline,
        });
        Ok(scale)
    }

    /// Clears `target` to the background and draws what was last prepared (only the background
    /// before the first `prepare`). The pass is recorded into `encoder`; submit it as usual.
    /// Uploads go through `queue.write_buffer`, which lands at the next submit: submit between
    /// two renders with one renderer, or keep one renderer per view.
    pub fn render(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
    ) -> Result<(), RenderError> {
        let texture = target.texture();
        if texture.format().remove_srgb_suffix() != self.format.remove_srgb_suffix() {
            return Err(RenderError::TargetFormat {
                expected: self.format,
                found: texture.format(),
            });
        }
        let size = [texture.width(), texture.height()];
        let background = self.frame.as_ref().map_or([0; 3], |f| f.legend.background);
        let panel_width = match &self.frame {
            Some(frame) if frame.colorbar => {
                colorbar::panel_width(size[1]).filter(|&w| 3 * w <= size[0])
            }
            _ => None,
        };
        let scene = [size[0] - panel_width.unwrap_or(0), size[1]];
        if let Some(frame) = &self.frame {
            let globals = self.globals_for(frame, scene, background);
            self.queue
                .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        }
        if let Some(width) = panel_width {
            self.update_panel(width, size[1]);
        }
        let depth_view = self.depth_view(size);

        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("clump scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(self.clear_color(background)),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let Some(frame) = &self.frame else {
            return Ok(());
        };
        pass.set_viewport(0.0, 0.0, scene[0] as f32, scene[1] as f32, 0.0, 1.0);
        pass.set_bind_group(0, &self.globals_bind_group, &[]);
        if self.instance_count > 0 {
            let bytes = self.instance_count as u64 * size_of::<Instance>() as u64;
            let pipeline = if frame.dim == 3 {
                &self.sphere_pipeline
            } else {
                &self.disc_pipeline
            };
            pass.set_pipeline(pipeline);
            pass.set_vertex_buffer(0, self.instances.slice(..bytes));
            pass.draw(0..4, 0..self.instance_count);
        }
        if frame.dim == 3 && frame.box_outline {
            pass.set_pipeline(&self.line_pipeline);
            pass.set_vertex_buffer(0, self.box_lines.slice(..));
            pass.draw(0..24, 0..1);
        }
        if let (Some(width), Some(panel)) = (panel_width, &self.panel) {
            pass.set_viewport(scene[0] as f32, 0.0, width as f32, size[1] as f32, 0.0, 1.0);
            pass.set_pipeline(&self.overlay_pipeline);
            pass.set_bind_group(1, &panel.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        Ok(())
    }

    fn upload_instances(&mut self) {
        let needed = self.staging.len() as u64 * size_of::<Instance>() as u64;
        if needed > self.instances.size() {
            let count = self.staging.len().next_power_of_two() as u64;
            self.instances = instance_buffer(&self.device, count);
        }
        if !self.staging.is_empty() {
            self.queue
                .write_buffer(&self.instances, 0, bytemuck::cast_slice(&self.staging));
        }
        self.instance_count = self.staging.len() as u32;
    }

    fn globals_for(&self, frame: &Frame, scene: [u32; 2], background: [u8; 3]) -> Globals {
        let mut flags = if self.format.is_srgb() {
            0
        } else {
            FLAG_ENCODE_SRGB
        };
        let (view, proj, px) = if frame.dim == 3 {
            let center = Vec3::splat(frame.box_len / 2.0);
            let (view, proj) = frame.camera3d.matrices(scene, center, frame.scene_radius);
            (view, proj, [0.0; 2])
        } else {
            if frame.dim == 1 {
                flags |= FLAG_RODS;
            }
            let (m, px) = frame.camera2d.transform(scene, frame.dim);
            (m, Mat4::IDENTITY, px)
        };
        let ink = colorbar::ink_for(background);
        let line = |k: usize| {
            (background[k] as f32 + 0.55 * (ink[k] as f32 - background[k] as f32)) / 255.0
        };
        Globals {
            view: view.to_cols_array_2d(),
            proj: proj.to_cols_array_2d(),
            line_color: [line(0), line(1), line(2), 1.0],
            px,
            box_len: frame.box_len,
            rod_half_height: ROD_HALF_HEIGHT,
            flags,
            _pad: [0; 3],
        }
    }

    fn clear_color(&self, background: [u8; 3]) -> wgpu::Color {
        // Clear values are linear for sRGB targets and taken as they are otherwise.
        let channel = |c: u8| {
            if self.format.is_srgb() {
                srgb_to_linear(c) as f64
            } else {
                c as f64 / 255.0
            }
        };
        wgpu::Color {
            r: channel(background[0]),
            g: channel(background[1]),
            b: channel(background[2]),
            a: 1.0,
        }
    }

    fn depth_view(&mut self, size: [u32; 2]) -> wgpu::TextureView {
        let depth = match &self.depth {
            Some(d) if d.width() == size[0] && d.height() == size[1] => d.clone(),
            _ => texture_2d(
                &self.device,
                "clump depth",
                size,
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
        };
        let view = depth.create_view(&wgpu::TextureViewDescriptor::default());
        self.depth = Some(depth);
        view
    }

    fn update_panel(&mut self, width: u32, height: u32) {
        let Some(frame) = &self.frame else { return };
        let legend = frame.legend.clone();
        let same_size = self
            .panel
            .as_ref()
            .is_some_and(|p| p.texture.width() == width && p.texture.height() == height);
        if same_size && self.panel.as_ref().is_some_and(|p| p.legend == legend) {
            return;
        }
        let image = colorbar::draw_panel(
            &self.font,
            &legend.scale,
            legend.palette,
            legend.title,
            legend.background,
            width,
            height,
        );
        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = match &self.panel {
            Some(panel) if same_size => panel.texture.clone(),
            _ => texture_2d(
                &self.device,
                "clump colour bar",
                [width, height],
                wgpu::TextureFormat::Rgba8UnormSrgb,
                wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            ),
        };
        self.queue.write_texture(
            texture.as_image_copy(),
            &image,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * width),
                rows_per_image: Some(height),
            },
            extent,
        );
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("clump colour bar"),
            layout: &self.panel_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        self.panel = Some(Panel {
            legend,
            texture,
            bind_group,
        });
    }
}

fn validate_view(view: &View) -> Result<(), RenderError> {
    view.coloring.validate()?;
    if view.camera2d.is_some_and(|c| !c.is_valid()) {
        return Err(RenderError::View(
            "the 2D camera needs a finite centre and positive half sizes".into(),
        ));
    }
    if view.camera3d.is_some_and(|c| !c.is_valid()) {
        return Err(RenderError::View(
            "the 3D camera needs finite angles and target, a positive distance and a field of \
             view between 0 and π"
                .into(),
        ));
    }
    if let Some(s) = view.slab
        && !(s.axis < 3 && s.min.is_finite() && s.max.is_finite() && s.min <= s.max)
    {
        return Err(RenderError::View(format!(
            "the slab needs axis 0, 1 or 2 and finite min <= max, got axis {} and {}..{}",
            s.axis, s.min, s.max
        )));
    }
    Ok(())
}

/// A disc or rod and, for each edge of the box it overlaps, its periodic image on the far side,
/// so that the wrapped picture is complete (the fragment shader cuts everything at the box).
fn push_periodic_images(
    out: &mut Vec<Instance>,
    center: [f32; 3],
    radius: f32,
    color: [u8; 4],
    box_len: f32,
    dim: usize,
) {
    let shifts = |c: f32| {
        [
            Some(0.0),
            (c < radius).then_some(box_len),
            (c > box_len - radius).then_some(-box_len),
        ]
    };
    let ys = if dim == 2 {
        shifts(center[1])
    } else {
        [Some(0.0), None, None]
    };
    for dx in shifts(center[0]).into_iter().flatten() {
        for dy in ys.into_iter().flatten() {
            let c = [center[0] + dx, center[1] + dy, 0.0];
            out.push(Instance {
                center: c,
                radius,
                color,
            });
        }
    }
}

fn instance_buffer(device: &wgpu::Device, count: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("clump instances"),
        size: count * size_of::<Instance>() as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The twelve edges of the cube `[0, side]^3` as a line list.
fn cube_edges(side: f32) -> Vec<[f32; 3]> {
    let mut lines = Vec::with_capacity(24);
    for axis in 0..3 {
        for corner in 0..4 {
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut p = [0.0; 3];
            p[a] = (corner & 1) as f32 * side;
            p[b] = (corner >> 1) as f32 * side;
            lines.push(p);
            p[axis] = side;
            lines.push(p);
        }
    }
    lines
}

struct PipelineSpec<'a> {
    label: &'a str,
    layout: &'a wgpu::PipelineLayout,
    source: &'a str,
    topology: wgpu::PrimitiveTopology,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    blend: Option<wgpu::BlendState>,
    /// Depth write and test; `None` draws regardless of depth, leaving it untouched.
    depth: Option<(bool, wgpu::CompareFunction)>,
}

struct PipelineBuilder<'a> {
    device: &'a wgpu::Device,
    format: wgpu::TextureFormat,
}

impl PipelineBuilder<'_> {
    fn build(&self, spec: PipelineSpec<'_>) -> wgpu::RenderPipeline {
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(spec.label),
                source: wgpu::ShaderSource::Wgsl(Cow::Owned(format!(
                    "{COMMON_WGSL}\n{}",
                    spec.source
                ))),
            });
        let (write, compare) = spec.depth.unwrap_or((false, wgpu::CompareFunction::Always));
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(spec.label),
                layout: Some(spec.layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: spec.buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: spec.topology,
                    ..Default::default()
                },
                // Every pipeline shares the pass's depth buffer, so every one declares it.
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(write),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: self.format,
                        blend: spec.blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }
}
