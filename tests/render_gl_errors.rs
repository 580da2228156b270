//! Every version draws a real molecule, and a second frame of it, without raising a GL error, into
//! the headless framebuffer and into a float-depth RenderTarget as the viewer does. (A GL error the
//! renderer leaves behind surfaces later in somebody else's code — egui's painter, for one.)

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use atomcast::camera::Camera;
use atomcast::io::{self, Frame};
use atomcast::render::gl_util::check_error;
use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
use atomcast::render::{DrawParams, Headless, MoleculeRenderer, ShaderVersion, element_colors};
use glam::DVec3;

const PDB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_open.pdb");
const DCD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_dims.dcd");

#[test]
fn every_version_draws_without_a_gl_error() {
    let h = Headless::new(320, 240).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl();
    let system = io::open_system(Some(std::path::Path::new(PDB)), std::path::Path::new(DCD)).unwrap();
    let mut frames = [Frame::default(), Frame::default()];
    for (i, f) in frames.iter_mut().enumerate() {
        system.trajectory.read_frame(i * 50, f).unwrap();
    }
    let (lo, hi) = frames[0].bounding_box().unwrap();
    let cam = Camera::fit(DVec3::from_array(lo.map(f64::from)), DVec3::from_array(hi.map(f64::from)), 1.2, 4.0 / 3.0);
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    let target = RenderTarget::new(gl, 320, 240, ColorFormat::Rgba8, DepthFormat::Float32).unwrap();
    check_error(gl, "setup").unwrap();
    r.set_colors(&element_colors(&system.topology));
    for &v in ShaderVersion::all() {
        for f in &frames {
            r.set_positions(&f.positions);
            h.bind();
            r.draw(gl, &DrawParams::new(cam, 320, 240, v)).unwrap();
            check_error(gl, &format!("{v} into the headless framebuffer")).unwrap();
            target.bind(gl);
            r.draw(gl, &DrawParams::new(cam, 320, 240, v)).unwrap();
            check_error(gl, &format!("{v} into a render target")).unwrap();
        }
        // something was drawn: the front atom ids of the last draw are not all empty
        assert!(target.read_ids(gl).iter().any(|&id| id != 0), "{v} drew nothing");
    }
    r.destroy(gl);
    target.destroy(gl);
    h.destroy();
}
