//! [`CellLines`]: the periodic cell's twelve edges, drawn as lines over the image the atoms left and
//! depth-tested against it, in the projection and depth convention of the renderer that drew them
//! (standard depth for v0–v4, reversed-Z for `best`). The corners are taken relative to the eye in
//! f64 on the CPU, as `best` takes its chunk origins, so the box is where the atoms are however far
//! the system lies from the origin, and each edge is clipped to the view there
//! ([`visible_edges`]). Shaders: `shaders/cell/`.
//!
//! The near and far planes are the atoms' (a cell much larger than the atoms, or a damaged one,
//! must not take their depth precision), so the edges are drawn with depth clamping: a part beyond
//! the far plane gets the far plane's depth and shows wherever no atom is (the test passes on
//! equal depths), a part nearer than the near plane gets the near plane's and shows over the
//! atoms, which all lie behind it.

// GL calls are unsafe in glow; this module draws.
#![allow(unsafe_code)]

use glam::{DMat3, DVec3};
use glow::HasContext;

use super::best::ClipControl;
use super::shaders::{GlslHeader, ShaderSource, build_program};
use crate::camera::Camera;
use crate::io::Frame;

/// A periodic cell in world space: a corner and the three edge vectors a, b, c, in Å.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellBox {
    /// The corner the vectors start from.
    pub origin: DVec3,
    /// The edge vectors a, b, c.
    pub vectors: [DVec3; 3],
}

impl CellBox {
    /// The cell of `frame`, where it has one with three non-zero vectors.
    pub fn of_frame(frame: &Frame) -> Option<CellBox> {
        let cell = frame.cell?;
        let vectors = cell.map(|v| DVec3::from_array(v.map(f64::from)));
        let usable = vectors.iter().all(|v| v.is_finite() && v.length_squared() > 0.0);
        usable.then(|| CellBox { origin: DVec3::from_array(frame.cell_origin.map(f64::from)), vectors })
    }

    /// The eight corners: corner `k` is the origin plus the vectors whose bits are set in `k`
    /// (bit 0: a, bit 1: b, bit 2: c).
    pub fn corners(&self) -> [DVec3; 8] {
        let [a, b, c] = self.vectors;
        std::array::from_fn(|k| {
            let pick = |bit: usize, v: DVec3| if k & (1 << bit) != 0 { v } else { DVec3::ZERO };
            self.origin + pick(0, a) + pick(1, b) + pick(2, c)
        })
    }
}

/// The twelve edges as pairs of [`CellBox::corners`]: corners that differ in one bit.
const EDGES: [u16; 24] = [0, 1, 2, 3, 4, 5, 6, 7, 0, 2, 1, 3, 4, 6, 5, 7, 0, 4, 1, 5, 2, 6, 3, 7];

/// How far past the image's sides [`visible_edges`] keeps an edge, as a share of the view's half
/// width: a wide line's pixels at the border stay, and GL clips what is left.
const SIDE_MARGIN: f64 = 0.05;

/// The parts of `cell`'s twelve edges within the view of `camera` through `projection` (eye space
/// to clip space), as pairs of eye-space points: each edge clipped in f64 against the image's four
/// sides (grown by [`SIDE_MARGIN`]) and the eye's plane. An edge handed to GL whole, 10⁸ Å long
/// beside an eye 10 Å from it, came out of llvmpipe's f32 clipping cut short.
pub fn visible_edges(cell: &CellBox, camera: &Camera, projection: &glam::DMat4) -> Vec<[[f32; 3]; 2]> {
    let rotation = DMat3::from_mat4(camera.view_rotation());
    let eye = cell.corners().map(|c| rotation * (c - camera.eye));
    let grown = 1.0 + SIDE_MARGIN;
    // signed distances (clip space) inside the view: both sides along x and y, and ahead of the eye
    let inside = |p: DVec3| {
        let c = *projection * p.extend(1.0);
        [grown * c.w + c.x, grown * c.w - c.x, grown * c.w + c.y, grown * c.w - c.y, c.w - 1e-9 * c.w.abs().max(1.0)]
    };
    EDGES
        .chunks_exact(2)
        .filter_map(|pair| {
            let (a, b) = (*eye.get(usize::from(*pair.first()?))?, *eye.get(usize::from(*pair.get(1)?))?);
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for (fa, fb) in inside(a).into_iter().zip(inside(b)) {
                if fa < 0.0 && fb < 0.0 {
                    return None;
                }
                if fa < 0.0 {
                    t0 = t0.max(fa / (fa - fb));
                } else if fb < 0.0 {
                    t1 = t1.min(fa / (fa - fb));
                }
            }
            let at = |t: f64| (a + (b - a) * t).as_vec3().to_array();
            (t0 <= t1 && (a - b).is_finite()).then(|| [at(t0), at(t1)])
        })
        .collect()
}

/// The colour of the edges: a light grey, seen on the viewer's dark background and on black.
pub const CELL_COLOUR: [f32; 3] = [0.75, 0.75, 0.75];

/// The colour of the edges on a light background (white for a figure), where the light grey fades.
pub const CELL_COLOUR_ON_LIGHT: [f32; 3] = [0.3, 0.3, 0.3];

/// Whether `background` (RGB 0–1) is light: its luminance (Rec. 709) past one half. What is drawn
/// over it (the cell's edges, the picks' marks) then takes a dark colour.
pub fn is_light(background: [f32; 3]) -> bool {
    let [r, g, b] = background;
    0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5
}

/// The colour of the edges over `background` (`None`: the caller's, taken as dark): the light grey,
/// or the dark one where the background is light ([`is_light`]).
pub fn edge_colour(background: Option<[f32; 3]>) -> [f32; 3] {
    if background.is_some_and(is_light) { CELL_COLOUR_ON_LIGHT } else { CELL_COLOUR }
}

/// How the atoms were projected: what the edges must be drawn with to be depth-tested against them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    /// Eye space to clip space, column-major.
    pub projection: [f32; 16],
    /// Reversed-Z (depth 1 at the near plane, `GREATER` passes, clip depth 0 to 1) rather than the
    /// standard depth (`LESS`, clip depth −1 to 1).
    pub reversed: bool,
    /// Depth `near / (s + shift)` per fragment instead of the projection's, `s` the point's depth in
    /// front of the camera's eye: `best`'s fast path in an orthographic view, whose eye lies `shift`
    /// Å behind the camera's ([`crate::culling::ViewVolume::orthographic`]); `(near, shift)`.
    pub depth_from_eye: Option<(f32, f32)>,
}

/// The folder of the cell's shaders, under `shaders/` and a `--shader-dir`.
pub const CELL_FOLDER: &str = "cell";

/// The cell's shader files, built into the binary.
pub fn source() -> ShaderSource {
    ShaderSource {
        vertex: include_str!("../../shaders/cell/VertexShader.vert").into(),
        fragment: include_str!("../../shaders/cell/FragmentShader.frag").into(),
        vertex_path: "shaders/cell/VertexShader.vert".into(),
        fragment_path: "shaders/cell/FragmentShader.frag".into(),
    }
}

/// Draws a [`CellBox`] (see the module documentation).
pub struct CellLines {
    program: glow::Program,
    vao: glow::VertexArray,
    /// The visible parts of the edges, two eye-space points each.
    segments: glow::Buffer,
}

impl CellLines {
    /// Build the program and buffers on the current context.
    pub fn new(gl: &glow::Context) -> Result<CellLines, String> {
        let program = build_program(gl, GlslHeader::for_context(gl), &source())?;
        unsafe {
            let made = (gl.create_vertex_array(), gl.create_buffer());
            let (Ok(vao), Ok(segments)) = made else {
                if let Ok(vao) = made.0 {
                    gl.delete_vertex_array(vao);
                }
                if let Ok(b) = made.1 {
                    gl.delete_buffer(b);
                }
                gl.delete_program(program);
                return Err("cannot make the cell's buffers".into());
            };
            gl.bind_vertex_array(Some(vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(segments));
            gl.buffer_data_size(glow::ARRAY_BUFFER, (EDGES.len() * 12) as i32, glow::DYNAMIC_DRAW);
            gl.enable_vertex_attrib_array(0);
            gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 12, 0);
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            Ok(CellLines { program, vao, segments })
        }
    }

    /// Draw `cell`'s edges for `camera` into the bound framebuffer (viewport `width` × `height`),
    /// over what the atoms drew with `projected`: depth-tested against them, depth not written.
    /// `clip_control` must be there for a reversed-Z `projected`. The edges are `line_width`
    /// pixels wide, in `colour`.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        gl: &glow::Context,
        cell: &CellBox,
        camera: &Camera,
        (width, height): (u32, u32),
        (line_width, colour): (f32, [f32; 3]),
        projected: Projected,
        clip_control: Option<ClipControl>,
    ) {
        let projection = glam::Mat4::from_cols_array(&projected.projection).as_dmat4();
        let edges = visible_edges(cell, camera, &projection);
        if edges.is_empty() {
            return;
        }
        unsafe {
            if projected.reversed
                && let Some(cc) = clip_control
            {
                cc.set(glow::LOWER_LEFT, glow::ZERO_TO_ONE);
            }
            gl.viewport(0, 0, width as i32, height as i32);
            gl.enable(glow::DEPTH_TEST);
            gl.enable(glow::DEPTH_CLAMP);
            gl.depth_func(if projected.reversed { glow::GEQUAL } else { glow::LEQUAL });
            gl.depth_mask(false);
            gl.disable(glow::BLEND);
            gl.use_program(Some(self.program));
            let loc = |name: &str| gl.get_uniform_location(self.program, name);
            gl.uniform_matrix_4_f32_slice(loc("Projection").as_ref(), false, &projected.projection);
            let (near, shift) = projected.depth_from_eye.unwrap_or((0.0, 0.0));
            gl.uniform_1_i32(loc("DepthFromEye").as_ref(), i32::from(projected.depth_from_eye.is_some()));
            gl.uniform_1_f32(loc("Near").as_ref(), near);
            gl.uniform_1_f32(loc("Shift").as_ref(), shift);
            gl.uniform_3_f32_slice(loc("Colour").as_ref(), &colour);
            gl.bind_vertex_array(Some(self.vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.segments));
            gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, 0, bytemuck::cast_slice(&edges));
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            // the picking ids keep the atoms under the edges: a double-click on an edge over an
            // atom picks the atom
            gl.color_mask_draw_buffer(1, false, false, false, false);
            gl.line_width(line_width.max(1.0));
            gl.draw_arrays(glow::LINES, 0, 2 * edges.len() as i32);
            gl.line_width(1.0);
            gl.color_mask_draw_buffer(1, true, true, true, true);
            gl.bind_vertex_array(None);
            gl.use_program(None);
            gl.depth_mask(true);
            gl.depth_func(glow::LESS);
            gl.disable(glow::DEPTH_CLAMP);
            if projected.reversed
                && let Some(cc) = clip_control
            {
                cc.set(glow::LOWER_LEFT, glow::NEGATIVE_ONE_TO_ONE);
            }
        }
    }

    /// Rebuild the program from `dir/cell/` (`None`, or a `dir` without that folder: the built-in
    /// files). On an error the last good program keeps drawing.
    pub fn reload_shaders(&mut self, gl: &glow::Context, dir: Option<&std::path::Path>) -> Result<(), String> {
        let source = super::shaders::folder_or_embedded(dir, CELL_FOLDER, source)?;
        let program = build_program(gl, GlslHeader::for_context(gl), &source)?;
        unsafe { gl.delete_program(self.program) };
        self.program = program;
        Ok(())
    }

    /// Release every GL object (context current).
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            gl.delete_program(self.program);
            gl.delete_buffer(self.segments);
            gl.delete_vertex_array(self.vao);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_edges_join_corners_one_vector_apart() {
        let cell = CellBox {
            origin: DVec3::new(-1.0, 2.0, 3.0),
            vectors: [DVec3::new(10.0, 0.0, 0.0), DVec3::new(2.0, 11.0, 0.0), DVec3::new(-3.0, 1.0, 12.0)],
        };
        let corners = cell.corners();
        assert_eq!(corners[0], cell.origin);
        assert_eq!(corners[7], cell.origin + cell.vectors[0] + cell.vectors[1] + cell.vectors[2]);
        let mut seen = std::collections::BTreeSet::new();
        for pair in EDGES.chunks_exact(2) {
            let (i, j) = (usize::from(pair[0]), usize::from(pair[1]));
            assert_eq!((i ^ j).count_ones(), 1, "edge {i}–{j}");
            let d = corners[j] - corners[i];
            assert!(cell.vectors.contains(&d), "edge {i}–{j} is one of a, b, c");
            assert!(seen.insert((i.min(j), i.max(j))));
        }
        assert_eq!(seen.len(), 12);
    }

    /// The edges handed to GL are the parts within the view, clipped in f64: a cell 10⁸ Å wide seen
    /// from 10 Å off its edge keeps that edge across the whole image (it came out of llvmpipe cut
    /// at 90 % of the width, handed over whole), an edge behind the eye is dropped, and a cell in
    /// view keeps its twelve edges as they are.
    #[test]
    fn the_edges_are_clipped_to_the_view_in_f64() {
        let camera = Camera {
            eye: DVec3::new(25.0, 1.0, 10.0),
            target: DVec3::new(25.0, 1.0, 0.0),
            up: DVec3::Y,
            projection: crate::camera::Projection::Perspective { fov_y_deg: 90.0 },
        };
        let projection = camera.projection_matrix(1.0, 0.1, 1e9);
        let ndc = |p: [f32; 3]| {
            let c = projection * DVec3::from_array(p.map(f64::from)).extend(1.0);
            (c.x / c.w, c.y / c.w, c.w)
        };
        let huge = CellBox { origin: DVec3::ZERO, vectors: [DVec3::X * 1e8, DVec3::Y * 1e8, DVec3::Z * 1e8] };
        let edges = visible_edges(&huge, &camera, &projection);
        for [a, b] in &edges {
            for (x, y, w) in [ndc(*a), ndc(*b)] {
                assert!(
                    w > 0.0 && x.abs() <= 1.0 + SIDE_MARGIN + 1e-6 && y.abs() <= 1.0 + SIDE_MARGIN + 1e-6,
                    "{a:?} {b:?}"
                );
            }
        }
        // the edge along a at b = c = 0: from the left side of the image to past its right
        let along_a = edges
            .iter()
            .map(|&[a, b]| (ndc(a), ndc(b)))
            .find(|((_, ya, _), (_, yb, _))| (ya + 0.1).abs() < 1e-6 && (yb + 0.1).abs() < 1e-6);
        let ((xa, _, _), (xb, _, _)) = along_a.unwrap_or_else(|| panic!("the edge along a: {edges:?}"));
        assert!(xa.min(xb) <= -1.0 && xa.max(xb) >= 1.0, "{xa} … {xb}");
        // the face at z = 10⁸ Å lies wholly behind the eye (at z = 10): none of its four edges is kept
        let behind = edges.iter().flatten().filter(|p| p[2] > 0.0).count();
        assert!(behind == 0 && edges.len() <= 8, "{behind} points behind the eye, {} edges", edges.len());
        // a cell in view: every edge whole
        let small = CellBox {
            origin: DVec3::new(20.0, -4.0, -6.0),
            vectors: [DVec3::X * 10.0, DVec3::Y * 10.0, DVec3::Z * 10.0],
        };
        let edges = visible_edges(&small, &camera, &projection);
        assert_eq!(edges.len(), 12);
        let rotation = DMat3::from_mat4(camera.view_rotation());
        let corners = small.corners().map(|c| (rotation * (c - camera.eye)).as_vec3().to_array());
        for ([a, b], pair) in edges.iter().zip(EDGES.chunks_exact(2)) {
            assert_eq!((*a, *b), (corners[usize::from(pair[0])], corners[usize::from(pair[1])]));
        }
    }

    #[test]
    fn a_frame_without_a_usable_cell_has_none() {
        let mut frame =
            Frame { cell: Some([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]), ..Frame::default() };
        frame.cell_origin = [1.0, 2.0, 3.0];
        assert_eq!(CellBox::of_frame(&frame).map(|c| c.origin), Some(DVec3::new(1.0, 2.0, 3.0)));
        frame.cell = Some([[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 10.0]]);
        assert_eq!(CellBox::of_frame(&frame), None);
        frame.cell = None;
        assert_eq!(CellBox::of_frame(&frame), None);
    }
}
