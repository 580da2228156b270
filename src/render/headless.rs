//! Headless OpenGL: a surfaceless context on EGL's device platform (Mesa's software device, no X
//! server, no GPU needed) and a framebuffer object to draw into and read back. Used by `atomcast
//! render`, the benchmarks and the pixel tests. Nothing here opens a window, and a context that cannot
//! be made is an `Err` with the reason, never a panic or a silent fallback.

#![allow(unsafe_code)]

use std::ffi::CString;

use glow::HasContext;
use glutin::api::egl::context::PossiblyCurrentContext;
use glutin::api::egl::device::Device;
use glutin::api::egl::display::Display;
use glutin::config::{Api, ConfigSurfaceTypes, ConfigTemplateBuilder};
use glutin::context::{ContextApi, ContextAttributesBuilder, GlProfile, Version};
use glutin::prelude::*;

use super::gl_util::read_image;

/// A current, surfaceless GL context with an offscreen framebuffer: RGBA8 colour (attachment 0), an
/// R32UI picking buffer (attachment 1: atom index + 1, 0 for background) and a 32-bit float depth
/// buffer.
pub struct Headless {
    gl: glow::Context,
    _context: PossiblyCurrentContext,
    display: Display,
    framebuffer: glow::Framebuffer,
    color: glow::Renderbuffer,
    ids: glow::Renderbuffer,
    depth: glow::Renderbuffer,
    width: u32,
    height: u32,
    description: String,
}

/// The GL functions of `display`'s current context.
fn gl_functions(display: &Display) -> glow::Context {
    unsafe {
        glow::Context::from_loader_function(|name| match CString::new(name) {
            Ok(c) => display.get_proc_address(&c),
            Err(_) => std::ptr::null(),
        })
    }
}

impl Headless {
    /// Make a context on the EGL software device (or, failing that, the first EGL device), core 4.5
    /// where offered, else core 3.3, and a `width`×`height` framebuffer, bound.
    pub fn new(width: u32, height: u32) -> Result<Headless, String> {
        let width = width.max(1);
        let height = height.max(1);
        let devices: Vec<Device> = Device::query_devices()
            .map_err(|e| format!("no EGL devices can be listed (is Mesa's libEGL installed?): {e}"))?
            .collect();
        let device = devices
            .iter()
            .find(|d| d.extensions().contains("EGL_MESA_device_software"))
            .or_else(|| devices.first())
            .ok_or("EGL lists no device: cannot make a headless OpenGL context")?;
        let display = unsafe { Display::with_device(device, None) }
            .map_err(|e| format!("cannot open an EGL display on the device: {e}"))?;
        let template =
            ConfigTemplateBuilder::new().with_surface_type(ConfigSurfaceTypes::empty()).with_api(Api::OPENGL).build();
        let config = unsafe { display.find_configs(template) }
            .map_err(|e| format!("no EGL config for OpenGL without a surface: {e}"))?
            .next()
            .ok_or("no EGL config for OpenGL without a surface")?;
        let mut last_error = String::new();
        let mut context = None;
        for (major, minor) in [(4, 5), (3, 3)] {
            let attributes = ContextAttributesBuilder::new()
                .with_profile(GlProfile::Core)
                .with_context_api(ContextApi::OpenGl(Some(Version::new(major, minor))))
                .build(None);
            match unsafe { display.create_context(&config, &attributes) } {
                Ok(c) => {
                    context = Some(c);
                    break;
                }
                Err(e) => last_error = format!("core {major}.{minor}: {e}"),
            }
        }
        let context = context.ok_or_else(|| format!("cannot create an OpenGL core context ({last_error})"))?;
        let context =
            context.make_current_surfaceless().map_err(|e| format!("cannot make the context current: {e}"))?;
        let gl = gl_functions(&display);
        let description = unsafe {
            format!(
                "{} / {} ({})",
                gl.get_parameter_string(glow::VERSION),
                gl.get_parameter_string(glow::RENDERER),
                device.name().or(device.vendor()).unwrap_or("EGL device"),
            )
        };
        log::info!("headless OpenGL: {description}");
        let (framebuffer, color, ids, depth) = unsafe {
            let framebuffer = gl.create_framebuffer()?;
            let color = gl.create_renderbuffer()?;
            let ids = gl.create_renderbuffer()?;
            let depth = gl.create_renderbuffer()?;
            (framebuffer, color, ids, depth)
        };
        let mut headless =
            Headless { gl, _context: context, display, framebuffer, color, ids, depth, width, height, description };
        headless.resize(width, height)?;
        Ok(headless)
    }

    /// The GL functions of this context.
    pub fn gl(&self) -> &glow::Context {
        &self.gl
    }

    /// Another handle on this context's GL functions, for code that keeps one of its own (egui's
    /// painter).
    pub fn gl_handle(&self) -> std::sync::Arc<glow::Context> {
        std::sync::Arc::new(gl_functions(&self.display))
    }

    /// `glClipControl` of this context, where it has one (reversed-Z for `best`).
    pub fn clip_control(&self) -> Option<super::best::ClipControl> {
        use glutin::prelude::GlDisplay;
        super::best::ClipControl::load(&self.gl, |name| self.display.get_proc_address(name))
    }

    /// GL version, renderer and EGL device, for logs and benchmark headers.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Framebuffer width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Framebuffer height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Reallocate the attachments at a new size and bind the framebuffer.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), String> {
        let width = width.max(1);
        let height = height.max(1);
        let gl = &self.gl;
        unsafe {
            let max = gl.get_parameter_i32(glow::MAX_RENDERBUFFER_SIZE).max(1) as u32;
            if width > max || height > max {
                return Err(format!("{width}×{height} is larger than this GL's framebuffer limit of {max}"));
            }
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.framebuffer));
            for (rb, format, attachment) in [
                (self.color, glow::RGBA8, glow::COLOR_ATTACHMENT0),
                (self.ids, glow::R32UI, glow::COLOR_ATTACHMENT1),
                (self.depth, glow::DEPTH_COMPONENT32F, glow::DEPTH_ATTACHMENT),
            ] {
                gl.bind_renderbuffer(glow::RENDERBUFFER, Some(rb));
                gl.renderbuffer_storage(glow::RENDERBUFFER, format, width as i32, height as i32);
                gl.framebuffer_renderbuffer(glow::FRAMEBUFFER, attachment, glow::RENDERBUFFER, Some(rb));
            }
            gl.bind_renderbuffer(glow::RENDERBUFFER, None);
            gl.draw_buffers(&[glow::COLOR_ATTACHMENT0, glow::COLOR_ATTACHMENT1]);
            let status = gl.check_framebuffer_status(glow::FRAMEBUFFER);
            if status != glow::FRAMEBUFFER_COMPLETE {
                return Err(format!("the offscreen framebuffer is incomplete (status 0x{status:x})"));
            }
        }
        self.width = width;
        self.height = height;
        Ok(())
    }

    /// Bind the offscreen framebuffer (after someone else bound another).
    pub fn bind(&self) {
        unsafe { self.gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.framebuffer)) };
    }

    /// Bind the offscreen framebuffer and clear it: colour to `rgba`, picking ids to 0 (no atom),
    /// depth to `depth` (window depth 0–1). What a pass then leaves is its own.
    pub fn clear(&self, rgba: [f32; 4], depth: f32) {
        let gl = &self.gl;
        unsafe {
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.framebuffer));
            gl.disable(glow::SCISSOR_TEST);
            gl.color_mask(true, true, true, true);
            gl.depth_mask(true);
            gl.clear_buffer_f32_slice(glow::COLOR, 0, &rgba);
            gl.clear_buffer_u32_slice(glow::COLOR, 1, &[0; 4]);
            gl.clear_buffer_f32_slice(glow::DEPTH, 0, &[depth]);
        }
    }

    /// Wait for every GL command to finish (`glFinish`), for timing.
    pub fn finish(&self) {
        unsafe { self.gl.finish() };
    }

    /// The colour attachment as RGBA8, row 0 at the top (PNG order), `width * height * 4` bytes.
    pub fn read_rgba(&self) -> Vec<u8> {
        let rgba: Vec<[u8; 4]> = self.read(Some(glow::COLOR_ATTACHMENT0), (glow::RGBA, glow::UNSIGNED_BYTE));
        bytemuck::cast_slice(&rgba).to_vec()
    }

    /// The picking attachment, row 0 at the top: per pixel the atom index + 1, 0 where no atom is.
    pub fn read_ids(&self) -> Vec<u32> {
        self.read(Some(glow::COLOR_ATTACHMENT1), (glow::RED_INTEGER, glow::UNSIGNED_INT))
    }

    /// The depth attachment (window depth 0–1), row 0 at the top.
    pub fn read_depth(&self) -> Vec<f32> {
        self.read(None, (glow::DEPTH_COMPONENT, glow::FLOAT))
    }

    fn read<T: bytemuck::Pod>(&self, attachment: Option<u32>, format: (u32, u32)) -> Vec<T> {
        read_image(&self.gl, Some(self.framebuffer), attachment, format, (self.width, self.height))
    }

    /// Release the framebuffer and its attachments; the context goes when `self` is dropped.
    pub fn destroy(self) {
        unsafe {
            self.gl.bind_framebuffer(glow::FRAMEBUFFER, None);
            self.gl.delete_framebuffer(self.framebuffer);
            for rb in [self.color, self.ids, self.depth] {
                self.gl.delete_renderbuffer(rb);
            }
        }
    }
}
