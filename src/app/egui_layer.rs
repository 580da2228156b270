//! egui over the window, as egui_glow's `EguiGlow` runs and paints it, except that the side panel's
//! pixels are kept: a redraw puts the panel's strip of the window back from a copy, paints again
//! only the part of it that the shapes which changed cover (none for an orbit or a zoom, the frame
//! line and slider for a playing trajectory), and paints what egui draws over the scene. On
//! llvmpipe, painting the whole panel took ≈ 4.3 ms of a redraw at 1280×800; putting it back takes
//! ≈ 2.4 ms while the view turns and ≈ 1.9 ms playing, most of it the strip's blit (docs/viewer.md).
//! The panel's figures are held for [`super::panel::STATS_HELD`] so that they do not change every
//! redraw.

use std::sync::Arc;

use egui::epaint::ClippedShape;
use egui_glow::egui_winit::{self, winit};

use crate::render::target::FramebufferStrip;

/// What a paint's pixels in the panel's strip depend on besides the shapes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaintSetting {
    /// The framebuffer's size, pixels.
    pub size: [u32; 2],
    /// egui's pixels per point.
    pub pixels_per_point: f32,
    /// The panel's strip: the pixels left of this column (the scene starts there).
    pub panel_px: u32,
    /// The colour the strip was cleared to before egui painted.
    pub background: [f32; 3],
}

/// The panel's strip of the last paint, and what it was painted from.
pub struct KeptPanel {
    strip: FramebufferStrip,
    /// The last paint's shapes and setting.
    last: Option<(Vec<ClippedShape>, PaintSetting)>,
    /// The strip holds the pixels those shapes painted there.
    valid: bool,
    /// Paints that put the strip back whole (for the log and the tests).
    pub reused: u64,
    /// Paints that put the strip back and painted only the part of it that changed.
    pub patched: u64,
}

/// Pixels around a changed shape's bounds that are painted again with it (egui's feathering
/// reaches ≈ 1 px past a shape, a glyph may reach past its line).
const CHANGE_MARGIN_PX: f32 = 4.0;

/// The area (points) the shapes that differ between `old` and `new` cover, old and new, grown by
/// [`CHANGE_MARGIN_PX`]: `Rect::NOTHING` where none differs; `None` where the lists cannot be
/// compared shape by shape (other lengths, a transformed shape).
fn changed_area(old: &[ClippedShape], new: &[ClippedShape], pixels_per_point: f32) -> Option<egui::Rect> {
    if old.len() != new.len() {
        return None;
    }
    let mut area = egui::Rect::NOTHING;
    for (a, b) in old.iter().zip(new) {
        if a == b {
            continue;
        }
        for s in [a, b] {
            if s.transform_after_tessellation != egui::emath::TSTransform::IDENTITY {
                return None;
            }
            let covered = s.shape.visual_bounding_rect().intersect(s.clip_rect);
            if covered.is_positive() {
                area |= covered;
            }
        }
    }
    Some(if area.is_positive() { area.expand(CHANGE_MARGIN_PX / pixels_per_point) } else { egui::Rect::NOTHING })
}

/// `shapes` drawn only within `area` (points): each clipped to it, those outside it left out.
fn clipped_to(shapes: &[ClippedShape], area: egui::Rect) -> Vec<ClippedShape> {
    shapes
        .iter()
        .filter_map(|s| {
            let clip = s.clip_rect.intersect(area);
            clip.is_positive().then(|| ClippedShape { clip_rect: clip, ..s.clone() })
        })
        .collect()
}

impl KeptPanel {
    /// A panel with nothing kept yet.
    pub fn new(gl: &glow::Context) -> Result<KeptPanel, String> {
        Ok(KeptPanel { strip: FramebufferStrip::new(gl)?, last: None, valid: false, reused: 0, patched: 0 })
    }

    /// Paint `shapes` (with their textures' changes) into `target` (`None`: the window), bound,
    /// over a strip left of `setting.panel_px` of `setting.background`: the strip is cleared to it
    /// here, where it is painted whole, so that a strip put back is not cleared first (≈ 0.6 ms a
    /// redraw of a 300×800 strip on llvmpipe). The same pixels as painting everything. Where the
    /// setting is the last paint's and nothing in egui's textures changed, the strip is put back
    /// from its copy, and of it only the area that the shapes which changed cover (a playing
    /// trajectory's frame line and slider) is cleared and painted again, with every shape that
    /// reaches into it, clipped to it; then what lies right of the strip is painted. The strip
    /// is copied whole after a paint of everything, and only its changed part after a paint of
    /// that part.
    pub fn paint(
        &mut self,
        ctx: &egui::Context,
        painter: &mut egui_glow::Painter,
        target: Option<glow::Framebuffer>,
        shapes: Vec<ClippedShape>,
        mut textures: egui::TexturesDelta,
        setting: PaintSetting,
    ) {
        let textures_changed = !textures.is_empty();
        #[allow(clippy::iter_over_hash_type)] // each texture's deltas in order; textures in any
        for (id, deltas) in textures.set.drain() {
            for delta in deltas {
                painter.set_texture(id, &delta);
            }
        }
        let [_, height] = setting.size;
        let strip = (setting.panel_px.min(setting.size[0]), height);
        let ppp = setting.pixels_per_point;
        let kept = !textures_changed && self.valid && strip.0 > 0 && self.strip.holds(strip.0, strip.1);
        let changed = match &self.last {
            Some((old, k)) if kept && *k == setting => changed_area(old, &shapes, ppp),
            _ => None,
        };
        // the strip in points, and the changed part of it in whole pixels
        let strip_area =
            egui::Rect::from_min_max(egui::Pos2::ZERO, egui::pos2(strip.0 as f32 / ppp, strip.1 as f32 / ppp));
        let patch = changed.map(|c| {
            let c = c.intersect(strip_area);
            let px = |v: f32, round: fn(f32) -> f32| round(v * ppp) / ppp;
            egui::Rect::from_min_max(
                egui::pos2(px(c.min.x, f32::floor), px(c.min.y, f32::floor)),
                egui::pos2(px(c.max.x, f32::ceil), px(c.max.y, f32::ceil)),
            )
        });
        match patch {
            // a large change is painted whole: as cheap, and no copy of the old strip is read
            Some(p) if p.area() <= 0.5 * strip_area.area() => {
                let gl = painter.gl().clone();
                self.strip.restore(&gl, target);
                let left = strip_area.max.x;
                let mut again = Vec::new();
                let mut painted = None;
                if p.is_positive() {
                    let rect = [
                        (p.min.x * ppp).round() as u32,
                        (p.min.y * ppp).round() as u32,
                        (p.max.x * ppp).round() as u32,
                        (p.max.y * ppp).round() as u32,
                    ];
                    crate::render::target::clear_rect_from_top(&gl, target, strip.1, rect, setting.background);
                    again = clipped_to(&shapes, p);
                    painted = Some(rect);
                }
                let scene = egui::Rect::from_min_max(egui::pos2(left, 0.0), egui::pos2(f32::INFINITY, f32::INFINITY));
                again.extend(clipped_to(&shapes, scene));
                painter.paint_primitives(setting.size, ppp, &ctx.tessellate(again, ppp));
                if let Some(rect) = painted {
                    self.strip.store_part(&gl, target, rect);
                    self.patched += 1;
                    log::trace!("panel kept: {p:?} of its strip painted again ({} times)", self.patched);
                } else {
                    self.reused += 1;
                    log::trace!("panel kept: its strip put back ({} times)", self.reused);
                }
            }
            _ => {
                let gl = painter.gl().clone();
                crate::render::target::clear_rect_from_top(
                    &gl,
                    target,
                    strip.1,
                    [0, 0, strip.0, strip.1],
                    setting.background,
                );
                painter.paint_primitives(setting.size, ppp, &ctx.tessellate(shapes.clone(), ppp));
                self.valid = strip.0 > 0;
                if self.valid {
                    self.strip.store(&gl, target, strip.0, strip.1);
                }
            }
        }
        #[allow(clippy::iter_over_hash_type)] // freed in any order
        for id in textures.free.drain() {
            painter.free_texture(id);
        }
        self.last = Some((shapes, setting));
    }

    /// Release the GL objects.
    pub fn destroy(self, gl: &glow::Context) {
        self.strip.destroy(gl);
    }
}

/// egui in the window: egui_glow's context, input and painter, run here so that the shapes reach
/// [`KeptPanel`].
pub struct EguiLayer {
    /// egui_glow's parts (its own `run` and `paint` are not used).
    pub glow: egui_glow::EguiGlow,
    viewport_info: egui::ViewportInfo,
    shapes: Vec<ClippedShape>,
    pixels_per_point: f32,
    textures: egui::TexturesDelta,
    /// The panel's strip, kept between paints.
    pub kept: KeptPanel,
}

impl EguiLayer {
    /// egui for the window whose GL context `gl` is current.
    pub fn new(event_loop: &winit::event_loop::ActiveEventLoop, gl: &Arc<glow::Context>) -> Result<EguiLayer, String> {
        let glow = egui_glow::EguiGlow::new(event_loop, Arc::clone(gl), None, None, true);
        let kept = KeptPanel::new(gl)?;
        Ok(EguiLayer {
            glow,
            viewport_info: egui::ViewportInfo::default(),
            shapes: Vec::new(),
            pixels_per_point: 1.0,
            textures: egui::TexturesDelta::default(),
            kept,
        })
    }

    /// egui's context.
    pub fn ctx(&self) -> &egui::Context {
        &self.glow.egui_ctx
    }

    /// Hand a window event to egui.
    pub fn on_window_event(
        &mut self,
        window: &winit::window::Window,
        event: &winit::event::WindowEvent,
    ) -> egui_winit::EventResponse {
        self.glow.on_window_event(window, event)
    }

    /// Run the UI (as `EguiGlow::run`); [`EguiLayer::paint`] paints what it made.
    pub fn run(&mut self, window: &winit::window::Window, run_ui: impl FnMut(&mut egui::Ui)) {
        let raw_input = self.glow.egui_winit.take_egui_input(window);
        let egui::FullOutput { platform_output, textures_delta, shapes, pixels_per_point, viewport_output } =
            self.glow.egui_ctx.run_ui(raw_input, run_ui);
        for (_, egui::ViewportOutput { commands, .. }) in viewport_output {
            let mut asked = Default::default();
            egui_winit::process_viewport_commands(
                &self.glow.egui_ctx,
                &mut self.viewport_info,
                commands,
                window,
                &mut asked,
            );
            // as EguiGlow says of them (the panel asks for none)
            #[allow(clippy::iter_over_hash_type)]
            for action in asked {
                log::warn!("{action:?} not supported by the viewer's egui");
            }
        }
        self.glow.egui_winit.handle_platform_output(window, platform_output);
        self.shapes = shapes;
        self.pixels_per_point = pixels_per_point;
        self.textures.append(textures_delta);
    }

    /// Paint the last run's shapes into the window's default framebuffer, bound, over a panel
    /// strip left of `panel_px` of `background` ([`KeptPanel::paint`] clears it where it paints
    /// it whole).
    pub fn paint(&mut self, window: &winit::window::Window, panel_px: u32, background: [f32; 3]) {
        let shapes = std::mem::take(&mut self.shapes);
        let textures = std::mem::take(&mut self.textures);
        let setting = PaintSetting {
            size: window.inner_size().into(),
            pixels_per_point: self.pixels_per_point,
            panel_px,
            background,
        };
        let ctx = self.glow.egui_ctx.clone();
        self.kept.paint(&ctx, &mut self.glow.painter, None, shapes, textures, setting);
    }

    /// Release the GL objects.
    pub fn destroy(mut self) {
        let gl = Arc::clone(self.glow.painter.gl());
        self.glow.destroy();
        self.kept.destroy(&gl);
    }
}
