//! Small GL helpers shared by the renderer modules. GL calls only; no state kept here.

#![allow(unsafe_code)]

use glow::HasContext;

/// The pending GL error, if any, as `Err("<what>: GL error 0x…")`. Call after a step worth checking;
/// it drains every queued error so the next check starts clean.
pub fn check_error(gl: &glow::Context, what: &str) -> Result<(), String> {
    let mut codes = Vec::new();
    loop {
        let code = unsafe { gl.get_error() };
        if code == glow::NO_ERROR || codes.len() >= 8 {
            break;
        }
        codes.push(format!("0x{code:04x}"));
    }
    if codes.is_empty() { Ok(()) } else { Err(format!("{what}: GL error {}", codes.join(", "))) }
}

/// Read a rectangle `[x0, x1) × [y0, y1)` (GL window coordinates) of `framebuffer`'s `attachment`
/// (`None`: its depth; the framebuffer `None`: the window's, whose colour is `BACK`) into `buf`, a
/// `width × height` image bottom row first, at the rectangle's place (`GL_PACK_ROW_LENGTH`). `buf`
/// is resized to the image and zeroed first, so every pixel outside the rectangle reads 0; `rect:
/// None` reads nothing. The rectangle is clipped to the image.
/// Leaves the framebuffer's read buffer at `COLOR_ATTACHMENT0` (the window's at `BACK`) and no
/// framebuffer bound for reading.
#[allow(clippy::too_many_arguments)]
pub fn read_pixels_into<T: bytemuck::Pod>(
    gl: &glow::Context,
    framebuffer: Option<glow::Framebuffer>,
    attachment: Option<u32>,
    (format, kind): (u32, u32),
    (width, height): (u32, u32),
    rect: Option<[u32; 4]>,
    buf: &mut Vec<T>,
) {
    let w = width as usize;
    buf.clear();
    buf.resize(w * height as usize, T::zeroed());
    let Some([x0, x1, y0, y1]) = rect.map(|[a, b, c, d]| [a, b.min(width), c, d.min(height)]) else { return };
    if x0 >= x1 || y0 >= y1 {
        return;
    }
    let Some(first) = buf.get_mut(y0 as usize * w + x0 as usize..) else { return };
    unsafe {
        gl.bind_framebuffer(glow::READ_FRAMEBUFFER, framebuffer);
        if let Some(a) = attachment {
            gl.read_buffer(a);
        }
        gl.pixel_store_i32(glow::PACK_ALIGNMENT, 4);
        gl.pixel_store_i32(glow::PACK_ROW_LENGTH, width as i32);
        gl.read_pixels(
            x0 as i32,
            y0 as i32,
            (x1 - x0) as i32,
            (y1 - y0) as i32,
            format,
            kind,
            glow::PixelPackData::Slice(Some(bytemuck::cast_slice_mut(first))),
        );
        gl.pixel_store_i32(glow::PACK_ROW_LENGTH, 0);
        if attachment.is_some() {
            gl.read_buffer(if framebuffer.is_some() { glow::COLOR_ATTACHMENT0 } else { glow::BACK });
        }
        gl.bind_framebuffer(glow::READ_FRAMEBUFFER, None);
    }
}

/// A whole `width × height` image of `framebuffer`'s `attachment` (as [`read_pixels_into`]), row 0
/// at the top (PNG order; GL reads bottom row first).
pub fn read_image<T: bytemuck::Pod>(
    gl: &glow::Context,
    framebuffer: Option<glow::Framebuffer>,
    attachment: Option<u32>,
    format: (u32, u32),
    (width, height): (u32, u32),
) -> Vec<T> {
    let mut raw = Vec::new();
    read_pixels_into(gl, framebuffer, attachment, format, (width, height), Some([0, width, 0, height]), &mut raw);
    let mut out = Vec::with_capacity(raw.len());
    for row in raw.chunks_exact(width.max(1) as usize).rev() {
        out.extend_from_slice(row);
    }
    out
}
