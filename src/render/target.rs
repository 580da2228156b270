//! An offscreen render target for the `best` pipeline: colour (RGBA8, or RGBA32F to see NaN and
//! values past 1), an R32UI picking buffer (atom index + 1) and a depth buffer that is 32-bit float
//! (what reversed-Z needs) or 24-bit fixed (the window's kind, for comparisons). The viewer draws into
//! it and blits the colour to the window, whose default framebuffer only has 24-bit depth. GL calls
//! only; it never opens windows or contexts.

#![allow(unsafe_code)]

use glow::HasContext;

use super::gl_util::read_image;

/// Format of the colour attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorFormat {
    /// 8 bits per channel, clamped to 0–1 on write.
    Rgba8,
    /// 32-bit float per channel: NaN, infinity and values past 1 survive, for stress tests.
    Rgba32F,
}

/// Format of the depth attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthFormat {
    /// `DEPTH_COMPONENT32F`: needed for reversed-Z.
    Float32,
    /// `DEPTH_COMPONENT24`: what a window's default framebuffer usually has.
    Fixed24,
}

/// A framebuffer object with colour (attachment 0), picking ids (attachment 1) and depth.
pub struct RenderTarget {
    framebuffer: glow::Framebuffer,
    color: glow::Renderbuffer,
    ids: glow::Renderbuffer,
    depth: glow::Renderbuffer,
    width: u32,
    height: u32,
    color_format: ColorFormat,
    depth_format: DepthFormat,
}

impl RenderTarget {
    /// Make a `width`×`height` target with these formats; it is left bound.
    pub fn new(
        gl: &glow::Context,
        width: u32,
        height: u32,
        color_format: ColorFormat,
        depth_format: DepthFormat,
    ) -> Result<RenderTarget, String> {
        let (framebuffer, color, ids, depth) = unsafe {
            (gl.create_framebuffer()?, gl.create_renderbuffer()?, gl.create_renderbuffer()?, gl.create_renderbuffer()?)
        };
        let mut target =
            RenderTarget { framebuffer, color, ids, depth, width: 0, height: 0, color_format, depth_format };
        if let Err(e) = target.resize(gl, width, height) {
            target.destroy(gl);
            return Err(e);
        }
        Ok(target)
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The depth format.
    pub fn depth_format(&self) -> DepthFormat {
        self.depth_format
    }

    /// Reallocate the attachments at a new size (no-op when unchanged); leaves the target bound.
    pub fn resize(&mut self, gl: &glow::Context, width: u32, height: u32) -> Result<(), String> {
        let (width, height) = (width.max(1), height.max(1));
        self.bind(gl);
        if (width, height) == (self.width, self.height) {
            return Ok(());
        }
        let color = match self.color_format {
            ColorFormat::Rgba8 => glow::RGBA8,
            ColorFormat::Rgba32F => glow::RGBA32F,
        };
        let depth = match self.depth_format {
            DepthFormat::Float32 => glow::DEPTH_COMPONENT32F,
            DepthFormat::Fixed24 => glow::DEPTH_COMPONENT24,
        };
        unsafe {
            let max = gl.get_parameter_i32(glow::MAX_RENDERBUFFER_SIZE).max(1) as u32;
            if width > max || height > max {
                return Err(format!("{width}×{height} is larger than this GL's framebuffer limit of {max}"));
            }
            for (rb, format, attachment) in [
                (self.color, color, glow::COLOR_ATTACHMENT0),
                (self.ids, glow::R32UI, glow::COLOR_ATTACHMENT1),
                (self.depth, depth, glow::DEPTH_ATTACHMENT),
            ] {
                gl.bind_renderbuffer(glow::RENDERBUFFER, Some(rb));
                gl.renderbuffer_storage(glow::RENDERBUFFER, format, width as i32, height as i32);
                gl.framebuffer_renderbuffer(glow::FRAMEBUFFER, attachment, glow::RENDERBUFFER, Some(rb));
            }
            gl.bind_renderbuffer(glow::RENDERBUFFER, None);
            gl.draw_buffers(&[glow::COLOR_ATTACHMENT0, glow::COLOR_ATTACHMENT1]);
            let status = gl.check_framebuffer_status(glow::FRAMEBUFFER);
            if status != glow::FRAMEBUFFER_COMPLETE {
                return Err(format!("the render target is incomplete (status 0x{status:x})"));
            }
        }
        self.width = width;
        self.height = height;
        Ok(())
    }

    /// Make a `width`×`height` target (RGBA8 colour, 32-bit float depth), run `draw` with it bound,
    /// read its colour back (RGBA8, row 0 at the top) and release it; the framebuffer bound before
    /// is bound again. An error where GL cannot make a target that large (its framebuffer limit).
    pub fn draw_once(
        gl: &glow::Context,
        width: u32,
        height: u32,
        draw: impl FnOnce() -> Result<(), String>,
    ) -> Result<Vec<u8>, String> {
        let bound = unsafe { gl.get_parameter_framebuffer(glow::FRAMEBUFFER_BINDING) };
        let target = RenderTarget::new(gl, width, height, ColorFormat::Rgba8, DepthFormat::Float32)?;
        target.bind(gl);
        let drawn = draw().map(|()| target.read_rgba8(gl));
        target.destroy(gl);
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, bound) };
        drawn
    }

    /// Bind as the draw and read framebuffer.
    pub fn bind(&self, gl: &glow::Context) {
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.framebuffer)) };
    }

    /// Copy the colour, pixel for pixel, into the window's default framebuffer with its lower-left
    /// corner at (`x`, `y`) (GL window coordinates); leaves the default framebuffer bound.
    pub fn blit_color_to_window_at(&self, gl: &glow::Context, x: u32, y: u32) {
        copy_color(gl, Some(self.framebuffer), None, [0, 0, self.width, self.height], (x, y));
    }

    /// Colour as RGBA8, row 0 at the top (PNG order).
    pub fn read_rgba8(&self, gl: &glow::Context) -> Vec<u8> {
        let rgba: Vec<[u8; 4]> = self.read(gl, Some(glow::COLOR_ATTACHMENT0), (glow::RGBA, glow::UNSIGNED_BYTE));
        bytemuck::cast_slice(&rgba).to_vec()
    }

    /// Colour as f32 RGBA (unclamped with [`ColorFormat::Rgba32F`]), row 0 at the top.
    pub fn read_rgba_f32(&self, gl: &glow::Context) -> Vec<[f32; 4]> {
        self.read(gl, Some(glow::COLOR_ATTACHMENT0), (glow::RGBA, glow::FLOAT))
    }

    /// The picking id at pixel (`x`, `y`), row 0 at the top: the index + 1 of the atom drawn there
    /// (0 for background); `None` outside the target.
    pub fn id_at(&self, gl: &glow::Context, x: u32, y: u32) -> Option<u32> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let mut id = [0u32; 1];
        unsafe {
            gl.bind_framebuffer(glow::READ_FRAMEBUFFER, Some(self.framebuffer));
            gl.read_buffer(glow::COLOR_ATTACHMENT1);
            gl.pixel_store_i32(glow::PACK_ALIGNMENT, 4);
            gl.read_pixels(
                x as i32,
                (self.height - 1 - y) as i32,
                1,
                1,
                glow::RED_INTEGER,
                glow::UNSIGNED_INT,
                glow::PixelPackData::Slice(Some(bytemuck::cast_slice_mut(&mut id))),
            );
            gl.read_buffer(glow::COLOR_ATTACHMENT0);
            gl.bind_framebuffer(glow::READ_FRAMEBUFFER, None);
        }
        Some(id[0])
    }

    /// Picking ids (atom index + 1, 0 for background), row 0 at the top.
    pub fn read_ids(&self, gl: &glow::Context) -> Vec<u32> {
        self.read(gl, Some(glow::COLOR_ATTACHMENT1), (glow::RED_INTEGER, glow::UNSIGNED_INT))
    }

    /// Window depth (0–1) as f32, row 0 at the top.
    pub fn read_depth(&self, gl: &glow::Context) -> Vec<f32> {
        self.read(gl, None, (glow::DEPTH_COMPONENT, glow::FLOAT))
    }

    /// Release the framebuffer and its attachments.
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            gl.delete_framebuffer(self.framebuffer);
            for rb in [self.color, self.ids, self.depth] {
                gl.delete_renderbuffer(rb);
            }
        }
    }

    fn read<T: bytemuck::Pod>(&self, gl: &glow::Context, attachment: Option<u32>, format: (u32, u32)) -> Vec<T> {
        read_image(gl, Some(self.framebuffer), attachment, format, (self.width, self.height))
    }
}

/// Copy the colour of `source` (`None`: the window's back buffer) in `[x0, y0, x1, y1)` (GL window
/// coordinates) into `destination` (`None`: the window's), pixel for pixel, with that rectangle's
/// lower-left corner at `to`; leaves `destination` bound and the scissor test off (a blit obeys
/// it, and a UI painter may leave it on).
fn copy_color(
    gl: &glow::Context,
    source: Option<glow::Framebuffer>,
    destination: Option<glow::Framebuffer>,
    [x0, y0, x1, y1]: [u32; 4],
    (x, y): (u32, u32),
) {
    let [x0, y0, x1, y1, x, y] = [x0, y0, x1, y1, x, y].map(|v| v as i32);
    unsafe {
        gl.disable(glow::SCISSOR_TEST);
        gl.bind_framebuffer(glow::READ_FRAMEBUFFER, source);
        gl.read_buffer(if source.is_some() { glow::COLOR_ATTACHMENT0 } else { glow::BACK });
        gl.bind_framebuffer(glow::DRAW_FRAMEBUFFER, destination);
        let (w, h) = (x1 - x0, y1 - y0);
        gl.blit_framebuffer(x0, y0, x1, y1, x, y, x + w, y + h, glow::COLOR_BUFFER_BIT, glow::NEAREST);
        gl.bind_framebuffer(glow::FRAMEBUFFER, destination);
    }
}

/// A copy of the left strip of a framebuffer (the window's side panel, as egui painted it), to put
/// back unchanged at a later redraw instead of painting it again.
pub struct FramebufferStrip {
    framebuffer: glow::Framebuffer,
    color: glow::Renderbuffer,
    size: Option<(u32, u32)>,
}

impl FramebufferStrip {
    /// An empty strip (it holds nothing until [`FramebufferStrip::store`]).
    pub fn new(gl: &glow::Context) -> Result<FramebufferStrip, String> {
        let (framebuffer, color) = unsafe { (gl.create_framebuffer()?, gl.create_renderbuffer()?) };
        Ok(FramebufferStrip { framebuffer, color, size: None })
    }

    /// Copy the `width`×`height` strip at the lower left of `source` (`None`: the window's back
    /// buffer) into the strip, pixel for pixel; leaves `source` bound and the scissor test off.
    pub fn store(&mut self, gl: &glow::Context, source: Option<glow::Framebuffer>, width: u32, height: u32) {
        if self.size != Some((width, height)) {
            unsafe {
                gl.bind_renderbuffer(glow::RENDERBUFFER, Some(self.color));
                gl.renderbuffer_storage(glow::RENDERBUFFER, glow::RGBA8, width.max(1) as i32, height.max(1) as i32);
                gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.framebuffer));
                gl.framebuffer_renderbuffer(
                    glow::FRAMEBUFFER,
                    glow::COLOR_ATTACHMENT0,
                    glow::RENDERBUFFER,
                    Some(self.color),
                );
            }
            self.size = Some((width, height));
        }
        copy_color(gl, source, Some(self.framebuffer), [0, 0, width, height], (0, 0));
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, source) };
    }

    /// Copy only the rectangle `[x0, y0, x1, y1)` (pixels from the top left) of `source` into the
    /// strip it already holds (the part of the panel painted again); leaves `source` bound and the
    /// scissor test off.
    pub fn store_part(&self, gl: &glow::Context, source: Option<glow::Framebuffer>, [x0, y0, x1, y1]: [u32; 4]) {
        let Some((w, h)) = self.size else { return };
        let (x1, y1) = (x1.min(w), y1.min(h));
        if x0 < x1 && y0 < y1 {
            let rect = [x0, h - y1, x1, h - y0];
            copy_color(gl, source, Some(self.framebuffer), rect, (rect[0], rect[1]));
        }
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, source) };
    }

    /// Whether the strip holds a `width`×`height` copy.
    pub fn holds(&self, width: u32, height: u32) -> bool {
        self.size == Some((width, height))
    }

    /// Put the stored strip back at the lower left of `destination` (`None`: the window's default
    /// framebuffer); leaves `destination` bound and the scissor test off.
    pub fn restore(&self, gl: &glow::Context, destination: Option<glow::Framebuffer>) {
        let Some((w, h)) = self.size else { return };
        copy_color(gl, Some(self.framebuffer), destination, [0, 0, w, h], (0, 0));
    }

    /// Release the GL objects.
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            gl.delete_framebuffer(self.framebuffer);
            gl.delete_renderbuffer(self.color);
        }
    }
}

/// Clear the rectangle `[x0, y0, x1, y1)` of `target` (`None`: the window), in pixels from the top
/// left of a framebuffer `height` pixels high, to `background` (opaque): the panel's strip, whole
/// or the part of it painted again; leaves `target` bound and the scissor test off.
pub fn clear_rect_from_top(
    gl: &glow::Context,
    target: Option<glow::Framebuffer>,
    height: u32,
    [x0, y0, x1, y1]: [u32; 4],
    background: [f32; 3],
) {
    let [r, g, b] = background;
    let (x0, y0, x1, y1) = (x0 as i32, y0.min(height) as i32, x1 as i32, y1.min(height) as i32);
    unsafe {
        gl.bind_framebuffer(glow::FRAMEBUFFER, target);
        gl.clear_color(r, g, b, 1.0);
        gl.color_mask(true, true, true, true);
        gl.enable(glow::SCISSOR_TEST);
        gl.scissor(x0, height as i32 - y1, (x1 - x0).max(0), (y1 - y0).max(0));
        gl.clear(glow::COLOR_BUFFER_BIT);
        gl.disable(glow::SCISSOR_TEST);
    }
}

/// Undo what a UI painter leaves on that the renderers assume off: egui paints with the scissor
/// test enabled.
pub fn reset_after_ui(gl: &glow::Context) {
    unsafe { gl.disable(glow::SCISSOR_TEST) };
}

/// The window's back buffer (`width`×`height`) as RGBA8, row 0 at the top (PNG order), what the
/// next swap shows; opaque (alpha 255), whatever alpha the panel's blending left there.
pub fn read_window_rgba(gl: &glow::Context, width: u32, height: u32) -> Vec<u8> {
    let rgba: Vec<[u8; 4]> = read_image(gl, None, Some(glow::BACK), (glow::RGBA, glow::UNSIGNED_BYTE), (width, height));
    rgba.into_iter().flat_map(|[r, g, b, _]| [r, g, b, 255]).collect()
}
