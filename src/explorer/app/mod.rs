//! The window: winit events, the wgpu surface, the scene texture and egui on top.
//!
//! Each frame: take the worker's newest frame and its reports, render the scene into a texture
//! the size of the central panel (the same [`Renderer`] as headless images), lay the panels out
//! with egui around it, and compose the window: clear, copy the scene texture into its place,
//! draw egui on top. A screenshot composes the same frame into a texture of its own and reads
//! it back.
//!
//! Copying the scene rather than letting egui draw it as an image matters on software renderers
//! (lavapipe): every egui fragment samples a texture, which there costs far more than a copy, and
//! for the same reason the panels have no fills of their own (the clear colour is their fill).
//! Where a surface cannot be copied into, egui draws the scene as an image instead.

mod record;

use record::Recording;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

use super::capture::{
    EXPORT_FORMAT, finish_readback, offscreen_texture, record_readback, save_png,
};
use super::ui::{Action, Panels, SceneImage};
use super::worker::{RunState, Worker};
use crate::render::{ColorScale, RenderError, Renderer, texture_2d};

/// Frame rate cap of the interactive window: more would only take CPU from the simulation.
const FRAME_INTERVAL: Duration = Duration::from_millis(16);

/// What a run of the window is asked to do.
pub struct WindowOptions {
    pub title: String,
    pub size: [u32; 2],
    /// Stop after this many frames that showed the system.
    pub frames: Option<u64>,
    pub screenshot: Option<PathBuf>,
    /// Record the scene from the first frame on into this movie (GIF or MP4), finished when the
    /// window closes.
    pub record: Option<PathBuf>,
    /// The size of the panels' text and controls, 1 as egui draws them; larger for a projector.
    pub ui_scale: f32,
}

/// What a finished window run measured.
pub struct Outcome {
    /// Frames drawn while the system was shown, and the wall time they took.
    pub frames: u64,
    pub seconds: f64,
    pub adapter: String,
    pub particles: usize,
    pub dim: usize,
    /// Where the scene and the plot panel were, in physical pixels: [x0, y0, x1, y1].
    pub scene_rect: Option<[f32; 4]>,
    pub plots_rect: Option<[f32; 4]>,
    pub collision_rate: f64,
    /// The simulated time of the last frame, and whether the run went on, was paused or was
    /// stopped, with the reason.
    pub time: f64,
    pub state: Option<String>,
    /// How the last recording ended: its file and frames, or why it was not written.
    pub recorded: Option<Result<(PathBuf, usize), String>>,
    /// The camera and the picked particle at the end (`Panels::view_text`).
    pub view: String,
}

/// Opens the window and runs until it is closed (or the frames asked for are done).
pub fn run(
    options: WindowOptions,
    panels: Panels,
    worker: Worker,
    event_loop: EventLoop<()>,
) -> anyhow::Result<Outcome> {
    let mut app = App {
        options,
        panels,
        worker: Some(worker),
        gfx: None,
        error: None,
        counted: 0,
        counting_since: None,
        last_frame: Instant::now(),
        outcome: None,
        recording: None,
        recorded: None,
    };
    event_loop.run_app(&mut app)?;
    if let Some(error) = app.error {
        return Err(error);
    }
    app.outcome
        .ok_or_else(|| anyhow::anyhow!("the window closed before it was set up"))
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    surface_config: wgpu::SurfaceConfiguration,
    adapter: String,
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// Draws the scene into textures of the surface's format.
    renderer: Renderer,
    /// Draws exported pictures (a renderer serves one format).
    export_renderer: Option<Renderer>,
    scene: Option<SceneTarget>,
    /// Whether the scene is copied into the surface (else egui draws it as an image).
    copy_scene: bool,
    clear: wgpu::Color,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

struct SceneTarget {
    size: [u32; 2],
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// Its registration with egui, for the image fallback.
    id: Option<egui::TextureId>,
}

struct App {
    options: WindowOptions,
    panels: Panels,
    worker: Option<Worker>,
    gfx: Option<Gfx>,
    error: Option<anyhow::Error>,
    /// Frames drawn since the system first appeared, and when that was.
    counted: u64,
    counting_since: Option<Instant>,
    last_frame: Instant,
    outcome: Option<Outcome>,
    recording: Option<Recording>,
    recorded: Option<Result<(PathBuf, usize), String>>,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match Gfx::new(event_loop, &self.options) {
            Ok(gfx) => {
                gfx.window.request_redraw();
                self.gfx = Some(gfx);
            }
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(gfx) = &mut self.gfx else { return };
        let response = gfx.egui_state.on_window_event(&gfx.window, &event);
        match event {
            WindowEvent::CloseRequested => self.close(event_loop),
            WindowEvent::Resized(size) => {
                gfx.surface_config.width = size.width.max(1);
                gfx.surface_config.height = size.height.max(1);
                gfx.surface.configure(&gfx.device, &gfx.surface_config);
                gfx.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.error = Some(e);
                    self.close(event_loop);
                }
            }
            _ => {
                if response.repaint {
                    gfx.window.request_redraw();
                }
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(gfx) = &self.gfx else { return };
        if self.options.frames.is_some() {
            // Scripted runs draw flat out: their frame rate is what they measure.
            gfx.window.request_redraw();
            event_loop.set_control_flow(ControlFlow::Poll);
            return;
        }
        let next = self.last_frame + FRAME_INTERVAL;
        if Instant::now() >= next {
            gfx.window.request_redraw();
        } else {
            event_loop.set_control_flow(ControlFlow::WaitUntil(next));
        }
    }
}

impl App {
    fn close(&mut self, event_loop: &ActiveEventLoop) {
        self.stop_recording();
        if let Some(gfx) = &self.gfx {
            // Hide first: the simulation thread may take a moment to notice and finish.
            gfx.window.set_visible(false);
        }
        if self.outcome.is_none() {
            self.outcome = Some(self.outcome_now());
        }
        if let Some(worker) = self.worker.take()
            && !worker.shutdown()
            && self.error.is_none()
        {
            self.error = Some(anyhow::anyhow!("the simulation thread panicked"));
        }
        event_loop.exit();
    }

    fn outcome_now(&self) -> Outcome {
        let gfx = self.gfx.as_ref();
        let ppp = gfx.map_or(1.0, |g| g.egui_ctx.pixels_per_point());
        let px = |r: egui::Rect| [r.min.x * ppp, r.min.y * ppp, r.max.x * ppp, r.max.y * ppp];
        let frame = self.panels.frame();
        Outcome {
            frames: self.counted,
            seconds: self
                .counting_since
                .map_or(0.0, |t| t.elapsed().as_secs_f64()),
            adapter: gfx.map_or_else(String::new, |g| g.adapter.clone()),
            particles: frame.map_or(0, |f| f.snapshot.len()),
            dim: frame.map_or(0, |f| f.snapshot.dim),
            scene_rect: self.panels.scene_rect.map(px),
            plots_rect: self.panels.plots_rect.map(px),
            collision_rate: frame.map_or(0.0, |f| f.collision_rate),
            time: frame.map_or(0.0, |f| f.measurements.time),
            state: self.panels.state_text(),
            recorded: self.recorded.clone(),
            view: self.panels.view_text(),
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f64();
        self.last_frame = now;
        if dt > 0.0 {
            self.panels.fps = 0.9 * self.panels.fps + 0.1 / dt;
        }
        let Some(worker) = &mut self.worker else {
            return Ok(());
        };
        // The frame first: its run's start report was sent before it, so it is among these.
        let frame = worker.latest();
        for report in worker.reports() {
            self.panels.on_report(report);
        }
        if let Some(frame) = frame {
            self.panels.on_frame(frame);
        }
        for command in self.panels.take_commands() {
            worker.send(command);
        }
        let Some(gfx) = &mut self.gfx else {
            return Ok(());
        };
        // A picture that cannot be drawn is reported in the panels; the window carries on.
        let scale = gfx.prepare_scene(&mut self.panels).unwrap_or_else(|e| {
            self.panels.report_error(e.to_string());
            None
        });
        // A run that has paused or stopped draws nothing new to wait for.
        let settled = self
            .panels
            .frame()
            .is_some_and(|f| f.state != RunState::Running);
        let last = self.options.frames.is_some_and(|n| {
            self.counted + 1 >= n && (self.panels.plotted_points() >= 2 || settled)
        });
        let shown = self.panels.frame().is_some() && scale.is_some();
        let screenshot = if last && shown {
            self.options.screenshot.clone()
        } else {
            None
        };
        let actions = gfx.draw(&mut self.panels, scale, screenshot.as_deref())?;
        // Recordings start and stop after the other actions, which borrow the window's device.
        let mut recording = Vec::new();
        for action in actions {
            match action {
                Action::Send(command) => {
                    worker.send(command);
                }
                Action::ExportPng {
                    path,
                    width,
                    height,
                } => {
                    let result = gfx.export_png(&self.panels, &path, width, height);
                    self.panels.report_export(result.map(|()| path));
                }
                other => recording.push(other),
            }
        }
        for action in recording {
            match action {
                Action::StartRecording { path, size } => self.start_recording(path, size),
                Action::StopRecording => self.stop_recording(),
                _ => {}
            }
        }
        if shown {
            if let Some(path) = self.options.record.take() {
                let size = self.panels.movie_size();
                self.start_recording(path, size);
            }
            self.record_frame();
            if self.counting_since.is_none() {
                self.counting_since = Some(Instant::now());
            }
            self.counted += 1;
        }
        if last && shown {
            self.close(event_loop);
        }
        Ok(())
    }
}

impl Gfx {
    fn new(event_loop: &ActiveEventLoop, options: &WindowOptions) -> anyhow::Result<Self> {
        let attributes = Window::default_attributes()
            .with_title(format!("clump explorer: {}", options.title))
            .with_inner_size(winit::dpi::PhysicalSize::new(
                options.size[0],
                options.size[1],
            ));
        let window = Arc::new(event_loop.create_window(attributes)?);
        let mut desc = wgpu::InstanceDescriptor::new_with_display_handle(Box::new(
            event_loop.owned_display_handle(),
        ));
        desc.backends = wgpu::Backends::all();
        let instance = wgpu::Instance::new(desc.with_env());
        let surface = instance.create_surface(window.clone())?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(RenderError::from)?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("clump explorer"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(RenderError::from)?;
        let info = adapter.get_info();
        let caps = surface.get_capabilities(&adapter);
        // egui wants a gamma-space target (it encodes colours itself).
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or(caps.formats.first().copied())
            .ok_or_else(|| anyhow::anyhow!("the window surface offers no pixel format"))?;
        let size = window.inner_size();
        let mut surface_config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| anyhow::anyhow!("the graphics adapter cannot draw into this window"))?;
        surface_config.format = format;
        surface_config.view_formats = vec![];
        let copy_scene = caps.usages.contains(wgpu::TextureUsages::COPY_DST);
        if copy_scene {
            surface_config.usage |= wgpu::TextureUsages::COPY_DST;
        }
        surface_config.present_mode = if options.frames.is_some() {
            wgpu::PresentMode::AutoNoVsync
        } else {
            wgpu::PresentMode::AutoVsync
        };
        surface.configure(&device, &surface_config);
        let renderer = Renderer::new(&device, &queue, format)?;
        let egui_ctx = egui::Context::default();
        egui_ctx.set_visuals(egui::Visuals::dark());
        egui_ctx.set_zoom_factor(options.ui_scale);
        // The panels' fill, as the surface stores it: gamma-encoded bytes (or linear for sRGB).
        let fill = egui_ctx.global_style().visuals.panel_fill;
        let channel = |c: u8| {
            if format.is_srgb() {
                egui::ecolor::linear_f32_from_gamma_u8(c) as f64
            } else {
                c as f64 / 255.0
            }
        };
        let clear = wgpu::Color {
            r: channel(fill.r()),
            g: channel(fill.g()),
            b: channel(fill.b()),
            a: 1.0,
        };
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(device.limits().max_texture_dimension_2d as usize),
        );
        // Dithering costs every fragment a noise computation, which a software renderer feels.
        let egui_renderer = egui_wgpu::Renderer::new(
            &device,
            format,
            egui_wgpu::RendererOptions {
                dithering: false,
                ..Default::default()
            },
        );
        Ok(Self {
            window,
            surface,
            surface_config,
            adapter: format!("{} ({:?})", info.name, info.backend),
            device,
            queue,
            renderer,
            export_renderer: None,
            scene: None,
            copy_scene,
            clear,
            egui_ctx,
            egui_state,
            egui_renderer,
        })
    }

    /// Uploads the newest snapshot for the scene; returns the colour range, or `None` if there
    /// is nothing to draw yet.
    fn prepare_scene(&mut self, panels: &mut Panels) -> Result<Option<ColorScale>, RenderError> {
        let Some(size) = panels.scene_texture_size(self.egui_ctx.pixels_per_point()) else {
            return Ok(None);
        };
        if self.scene.as_ref().is_none_or(|s| s.size != size) {
            let texture = texture_2d(
                &self.device,
                "clump explorer scene",
                size,
                self.surface_config.format,
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let old = self.scene.take().and_then(|s| s.id);
            let id = match (self.copy_scene, old) {
                (true, _) => None,
                (false, Some(id)) => {
                    self.egui_renderer.update_egui_texture_from_wgpu_texture(
                        &self.device,
                        &view,
                        wgpu::FilterMode::Nearest,
                        id,
                    );
                    Some(id)
                }
                (false, None) => Some(self.egui_renderer.register_native_texture(
                    &self.device,
                    &view,
                    wgpu::FilterMode::Nearest,
                )),
            };
            self.scene = Some(SceneTarget {
                size,
                texture,
                view,
                id,
            });
        }
        let Some(frame) = panels.frame() else {
            return Ok(None);
        };
        Ok(Some(
            self.renderer.prepare(&frame.snapshot, &panels.view())?,
        ))
    }

    /// Lays the panels out and draws scene and panels into the window (and into `screenshot`).
    fn draw(
        &mut self,
        panels: &mut Panels,
        scale: Option<ColorScale>,
        screenshot: Option<&std::path::Path>,
    ) -> anyhow::Result<Vec<Action>> {
        let raw = self.egui_state.take_egui_input(&self.window);
        let image = SceneImage {
            texture: self.scene.as_ref().and_then(|s| s.id),
            scale,
        };
        let (mut output, actions) = panels.run(&self.egui_ctx, raw, image);
        self.egui_state
            .handle_platform_output(&self.window, output.platform_output);
        let jobs = self
            .egui_ctx
            .tessellate(output.shapes, output.pixels_per_point);
        // Every delta is taken out here: epaint insists that none is dropped unapplied.
        for (id, deltas) in output.textures_delta.set.drain() {
            for delta in &deltas {
                self.egui_renderer
                    .update_texture(&self.device, &self.queue, id, delta);
            }
        }
        let freed = std::mem::take(&mut output.textures_delta.free);

        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("clump explorer frame"),
            });
        if let (Some(scene), Some(_)) = (&self.scene, scale) {
            self.renderer.render(&mut encoder, &scene.view)?;
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.surface_config.width, self.surface_config.height],
            pixels_per_point: output.pixels_per_point,
        };
        let extra = self.egui_renderer.update_buffers(
            &self.device,
            &self.queue,
            &mut encoder,
            &jobs,
            &screen,
        );
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame) => Some(frame),
            wgpu::CurrentSurfaceTexture::Suboptimal(frame) => {
                self.surface.configure(&self.device, &self.surface_config);
                Some(frame)
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.surface_config);
                None
            }
            // Timeout, occluded, a validation error: skip this frame.
            _ => None,
        };
        let ppp = output.pixels_per_point;
        // Where the scene goes: the rect egui laid out for it, in pixels.
        let origin = panels.scene_rect.map(|r| {
            [
                (r.min.x * ppp).round() as u32,
                (r.min.y * ppp).round() as u32,
            ]
        });
        let draw_scene = scale.is_some();
        if let Some(frame) = &frame {
            self.compose(
                &mut encoder,
                &frame.texture,
                origin,
                draw_scene,
                &jobs,
                &screen,
            );
        }
        let capture = screenshot.map(|_| {
            let texture = offscreen_texture(
                &self.device,
                self.surface_config.format,
                self.surface_config.width,
                self.surface_config.height,
                "clump explorer screenshot",
            );
            self.compose(&mut encoder, &texture, origin, draw_scene, &jobs, &screen);
            let buffer = record_readback(&self.device, &mut encoder, &texture);
            (texture, buffer)
        });
        self.queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        if let Some(frame) = frame {
            self.window.pre_present_notify();
            self.queue.present(frame);
        }
        for id in &freed {
            self.egui_renderer.free_texture(id);
        }
        if let (Some(path), Some((texture, buffer))) = (screenshot, capture) {
            let image = finish_readback(&self.device, &buffer, &texture)
                .map_err(|e| anyhow::anyhow!("reading the screenshot back failed: {e}"))?;
            image.save(path).map_err(|e| {
                anyhow::anyhow!("cannot write the screenshot {}: {e}", path.display())
            })?;
        }
        Ok(actions)
    }

    /// Clears `target`, copies the scene texture to `origin` (when it fits; right after a resize
    /// it may not until the next frame) and draws egui over it.
    fn compose(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::Texture,
        origin: Option<[u32; 2]>,
        draw_scene: bool,
        jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) {
        let view = target.create_view(&wgpu::TextureViewDescriptor::default());
        let pass = |encoder: &mut wgpu::CommandEncoder, load| {
            encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("clump explorer window"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime()
        };
        drop(pass(encoder, wgpu::LoadOp::Clear(self.clear)));
        if let (true, true, Some(scene), Some(at)) =
            (self.copy_scene, draw_scene, &self.scene, origin)
            && at[0] + scene.size[0] <= target.width()
            && at[1] + scene.size[1] <= target.height()
        {
            encoder.copy_texture_to_texture(
                scene.texture.as_image_copy(),
                wgpu::TexelCopyTextureInfo {
                    texture: target,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: at[0],
                        y: at[1],
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                scene.texture.size(),
            );
        }
        let mut egui_pass = pass(encoder, wgpu::LoadOp::Load);
        self.egui_renderer.render(&mut egui_pass, jobs, screen);
    }

    /// The current snapshot at `width` x `height` with a colour bar, as a PNG, drawn as a
    /// recording's frames are.
    fn export_png(
        &mut self,
        panels: &Panels,
        path: &std::path::Path,
        width: u32,
        height: u32,
    ) -> Result<(), String> {
        save_png(&self.capture(panels, [width, height])?, path)
    }
}

/// The renderer of exported pictures and recordings in `slot`, made at the first use.
fn export_renderer<'a>(
    slot: &'a mut Option<Renderer>,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
) -> Result<&'a mut Renderer, String> {
    if slot.is_none() {
        *slot = Some(Renderer::new(device, queue, EXPORT_FORMAT).map_err(|e| e.to_string())?);
    }
    Ok(slot.as_mut().expect("the renderer was made above"))
}
