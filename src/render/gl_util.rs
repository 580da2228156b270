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
