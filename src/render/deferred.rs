//! The fast path of the `best` pipeline for large systems on a software rasterizer: decide on the
//! CPU, atom by atom, what could still be seen; draw only that in a geometry pass that writes depth
//! and an index; then light every covered pixel once in a full-screen shading pass. It draws the same
//! image as [`BestRenderer`](super::best::BestRenderer) (same roots, same reversed-Z depth, same
//! lighting); it never opens windows or reads files.
//!
//! Why (DESIGN.md §2, docs/performance.md): on llvmpipe every sphere handed to the GPU costs
//! ≈ 0.3–1 µs in the single-threaded vertex front end, and writing `gl_FragDepth` turns the early
//! depth test off, so each rasterized fragment of each submitted sphere is shaded, hidden or not. So
//! the work is to submit as few spheres as possible, as cheaply as possible:
//! - **frustum culling** of chunks (bounding spheres) and then of single atoms; an atom whose exact
//!   screen rectangle holds no pixel centre draws nothing and is dropped too;
//! - **temporal seeding**: the atoms seen in the last frame are drawn first (with this frame's
//!   positions and camera; the seed needs no chunk list, so a second thread bounds and sorts the
//!   chunks while this one hands the seed to the GPU), the depth is read back, and every other atom
//!   is then tested against it
//!   ([`DepthTiles`]): first per chunk (its bounding sphere and box against the farthest depth per
//!   4×4-pixel tile), then per atom (its rectangle against the tiles, then, for an atom of at most
//!   [`EXACT_MAX_PIXELS`] left, each pixel's ray against the depth there:
//!   [`DepthTiles::front_pixels`]). An atom that no pixel could show is left out, and one that some
//!   could is drawn over the bounding box of those pixels only, and once: the depth drawn by then
//!   hides the rest, and depth only grows nearer within a frame. Every test is conservative, so the
//!   image is the one drawing everything gives, pixel for pixel (but where two atoms tie exactly in
//!   depth: the first drawn wins there, and culling changes the order); the seed only decides how
//!   much the tests can drop. Without a seed (first frame) the nearest chunks are drawn first, in a
//!   few rounds of growing size.
//! - **depth recorded on the CPU**: each atom a round accepts after its pixel test writes, into the
//!   CPU's copy of the depth, the depth of its sphere shrunk by the test's margin
//!   ([`DepthTiles::draw_front`]: never nearer than what the GPU will write), so the atoms tested
//!   after it in the same round are tested against it, and the tiles under it are made again from
//!   those pixels at once, so that the atoms after it are dropped by a tile's look-up, not pixel by
//!   pixel; the round's points are then tested once more against everything the round recorded. The
//!   depth is read back from the GPU only while the CPU image lacks something drawn (the seed, atoms
//!   too large to test pixel by pixel), without a wait otherwise. So the first frame of a view is
//!   culled almost as well as a seeded one.
//! - **points for small atoms**: an atom whose screen rectangle is at most [`POINT_MAX_PIXELS`] wide
//!   and lies on screen is one `GL_POINTS` vertex whose square covers exactly the pixels whose centres
//!   lie in that rectangle (the fragment shader rebuilds the pixel's ray from `gl_FragCoord`); the
//!   others are the forward path's tangent-plane quads (instanced). A point costs llvmpipe about a
//!   third of an instanced quad, and most of that before its first fragment, so neighbours of a few
//!   pixels (up to [`CLUSTER_ATOMS`] that follow each other in the stream, within
//!   [`CLUSTER_SIDE`] pixels) share one point whose fragment shader keeps the nearest of their hits.
//! - the geometry pass runs the ray–sphere root only; the shading pass lights each covered pixel
//!   once.
//! - **orthographic views** take the same path: the view volume has parallel sides and its eye is
//!   moved back along the view axis behind every atom ([`ViewVolume::orthographic`]), so the depth
//!   is `near / s` as in a perspective view and every test reads it the same way; the rays run along
//!   −z from their pixel (points, quads, and the shading pass that rebuilds the hit).
//!
//! GPU data: colour and radius per atom, in the file's order, live in buffer textures that change
//! only with the atoms (not with a re-chunk). Per frame the GPU receives only the atoms it draws, 16
//! bytes each (+16 per point: its pixel rectangle, first atom and count): the centre in eye space
//! (computed in f64 from the chunk origin and the f32 offset, rounded once) and the atom's index in
//! the file. A new trajectory frame therefore costs no upload of its own, only the chunk update on
//! the CPU: the chunks are lazy ([`ChunkedPositions::new_lazy`]), so the update copies the frame and
//! bounds each chunk in one pass in the file's order, and the draw gathers the offsets of only the
//! chunks whose atoms it reads.

#![allow(unsafe_code)]

use std::path::Path;

use glam::{DMat3, DVec3};
use glow::HasContext;
use rayon::prelude::*;

use super::Radii;
use super::best::{ClipControl, REVERSED_Z_NEAR};
use super::gl_util::read_pixels_into;
use super::shaders::{GlslHeader, ShaderSource, build_program, folder_or_embedded};
use super::spheres::{DEFAULT_RADIUS, DrawParams};
use crate::camera::Projection;
use crate::culling::{DepthTiles, ViewVolume};
use crate::scene::{Chunk, ChunkedPositions, Positions, SharedFrame, Update};

/// Atoms per chunk of the fast path: small, so that the chunk test drops most hidden atoms before
/// the per-atom test.
pub const FAST_CHUNK_ATOMS: usize = 64;

/// Side, in pixels, of the tiles of the occlusion test's farthest-depth grid.
pub const OCCLUSION_TILE: u32 = 4;

/// Most depth read-backs per frame.
pub const OCCLUSION_ROUNDS: usize = 4;

/// The depth is read back again before a round once this many atoms were drawn since the last read.
/// A read and its tiles cost ≈ 1–1.7 ms on a million atoms; on the tiled adk system the 1.9k atoms
/// drawn after the seed change no later test, so at 512 two reads a frame were pure cost.
pub const REREAD_ATOMS: usize = 2048;

/// Largest pixel rectangle (pixels) that the per-atom occlusion test checks pixel by pixel (beyond
/// it, the tiles alone decide).
pub const EXACT_MAX_PIXELS: u64 = 1024;

/// [`EXACT_MAX_PIXELS`] while the depth is only what the CPU recorded (the first frame of a view,
/// before any read-back): testing large atoms pixel by pixel against a blank image costs more than
/// it saves (from inside a box, where the nearest chunks' atoms are large).
pub const BLANK_EXACT_MAX_PIXELS: u64 = 256;

/// A frame whose nearest chunk holds atoms wider than [`POINT_MAX_PIXELS`] (the eye among the
/// atoms) takes its chunks in rounds from this many on (doubling), each tested against the depth
/// the rounds before it recorded, large atoms' far sides included ([`DepthTiles::draw_behind`]),
/// instead of from an eighth of them. From inside the 1M box the first frame's first round drew
/// 19.7k atoms against a blank image, of which the screen shows ≈ 70, and a turning camera drew
/// ≈ 3k a frame where the view had just come in (the seed does not cover it).
pub const NEAR_START_CHUNKS: usize = 8;

/// From this many chunks on, the chunk list is made on a second thread while the seed is drawn
/// (≈ 0.2 µs a chunk; a scoped thread here costs 16 µs at best and 87 µs on average).
const CHUNK_LIST_THREAD: usize = 1024;

/// Most atoms drawn by one point (the fragment shader loops over them; `Spheres[4]` in
/// shaders/deferred_geometry holds this many).
pub const CLUSTER_ATOMS: usize = 4;

/// Largest side, pixels, of the rectangle of a point that draws more than one atom. On llvmpipe a
/// point costs ≈ 0.3 µs before its first fragment and a fragment ≈ 6 ns, so atoms of a few pixels are
/// far cheaper drawn four at a time; larger ones are not.
pub const CLUSTER_SIDE: u32 = 6;

/// Widest screen rectangle, in pixels, of an atom drawn as a point (llvmpipe's points go to 255).
pub const POINT_MAX_PIXELS: f64 = 96.0;

/// Margin, in pixels, around an atom's exact screen rectangle within which a pixel centre counts as
/// covered (the GPU's f32 ray is off by far less).
const PIXEL_MARGIN: f64 = 0.01;

/// After a re-chunk the first round draws the atoms whose nearest point lies at most this many
/// radii behind the last frame's depth (the surface moves as the atoms do).
const SURFACE_SLACK: f64 = 3.0;

/// A drawn rectangle that stands for "the whole atom".
const WHOLE: [u32; 4] = [0, u32::MAX, 0, u32::MAX];

/// What a shading pass lights.
#[derive(Debug, Clone, Copy)]
enum Shading {
    /// A frame: the target cleared first, then the pixels within the bounding box of those its
    /// atoms can cover (none: nothing was drawn).
    Frame(Option<[u32; 4]>),
    /// The benchmark's floor: the whole screen, over what the last frame left.
    Floor,
    /// The floor behind an early depth test ([`DeferredRenderer::shade_only_early_depth`]).
    EarlyFloor,
}

/// Which culling the fast path does. Every combination draws the same image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Culling {
    /// Drop chunks, then atoms, outside the view volume.
    pub frustum: bool,
    /// Drop chunks, then atoms, hidden behind what is already drawn (rounds with depth read-back).
    pub occlusion: bool,
    /// Draw chunks nearest first (always on when `occlusion` is).
    pub front_to_back: bool,
    /// Start from the atoms the last frame showed (with `occlusion`).
    pub temporal: bool,
}

impl Culling {
    /// Everything on: what the fast path uses by default.
    pub const ALL: Culling = Culling { frustum: true, occlusion: true, front_to_back: true, temporal: true };
    /// Nothing culled, chunks in storage order.
    pub const NONE: Culling = Culling { frustum: false, occlusion: false, front_to_back: false, temporal: false };

    /// A short name for tables: `none`, `frustum`, `frustum+occlusion+temporal`, …
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.frustum {
            parts.push("frustum");
        }
        if self.occlusion {
            parts.push("occlusion");
            if self.temporal {
                parts.push("temporal");
            }
        } else if self.front_to_back {
            parts.push("front-to-back");
        }
        if parts.is_empty() { "none".into() } else { parts.join("+") }
    }
}

impl Default for Culling {
    fn default() -> Self {
        Culling::ALL
    }
}

/// What the last [`DeferredRenderer::draw`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameReport {
    /// Atoms in the scene.
    pub atoms: usize,
    /// Atoms handed to the GPU (after culling).
    pub atoms_submitted: usize,
    /// Of those, atoms drawn as points (the rest are quads).
    pub atoms_as_points: usize,
    /// Of those, atoms drawn by a point that draws more than one atom (a cluster).
    pub atoms_clustered: usize,
    /// Atoms drawn first because the last frame showed them (after a re-chunk: because they lie
    /// near the last frame's depth).
    pub atoms_seeded: usize,
    /// Atoms dropped one by one (outside the view volume or hidden) in chunks that were kept.
    pub atoms_culled: usize,
    /// Atoms the image shows (on at least one pixel), counted as the ids are read back for the
    /// next frame's seed (with temporal occlusion culling; 0 without).
    pub atoms_shown: usize,
    /// Of those, the atoms the seed did not draw: what this frame shows that the last one did not
    /// (after a re-chunk: that the surface seed missed). Each is found by the rounds' tests, so
    /// this is the work a new frame adds to a redrawn one; 0 for an unchanged frame and view.
    pub atoms_shown_unseeded: usize,
    /// Chunks in the scene.
    pub chunks: usize,
    /// Chunks dropped by the frustum test.
    pub chunks_outside: usize,
    /// Chunks dropped whole by the occlusion test.
    pub chunks_hidden: usize,
    /// Geometry rounds (each but the last ends in a depth read-back).
    pub rounds: usize,
    /// Bytes sent to the GPU for this frame (atoms drawn; tables after a change).
    pub bytes_uploaded: u64,
}

/// One atom handed to the geometry pass: its centre in eye space (Å, f64 rounded once to f32) and its
/// index in the file. The stream of these is both the vertex input of the geometry pass and, as a
/// buffer texture, what the shading pass looks the covering atom up in.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct DrawnAtom {
    centre: [f32; 3],
    atom: u32,
}

/// One `GL_POINTS` vertex of the geometry pass: `count` (1 to [`CLUSTER_ATOMS`]) atoms that follow
/// each other in the stream from `first`, and the pixel rectangle `x0, x1, y0, y1` that holds every
/// pixel any of them must cover.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
struct PointCluster {
    clip: [u16; 4],
    first: u32,
    count: u32,
}

/// The points of a round (their rectangles; the first is the stream's atom `first`) gathered into
/// clusters in stream order: the next point joins the current cluster while it has fewer than
/// [`CLUSTER_ATOMS`] and the union of their rectangles stays within [`CLUSTER_SIDE`] pixels a side.
/// Returns the points left alone, then the clusters of more than one (each kind has its program).
fn clusters_of(rects: &[[u16; 4]], first: u32) -> (Vec<PointCluster>, Vec<PointCluster>) {
    let (mut singles, mut clusters) = (Vec::with_capacity(rects.len()), Vec::new());
    let mut current: Option<PointCluster> = None;
    let mut flush = |c: PointCluster| if c.count == 1 { singles.push(c) } else { clusters.push(c) };
    for (index, r) in (first..).zip(rects) {
        if let Some(c) = &mut current {
            let [x0, x1, y0, y1] = c.clip;
            let u = [x0.min(r[0]), x1.max(r[1]), y0.min(r[2]), y1.max(r[3])];
            let side = u32::from(u[1].saturating_sub(u[0]).max(u[3].saturating_sub(u[2])));
            if (c.count as usize) < CLUSTER_ATOMS && side <= CLUSTER_SIDE {
                c.clip = u;
                c.count += 1;
                continue;
            }
            flush(*c);
        }
        current = Some(PointCluster { clip: *r, first: index, count: 1 });
    }
    if let Some(c) = current {
        flush(c);
    }
    (singles, clusters)
}

/// A buffer and the buffer texture that reads it.
#[derive(Debug, Clone, Copy)]
struct TexBuffer {
    buffer: glow::Buffer,
    texture: glow::Texture,
}

/// The geometry pass's framebuffer: drawn-atom index + 1 (R32UI) and reversed-Z depth (32-bit
/// float), as textures.
#[derive(Debug, Clone, Copy)]
struct GBuffer {
    framebuffer: glow::Framebuffer,
    ids: glow::Texture,
    depth: glow::Texture,
    width: u32,
    height: u32,
}

/// Texture units of the shading and geometry programs.
const UNIT_IDS: u32 = 0;
const UNIT_DEPTH: u32 = 1;
const UNIT_DRAWN: u32 = 2;
const UNIT_COLORS: u32 = 5;
const UNIT_RADII: u32 = 7;

/// Chunks a core takes at a time in a round ([`nearest_first`]).
const ROUND_BLOCK: usize = 64;

/// A chunk that passed the frustum test: sort key (distance of its nearest point), index, eye-space
/// bounding sphere (atom radii included), and for the occlusion test the pixel rectangle its atoms
/// can cover and their largest possible depth (from its bounding sphere and box, whichever is
/// tighter; `None` near the eye).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    key: f64,
    chunk: usize,
    centre: DVec3,
    radius: f64,
    bounds: Option<([u32; 4], f64)>,
}

/// The atoms one round hands to the GPU, and what it left out.
#[derive(Debug, Default)]
struct RoundAtoms {
    points: Vec<DrawnAtom>,
    /// Per point: its slot (index in chunk order).
    point_slots: Vec<u32>,
    /// Per point: the pixel rectangle `x0, x1, y0, y1` its square must cover: every pixel whose
    /// centre sees the atom, or only those the depth drawn so far does not hide.
    point_rects: Vec<[u16; 4]>,
    quads: Vec<DrawnAtom>,
    /// Per quad: its slot.
    quad_slots: Vec<u32>,
    /// Bounding box of the pixels the round's atoms can cover; `None` when it draws nothing.
    bbox: Option<[u32; 4]>,
    /// How many of its atoms did not record their depth in the CPU image
    /// ([`DepthTiles::draw_front`]): until the depth is read back, the image lacks them.
    unrecorded: usize,
    atoms_culled: usize,
    chunks_hidden: usize,
}

impl RoundAtoms {
    fn push_point(&mut self, slot: usize, atom: DrawnAtom, rect: [u32; 4]) {
        self.points.push(atom);
        self.point_slots.push(slot as u32);
        let narrow = |v: u32| v.min(u32::from(u16::MAX)) as u16;
        self.point_rects.push(rect.map(narrow));
        self.cover(rect);
    }

    /// A quad over the pixel rectangle `rect` (`None`: it may cover anything, near the eye).
    fn push_quad(&mut self, slot: usize, atom: DrawnAtom, rect: Option<[u32; 4]>) {
        self.quads.push(atom);
        self.quad_slots.push(slot as u32);
        self.cover(rect.unwrap_or(WHOLE));
    }

    fn cover(&mut self, rect: [u32; 4]) {
        self.bbox = Some(self.bbox.map_or(rect, |b| union(b, rect)));
    }

    fn reserve(&mut self, points: usize, quads: usize) {
        self.points.reserve(points);
        self.point_slots.reserve(points);
        self.point_rects.reserve(points);
        self.quads.reserve(quads);
        self.quad_slots.reserve(quads);
    }

    /// Test the points again, each over its rectangle (`test`: the part of it where the point can
    /// still show, or `None`), and keep those that can, over that part. The bounding box is kept
    /// (a little larger than needed, never smaller).
    fn retest_points(&mut self, test: impl Fn(&DrawnAtom, u32, [u32; 4]) -> Option<[u32; 4]> + Sync) {
        let rects: Vec<Option<[u32; 4]>> =
            (self.points.par_iter(), self.point_slots.par_iter(), self.point_rects.par_iter())
                .into_par_iter()
                .map(|(atom, &slot, rect)| test(atom, slot, rect.map(u32::from)))
                .collect();
        let mut kept = 0;
        for (i, rect) in rects.into_iter().enumerate() {
            let Some(rect) = rect else { continue };
            let (Some(&atom), Some(&slot)) = (self.points.get(i), self.point_slots.get(i)) else {
                continue;
            };
            let narrow = rect.map(|v| v.min(u32::from(u16::MAX)) as u16);
            if let (Some(p), Some(s), Some(r)) =
                (self.points.get_mut(kept), self.point_slots.get_mut(kept), self.point_rects.get_mut(kept))
            {
                (*p, *s, *r) = (atom, slot, narrow);
            }
            kept += 1;
        }
        let dropped = self.points.len() - kept;
        self.points.truncate(kept);
        self.point_slots.truncate(kept);
        self.point_rects.truncate(kept);
        self.atoms_culled += dropped;
    }

    fn append(&mut self, other: RoundAtoms) {
        self.points.extend(other.points);
        self.point_slots.extend(other.point_slots);
        self.point_rects.extend(other.point_rects);
        self.quads.extend(other.quads);
        self.quad_slots.extend(other.quad_slots);
        if let Some(b) = other.bbox {
            self.cover(b);
        }
        self.atoms_culled += other.atoms_culled;
        self.chunks_hidden += other.chunks_hidden;
        self.unrecorded += other.unrecorded;
    }
}

/// The deferred, culled sphere renderer (see the module documentation).
///
/// Make it with [`DeferredRenderer::new`] on a current context, feed it colours, radii and positions,
/// [`draw`](DeferredRenderer::draw) each frame into the bound framebuffer (colour at attachment 0,
/// picking ids at attachment 1 if present, a 32-bit float depth buffer), release it with
/// [`destroy`](DeferredRenderer::destroy).
pub struct DeferredRenderer {
    points_vao: glow::VertexArray,
    /// This frame's point clusters ([`PointCluster`], the vertices of the points VAO), each round's
    /// after the last's.
    point_clusters: glow::Buffer,
    point_clusters_capacity: usize,
    clusters_drawn: usize,
    quads_vao: glow::VertexArray,
    empty_vao: glow::VertexArray,
    drawn_tex: TexBuffer,
    colors_tex: TexBuffer,
    radii_tex: TexBuffer,
    geometry_points: glow::Program,
    geometry_clusters: glow::Program,
    geometry_quads: glow::Program,
    shade: glow::Program,
    /// The shading pass behind an early depth test (the benchmark's second floor).
    shade_early_depth: glow::Program,
    use_points: bool,
    point_max: f64,
    gbuffer: Option<GBuffer>,
    clip_control: ClipControl,
    culling: Culling,
    chunk_atoms: usize,
    chunks: ChunkedPositions,
    colors: Vec<[f32; 3]>,
    radii: Radii,
    /// Per slot: the radius in chunk order (per-atom radii only).
    slot_radii: Vec<f32>,
    /// Colours or radii changed since they were uploaded.
    tables_dirty: bool,
    pending_bytes: u64,
    report: FrameReport,
    /// This frame's stream, as uploaded (drawn-atom index → centre and atom).
    drawn: Vec<DrawnAtom>,
    /// Per atom of the stream: its slot.
    drawn_slots: Vec<u32>,
    drawn_capacity: usize,
    /// The atoms the last frame showed, as slots in increasing order (so that gathering them walks
    /// the per-slot arrays forwards instead of jumping about them in screen order).
    seed: Vec<u32>,
    /// The chunks were rebuilt since the seed was taken: the atoms moved far, so the seed says little
    /// and the next draw starts from the atoms near the last frame's depth instead.
    seed_stale: bool,
    /// Per slot: the mark of the last frame that drew it. An atom is drawn at most once a frame:
    /// where a round draws it over part of its pixels, the depth drawn by then hides the rest,
    /// and depth only grows nearer within a frame, so no later round could find more of it to show.
    marks: Vec<u32>,
    mark: u32,
    /// Bounding box of the pixels this frame's atoms can cover: the shading pass runs only there.
    covered: Option<[u32; 4]>,
    /// Draws since the positions were last set: the second draw of the same frame makes every
    /// chunk's offsets (a paused trajectory is drawn again and again; a playing one never twice).
    draws_of_frame: u32,
    /// Read-back buffers, kept between frames (a screen of depth or ids each).
    depth_readback: Vec<f32>,
    /// The depth image the occlusion tests read and draw into ([`DepthTiles`]); background
    /// between frames.
    cpu_depth: Vec<std::sync::atomic::AtomicU32>,
    ids_readback: Vec<u32>,
    /// One bit per slot, all clear between frames: the atoms the id read-back shows, so that the
    /// seed comes out in slot order without a sort.
    shown_slots: Vec<u64>,
}

impl DeferredRenderer {
    /// Build the programs and buffers on the current context. Reversed-Z needs `glClipControl`:
    /// without `clip_control` this is an `Err` (use the forward `best` path there).
    pub fn new(
        gl: &glow::Context,
        clip_control: Option<ClipControl>,
        culling: Culling,
    ) -> Result<DeferredRenderer, String> {
        let clip_control = clip_control.ok_or("the deferred path needs glClipControl (GL 4.5 or ARB_clip_control)")?;
        let [geometry_points, geometry_clusters, geometry_quads, shade, shade_early_depth] = build_passes(gl, None)?;
        let point_max = unsafe {
            let mut range = [1.0f32; 2];
            gl.get_parameter_f32_slice(glow::POINT_SIZE_RANGE, &mut range);
            f64::from(range[1] - 4.0).min(POINT_MAX_PIXELS)
        };
        unsafe {
            let tex = |format: u32| -> Result<TexBuffer, String> {
                let buffer = gl.create_buffer()?;
                let texture = gl.create_texture()?;
                gl.bind_buffer(glow::TEXTURE_BUFFER, Some(buffer));
                gl.buffer_data_size(glow::TEXTURE_BUFFER, 16, glow::DYNAMIC_DRAW);
                gl.bind_texture(glow::TEXTURE_BUFFER, Some(texture));
                gl.tex_buffer(glow::TEXTURE_BUFFER, format, Some(buffer));
                gl.bind_texture(glow::TEXTURE_BUFFER, None);
                gl.bind_buffer(glow::TEXTURE_BUFFER, None);
                Ok(TexBuffer { buffer, texture })
            };
            let drawn_tex = tex(glow::RGBA32UI)?;
            // the quads read the stream, one atom per instance: centre at location 0, index in the
            // file at location 1
            let quads_vao = gl.create_vertex_array()?;
            gl.bind_vertex_array(Some(quads_vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(drawn_tex.buffer));
            gl.enable_vertex_attrib_array(0);
            gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 16, 0);
            gl.vertex_attrib_divisor(0, 1);
            gl.enable_vertex_attrib_array(1);
            gl.vertex_attrib_pointer_i32(1, 1, glow::UNSIGNED_INT, 16, 12);
            gl.vertex_attrib_divisor(1, 1);
            // the points read their clusters, one per vertex: rectangle at location 0, first atom
            // and count at location 1 (the atoms themselves from the stream's buffer texture)
            let point_clusters = gl.create_buffer()?;
            let points_vao = gl.create_vertex_array()?;
            gl.bind_vertex_array(Some(points_vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(point_clusters));
            gl.enable_vertex_attrib_array(0);
            gl.vertex_attrib_pointer_i32(0, 4, glow::UNSIGNED_SHORT, 16, 0);
            gl.enable_vertex_attrib_array(1);
            gl.vertex_attrib_pointer_i32(1, 2, glow::UNSIGNED_INT, 16, 8);
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            Ok(DeferredRenderer {
                points_vao,
                point_clusters,
                point_clusters_capacity: 0,
                clusters_drawn: 0,
                quads_vao,
                empty_vao: gl.create_vertex_array()?,
                drawn_tex,
                colors_tex: tex(glow::RGB32F)?,
                radii_tex: tex(glow::R32F)?,
                geometry_points,
                geometry_clusters,
                geometry_quads,
                shade,
                shade_early_depth,
                use_points: true,
                point_max,
                gbuffer: None,
                clip_control,
                culling,
                chunk_atoms: FAST_CHUNK_ATOMS,
                chunks: ChunkedPositions::default(),
                colors: Vec::new(),
                radii: Radii::Uniform(DEFAULT_RADIUS),
                slot_radii: Vec::new(),
                tables_dirty: true,
                pending_bytes: 0,
                report: FrameReport::default(),
                drawn: Vec::new(),
                drawn_slots: Vec::new(),
                drawn_capacity: 0,
                seed: Vec::new(),
                seed_stale: false,
                marks: Vec::new(),
                mark: 0,
                covered: None,
                draws_of_frame: 0,
                depth_readback: Vec::new(),
                cpu_depth: Vec::new(),
                ids_readback: Vec::new(),
                shown_slots: Vec::new(),
            })
        }
    }

    /// Rebuild the geometry and shading passes from `dir/deferred_geometry/` and
    /// `dir/deferred_shade/` (`None`: the built-in files). On an error nothing changes: the last good
    /// programs keep drawing.
    pub fn reload_shaders(&mut self, gl: &glow::Context, dir: Option<&Path>) -> Result<(), String> {
        let programs = build_passes(gl, dir)?;
        for old in self.programs() {
            unsafe { gl.delete_program(old) };
        }
        [self.geometry_points, self.geometry_clusters, self.geometry_quads, self.shade, self.shade_early_depth] =
            programs;
        Ok(())
    }

    fn programs(&self) -> [glow::Program; 5] {
        [self.geometry_points, self.geometry_clusters, self.geometry_quads, self.shade, self.shade_early_depth]
    }

    /// The culling in use.
    pub fn culling(&self) -> Culling {
        self.culling
    }

    /// Change the culling (takes effect at the next draw; the image does not change).
    pub fn set_culling(&mut self, culling: Culling) {
        self.culling = culling;
    }

    /// Whether small atoms are drawn as points (the default) or every atom as a quad; the image does
    /// not change.
    pub fn set_points(&mut self, on: bool) {
        self.use_points = on;
    }

    /// Largest number of atoms per chunk (default [`FAST_CHUNK_ATOMS`]); re-chunks at the next
    /// positions.
    pub fn set_chunk_atoms(&mut self, max_atoms: usize) {
        self.chunk_atoms = max_atoms.max(1);
    }

    /// Set every atom's colour (linear RGB 0–1, file order).
    pub fn set_colors(&mut self, colors: &[[f32; 3]]) {
        if colors != self.colors.as_slice() {
            self.colors = colors.to_vec();
            self.tables_dirty = true;
        }
    }

    /// One radius (Å) for every atom.
    pub fn set_radius(&mut self, radius: f32) {
        self.radii = Radii::Uniform(radius);
    }

    /// One radius per atom (Å, file order).
    pub fn set_radii(&mut self, radii: &[f32]) {
        self.radii = Radii::PerAtom(radii.to_vec());
        self.tables_dirty = true;
    }

    /// The largest radius in use (Å).
    pub fn max_radius(&self) -> f32 {
        self.radii.max()
    }

    /// One frame's positions (f32 Å, file order).
    pub fn set_positions(&mut self, gl: &glow::Context, positions: &[[f32; 3]]) {
        self.take_positions(gl, positions);
    }

    /// One frame's positions (f32 Å, file order), kept as they were handed over: nothing is copied.
    pub fn set_shared_positions(&mut self, gl: &glow::Context, positions: &SharedFrame) {
        self.take_positions(gl, positions);
    }

    /// One frame's positions in f64 Å (file order).
    pub fn set_positions_f64(&mut self, gl: &glow::Context, positions: &[DVec3]) {
        self.take_positions(gl, positions);
    }

    /// The chunks are kept while the trajectory plays (only bounds change, on the CPU:
    /// [`ChunkedPositions::update`] of lazy chunks) and rebuilt when many have grown; the GPU's
    /// colour and radius tables are in the file's order, so neither sends anything to the GPU: the
    /// draw sends the centres of the atoms it draws.
    pub(crate) fn take_positions<P: Positions + ?Sized>(&mut self, gl: &glow::Context, positions: &P) {
        let t0 = std::time::Instant::now();
        self.draws_of_frame = 0;
        let rebuilt = if self.chunks.len() != positions.count() || self.chunks.max_atoms() != self.chunk_atoms {
            self.chunks = ChunkedPositions::new_lazy(positions, self.chunk_atoms);
            true
        } else {
            self.chunks.update(positions) == Update::Rebuilt
        };
        if rebuilt {
            self.rechunked();
        }
        if self.tables_dirty {
            self.upload_tables(gl);
        }
        log::trace!("positions: rebuilt {rebuilt}, {:?}", t0.elapsed());
    }

    /// After a re-chunk: the per-slot arrays of the CPU in the new order; the seed (slots of the old
    /// order) gives way to the surface seed. The GPU's tables are in the file's order, so nothing is
    /// uploaded.
    fn rechunked(&mut self) {
        let n = self.chunks.len();
        self.permute_radii();
        // no slot holds a mark newer than the last frame's, so the next frame's fresh mark makes
        // every entry stale: nothing to clear
        self.marks.resize(n, 0);
        self.seed_stale = !self.seed.is_empty();
        self.seed.clear();
    }

    fn permute_radii(&mut self) {
        self.slot_radii = match &self.radii {
            Radii::PerAtom(r) => self.chunks.permute(r),
            Radii::Uniform(_) => Vec::new(),
        };
    }

    /// The size of the G-buffer the last draw made (`None` before the first, or once released).
    pub fn gbuffer_size(&self) -> Option<(u32, u32)> {
        self.gbuffer.map(|g| (g.width, g.height))
    }

    /// Give back the G-buffer and the per-pixel buffers of the last size drawn (say, after an image
    /// far larger than the window): the next draw makes them again at its size, without a seed.
    pub fn release_gbuffer(&mut self, gl: &glow::Context) {
        if let Some(g) = self.gbuffer.take() {
            delete_gbuffer(gl, g);
        }
        self.seed.clear();
        self.depth_readback = Vec::new();
        self.cpu_depth = Vec::new();
        self.ids_readback = Vec::new();
    }

    /// Bytes the per-pixel buffers kept between frames take (the depth and id read-backs, the
    /// CPU's depth image): about 12 bytes a pixel of the last size drawn.
    pub fn pixel_buffer_bytes(&self) -> usize {
        self.depth_readback.capacity() * size_of::<f32>()
            + self.cpu_depth.capacity() * size_of::<std::sync::atomic::AtomicU32>()
            + self.ids_readback.capacity() * size_of::<u32>()
    }

    /// The chunks of the positions last set.
    pub fn chunks(&self) -> &ChunkedPositions {
        &self.chunks
    }

    /// Bytes sent to the GPU since the last draw (tables after a re-chunk or a colour change).
    pub fn pending_upload(&self) -> u64 {
        self.pending_bytes
    }

    /// What the last draw did.
    pub fn report(&self) -> FrameReport {
        self.report
    }

    /// Colours and radii to the GPU, in the file's order (they change only with the atoms).
    fn upload_tables(&mut self, gl: &glow::Context) {
        let colors: &[u8] = bytemuck::cast_slice(&self.colors);
        upload(gl, self.colors_tex.buffer, colors);
        let mut bytes = colors.len();
        if let Radii::PerAtom(r) = &self.radii {
            upload(gl, self.radii_tex.buffer, bytemuck::cast_slice(r));
            bytes += r.len() * 4;
        }
        self.permute_radii();
        self.pending_bytes += bytes as u64;
        self.tables_dirty = false;
    }

    fn ensure_gbuffer(&mut self, gl: &glow::Context, width: u32, height: u32) -> Result<GBuffer, String> {
        if let Some(g) = self.gbuffer
            && (g.width, g.height) == (width, height)
        {
            return Ok(g);
        }
        // the read-back buffers of another size say nothing of this one (the surface seed checks
        // the depth's size), and those of an image far larger than the window (I, at 16384²: 3 GB)
        // would be kept for nothing: made again at this size as needed
        self.release_gbuffer(gl);
        unsafe {
            let framebuffer = gl.create_framebuffer()?;
            let ids = gl.create_texture()?;
            let depth = gl.create_texture()?;
            let g = GBuffer { framebuffer, ids, depth, width, height };
            for (tex, internal, format, kind) in [
                (ids, glow::R32UI, glow::RED_INTEGER, glow::UNSIGNED_INT),
                (depth, glow::DEPTH_COMPONENT32F, glow::DEPTH_COMPONENT, glow::FLOAT),
            ] {
                gl.bind_texture(glow::TEXTURE_2D, Some(tex));
                gl.tex_image_2d(
                    glow::TEXTURE_2D,
                    0,
                    internal as i32,
                    width as i32,
                    height as i32,
                    0,
                    format,
                    kind,
                    glow::PixelUnpackData::Slice(None),
                );
                gl.tex_parameter_i32(glow::TEXTURE_2D, glow::TEXTURE_MIN_FILTER, glow::NEAREST as i32);
                gl.tex_parameter_i32(glow::TEXTURE_2D, glow::TEXTURE_MAG_FILTER, glow::NEAREST as i32);
            }
            gl.bind_texture(glow::TEXTURE_2D, None);
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(framebuffer));
            gl.framebuffer_texture_2d(glow::FRAMEBUFFER, glow::COLOR_ATTACHMENT0, glow::TEXTURE_2D, Some(ids), 0);
            gl.framebuffer_texture_2d(glow::FRAMEBUFFER, glow::DEPTH_ATTACHMENT, glow::TEXTURE_2D, Some(depth), 0);
            gl.draw_buffers(&[glow::COLOR_ATTACHMENT0]);
            let status = gl.check_framebuffer_status(glow::FRAMEBUFFER);
            if status != glow::FRAMEBUFFER_COMPLETE {
                delete_gbuffer(gl, g);
                return Err(format!("the G-buffer is incomplete (status 0x{status:x})"));
            }
            self.gbuffer = Some(g);
            Ok(g)
        }
    }

    /// Draw every atom into the bound framebuffer: cull, geometry pass, shading pass, in a
    /// perspective or an orthographic view ([`DeferredRenderer::view_volume`]). Fails when colour or
    /// radius counts differ from the atoms.
    ///
    /// The chunks are lazy ([`ChunkedPositions::new_lazy`]): a new frame's offsets are gathered
    /// from it for the chunks whose atoms the draw reads, and not kept, so a playing trajectory
    /// never gathers the atoms of the chunks the culling drops whole. The second draw of the same
    /// positions (a paused trajectory, a turning camera) makes every chunk's offsets first, once.
    pub fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        let target = unsafe { gl.get_parameter_framebuffer(glow::DRAW_FRAMEBUFFER_BINDING) };
        let t0 = std::time::Instant::now();
        let frame = self.prepare(gl, params)?;
        let g = self.ensure_gbuffer(gl, params.width.max(1), params.height.max(1))?;
        if self.draws_of_frame > 0 && !self.chunks.offsets_made() {
            self.chunks.make_offsets();
            log::trace!("offsets made in {:?}", t0.elapsed());
        }
        self.draws_of_frame = self.draws_of_frame.saturating_add(1);
        self.geometry_pass(gl, params, &frame, g);
        let t1 = t0.elapsed();
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, target) };
        self.shade_pass(gl, params, &frame, g, Shading::Frame(self.covered));
        let t2 = t0.elapsed();
        if self.culling.occlusion && self.culling.temporal {
            self.remember_seen(gl, g);
        } else {
            self.seed.clear();
        }
        log::trace!("draw: geometry {t1:?}, shading {:?}, seed read-back {:?}", t2 - t1, t0.elapsed() - t2);
        self.report.bytes_uploaded = std::mem::take(&mut self.pending_bytes);
        Ok(())
    }

    /// The shading pass alone over the G-buffer the last [`draw`](DeferredRenderer::draw) left, into
    /// the bound framebuffer (nothing cleared): one lighting evaluation per covered pixel, the floor
    /// any renderer of this image pays. For benchmarks.
    pub fn shade_only(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        self.shade_again(gl, params, Shading::Floor)
    }

    /// [`DeferredRenderer::shade_only`] behind an early depth test, the benchmark's second floor:
    /// the G-buffer's depth is copied into the bound framebuffer's (which must be 32-bit float,
    /// as [`DeferredRenderer::draw`] asks), then the full-screen triangle, at the far plane, passes
    /// only where an atom was drawn, so llvmpipe skips the background in blocks of pixels before the
    /// shader runs. The same pixels are lit, with the same lighting; the depth is the G-buffer's.
    pub fn shade_only_early_depth(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        self.shade_again(gl, params, Shading::EarlyFloor)
    }

    /// One of the floors' shading passes over the G-buffer the last draw left.
    fn shade_again(&mut self, gl: &glow::Context, params: &DrawParams, shading: Shading) -> Result<(), String> {
        let g = self.gbuffer.ok_or("a floor before any draw")?;
        if (g.width, g.height) != (params.width.max(1), params.height.max(1)) {
            return Err("a floor at another size than the last draw".into());
        }
        let frame = self.prepare_uniforms(params)?;
        self.shade_pass(gl, params, &frame, g, shading);
        Ok(())
    }

    fn prepare_uniforms(&self, params: &DrawParams) -> Result<FrameSetup, String> {
        let n = self.chunks.len();
        self.radii.check_counts(self.colors.len(), n)?;
        let camera = params.camera;
        let near = params.clip_planes.map_or(REVERSED_Z_NEAR, |(n, _)| n);
        let volume = self.view_volume(params).ok_or("no view volume for this camera")?;
        let projection = match camera.projection {
            Projection::Perspective { fov_y_deg } => super::best::infinite_reversed(fov_y_deg, params.aspect(), near),
            // the quads of parallel rays map x and y by the half extents alone
            Projection::Orthographic { .. } => [0.0; 16],
        };
        Ok(FrameSetup { volume, projection, rotation: volume.rotation })
    }

    /// The view volume the culling and the passes use for `params`: an orthographic one has its eye
    /// moved behind every atom of the chunks ([`ViewVolume::orthographic`]).
    pub fn view_volume(&self, params: &DrawParams) -> Option<ViewVolume> {
        let camera = params.camera;
        let near = params.clip_planes.map_or(REVERSED_Z_NEAR, |(n, _)| n);
        match camera.projection {
            Projection::Perspective { .. } => ViewVolume::new(&camera, params.width, params.height, near),
            Projection::Orthographic { .. } => {
                // parallel rays see what lies behind the camera's eye too: the nearest proxy along
                // the view axis places the volume's eye
                let pad = f64::from(self.max_radius()) + 0.01;
                let forward = camera.forward();
                let nearest = self
                    .chunks
                    .chunks()
                    .iter()
                    .map(|c| (c.center - camera.eye).dot(forward) - c.radius - pad)
                    .fold(f64::INFINITY, f64::min);
                let nearest = if nearest.is_finite() { nearest } else { 0.0 };
                ViewVolume::orthographic(&camera, params.width, params.height, near, nearest)
            }
        }
    }

    fn prepare(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<FrameSetup, String> {
        let frame = self.prepare_uniforms(params)?;
        if self.tables_dirty {
            self.upload_tables(gl);
        }
        let n = self.chunks.len();
        if self.marks.len() != n {
            self.marks = vec![0; n];
            self.seed.clear();
        }
        Ok(frame)
    }

    fn bind_tables(&self, gl: &glow::Context, program: glow::Program, frame: &FrameSetup, params: &DrawParams) {
        unsafe {
            gl.use_program(Some(program));
            let loc = |name: &str| gl.get_uniform_location(program, name);
            for (unit, t, name) in [
                (UNIT_DRAWN, self.drawn_tex, "Drawn"),
                (UNIT_COLORS, self.colors_tex, "Colors"),
                (UNIT_RADII, self.radii_tex, "Radii"),
            ] {
                gl.active_texture(glow::TEXTURE0 + unit);
                gl.bind_texture(glow::TEXTURE_BUFFER, Some(t.texture));
                gl.uniform_1_i32(loc(name).as_ref(), unit as i32);
            }
            let (per_atom, uniform) = match &self.radii {
                Radii::Uniform(r) => (false, *r),
                Radii::PerAtom(_) => (true, 0.0),
            };
            gl.uniform_1_i32(loc("PerAtomRadius").as_ref(), i32::from(per_atom));
            gl.uniform_1_f32(loc("UniformRadius").as_ref(), uniform);
            gl.uniform_matrix_4_f32_slice(loc("Projection").as_ref(), false, &frame.projection);
            gl.uniform_1_f32(loc("Near").as_ref(), frame.volume.near as f32);
            gl.uniform_1_i32(loc("Orthographic").as_ref(), i32::from(frame.volume.orthographic));
            gl.uniform_2_f32(loc("TanHalfFov").as_ref(), frame.volume.tan_x as f32, frame.volume.tan_y as f32);
            gl.uniform_2_f32(loc("Viewport").as_ref(), params.width as f32, params.height as f32);
            // a pixel's ray, x and y at z = -1 (orthographic: its offset, Å): PixelRay.xy *
            // gl_FragCoord.xy + PixelRay.zw
            let v = &frame.volume;
            let (sx, sy) = (2.0 * v.tan_x / f64::from(params.width), 2.0 * v.tan_y / f64::from(params.height));
            gl.uniform_4_f32(loc("PixelRay").as_ref(), sx as f32, sy as f32, -v.tan_x as f32, -v.tan_y as f32);
            gl.uniform_3_f32_slice(loc("LightDirection").as_ref(), &params.light.unit_direction());
            gl.uniform_1_f32(loc("LightIntensity").as_ref(), params.light.intensity);
            // the depth cue in distances from this pass's eye (an orthographic one lies behind
            // the camera's)
            let shift = (v.eye - params.camera.eye).dot(params.camera.forward());
            let (colour, range) = params.depth_cue.map_or(([0.0; 3], [0.0; 3]), |c| (c.colour, c.uniform(shift)));
            gl.uniform_3_f32_slice(loc("CueColour").as_ref(), &colour);
            gl.uniform_3_f32_slice(loc("CueRange").as_ref(), &range);
        }
    }

    /// The atoms of `chunk` with their `offsets` (from [`DeferredRenderer::offsets_of`]): slot,
    /// index in the file, and centre in eye space (f64).
    fn atoms_of<'a>(
        &'a self,
        chunk: &Chunk,
        offsets: &'a [[f32; 3]],
        frame: &'a FrameSetup,
    ) -> impl Iterator<Item = (usize, u32, DVec3)> + 'a {
        let origin = frame.volume.to_eye(chunk.origin);
        let range = chunk.start..chunk.start + chunk.len;
        let atoms = self.chunks.order().get(range.clone()).unwrap_or_default();
        range
            .zip(offsets)
            .zip(atoms)
            .map(move |((slot, o), &index)| (slot, index, eye_centre(origin, &frame.rotation, o)))
    }

    /// The offsets of chunk `index`: those made, or, while the positions are new (a playing
    /// trajectory), gathered from the frame into `scratch` for the chunks whose atoms are read, and
    /// not kept (see [`DeferredRenderer::draw`]).
    fn offsets_of<'a>(&'a self, index: usize, scratch: &'a mut Vec<[f32; 3]>) -> &'a [[f32; 3]] {
        match self.chunks.chunk_offsets(index) {
            Some(made) => made,
            None => {
                self.chunks.gather_offsets(index, scratch);
                scratch
            }
        }
    }

    /// Radius of the atom at `slot`, Å.
    fn radius_of(&self, slot: usize) -> f64 {
        match &self.radii {
            Radii::Uniform(r) => f64::from(*r),
            Radii::PerAtom(_) => f64::from(self.slot_radii.get(slot).copied().unwrap_or(0.0)),
        }
    }

    fn classifier(&self, frame: &FrameSetup) -> Classifier {
        Classifier { volume: frame.volume, point_max: if self.use_points { self.point_max } else { 0.0 } }
    }

    /// A fresh mark for `marks` (a wrap clears them all).
    fn next_mark(&mut self) {
        self.mark = self.mark.wrapping_add(1);
        if self.mark == 0 {
            self.marks.fill(0);
            self.mark = 1;
        }
    }

    /// The atoms of `chunks` (eye-space bounding spheres) that could still show, sorted into points
    /// and quads: atoms already drawn this frame are skipped; with `tiles`, chunks and then atoms
    /// hidden behind them are dropped; with the frustum test on, atoms outside the view are dropped.
    /// Atoms of more than `exact_max` pixels record their far side's depth; with `far_side_enough`
    /// that counts as their depth being in the CPU image (no read-back is needed for them).
    fn collect(
        &self,
        frame: &FrameSetup,
        chunks: &[Candidate],
        tiles: Option<&DepthTiles>,
        exact_max: u64,
        far_side_enough: bool,
    ) -> RoundAtoms {
        let volume = &frame.volume;
        let classifier = self.classifier(frame);
        let mark = self.mark;
        let per_block = |block: &[Candidate]| -> RoundAtoms {
            let mut out = RoundAtoms::default();
            let mut scratch = Vec::new();
            for cand in block {
                let Some(chunk) = self.chunks.chunks().get(cand.chunk) else { continue };
                if let Some(t) = tiles
                    && let Some((rect, depth)) = cand.bounds
                    && (t.hides(rect, depth) || (area(rect) <= exact_max && t.hides_pixels(rect, depth)))
                {
                    out.chunks_hidden += 1;
                    continue;
                }
                // a chunk wholly in view needs no frustum test per atom
                let test_frustum = self.culling.frustum && !volume.sphere_inside(cand.centre, cand.radius);
                // an atom behind the farthest depth of every tile under its chunk is hidden wherever
                // in the chunk's rectangle it lands: one comparison instead of its rectangle's tests
                let floor = match (tiles, cand.bounds) {
                    (Some(t), Some((rect, _))) => t.farthest_within(rect),
                    _ => 0.0,
                };
                for (slot, index, centre) in self.atoms_of(chunk, self.offsets_of(cand.chunk, &mut scratch), frame) {
                    if self.marks.get(slot) == Some(&mark) {
                        continue;
                    }
                    let r = self.radius_of(slot);
                    let nearest = volume.nearest_depth(centre, r);
                    if nearest < floor {
                        out.atoms_culled += 1;
                        continue;
                    }
                    if test_frustum && !volume.sphere_visible(centre, r) {
                        out.atoms_culled += 1;
                        continue;
                    }
                    let footprint = classifier.footprint(centre, r);
                    if self.culling.frustum && footprint.is_some_and(|f| area(f.rect) == 0) {
                        // between pixel centres: no fragment could be drawn (a frustum test of
                        // sorts: the sphere misses every pixel's ray)
                        out.atoms_culled += 1;
                        continue;
                    }
                    // where the depth drawn so far leaves something of the atom to show
                    let mut clip = None;
                    let mut recorded = false;
                    if let (Some(t), Some(f)) = (tiles, &footprint) {
                        // the tiles first (cheap), then the pixels left, one by one, if few (and
                        // then the atom's depth goes into the image, for the atoms after it)
                        let unhidden = t.unhidden(f.rect, nearest).and_then(|u| {
                            if area(u) > exact_max {
                                // too large to test pixel by pixel: its far side's depth, for the
                                // atoms after it (the image still lacks its true depth)
                                t.draw_behind(volume, centre, r, u);
                                recorded = far_side_enough;
                                return Some(u);
                            }
                            recorded = true;
                            t.draw_front(volume, centre, r, u)
                        });
                        match unhidden {
                            None => {
                                out.atoms_culled += 1;
                                continue;
                            }
                            Some(u) if u != f.rect => clip = Some(u),
                            Some(_) => {}
                        }
                    }
                    let atom = DrawnAtom { centre: [centre.x as f32, centre.y as f32, centre.z as f32], atom: index };
                    // a point or a quad as drawing everything would make it (a point's ray is
                    // rebuilt from the pixel, a quad's from its plane: their depths can differ in the
                    // last bit), a point only over what can still show
                    out.unrecorded += usize::from(!recorded);
                    match (footprint, clip) {
                        (Some(f), Some(u)) if f.point => out.push_point(slot, atom, u),
                        (Some(f), _) if f.point => out.push_point(slot, atom, f.rect),
                        _ => out.push_quad(slot, atom, footprint.map(|f| f.rect)),
                    }
                }
            }
            out
        };
        let mut round = nearest_first(chunks, per_block);
        if let Some(t) = tiles {
            self.retest(&mut round, t, volume, exact_max);
        }
        round
    }

    /// Test a round's points again against the depth they recorded ([`DepthTiles::draw_front`]: the
    /// nearer ones may have come after), and drop those now hidden everywhere. Every pixel's nearest
    /// recorded depth is its writer's, which still passes there, so what is drawn writes at least
    /// what the image holds.
    fn retest(&self, round: &mut RoundAtoms, tiles: &DepthTiles, volume: &ViewVolume, exact_max: u64) {
        round.retest_points(|atom, slot, rect| {
            if area(rect) > exact_max {
                return Some(rect);
            }
            // the centre as the GPU gets it (the margin covers the f32 either way)
            let centre = DVec3::from(atom.centre.map(f64::from));
            tiles.front_pixels(volume, centre, self.radius_of(slot as usize), rect)
        });
    }

    /// The seed: the atoms the last frame showed, at this frame's positions, as one round.
    fn collect_seed(&self, frame: &FrameSetup) -> RoundAtoms {
        let volume = &frame.volume;
        let classifier = self.classifier(frame);
        let chunks = self.chunks.chunks();
        let per_part = |part: &[u32]| -> RoundAtoms {
            let mut out = RoundAtoms::default();
            let mut offsets = Vec::new();
            self.chunks.gather_slot_offsets(part, &mut offsets);
            for (&slot, o) in part.iter().zip(&offsets) {
                let k = slot as usize;
                let (Some(chunk), Some(&atom)) =
                    (self.chunks.chunk_of().get(k).and_then(|&c| chunks.get(c as usize)), self.chunks.order().get(k))
                else {
                    continue;
                };
                let centre = eye_centre(volume.to_eye(chunk.origin), &frame.rotation, o);
                let r = self.radius_of(k);
                if !volume.sphere_visible(centre, r) {
                    continue;
                }
                let drawn = DrawnAtom { centre: [centre.x as f32, centre.y as f32, centre.z as f32], atom };
                match classifier.footprint(centre, r) {
                    Some(f) if area(f.rect) == 0 => {}
                    Some(f) if f.point => out.push_point(k, drawn, f.rect),
                    f => out.push_quad(k, drawn, f.map(|f| f.rect)),
                }
            }
            out
        };
        let mut round = merged(self.seed.par_chunks(4096).map(per_part));
        round.unrecorded = round.points.len() + round.quads.len();
        round
    }

    /// After a re-chunk (atoms moved far since the last frame): instead of the last frame's visible
    /// atoms, the atoms of `chunks` whose nearest point lies at most [`SURFACE_SLACK`] radii behind the
    /// depth the last frame read back at their centre's pixel, which is where the surface was. Only a guess
    /// of what shows (the rounds after test everything else), but a far better one than atoms that
    /// have moved away.
    fn collect_surface(&self, frame: &FrameSetup, chunks: &[Candidate], width: u32) -> RoundAtoms {
        let volume = &frame.volume;
        let classifier = self.classifier(frame);
        let old = &self.depth_readback;
        let (w, h) = (width.max(1) as usize, (old.len() / width.max(1) as usize).max(1));
        let per_block = |block: &[Candidate]| -> RoundAtoms {
            let mut out = RoundAtoms::default();
            let mut scratch = Vec::new();
            for cand in block {
                let Some(chunk) = self.chunks.chunks().get(cand.chunk) else { continue };
                for (slot, index, centre) in self.atoms_of(chunk, self.offsets_of(cand.chunk, &mut scratch), frame) {
                    let r = self.radius_of(slot);
                    // the depth at the centre's pixel first (most atoms lie deeper): the footprint
                    // only for those near the surface
                    let Some((px, py)) = volume.project(centre) else { continue };
                    let (x, y) = ((px.max(0.0) as usize).min(w - 1), (py.max(0.0) as usize).min(h - 1));
                    let pixel = y * w + x;
                    // its nearest point more than the slack behind the old surface (near / d), with
                    // no division: d · (that distance less the slack) > near; never on background
                    let behind = -centre.z - (1.0 + SURFACE_SLACK) * r;
                    if old.get(pixel).is_some_and(|&d| f64::from(d) * behind > volume.near) {
                        continue;
                    }
                    let Some(f) = classifier.footprint(centre, r) else { continue };
                    if area(f.rect) == 0 {
                        continue;
                    }
                    let atom = DrawnAtom { centre: [centre.x as f32, centre.y as f32, centre.z as f32], atom: index };
                    if f.point {
                        out.push_point(slot, atom, f.rect);
                    } else {
                        out.push_quad(slot, atom, Some(f.rect));
                    }
                }
            }
            out
        };
        // no tests against one another here: writing their depth on the CPU (as the rounds do)
        // halved the atoms drawn on the tiled trajectory, but cost more than drawing them
        let mut round = merged(chunks.par_chunks(64).map(per_block));
        round.unrecorded = round.points.len() + round.quads.len();
        round
    }

    fn geometry_pass(&mut self, gl: &glow::Context, params: &DrawParams, frame: &FrameSetup, g: GBuffer) {
        let t0 = std::time::Instant::now();
        let volume = frame.volume;
        let pad = f64::from(self.max_radius()) + 0.01;
        let culling = self.culling;
        unsafe {
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(g.framebuffer));
            self.clip_control_set(true);
            gl.viewport(0, 0, g.width as i32, g.height as i32);
            gl.clear_buffer_u32_slice(glow::COLOR, 0, &[0, 0, 0, 0]);
            gl.clear_buffer_f32_slice(glow::DEPTH, 0, &[0.0]);
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::GREATER);
            gl.depth_mask(true);
            gl.disable(glow::BLEND);
            gl.disable(glow::CULL_FACE);
            gl.enable(glow::PROGRAM_POINT_SIZE);
        }
        log::trace!("g-buffer cleared at {:?}", t0.elapsed());
        self.next_mark();
        self.covered = None;
        let mut drawn = std::mem::take(&mut self.drawn);
        drawn.clear();
        self.drawn_slots.clear();
        self.clusters_drawn = 0;
        let mut report =
            FrameReport { atoms: self.chunks.len(), chunks: self.chunks.chunks().len(), ..FrameReport::default() };
        let seeded = culling.occlusion && culling.temporal && (self.seed_stale || !self.seed.is_empty());
        let mut unread = 0;
        // of those, the atoms whose depth the CPU image lacks (the seed's)
        let mut unrecorded = 0;
        // the chunk list (bounded, nearest first) is made on a second thread while this one hands
        // the seed of the last frame's atoms to the GPU (llvmpipe's front end runs here, on one
        // core); the surface seed after a re-chunk needs the list first
        let (candidates, outside) = if seeded && !self.seed_stale {
            let t = std::time::Instant::now();
            let round = self.collect_seed(frame);
            log::trace!(
                "  seed collect {:?} seed {} -> {}",
                t.elapsed(),
                self.seed.len(),
                round.points.len() + round.quads.len()
            );
            report.atoms_seeded = round.points.len() + round.quads.len();
            let t = std::time::Instant::now();
            let list = if self.chunks.chunks().len() < CHUNK_LIST_THREAD {
                // a thread costs more than so short a list
                let list = chunk_list(self.chunks.chunks(), &volume, pad, culling);
                unread += self.draw_round(gl, params, frame, &mut drawn, &round, &mut report);
                unrecorded += round.unrecorded;
                list
            } else {
                let chunks = std::mem::take(&mut self.chunks);
                let list = std::thread::scope(|scope| {
                    let job = scope.spawn(|| chunk_list(chunks.chunks(), &volume, pad, culling));
                    unread += self.draw_round(gl, params, frame, &mut drawn, &round, &mut report);
                    unrecorded += round.unrecorded;
                    log::trace!("  seed draw submitted {:?}", t.elapsed());
                    job.join()
                });
                self.chunks = chunks;
                list.unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            };
            log::trace!("  seed draw submit and chunk list {:?}", t.elapsed());
            list
        } else {
            let list = chunk_list(self.chunks.chunks(), &volume, pad, culling);
            if seeded {
                // after a re-chunk the seed's slots mean nothing: the surface of the last frame's
                // depth instead, or no seed where that is gone too (the size changed)
                self.seed_stale = false;
                let t = std::time::Instant::now();
                let round = if self.depth_readback.len() == g.width as usize * g.height as usize {
                    let front = list.0.get(..list.0.len().div_ceil(4)).unwrap_or_default();
                    self.collect_surface(frame, front, g.width)
                } else {
                    RoundAtoms::default()
                };
                log::trace!("  surface seed collect {:?} -> {}", t.elapsed(), round.points.len() + round.quads.len());
                report.atoms_seeded = round.points.len() + round.quads.len();
                unread += self.draw_round(gl, params, frame, &mut drawn, &round, &mut report);
                unrecorded += round.unrecorded;
            }
            list
        };
        report.chunks_outside = outside;
        // rounds: after the seed, the chunks nearest first in batches of growing size, each tested
        // against the depth drawn before it. That depth is read back from the GPU when the CPU
        // image lacks some of it (the seed's atoms, and atoms too large to test pixel by pixel),
        // once enough new atoms were drawn since the last: an older depth is still conservative,
        // only less sharp. Otherwise the atoms drawn recorded their own depth, and the tiles under
        // it, as they were drawn. Without a seed (the first frame of a view) the first round starts
        // from blank tiles. From among the atoms, where the nearest are too large to test pixel by
        // pixel, the rounds start at NEAR_START_CHUNKS chunks and the far sides those atoms record
        // stand for their depth.
        let mut next = 0;
        let mut batch = if culling.occlusion { candidates.len().div_ceil(8).max(1) } else { candidates.len() };
        // the eye among the atoms: small rounds, each against what the last recorded
        let among_atoms = culling.occlusion
            && candidates.first().is_some_and(|c| volume.spans_more_than(pad, c.key, POINT_MAX_PIXELS));
        if among_atoms {
            batch = batch.min(NEAR_START_CHUNKS);
        }
        let mut tiles: Option<DepthTiles> = None;
        let mut reads = 0;
        while next < candidates.len() {
            let stale = tiles.is_none() || unread >= REREAD_ATOMS;
            if self.culling.occlusion && unrecorded > 0 && stale && reads < OCCLUSION_ROUNDS {
                let t = std::time::Instant::now();
                read_depth(gl, g, &mut self.depth_readback, self.covered);
                let t1 = t.elapsed();
                let read = self.covered.unwrap_or([0; 4]);
                // the read covers every pixel drawn, by the GPU or into the image, so far
                let image = tiles.take().map_or_else(|| std::mem::take(&mut self.cpu_depth), DepthTiles::into_image);
                tiles = Some(DepthTiles::within(&self.depth_readback, image, g.width, g.height, OCCLUSION_TILE, read));
                log::trace!("depth read back in {t1:?}, tiles in {:?}", t.elapsed() - t1);
                unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, Some(g.framebuffer)) };
                (unread, unrecorded) = (0, 0);
                reads += 1;
            } else if self.culling.occlusion && tiles.is_none() {
                // nothing drawn yet (the image is background between frames)
                let image = std::mem::take(&mut self.cpu_depth);
                tiles = Some(DepthTiles::within(&[], image, g.width, g.height, OCCLUSION_TILE, [0; 4]));
            } else if unread >= REREAD_ATOMS || (among_atoms && unread > 0) {
                // the atoms drawn since recorded their depth, and the tiles under it with it
                unread = 0;
            }
            let end = if reads >= OCCLUSION_ROUNDS { candidates.len() } else { (next + batch).min(candidates.len()) };
            let t = std::time::Instant::now();
            let exact_max = if reads == 0 { BLANK_EXACT_MAX_PIXELS } else { EXACT_MAX_PIXELS };
            let round = self.collect(
                frame,
                candidates.get(next..end).unwrap_or_default(),
                tiles.as_ref(),
                exact_max,
                among_atoms,
            );
            let t1 = t.elapsed();
            next = end;
            batch *= 2;
            unread += self.draw_round(gl, params, frame, &mut drawn, &round, &mut report);
            unrecorded += round.unrecorded;
            log::trace!(
                "  collect {} chunks {:?} -> {} atoms, hidden chunks {} culled atoms {}, draw submit {:?}",
                end,
                t1,
                round.points.len() + round.quads.len(),
                round.chunks_hidden,
                round.atoms_culled,
                t.elapsed() - t1
            );
        }
        if let Some(t) = tiles {
            if reads == 0 {
                // no depth was read back: the next frame's surface seed, should it need one, takes
                // the image the atoms recorded instead
                t.copy_into(&mut self.depth_readback, self.covered.unwrap_or([0; 4]));
            }
            // background again wherever this frame read or drew into it
            self.cpu_depth = t.into_blank_image(self.covered.unwrap_or([0; 4]));
        }
        log::trace!("geometry pass {:?}", t0.elapsed());
        report.atoms_submitted = drawn.len();
        self.report = report;
        self.drawn = drawn;
        unsafe { gl.bind_vertex_array(None) };
    }

    /// Count one round in the report, mark its atoms as drawn (and over which rectangle), append
    /// them to the stream (points, then quads) and draw them; returns how many it drew.
    fn draw_round(
        &mut self,
        gl: &glow::Context,
        params: &DrawParams,
        frame: &FrameSetup,
        drawn: &mut Vec<DrawnAtom>,
        round: &RoundAtoms,
        report: &mut FrameReport,
    ) -> usize {
        report.rounds += 1;
        if let Some(b) = round.bbox {
            self.covered = Some(self.covered.map_or(b, |c| union(c, b)));
        }
        report.atoms_culled += round.atoms_culled;
        report.chunks_hidden += round.chunks_hidden;
        report.atoms_as_points += round.points.len();
        for &slot in round.point_slots.iter().chain(&round.quad_slots) {
            if let Some(m) = self.marks.get_mut(slot as usize) {
                *m = self.mark;
            }
        }
        let base = drawn.len();
        drawn.extend_from_slice(&round.points);
        drawn.extend_from_slice(&round.quads);
        self.drawn_slots.extend_from_slice(&round.point_slots);
        self.drawn_slots.extend_from_slice(&round.quad_slots);
        let count = drawn.len() - base;
        if count == 0 {
            return 0;
        }
        let bytes: &[u8] = bytemuck::cast_slice(drawn.get(base..).unwrap_or_default());
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.drawn_tex.buffer));
            if drawn.len() > self.drawn_capacity {
                // grow (keeping what earlier rounds wrote: re-send it all)
                self.drawn_capacity = drawn.len().next_power_of_two().max(1024);
                gl.buffer_data_size(glow::ARRAY_BUFFER, (self.drawn_capacity * 16) as i32, glow::STREAM_DRAW);
                gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, 0, bytemuck::cast_slice(drawn.as_slice()));
            } else {
                gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, (base * 16) as i32, bytes);
            }
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.pending_bytes += bytes.len() as u64;
        // the points, gathered into clusters of neighbours in the stream: the single atoms first,
        // then the clusters of more (each kind has its own program)
        let (mut clusters, more) = clusters_of(&round.point_rects, base as u32);
        let singles = clusters.len();
        clusters.extend(more);
        report.atoms_clustered += clusters.iter().skip(singles).map(|c| c.count as usize).sum::<usize>();
        let first_cluster = self.clusters_drawn;
        if !clusters.is_empty() {
            let bytes: &[u8] = bytemuck::cast_slice(&clusters);
            unsafe {
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.point_clusters));
                if first_cluster + clusters.len() > self.point_clusters_capacity {
                    // a new store (the draws made from the old one keep it); this round's clusters
                    // are written after the last round's, as always
                    self.point_clusters_capacity = (first_cluster + clusters.len()).next_power_of_two().max(1024);
                    let size = self.point_clusters_capacity * std::mem::size_of::<PointCluster>();
                    gl.buffer_data_size(glow::ARRAY_BUFFER, size as i32, glow::STREAM_DRAW);
                }
                let offset = first_cluster * std::mem::size_of::<PointCluster>();
                gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, offset as i32, bytes);
                gl.bind_buffer(glow::ARRAY_BUFFER, None);
            }
            self.pending_bytes += bytes.len() as u64;
            self.clusters_drawn += clusters.len();
        }
        let stride = std::mem::size_of::<PointCluster>();
        for (program, from, n) in [
            (self.geometry_points, first_cluster, singles),
            (self.geometry_clusters, first_cluster + singles, clusters.len() - singles),
        ] {
            if n == 0 {
                continue;
            }
            self.bind_tables(gl, program, frame, params);
            unsafe {
                gl.bind_vertex_array(Some(self.points_vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.point_clusters));
                gl.vertex_attrib_pointer_i32(0, 4, glow::UNSIGNED_SHORT, stride as i32, (from * stride) as i32);
                gl.vertex_attrib_pointer_i32(1, 2, glow::UNSIGNED_INT, stride as i32, (from * stride + 8) as i32);
                gl.bind_buffer(glow::ARRAY_BUFFER, None);
                gl.draw_arrays(glow::POINTS, 0, n as i32);
            }
        }
        let start = base + round.points.len();
        if !round.quads.is_empty() {
            let program = self.geometry_quads;
            self.bind_tables(gl, program, frame, params);
            unsafe {
                gl.uniform_1_i32(gl.get_uniform_location(program, "BaseIndex").as_ref(), start as i32);
                gl.bind_vertex_array(Some(self.quads_vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.drawn_tex.buffer));
                gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 16, (start * 16) as i32);
                gl.vertex_attrib_pointer_i32(1, 1, glow::UNSIGNED_INT, 16, (start * 16 + 12) as i32);
                gl.bind_buffer(glow::ARRAY_BUFFER, None);
                gl.draw_arrays_instanced(glow::TRIANGLE_STRIP, 0, 4, round.quads.len() as i32);
            }
        }
        count
    }

    /// Read the G-buffer's ids back and keep the atoms they show as the next frame's seed (their
    /// slots, in increasing order).
    fn remember_seen(&mut self, gl: &glow::Context, g: GBuffer) {
        let mut ids = std::mem::take(&mut self.ids_readback);
        let covered = self.covered.map(|r| intersect(r, [0, g.width, 0, g.height]));
        read_region(gl, g, Some(glow::COLOR_ATTACHMENT0), glow::RED_INTEGER, glow::UNSIGNED_INT, &mut ids, covered);
        // one bit per atom of the stream (small enough to stay in cache while the ids are scanned)
        let mut shown = vec![0u64; self.drawn_slots.len().div_ceil(64)];
        let [x0, x1, y0, y1] = covered.unwrap_or([0; 4]);
        let w = g.width as usize;
        let rows = (y0 as usize..y1 as usize).filter_map(|y| ids.get(y * w + x0 as usize..y * w + x1 as usize));
        let mut last = 0;
        for &id in rows.flatten() {
            if id == 0 || id == last {
                continue;
            }
            last = id;
            let i = id as usize - 1;
            if let Some(word) = shown.get_mut(i / 64) {
                *word |= 1 << (i % 64);
            }
        }
        // the seed's atoms are the first of the stream (its first round)
        let seeded = self.report.atoms_seeded;
        let count = |words: &[u64]| words.iter().map(|w| w.count_ones() as usize).sum::<usize>();
        self.report.atoms_shown = count(&shown);
        let seed_shown = count(shown.get(..seeded / 64).unwrap_or_default())
            + shown.get(seeded / 64).map_or(0, |w| (w & ((1u64 << (seeded % 64)) - 1)).count_ones() as usize);
        self.report.atoms_shown_unseeded = self.report.atoms_shown - seed_shown;
        // then a bit per slot (a million atoms: 125 kB) for the atoms shown, read back in slot
        // order: the seed sorted without a sort (each slot is drawn at most once a frame, `marks`)
        let mut bits = std::mem::take(&mut self.shown_slots);
        bits.resize(self.marks.len().div_ceil(64), 0);
        for (i, &slot) in self.drawn_slots.iter().enumerate() {
            if shown.get(i / 64).is_some_and(|word| word & (1 << (i % 64)) != 0)
                && let Some(word) = bits.get_mut(slot as usize / 64)
            {
                *word |= 1 << (slot % 64);
            }
        }
        // each word cleared as it is read: all clear again for the next frame
        self.seed.clear();
        for (k, word) in bits.iter_mut().enumerate() {
            let mut w = std::mem::take(word);
            while w != 0 {
                self.seed.push((k * 64) as u32 + w.trailing_zeros());
                w &= w - 1;
            }
        }
        self.shown_slots = bits;
        self.ids_readback = ids;
    }

    /// Light the G-buffer's covered pixels into the bound framebuffer: a frame's within its pixel
    /// rectangle only (none where nothing was drawn), a floor's over the whole screen ([`Shading`]).
    fn shade_pass(&self, gl: &glow::Context, params: &DrawParams, frame: &FrameSetup, g: GBuffer, shading: Shading) {
        let (clear, over, early_depth) = match shading {
            Shading::Frame(over) => (true, over, false),
            Shading::Floor => (false, Some(WHOLE), false),
            Shading::EarlyFloor => (false, Some(WHOLE), true),
        };
        unsafe {
            self.clip_control_set(true);
            gl.viewport(0, 0, params.width as i32, params.height as i32);
            if clear && let Some([r, gr, b]) = params.background {
                gl.clear_buffer_f32_slice(glow::COLOR, 0, &[r, gr, b, 1.0]);
                gl.clear_buffer_f32_slice(glow::DEPTH, 0, &[0.0]);
                if gl.get_parameter_i32(glow::DRAW_BUFFER1) != glow::NONE as i32 {
                    gl.clear_buffer_u32_slice(glow::COLOR, 1, &[0, 0, 0, 0]);
                }
            }
            let Some(over) = over.map(|r| intersect(r, [0, params.width, 0, params.height])) else {
                // nothing drawn: the state as the lit path leaves it (the geometry pass's GREATER)
                gl.depth_func(glow::LESS);
                gl.depth_mask(true);
                gl.disable(glow::PROGRAM_POINT_SIZE);
                self.clip_control_set(false);
                return;
            };
            // the background needs no lighting: only the pixels the atoms can cover are run
            let scissored = over != [0, params.width, 0, params.height];
            if scissored {
                let [x0, x1, y0, y1] = over;
                gl.enable(glow::SCISSOR_TEST);
                gl.scissor(x0 as i32, y0 as i32, x1.saturating_sub(x0) as i32, y1.saturating_sub(y0) as i32);
            }
            gl.enable(glow::DEPTH_TEST);
            let program = if early_depth {
                // the G-buffer's depth into the target's, then only where it is nearer than the far
                // plane (0 in reversed Z), where the triangle lies: the covered pixels
                let [x0, x1, y0, y1] = over.map(|v| v as i32);
                let target = gl.get_parameter_framebuffer(glow::DRAW_FRAMEBUFFER_BINDING);
                gl.bind_framebuffer(glow::READ_FRAMEBUFFER, Some(g.framebuffer));
                gl.blit_framebuffer(x0, y0, x1, y1, x0, y0, x1, y1, glow::DEPTH_BUFFER_BIT, glow::NEAREST);
                gl.bind_framebuffer(glow::READ_FRAMEBUFFER, target);
                gl.depth_func(glow::LESS);
                gl.depth_mask(false);
                self.shade_early_depth
            } else {
                gl.depth_func(glow::ALWAYS);
                gl.depth_mask(true);
                self.shade
            };
            self.bind_tables(gl, program, frame, params);
            let loc = |name: &str| gl.get_uniform_location(program, name);
            gl.active_texture(glow::TEXTURE0 + UNIT_IDS);
            gl.bind_texture(glow::TEXTURE_2D, Some(g.ids));
            gl.uniform_1_i32(loc("Ids").as_ref(), UNIT_IDS as i32);
            gl.active_texture(glow::TEXTURE0 + UNIT_DEPTH);
            gl.bind_texture(glow::TEXTURE_2D, Some(g.depth));
            gl.uniform_1_i32(loc("Depth").as_ref(), UNIT_DEPTH as i32);
            gl.bind_vertex_array(Some(self.empty_vao));
            gl.draw_arrays(glow::TRIANGLES, 0, 3);
            gl.bind_vertex_array(None);
            for unit in [UNIT_IDS, UNIT_DEPTH] {
                gl.active_texture(glow::TEXTURE0 + unit);
                gl.bind_texture(glow::TEXTURE_2D, None);
            }
            for unit in [UNIT_DRAWN, UNIT_COLORS, UNIT_RADII] {
                gl.active_texture(glow::TEXTURE0 + unit);
                gl.bind_texture(glow::TEXTURE_BUFFER, None);
            }
            gl.active_texture(glow::TEXTURE0);
            gl.use_program(None);
            gl.depth_func(glow::LESS);
            // (clears obey the depth mask)
            gl.depth_mask(true);
            gl.disable(glow::PROGRAM_POINT_SIZE);
            if scissored {
                gl.disable(glow::SCISSOR_TEST);
            }
            self.clip_control_set(false);
        }
    }

    fn clip_control_set(&self, reversed: bool) {
        self.clip_control.set(glow::LOWER_LEFT, if reversed { glow::ZERO_TO_ONE } else { glow::NEGATIVE_ONE_TO_ONE });
    }

    /// Release every GL object. Call with the context current; the renderer is unusable after.
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            for p in self.programs() {
                gl.delete_program(p);
            }
            for v in [self.points_vao, self.quads_vao, self.empty_vao] {
                gl.delete_vertex_array(v);
            }
            gl.delete_buffer(self.point_clusters);
            for t in [self.drawn_tex, self.colors_tex, self.radii_tex] {
                gl.delete_buffer(t.buffer);
                gl.delete_texture(t.texture);
            }
        }
        if let Some(g) = self.gbuffer {
            delete_gbuffer(gl, g);
        }
    }
}

/// Per-draw values shared by the passes.
#[derive(Debug, Clone, Copy)]
struct FrameSetup {
    volume: ViewVolume,
    projection: [f32; 16],
    rotation: DMat3,
}

/// The chunks that pass the frustum test (all of them without it), with their eye-space bounds,
/// nearest first when `culling` occludes or orders; and how many were outside the view.
fn chunk_list(chunks: &[Chunk], volume: &ViewVolume, pad: f64, culling: Culling) -> (Vec<Candidate>, usize) {
    let t0 = std::time::Instant::now();
    let mut candidates: Vec<Candidate> = Vec::with_capacity(chunks.len());
    let mut outside = 0;
    for (k, c) in chunks.iter().enumerate() {
        let centre = volume.to_eye(c.center);
        let radius = c.radius + pad;
        if culling.frustum && !volume.sphere_visible(centre, radius) {
            outside += 1;
            continue;
        }
        // the tighter of the sphere's and the box's bounds (both hold every atom of the chunk)
        let sphere = volume.pixel_bounds(centre, radius).map(|r| (r, volume.nearest_depth(centre, radius)));
        let bounds = match (sphere, volume.box_bounds(centre, c.half_extent, pad)) {
            (Some((a, da)), Some((b, db))) => Some((intersect(a, b), da.min(db))),
            (s, b) => s.or(b),
        };
        candidates.push(Candidate { key: -(centre.z + radius), chunk: k, centre, radius, bounds });
    }
    let tsort = std::time::Instant::now();
    if culling.front_to_back || culling.occlusion {
        // sorted as one integer a chunk, the key's f32 bits over the index, then put in that
        // order: sorting the 80-byte candidates themselves moved ten times the bytes (1.5 ms for
        // 15.6k chunks), and (f64 key, index) pairs took twice as long. Keys equal in f32 keep
        // the chunks' order, an order as good for the rounds.
        let mut order: Vec<u64> = candidates
            .iter()
            .enumerate()
            .map(|(i, c)| u64::from(ordered_bits(c.key as f32)) << 32 | i as u64)
            .collect();
        order.sort_unstable();
        candidates = order.iter().filter_map(|&k| candidates.get(k as u32 as usize).copied()).collect();
    }
    log::trace!("chunks bounded in {:?}, sorted in {:?}", tsort - t0, tsort.elapsed());
    (candidates, outside)
}

/// The bits of `x` as an integer that sorts as `f32::total_cmp` sorts the floats.
fn ordered_bits(x: f32) -> u32 {
    let bits = x.to_bits();
    if bits >> 31 == 1 { !bits } else { bits | (1 << 31) }
}

/// The rounds' atoms gathered in parallel, put together in order.
fn merged(parts: impl IndexedParallelIterator<Item = RoundAtoms>) -> RoundAtoms {
    // in one pass into room made once: a pairwise reduce would copy the seed's atoms once per level
    let mut parts = parts.collect::<Vec<_>>().into_iter();
    let Some(mut all) = parts.next() else { return RoundAtoms::default() };
    let rest = parts.as_slice();
    all.reserve(rest.iter().map(|p| p.points.len()).sum(), rest.iter().map(|p| p.quads.len()).sum());
    for part in parts {
        all.append(part);
    }
    all
}

/// `per_block` over `chunks` (nearest first) in blocks of [`ROUND_BLOCK`], every core taking the
/// nearest block left, put together in order. So the atoms nearest the eye are drawn into the CPU's
/// depth first on both cores, and hide the chunks behind them, where halves of the list taken one per
/// core would test the far half against a depth that the near half has not yet filled in.
fn nearest_first(chunks: &[Candidate], per_block: impl Fn(&[Candidate]) -> RoundAtoms + Sync) -> RoundAtoms {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let blocks = chunks.len().div_ceil(ROUND_BLOCK);
    let next = AtomicUsize::new(0);
    // one taker per core, each a task of the pool (not a broadcast, which would wait for a core
    // busy elsewhere, say decoding the next frame): a free core that runs two takes every block
    let takers = rayon::current_num_threads().clamp(1, blocks.max(1));
    let mut parts: Vec<(usize, RoundAtoms)> = (0..takers)
        .into_par_iter()
        .with_max_len(1)
        .map(|_| {
            let mut mine = Vec::new();
            loop {
                let b = next.fetch_add(1, Ordering::Relaxed);
                if b >= blocks {
                    break mine;
                }
                let block = chunks.get(b * ROUND_BLOCK..((b + 1) * ROUND_BLOCK).min(chunks.len())).unwrap_or_default();
                mine.push((b, per_block(block)));
            }
        })
        .flatten()
        .collect();
    parts.sort_unstable_by_key(|&(b, _)| b);
    merged(parts.into_par_iter().map(|(_, part)| part))
}

/// The common part of two pixel rectangles (empty, `x0 >= x1` or `y0 >= y1`, when they miss).
fn intersect(a: [u32; 4], b: [u32; 4]) -> [u32; 4] {
    [a[0].max(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].min(b[3])]
}

/// The bounding box of two pixel rectangles.
fn union(a: [u32; 4], b: [u32; 4]) -> [u32; 4] {
    [a[0].min(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].max(b[3])]
}

/// Pixels in a rectangle `[x0, x1) × [y0, y1)`.
fn area(rect: [u32; 4]) -> u64 {
    let [x0, x1, y0, y1] = rect;
    u64::from(x1.saturating_sub(x0)) * u64::from(y1.saturating_sub(y0))
}

/// An atom's centre in eye space, in f64: its chunk's origin in eye space plus its rotated f32 offset.
/// Every path computes it this way, so an atom is drawn at the same f32 centre whichever round draws
/// it.
fn eye_centre(origin_eye: DVec3, rotation: &DMat3, offset: &[f32; 3]) -> DVec3 {
    origin_eye + *rotation * DVec3::new(f64::from(offset[0]), f64::from(offset[1]), f64::from(offset[2]))
}

/// Where an atom lands on screen, and whether it may be a point.
#[derive(Debug, Clone, Copy)]
struct Footprint {
    /// Pixel rectangle `[x0, x1) × [y0, y1)` of the pixels whose centre lies within
    /// [`PIXEL_MARGIN`] of the exact screen rectangle, clamped to the viewport; empty when the atom
    /// falls between pixel centres (then it draws nothing).
    rect: [u32; 4],
    /// Small and on screen: one `GL_POINTS` vertex can cover it.
    point: bool,
}

/// Computes [`Footprint`]s for one view.
#[derive(Debug, Clone, Copy)]
struct Classifier {
    volume: ViewVolume,
    /// Widest rectangle drawn as a point, pixels (0: no points).
    point_max: f64,
}

impl Classifier {
    /// Where the eye-space sphere (`centre`, `r`) lands ([`ViewVolume::screen_extent`]), and whether
    /// it may be a point. `None` near the eye (such an atom is a quad and is never culled by depth).
    fn footprint(&self, centre: DVec3, r: f64) -> Option<Footprint> {
        let v = &self.volume;
        let extent = v.screen_extent(centre, r)?;
        let [x0, x1, y0, y1] = extent;
        let (w, h) = (f64::from(v.width), f64::from(v.height));
        let (mx, my) = ((x0 + x1) * 0.5, (y0 + y1) * 0.5);
        let point =
            (x1 - x0).max(y1 - y0) <= self.point_max && mx >= 1.0 && mx <= w - 1.0 && my >= 1.0 && my <= h - 1.0;
        Some(Footprint { rect: v.pixel_centres(extent, PIXEL_MARGIN), point })
    }
}

fn upload(gl: &glow::Context, buffer: glow::Buffer, bytes: &[u8]) {
    unsafe {
        gl.bind_buffer(glow::TEXTURE_BUFFER, Some(buffer));
        if bytes.is_empty() {
            gl.buffer_data_size(glow::TEXTURE_BUFFER, 16, glow::DYNAMIC_DRAW);
        } else {
            gl.buffer_data_u8_slice(glow::TEXTURE_BUFFER, bytes, glow::DYNAMIC_DRAW);
        }
        gl.bind_buffer(glow::TEXTURE_BUFFER, None);
    }
}

/// Read the G-buffer's depth into `raw` (a screen, bottom row first), over `covered` only: nothing
/// was drawn outside it, so the rest is background (0).
fn read_depth(gl: &glow::Context, g: GBuffer, raw: &mut Vec<f32>, covered: Option<[u32; 4]>) {
    read_region(gl, g, None, glow::DEPTH_COMPONENT, glow::FLOAT, raw, covered);
}

/// Read a rectangle of the G-buffer (`attachment`, or its depth) into the screen-sized `buf`; every
/// other pixel of `buf` is zero, the cleared value.
fn read_region<T: bytemuck::Pod>(
    gl: &glow::Context,
    g: GBuffer,
    attachment: Option<u32>,
    format: u32,
    kind: u32,
    buf: &mut Vec<T>,
    rect: Option<[u32; 4]>,
) {
    read_pixels_into(gl, Some(g.framebuffer), attachment, (format, kind), (g.width, g.height), rect, buf);
}

fn delete_gbuffer(gl: &glow::Context, g: GBuffer) {
    unsafe {
        gl.delete_framebuffer(g.framebuffer);
        gl.delete_texture(g.ids);
        gl.delete_texture(g.depth);
    }
}

/// `GL_FRAGMENT_SHADER_INVOCATIONS` (ARB_pipeline_statistics_query; glow has no name for it).
pub const FRAGMENT_SHADER_INVOCATIONS: u32 = 0x82F4;

/// Whether the context counts fragment-shader invocations (GL 4.6 or
/// `GL_ARB_pipeline_statistics_query`).
pub fn pipeline_statistics(gl: &glow::Context) -> bool {
    let v = gl.version();
    gl.supported_extensions().contains("GL_ARB_pipeline_statistics_query")
        || (!v.is_embedded && (v.major, v.minor) >= (4, 6))
}

/// Run `work` (GL calls) and count the fragment-shader invocations it causes; `None` for the count
/// where the context has no pipeline statistics or the query fails. Waits for the result.
pub fn fragment_invocations<R>(gl: &glow::Context, work: impl FnOnce() -> R) -> (R, Option<u64>) {
    if !pipeline_statistics(gl) {
        return (work(), None);
    }
    let Ok(query) = (unsafe { gl.create_query() }) else {
        return (work(), None);
    };
    unsafe { gl.begin_query(FRAGMENT_SHADER_INVOCATIONS, query) };
    let out = work();
    let n = unsafe {
        gl.end_query(FRAGMENT_SHADER_INVOCATIONS);
        let n = gl.get_query_parameter_u64(query, glow::QUERY_RESULT);
        gl.delete_query(query);
        n
    };
    (out, Some(n))
}

/// The shader folders of the geometry and the shading pass (under `shaders/`, or a `--shader-dir`).
pub const PASS_FOLDERS: [&str; 2] = ["deferred_geometry", "deferred_shade"];

/// The programs of the geometry pass (points, point clusters, quads) and of the shading pass, from
/// `dir/deferred_geometry/` and `dir/deferred_shade/` or (`None`) the built-in files; on an error,
/// none (the ones made are deleted).
fn build_passes(gl: &glow::Context, dir: Option<&Path>) -> Result<[glow::Program; 5], String> {
    let header = GlslHeader::for_context(gl);
    let geometry = folder_or_embedded(dir, PASS_FOLDERS[0], geometry_source)?;
    let shade = folder_or_embedded(dir, PASS_FOLDERS[1], shade_source)?;
    let mut programs = Vec::new();
    for (source, defines) in [
        (&geometry, "#define POINTS 1\n"),
        (&geometry, "#define POINTS 1\n#define CLUSTER 1\n"),
        (&geometry, ""),
        (&shade, ""),
        (&shade, "#define EARLY_DEPTH 1\n"),
    ] {
        match build_with(gl, header, source, defines) {
            Ok(p) => programs.push(p),
            Err(e) => {
                for p in programs {
                    unsafe { gl.delete_program(p) };
                }
                return Err(e);
            }
        }
    }
    <[glow::Program; 5]>::try_from(programs).map_err(|_| "deferred programs".to_string())
}

/// Compile `source` with the context's header, then `defines`, then the files.
fn build_with(
    gl: &glow::Context,
    header: GlslHeader,
    source: &ShaderSource,
    defines: &str,
) -> Result<glow::Program, String> {
    let prefix = format!("{}{defines}#line 1\n", header.text());
    let with = ShaderSource {
        vertex: format!("{prefix}{}", source.vertex),
        fragment: format!("{prefix}{}", source.fragment),
        ..source.clone()
    };
    build_program(gl, header, &with)
}

/// The geometry pass's shader files, built into the binary.
pub fn geometry_source() -> ShaderSource {
    ShaderSource {
        vertex: include_str!("../../shaders/deferred_geometry/VertexShader.vert").to_owned(),
        fragment: include_str!("../../shaders/deferred_geometry/FragmentShader.frag").to_owned(),
        vertex_path: "shaders/deferred_geometry/VertexShader.vert".into(),
        fragment_path: "shaders/deferred_geometry/FragmentShader.frag".into(),
    }
}

/// The shading pass's shader files, built into the binary.
pub fn shade_source() -> ShaderSource {
    ShaderSource {
        vertex: include_str!("../../shaders/deferred_shade/VertexShader.vert").to_owned(),
        fragment: include_str!("../../shaders/deferred_shade/FragmentShader.frag").to_owned(),
        vertex_path: "shaders/deferred_shade/VertexShader.vert".into(),
        fragment_path: "shaders/deferred_shade/FragmentShader.frag".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixel rectangles of `n` small atoms on a wandering path (neighbours in the stream are
    /// mostly neighbours on screen, with a jump now and then), from a fixed linear congruential
    /// sequence.
    fn wandering_rects(n: usize) -> Vec<[u16; 4]> {
        let mut state = 12345u64;
        let mut next = move |m: u64| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 33) % m
        };
        let (mut x, mut y) = (600i64, 300i64);
        (0..n)
            .map(|_| {
                if next(50) == 0 {
                    (x, y) = (next(1200) as i64, next(700) as i64);
                }
                x = (x + next(7) as i64 - 3).clamp(0, 1270);
                y = (y + next(7) as i64 - 3).clamp(0, 710);
                let (w, h) = (1 + next(5) as i64, 1 + next(5) as i64);
                [x as u16, (x + w) as u16, y as u16, (y + h) as u16]
            })
            .collect()
    }

    fn union_of(rects: &[[u16; 4]]) -> [u16; 4] {
        rects
            .iter()
            .fold([u16::MAX, 0, u16::MAX, 0], |u, r| [u[0].min(r[0]), u[1].max(r[1]), u[2].min(r[2]), u[3].max(r[3])])
    }

    fn side(r: [u16; 4]) -> u32 {
        u32::from((r[1] - r[0]).max(r[3] - r[2]))
    }

    #[test]
    fn clusters_cover_every_point_once_in_stream_order_and_close_only_at_a_limit() {
        let rects = wandering_rects(20_000);
        let first = 1000;
        let (singles, clusters) = clusters_of(&rects, first);
        assert!(singles.iter().all(|c| c.count == 1) && clusters.iter().all(|c| c.count > 1));
        assert!(clusters.len() > rects.len() / 8, "neighbours on screen share points: {} clusters", clusters.len());
        let mut groups: Vec<PointCluster> = singles.iter().chain(&clusters).copied().collect();
        groups.sort_by_key(|c| c.first);
        let mut next = first;
        for (k, g) in groups.iter().enumerate() {
            assert_eq!(g.first, next, "group {k} starts where the one before ended");
            assert!(g.count as usize <= CLUSTER_ATOMS);
            let start = (g.first - first) as usize;
            let members = &rects[start..start + g.count as usize];
            assert_eq!(g.clip, union_of(members), "group {k} covers the union of its atoms' rectangles");
            if g.count > 1 {
                assert!(side(g.clip) <= CLUSTER_SIDE, "group {k} is {} px wide", side(g.clip));
            }
            // greedy: a group that could have taken the next atom did
            if let Some(after) = rects.get(start + g.count as usize)
                && (g.count as usize) < CLUSTER_ATOMS
            {
                assert!(side(union_of(&[g.clip, *after])) > CLUSTER_SIDE, "group {k} closed early");
            }
            next += g.count;
        }
        assert_eq!(next, first + rects.len() as u32, "every point is drawn");
        assert_eq!(clusters_of(&[], 7), (Vec::new(), Vec::new()));
    }

    #[test]
    fn ordered_bits_sort_as_total_cmp_sorts() {
        let mut xs = vec![3.5, -0.0, 0.0, -1e30, 1e-30, f32::INFINITY, f32::NEG_INFINITY, -2.25, 7.0, -7.0, 1.0];
        let mut by_bits = xs.clone();
        xs.sort_by(f32::total_cmp);
        by_bits.sort_by_key(|&x| ordered_bits(x));
        assert_eq!(
            xs.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            by_bits.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn merged_parts_keep_their_order_and_counts() {
        let part = |from: u32, n: u32, quads: &[u32]| {
            let mut r = RoundAtoms::default();
            for i in from..from + n {
                let atom = DrawnAtom { centre: [i as f32, 0.0, -1.0], atom: i };
                r.push_point(i as usize, atom, [i, i + 2, 5, 7]);
            }
            for &q in quads {
                r.push_quad(q as usize, DrawnAtom { centre: [0.0; 3], atom: q }, None);
            }
            r.atoms_culled = n as usize;
            r.chunks_hidden = 1;
            r
        };
        let parts = vec![part(0, 300, &[]), part(300, 0, &[1300, 1301]), part(300, 500, &[1600]), part(800, 7, &[])];
        let all = merged(parts.into_par_iter());
        let points: Vec<u32> = all.points.iter().map(|a| a.atom).collect();
        assert_eq!(points, (0..807).collect::<Vec<_>>());
        assert_eq!(all.point_slots, (0..807).collect::<Vec<_>>());
        assert_eq!(all.point_rects.len(), 807);
        assert_eq!(all.quad_slots, vec![1300, 1301, 1600]);
        assert_eq!(all.quads.len(), 3);
        assert_eq!((all.atoms_culled, all.chunks_hidden), (807, 4));
        assert_eq!(all.bbox, Some(WHOLE), "a quad without a rectangle may cover anything");
        let none = merged(Vec::<RoundAtoms>::new().into_par_iter());
        assert!(none.points.is_empty() && none.bbox.is_none());
    }
}
