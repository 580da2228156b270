//! Every version draws a real molecule, and a second frame of it, without raising a GL error, into
//! the headless framebuffer and into a float-depth RenderTarget as the viewer does, in perspective
//! and orthographic views, with and without the periodic cell's edges. (A GL error the
//! renderer leaves behind surfaces later in somebody else's code — egui's painter, for one.)

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use atomcast::camera::Camera;
use atomcast::io::{self, Frame};
use atomcast::render::gl_util::check_error;
use atomcast::render::target::{ColorFormat, DepthFormat, RenderTarget};
use atomcast::render::{CellBox, DrawParams, Headless, MoleculeRenderer, ShaderVersion, element_colors};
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
    // a cell around the molecule, for the draws with its edges
    let cell = CellBox {
        origin: DVec3::from_array(lo.map(f64::from)),
        vectors: [DVec3::X, DVec3::Y, DVec3::Z].map(|a| a * 60.0),
    };
    for &v in ShaderVersion::all() {
        // perspective, orthographic, and each with the cell's edges
        for (camera, with_cell) in
            [(cam, false), (cam.toggled_projection(), false), (cam, true), (cam.toggled_projection(), true)]
        {
            let mut params = DrawParams::new(camera, 320, 240, v);
            params.cell = with_cell.then_some(cell);
            let what = format!("{v}, {:?}, cell {with_cell}", camera.projection);
            for f in &frames {
                r.set_positions(&f.positions);
                h.bind();
                r.draw(gl, &params).unwrap();
                check_error(gl, &format!("{what} into the headless framebuffer")).unwrap();
                target.bind(gl);
                r.draw(gl, &params).unwrap();
                check_error(gl, &format!("{what} into a render target")).unwrap();
            }
            // something was drawn: the front atom ids of the last draw are not all empty
            assert!(target.read_ids(gl).iter().any(|&id| id != 0), "{what} drew nothing");
        }
    }
    r.destroy(gl);
    target.destroy(gl);
    h.destroy();
}
