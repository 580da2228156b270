//! The fast path of the `best` pipeline for large systems on a software rasterizer: cull chunks of
//! atoms on the CPU, draw the survivors front to back in a geometry pass that writes only depth and
//! the atom's slot, then light every covered pixel once in a full-screen shading pass. It draws the
//! same image as [`BestRenderer`](super::best::BestRenderer) (same proxy, same roots, same reversed-Z
//! depth, same lighting); it never opens windows or reads files.
//!
//! Why (DESIGN.md §2): on llvmpipe a sphere costs ≈ 1 µs in the vertex front end and writing
//! `gl_FragDepth` turns off the early depth test, so a forward pass pays for every fragment of every
//! sphere, hidden or not. Here
//! - the geometry pass runs the ray–sphere root only (no lighting) for the fragments it rasterizes;
//! - the shading pass costs one lighting evaluation per covered pixel;
//! - frustum culling drops chunks whose bounding sphere is outside the view volume;
//! - occlusion culling draws the nearest chunks first, reads the depth back, and drops every chunk
//!   whose nearest possible depth is behind the farthest depth already drawn over its whole screen
//!   rectangle ([`DepthTiles`]); it repeats in a few rounds of growing size. Both tests are
//!   conservative, so the image is the one drawing everything would give, pixel for pixel.
//! - an optional visibility path ([`DeferredRenderer::set_visibility`], off by default because it is
//!   slower on llvmpipe): an early-depth prepass plus `atomicMax` resolve (see the shader files).
//!
//! GPU data: per atom slot (chunk order) offsets, chunk index, colour, radius and file index live in
//! buffer textures uploaded when they change (offsets: 12 bytes per atom per new frame); per frame the
//! GPU receives the chunk origins relative to the eye (16 bytes per chunk) and the slots to draw
//! (4 bytes per submitted atom).

#![allow(unsafe_code)]

use glam::{DMat3, DVec3};
use glow::HasContext;

use super::Radii;
use super::best::{ClipControl, REVERSED_Z_NEAR};
use super::shaders::{GlslHeader, ShaderSource, build_program};
use super::spheres::{DEFAULT_RADIUS, DrawParams};
use crate::camera::Projection;
use crate::culling::{DepthTiles, ViewVolume};
use crate::scene::{ChunkedPositions, Update};

/// Atoms per chunk of the fast path: smaller than the forward path's chunks, so culling is finer.
pub const FAST_CHUNK_ATOMS: usize = 64;

/// Side, in pixels, of the tiles of the occlusion test's farthest-depth grid.
pub const OCCLUSION_TILE: u32 = 4;

/// Most geometry rounds of the occlusion test (each but the last reads the depth back).
pub const OCCLUSION_ROUNDS: usize = 4;

/// Which culling the fast path does. Every combination draws the same image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Culling {
    /// Drop chunks outside the view volume.
    pub frustum: bool,
    /// Drop chunks hidden behind what the nearer chunks drew (rounds with depth read-back).
    pub occlusion: bool,
    /// Draw chunks nearest first (always on when `occlusion` is).
    pub front_to_back: bool,
}

impl Culling {
    /// Everything on: what the fast path uses by default.
    pub const ALL: Culling = Culling { frustum: true, occlusion: true, front_to_back: true };
    /// Nothing culled, chunks in storage order.
    pub const NONE: Culling = Culling { frustum: false, occlusion: false, front_to_back: false };

    /// A short name for tables: `none`, `frustum`, `frustum+occlusion`, …
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.frustum {
            parts.push("frustum");
        }
        if self.occlusion {
            parts.push("occlusion");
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
    /// Chunks in the scene.
    pub chunks: usize,
    /// Chunks drawn.
    pub chunks_drawn: usize,
    /// Chunks dropped by the frustum test.
    pub chunks_outside: usize,
    /// Chunks dropped by the occlusion test.
    pub chunks_hidden: usize,
    /// Geometry rounds (each but the last ends in a depth read-back).
    pub rounds: usize,
    /// Bytes sent to the GPU for this frame (positions when new, chunk origins, slots).
    pub bytes_uploaded: u64,
}

/// A buffer and the buffer texture that reads it.
#[derive(Debug, Clone, Copy)]
struct TexBuffer {
    buffer: glow::Buffer,
    texture: glow::Texture,
}

/// The geometry pass's framebuffer: slot ids (R32UI) and reversed-Z depth (32-bit float), as textures.
#[derive(Debug, Clone, Copy)]
struct GBuffer {
    framebuffer: glow::Framebuffer,
    ids: glow::Texture,
    depth: glow::Texture,
    width: u32,
    height: u32,
}

/// The programs and buffer of the visibility path (see [`DeferredRenderer::uses_visibility`]).
#[derive(Debug, Clone, Copy)]
struct VisibilityPath {
    prepass: glow::Program,
    resolve: glow::Program,
    shade: glow::Program,
    buffer: glow::Buffer,
    pixels: usize,
}

/// Quad template corners, as a triangle strip.
const QUAD_CORNERS: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]];

/// Texture units of the shading and geometry programs.
const UNIT_IDS: u32 = 0;
const UNIT_DEPTH: u32 = 1;
const UNIT_CHUNK_EYE: u32 = 2;
const UNIT_OFFSETS: u32 = 3;
const UNIT_CHUNK_OF: u32 = 4;
const UNIT_COLORS: u32 = 5;
const UNIT_ORDER: u32 = 6;
const UNIT_RADII: u32 = 7;

/// The deferred, culled sphere renderer (see the module documentation).
///
/// Make it with [`DeferredRenderer::new`] on a current context, feed it colours, radii and positions,
/// [`draw`](DeferredRenderer::draw) each frame into the bound framebuffer (colour at attachment 0,
/// picking ids at attachment 1 if present, a 32-bit float depth buffer), release it with
/// [`destroy`](DeferredRenderer::destroy).
pub struct DeferredRenderer {
    quad_vao: glow::VertexArray,
    empty_vao: glow::VertexArray,
    quad_corners: glow::Buffer,
    slots: glow::Buffer,
    chunk_eye: TexBuffer,
    offsets: TexBuffer,
    chunk_of: TexBuffer,
    colors_tex: TexBuffer,
    order: TexBuffer,
    radii_tex: TexBuffer,
    geometry: glow::Program,
    shade: glow::Program,
    visibility: Option<VisibilityPath>,
    use_visibility: bool,
    keep_buffers: bool,
    visibility_dirty: bool,
    gbuffer: Option<GBuffer>,
    clip_control: ClipControl,
    culling: Culling,
    chunk_atoms: usize,
    chunks: ChunkedPositions,
    colors: Vec<[f32; 3]>,
    radii: Radii,
    static_dirty: bool,
    pending_bytes: u64,
    report: FrameReport,
    slot_list: Vec<u32>,
}

impl DeferredRenderer {
    /// Build both programs and the buffers on the current context. Reversed-Z needs `glClipControl`:
    /// without `clip_control` this is an `Err` (use the forward `best` path there).
    pub fn new(
        gl: &glow::Context,
        clip_control: Option<ClipControl>,
        culling: Culling,
    ) -> Result<DeferredRenderer, String> {
        let clip_control = clip_control.ok_or("the deferred path needs glClipControl (GL 4.5 or ARB_clip_control)")?;
        let header = GlslHeader::for_context(gl);
        let geometry = build_with(gl, header, &geometry_source(), "")?;
        let shade = match build_with(gl, header, &shade_source(), "") {
            Ok(p) => p,
            Err(e) => {
                unsafe { gl.delete_program(geometry) };
                return Err(e);
            }
        };
        let visibility = make_visibility(gl, header);
        unsafe {
            let quad_vao = gl.create_vertex_array()?;
            let empty_vao = gl.create_vertex_array()?;
            let quad_corners = gl.create_buffer()?;
            let slots = gl.create_buffer()?;
            gl.bind_vertex_array(Some(quad_vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(quad_corners));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(&QUAD_CORNERS), glow::STATIC_DRAW);
            gl.enable_vertex_attrib_array(0);
            gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 12, 0);
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(slots));
            gl.buffer_data_size(glow::ARRAY_BUFFER, 4, glow::STREAM_DRAW);
            gl.vertex_attrib_pointer_i32(1, 1, glow::UNSIGNED_INT, 4, 0);
            gl.vertex_attrib_divisor(1, 1);
            gl.enable_vertex_attrib_array(1);
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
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
            Ok(DeferredRenderer {
                quad_vao,
                empty_vao,
                quad_corners,
                slots,
                chunk_eye: tex(glow::RGBA32F)?,
                offsets: tex(glow::RGB32F)?,
                chunk_of: tex(glow::R32UI)?,
                colors_tex: tex(glow::RGB32F)?,
                order: tex(glow::R32UI)?,
                radii_tex: tex(glow::R32F)?,
                geometry,
                shade,
                use_visibility: false,
                visibility,
                keep_buffers: false,
                visibility_dirty: true,
                gbuffer: None,
                clip_control,
                culling,
                chunk_atoms: FAST_CHUNK_ATOMS,
                chunks: ChunkedPositions::default(),
                colors: Vec::new(),
                radii: Radii::Uniform(DEFAULT_RADIUS),
                static_dirty: true,
                pending_bytes: 0,
                report: FrameReport::default(),
                slot_list: Vec::new(),
            })
        }
    }

    /// The culling in use.
    pub fn culling(&self) -> Culling {
        self.culling
    }

    /// Change the culling (takes effect at the next draw; the image does not change).
    pub fn set_culling(&mut self, culling: Culling) {
        self.culling = culling;
    }

    /// Whether the geometry is resolved through the visibility path: a depth prepass of each atom's
    /// inscribed square (llvmpipe's early depth test on), then the true hits of the fragments that
    /// survive it, kept per pixel by `atomicMax` in a storage buffer (nearest depth, then the slot
    /// that has it). Needs GLSL 4.50 (storage buffers, early fragment tests); without it (or when
    /// turned off) the geometry pass writes `gl_FragDepth`, paying for every fragment.
    pub fn uses_visibility(&self) -> bool {
        self.use_visibility && self.visibility.is_some()
    }

    /// Whether this context offers the visibility path.
    pub fn visibility_available(&self) -> bool {
        self.visibility.is_some()
    }

    /// Turn the visibility path on or off (where available); the image does not change.
    pub fn set_visibility(&mut self, on: bool) {
        self.use_visibility = on;
    }

    /// Keep the G-buffer of the last draw intact for [`shade_only`](DeferredRenderer::shade_only)
    /// (benchmarks); the next draw then clears it in full instead of behind the shading pass.
    pub fn set_keep_buffers(&mut self, keep: bool) {
        self.keep_buffers = keep;
    }

    /// Largest number of atoms per chunk (default [`FAST_CHUNK_ATOMS`]); re-chunks at the next
    /// positions.
    pub fn set_chunk_atoms(&mut self, max_atoms: usize) {
        self.chunk_atoms = max_atoms.max(1);
        self.static_dirty = true;
    }

    /// Set every atom's colour (linear RGB 0–1, file order).
    pub fn set_colors(&mut self, colors: &[[f32; 3]]) {
        if colors != self.colors.as_slice() {
            self.colors = colors.to_vec();
            self.static_dirty = true;
        }
    }

    /// One radius (Å) for every atom.
    pub fn set_radius(&mut self, radius: f32) {
        self.radii = Radii::Uniform(radius);
    }

    /// One radius per atom (Å, file order).
    pub fn set_radii(&mut self, radii: &[f32]) {
        self.radii = Radii::PerAtom(radii.to_vec());
        self.static_dirty = true;
    }

    /// The largest radius in use (Å).
    pub fn max_radius(&self) -> f32 {
        self.radii.max()
    }

    /// One frame's positions (f32 Å, file order).
    pub fn set_positions(&mut self, gl: &glow::Context, positions: &[[f32; 3]]) {
        self.set_positions_f64(gl, &crate::scene::widen(positions));
    }

    /// One frame's positions in f64 Å (file order). The chunks are kept while the trajectory plays
    /// (only offsets and bounding spheres change, [`ChunkedPositions::update`]) and rebuilt when one
    /// has grown; then the per-atom tables are uploaded again in the new order.
    pub fn set_positions_f64(&mut self, gl: &glow::Context, positions: &[DVec3]) {
        let rebuilt =
            if self.static_dirty || self.chunks.len() != positions.len() || self.chunks.max_atoms() != self.chunk_atoms
            {
                self.chunks = ChunkedPositions::new(positions, self.chunk_atoms);
                true
            } else {
                self.chunks.update(positions) == Update::Rebuilt
            };
        if rebuilt || self.static_dirty {
            self.upload_static(gl);
        }
        let offsets = self.offsets.buffer;
        let bytes: &[u8] = bytemuck::cast_slice(self.chunks.offsets());
        upload(gl, offsets, bytes);
        self.pending_bytes += bytes.len() as u64;
    }

    /// The chunks of the positions last set.
    pub fn chunks(&self) -> &ChunkedPositions {
        &self.chunks
    }

    /// What the last draw did.
    /// Bytes sent to the GPU since the last draw (a new frame's offsets, tables after a re-chunk).
    pub fn pending_upload(&self) -> u64 {
        self.pending_bytes
    }

    pub fn report(&self) -> FrameReport {
        self.report
    }

    fn upload_static(&mut self, gl: &glow::Context) {
        let n = self.chunks.len();
        let colors = self.chunks.permute(&self.colors);
        let mut bytes = 0;
        for (t, data) in [
            (self.colors_tex.buffer, bytemuck::cast_slice::<[f32; 3], u8>(&colors)),
            (self.chunk_of.buffer, bytemuck::cast_slice(self.chunks.chunk_of())),
            (self.order.buffer, bytemuck::cast_slice(self.chunks.order())),
        ] {
            upload(gl, t, data);
            bytes += data.len();
        }
        if let Radii::PerAtom(r) = &self.radii {
            let permuted = self.chunks.permute(r);
            upload(gl, self.radii_tex.buffer, bytemuck::cast_slice(&permuted));
            bytes += n * 4;
        }
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.slots));
            gl.buffer_data_size(glow::ARRAY_BUFFER, (n.max(1) * 4) as i32, glow::STREAM_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.pending_bytes += bytes as u64;
        self.static_dirty = false;
    }

    fn ensure_visibility_buffer(&mut self, gl: &glow::Context, g: GBuffer, v: VisibilityPath) {
        let pixels = g.width as usize * g.height as usize;
        if v.pixels == pixels && !self.visibility_dirty {
            return;
        }
        let zeros = vec![0u8; pixels * 8];
        unsafe {
            gl.bind_buffer(glow::SHADER_STORAGE_BUFFER, Some(v.buffer));
            gl.buffer_data_u8_slice(glow::SHADER_STORAGE_BUFFER, &zeros, glow::DYNAMIC_COPY);
            gl.bind_buffer(glow::SHADER_STORAGE_BUFFER, None);
        }
        self.visibility = Some(VisibilityPath { pixels, ..v });
        self.visibility_dirty = false;
    }

    fn ensure_gbuffer(&mut self, gl: &glow::Context, width: u32, height: u32) -> Result<GBuffer, String> {
        if let Some(g) = self.gbuffer
            && (g.width, g.height) == (width, height)
        {
            return Ok(g);
        }
        if let Some(g) = self.gbuffer.take() {
            delete_gbuffer(gl, g);
        }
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

    /// Draw every atom into the bound framebuffer: cull, geometry pass, shading pass. Fails for an
    /// orthographic camera and when colour or radius counts differ from the atoms.
    pub fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        let target = unsafe { gl.get_parameter_framebuffer(glow::DRAW_FRAMEBUFFER_BINDING) };
        let frame = self.prepare(gl, params)?;
        let g = self.ensure_gbuffer(gl, params.width.max(1), params.height.max(1))?;
        self.geometry_pass(gl, params, &frame, g);
        unsafe { gl.bind_framebuffer(glow::FRAMEBUFFER, target) };
        self.shade_pass(gl, params, &frame, g, true);
        self.visibility_dirty = self.keep_buffers;
        self.report.bytes_uploaded = std::mem::take(&mut self.pending_bytes);
        Ok(())
    }

    /// The shading pass alone over the G-buffer the last [`draw`](DeferredRenderer::draw) left, into
    /// the bound framebuffer (nothing cleared): one lighting evaluation per covered pixel, the floor
    /// any renderer of this image pays. For benchmarks.
    pub fn shade_only(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        let g = self.gbuffer.ok_or("shade_only before any draw")?;
        if (g.width, g.height) != (params.width.max(1), params.height.max(1)) {
            return Err("shade_only at another size than the last draw".into());
        }
        let frame = self.prepare_uniforms(params)?;
        self.shade_pass(gl, params, &frame, g, false);
        Ok(())
    }

    fn prepare_uniforms(&self, params: &DrawParams) -> Result<FrameSetup, String> {
        let n = self.chunks.len();
        self.radii.check_counts(self.colors.len(), n)?;
        let camera = params.camera;
        let Projection::Perspective { fov_y_deg } = camera.projection else {
            return Err("the best pipeline draws perspective views only (use v4 for --ortho)".into());
        };
        let aspect = params.aspect();
        let tan_y = (fov_y_deg.to_radians() * 0.5).tan();
        let near = params.clip_planes.map_or(REVERSED_Z_NEAR, |(n, _)| n);
        let f = 1.0 / tan_y;
        #[rustfmt::skip]
        let projection = [
            (f / aspect) as f32, 0.0, 0.0, 0.0,
            0.0, f as f32, 0.0, 0.0,
            0.0, 0.0, 0.0, -1.0,
            0.0, 0.0, near as f32, 0.0,
        ];
        let volume = ViewVolume::new(&camera, params.width, params.height, near).ok_or("perspective only")?;
        Ok(FrameSetup { volume, projection, rotation: DMat3::from_mat4(camera.view_rotation()) })
    }

    fn prepare(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<FrameSetup, String> {
        let frame = self.prepare_uniforms(params)?;
        if self.static_dirty && !self.chunks.is_empty() {
            self.upload_static(gl);
        }
        let chunk_eye: Vec<[f32; 4]> = self
            .chunks
            .chunks()
            .iter()
            .map(|c| {
                let e = frame.volume.to_eye(c.origin);
                [e.x as f32, e.y as f32, e.z as f32, 0.0]
            })
            .collect();
        let bytes: &[u8] = bytemuck::cast_slice(&chunk_eye);
        upload(gl, self.chunk_eye.buffer, bytes);
        self.pending_bytes += bytes.len() as u64;
        Ok(frame)
    }

    fn bind_tables(&self, gl: &glow::Context, program: glow::Program, frame: &FrameSetup, params: &DrawParams) {
        unsafe {
            gl.use_program(Some(program));
            let loc = |name: &str| gl.get_uniform_location(program, name);
            for (unit, t, name) in [
                (UNIT_CHUNK_EYE, self.chunk_eye, "ChunkEye"),
                (UNIT_OFFSETS, self.offsets, "Offsets"),
                (UNIT_CHUNK_OF, self.chunk_of, "ChunkOf"),
                (UNIT_COLORS, self.colors_tex, "Colors"),
                (UNIT_ORDER, self.order, "Order"),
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
            gl.uniform_matrix_3_f32_slice(
                loc("ViewRotation").as_ref(),
                false,
                &frame.rotation.as_mat3().to_cols_array(),
            );
            gl.uniform_matrix_4_f32_slice(loc("Projection").as_ref(), false, &frame.projection);
            gl.uniform_1_f32(loc("Near").as_ref(), frame.volume.near as f32);
            gl.uniform_2_f32(loc("TanHalfFov").as_ref(), frame.volume.tan_x as f32, frame.volume.tan_y as f32);
            gl.uniform_2_f32(loc("Viewport").as_ref(), params.width as f32, params.height as f32);
            gl.uniform_3_f32_slice(loc("LightDirection").as_ref(), &params.light.direction);
            gl.uniform_1_f32(loc("LightIntensity").as_ref(), params.light.intensity);
        }
    }

    fn geometry_pass(&mut self, gl: &glow::Context, params: &DrawParams, frame: &FrameSetup, g: GBuffer) {
        let volume = frame.volume;
        let pad = f64::from(self.max_radius()) + 0.01;
        let mut candidates: Vec<(f64, usize, DVec3, f64)> = Vec::with_capacity(self.chunks.chunks().len());
        let mut outside = 0;
        for (k, c) in self.chunks.chunks().iter().enumerate() {
            let centre = volume.to_eye(c.center);
            let rho = c.radius + pad;
            if self.culling.frustum && !volume.sphere_visible(centre, rho) {
                outside += 1;
                continue;
            }
            candidates.push((-(centre.z + rho), k, centre, rho));
        }
        let ordered = self.culling.front_to_back || self.culling.occlusion;
        if ordered {
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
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
        }
        let visibility = if self.uses_visibility() { self.visibility } else { None };
        if let Some(v) = visibility {
            self.ensure_visibility_buffer(gl, g, v);
            unsafe { gl.color_mask(false, false, false, false) };
        }
        let first_program = visibility.map_or(self.geometry, |v| v.prepass);
        self.bind_tables(gl, first_program, frame, params);
        unsafe { gl.bind_vertex_array(Some(self.quad_vao)) };
        // rounds: draw the nearest `batch` surviving chunks, read the depth back, drop what it hides
        let mut slots = std::mem::take(&mut self.slot_list);
        slots.clear();
        let mut hidden = 0;
        let mut drawn = 0;
        let mut rounds = 0;
        let mut next = 0;
        let mut batch = if self.culling.occlusion { candidates.len().div_ceil(8).max(1) } else { candidates.len() };
        let mut pending: Vec<(f64, usize, DVec3, f64)> = candidates;
        while next < pending.len() {
            let end = (next + batch).min(pending.len());
            let round_start = slots.len();
            for &(_, k, _, _) in pending.get(next..end).unwrap_or_default() {
                if let Some(c) = self.chunks.chunks().get(k) {
                    slots.extend(c.start as u32..(c.start + c.len) as u32);
                }
            }
            drawn += end - next;
            next = end;
            rounds += 1;
            let count = slots.len() - round_start;
            if count > 0 {
                let bytes: &[u8] = bytemuck::cast_slice(slots.get(round_start..).unwrap_or_default());
                unsafe {
                    gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.slots));
                    gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, (round_start * 4) as i32, bytes);
                    gl.vertex_attrib_pointer_i32(1, 1, glow::UNSIGNED_INT, 4, (round_start * 4) as i32);
                    gl.bind_buffer(glow::ARRAY_BUFFER, None);
                    gl.draw_arrays_instanced(glow::TRIANGLE_STRIP, 0, 4, count as i32);
                }
                self.pending_bytes += bytes.len() as u64;
            }
            if !self.culling.occlusion || next >= pending.len() || rounds >= OCCLUSION_ROUNDS {
                batch = pending.len();
                continue;
            }
            let depth = read_depth(gl, g);
            let tiles = DepthTiles::new(&depth, g.width, g.height, OCCLUSION_TILE);
            let before = pending.len();
            let (done, rest) = pending.split_at(next);
            let kept: Vec<_> = rest
                .iter()
                .copied()
                .filter(|&(_, _, centre, rho)| match volume.pixel_bounds(centre, rho) {
                    Some(rect) => !tiles.hides(rect, volume.nearest_depth(centre, rho)),
                    None => true,
                })
                .collect();
            let mut merged = done.to_vec();
            merged.extend(kept);
            pending = merged;
            hidden += before - pending.len();
            batch *= 2;
            unsafe {
                gl.bind_framebuffer(glow::FRAMEBUFFER, Some(g.framebuffer));
                gl.bind_vertex_array(Some(self.quad_vao));
            }
        }
        if let Some(v) = visibility
            && !slots.is_empty()
        {
            // the true hits of the fragments the prepass did not hide, all slots in one draw
            self.bind_tables(gl, v.resolve, frame, params);
            unsafe {
                gl.bind_vertex_array(Some(self.quad_vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.slots));
                gl.vertex_attrib_pointer_i32(1, 1, glow::UNSIGNED_INT, 4, 0);
                gl.bind_buffer(glow::ARRAY_BUFFER, None);
                let w = gl.get_uniform_location(v.resolve, "ViewportWidth");
                gl.uniform_1_i32(w.as_ref(), g.width as i32);
                gl.bind_buffer_base(glow::SHADER_STORAGE_BUFFER, 0, Some(v.buffer));
                gl.depth_mask(false);
                let stage = gl.get_uniform_location(v.resolve, "Stage");
                for k in 0..2 {
                    gl.uniform_1_i32(stage.as_ref(), k);
                    gl.draw_arrays_instanced(glow::TRIANGLE_STRIP, 0, 4, slots.len() as i32);
                    gl.memory_barrier(glow::SHADER_STORAGE_BARRIER_BIT);
                }
                gl.depth_mask(true);
            }
        }
        unsafe {
            gl.color_mask(true, true, true, true);
            gl.bind_vertex_array(None);
        }
        self.report = FrameReport {
            atoms: self.chunks.len(),
            atoms_submitted: slots.len(),
            chunks: self.chunks.chunks().len(),
            chunks_drawn: drawn,
            chunks_outside: outside,
            chunks_hidden: hidden,
            rounds,
            bytes_uploaded: 0,
        };
        self.slot_list = slots;
    }

    fn shade_pass(&self, gl: &glow::Context, params: &DrawParams, frame: &FrameSetup, g: GBuffer, clear: bool) {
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
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::ALWAYS);
            gl.depth_mask(true);
            let visibility = if self.uses_visibility() { self.visibility } else { None };
            let program = visibility.map_or(self.shade, |v| v.shade);
            self.bind_tables(gl, program, frame, params);
            let loc = |name: &str| gl.get_uniform_location(program, name);
            if let Some(v) = visibility {
                gl.bind_buffer_base(glow::SHADER_STORAGE_BUFFER, 0, Some(v.buffer));
                gl.uniform_1_i32(loc("ResetVisibility").as_ref(), i32::from(clear && !self.keep_buffers));
            }
            gl.active_texture(glow::TEXTURE0 + UNIT_IDS);
            gl.bind_texture(glow::TEXTURE_2D, Some(g.ids));
            gl.uniform_1_i32(loc("SlotIds").as_ref(), UNIT_IDS as i32);
            gl.active_texture(glow::TEXTURE0 + UNIT_DEPTH);
            gl.bind_texture(glow::TEXTURE_2D, Some(g.depth));
            gl.uniform_1_i32(loc("Depth").as_ref(), UNIT_DEPTH as i32);
            gl.bind_vertex_array(Some(self.empty_vao));
            gl.draw_arrays(glow::TRIANGLES, 0, 3);
            gl.bind_vertex_array(None);
            gl.bind_buffer_base(glow::SHADER_STORAGE_BUFFER, 0, None);
            for unit in [UNIT_IDS, UNIT_DEPTH] {
                gl.active_texture(glow::TEXTURE0 + unit);
                gl.bind_texture(glow::TEXTURE_2D, None);
            }
            for unit in [UNIT_CHUNK_EYE, UNIT_OFFSETS, UNIT_CHUNK_OF, UNIT_COLORS, UNIT_ORDER, UNIT_RADII] {
                gl.active_texture(glow::TEXTURE0 + unit);
                gl.bind_texture(glow::TEXTURE_BUFFER, None);
            }
            gl.active_texture(glow::TEXTURE0);
            gl.use_program(None);
            gl.depth_func(glow::LESS);
            self.clip_control_set(false);
        }
    }

    fn clip_control_set(&self, reversed: bool) {
        self.clip_control.set(glow::LOWER_LEFT, if reversed { glow::ZERO_TO_ONE } else { glow::NEGATIVE_ONE_TO_ONE });
    }

    /// Release every GL object. Call with the context current; the renderer is unusable after.
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            gl.delete_program(self.geometry);
            gl.delete_program(self.shade);
            gl.delete_vertex_array(self.quad_vao);
            gl.delete_vertex_array(self.empty_vao);
            gl.delete_buffer(self.quad_corners);
            gl.delete_buffer(self.slots);
            for t in [self.chunk_eye, self.offsets, self.chunk_of, self.colors_tex, self.order, self.radii_tex] {
                gl.delete_buffer(t.buffer);
                gl.delete_texture(t.texture);
            }
        }
        if let Some(g) = self.gbuffer {
            delete_gbuffer(gl, g);
        }
        if let Some(v) = self.visibility {
            unsafe {
                for p in [v.prepass, v.resolve, v.shade] {
                    gl.delete_program(p);
                }
                gl.delete_buffer(v.buffer);
            }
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

fn read_depth(gl: &glow::Context, g: GBuffer) -> Vec<f32> {
    let mut raw = vec![0f32; g.width as usize * g.height as usize];
    unsafe {
        gl.bind_framebuffer(glow::READ_FRAMEBUFFER, Some(g.framebuffer));
        gl.pixel_store_i32(glow::PACK_ALIGNMENT, 4);
        gl.read_pixels(
            0,
            0,
            g.width as i32,
            g.height as i32,
            glow::DEPTH_COMPONENT,
            glow::FLOAT,
            glow::PixelPackData::Slice(Some(bytemuck::cast_slice_mut(&mut raw))),
        );
    }
    raw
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

/// The visibility path's programs and buffer, where the context has GLSL 4.50.
fn make_visibility(gl: &glow::Context, header: GlslHeader) -> Option<VisibilityPath> {
    if header != GlslHeader::Core450 {
        log::info!("deferred: no GLSL 4.50: the geometry pass writes gl_FragDepth");
        return None;
    }
    let mut made: Vec<glow::Program> = Vec::new();
    let built = (|| -> Result<VisibilityPath, String> {
        for (source, defines) in [
            (geometry_source(), "#define PREPASS 1\n"),
            (geometry_source(), "#define VISIBILITY 1\n"),
            (shade_source(), "#define VISIBILITY 1\n"),
        ] {
            made.push(build_with(gl, header, &source, defines)?);
        }
        let buffer = unsafe { gl.create_buffer()? };
        match made.as_slice() {
            &[prepass, resolve, shade] => Ok(VisibilityPath { prepass, resolve, shade, buffer, pixels: 0 }),
            _ => Err("visibility programs".into()),
        }
    })();
    if built.is_err() {
        for p in made {
            unsafe { gl.delete_program(p) };
        }
    }
    match built {
        Ok(v) => Some(v),
        Err(e) => {
            log::warn!("deferred: the visibility path does not build, using gl_FragDepth: {e}");
            None
        }
    }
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
