//! The `best` pipeline (DESIGN.md §2): eye-relative chunk coordinates, the tangent-plane quad proxy,
//! cancellation-free ray–sphere roots and reversed-Z float depth. [`BestRenderer`] has the method shape
//! of [`SphereRenderer`](super::SphereRenderer) so a caller can switch between them. It draws into
//! whatever framebuffer is bound (reversed-Z needs a 32-bit float depth attachment:
//! [`RenderTarget`](super::target::RenderTarget) with [`DepthFormat::Float32`](super::target::DepthFormat)
//! or [`Headless`](super::Headless)); it never opens windows or reads files.
//!
//! The intermediate steps from v4 to `best` are kept as options ([`Variant`]): stress tests use them as
//! controls that must fail, and `atomcast bench accuracy` measures each one.
//!
//! Per frame the GPU receives one vec4 per chunk (the chunk origin minus the eye, rotated into eye
//! space, computed in f64); the per-atom f32 offsets are uploaded only when the frame changes.

#![allow(unsafe_code)]

use std::ffi::{CStr, c_void};
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use glow::HasContext;

use super::Radii;
use super::cell::Projected;
use super::shaders::{GlslHeader, ShaderSource, build_program};
use super::spheres::{CUBE_CORNERS, CUBE_INDICES, DEFAULT_RADIUS, DrawParams, RenderStats};
use crate::camera::{Camera, Projection};
use crate::intersect::RootForm;
use crate::scene::{ChunkedPositions, DEFAULT_CHUNK_ATOMS, Positions, SharedFrame, Update};

/// Near plane of the reversed-Z path, Å. Reversed float depth keeps a relative precision of ~1e-7 at
/// every distance, so this only sets where the near-plane cap cuts an atom the eye is in: close to
/// the eye, so that a scene smaller than an ångström (whose fitted eye lies a fraction of one away)
/// is not cut, nor a hole left where the eye sits just inside an atom's surface.
pub const REVERSED_Z_NEAR: f64 = 1e-3;

/// Which proxy the vertex shader builds around each atom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Proxy {
    /// The tangent-plane quad: 4 corners, covers the silhouette at any field angle (`best`).
    TangentQuad,
    /// The v2 cube of side 2r (36 indices, 12 triangles).
    Cube,
    /// Control: an eye-facing square of half-size r in front of the centre; too small off-axis, so it
    /// leaves holes at wide fields of view.
    Billboard,
}

/// How depth is stored and tested.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthMode {
    /// Reversed-Z: depth = near / −z, infinite far plane, cleared to 0, test GREATER (needs
    /// `glClipControl` and a float depth buffer; falls back to `Standard { near: None }` without it).
    Reversed,
    /// The standard projection's depth, test LESS. `near: None` fits near and far tightly to the
    /// scene; `Some(n)` fixes the near plane at `n` Å (far still fitted), as many viewers do.
    Standard {
        /// A fixed near plane, Å; `None`: fitted to the scene.
        near: Option<f64>,
    },
}

/// The options that take v4's maths to `best`, one at a time. [`Variant::BEST`] is the pipeline; the
/// others exist to be measured against it and to show that the stress tests bite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Root formula: [`RootForm::Stable`] in `best`; `EyeOrigin` and `ProxyStart` are the textbook and
    /// v4 forms.
    pub roots: RootForm,
    /// Proxy shape.
    pub proxy: Proxy,
    /// Depth encoding.
    pub depth: DepthMode,
    /// Chunk origins relative to the eye in f64 (`true`, `best`); `false` hands the GPU world
    /// coordinates in f32 and the eye's position in f32, as a model-view matrix does.
    pub eye_relative: bool,
    /// Draw atoms the eye is in or next to with the near-plane cap (`true`, `best`); `false` lets
    /// their quad collapse (they vanish).
    pub near_cap: bool,
}

impl Variant {
    /// The `best` pipeline.
    pub const BEST: Variant = Variant {
        roots: RootForm::Stable,
        proxy: Proxy::TangentQuad,
        depth: DepthMode::Reversed,
        eye_relative: true,
        near_cap: true,
    };

    /// A short name for logs and tables, e.g. `best` or `roots=eye proxy=quad depth=std24@0.5`.
    pub fn name(&self) -> String {
        if *self == Variant::BEST {
            return "best".into();
        }
        let roots = match self.roots {
            RootForm::EyeOrigin => "eye",
            RootForm::ProxyStart => "proxy",
            RootForm::Stable => "stable",
        };
        let proxy = match self.proxy {
            Proxy::TangentQuad => "quad",
            Proxy::Cube => "cube",
            Proxy::Billboard => "billboard",
        };
        let depth = match self.depth {
            DepthMode::Reversed => "reversed".to_string(),
            DepthMode::Standard { near: None } => "std-fitted".to_string(),
            DepthMode::Standard { near: Some(n) } => format!("std@{n}"),
        };
        let mut s = format!("roots={roots} proxy={proxy} depth={depth}");
        if !self.eye_relative {
            s.push_str(" world-f32");
        }
        if !self.near_cap {
            s.push_str(" no-cap");
        }
        s
    }

    fn defines(&self) -> String {
        let mut s = String::new();
        s.push_str(match self.proxy {
            Proxy::TangentQuad => "#define PROXY_QUAD 1\n",
            Proxy::Cube => "#define PROXY_CUBE 1\n",
            Proxy::Billboard => "#define PROXY_BILLBOARD 1\n",
        });
        s.push_str(match self.roots {
            RootForm::Stable => "#define ROOTS_STABLE 1\n",
            RootForm::EyeOrigin => "#define ROOTS_EYE 1\n",
            RootForm::ProxyStart => "#define ROOTS_PROXY 1\n",
        });
        if self.depth == DepthMode::Reversed {
            s.push_str("#define DEPTH_REVERSED 1\n");
        }
        if self.near_cap {
            s.push_str("#define NEAR_CAP 1\n");
        }
        s
    }
}

impl Default for Variant {
    fn default() -> Self {
        Variant::BEST
    }
}

/// `glClipControl`, loaded by hand (glow 0.17 has no wrapper). Present on GL 4.5 and with
/// `GL_ARB_clip_control`.
#[derive(Debug, Clone, Copy)]
pub struct ClipControl {
    function: unsafe extern "system" fn(u32, u32),
}

impl ClipControl {
    /// Load it through a context's `get_proc_address` (the window's glutin display has one); `None`
    /// where the context lacks clip control.
    pub fn load(gl: &glow::Context, mut loader: impl FnMut(&CStr) -> *const c_void) -> Option<ClipControl> {
        let v = gl.version();
        let offered = (!v.is_embedded && (v.major, v.minor) >= (4, 5))
            || gl.supported_extensions().contains("GL_ARB_clip_control");
        if !offered {
            return None;
        }
        let pointer = loader(c"glClipControl");
        if pointer.is_null() {
            return None;
        }
        let function = unsafe { std::mem::transmute::<*const c_void, unsafe extern "system" fn(u32, u32)>(pointer) };
        Some(ClipControl { function })
    }

    pub(crate) fn set(&self, origin: u32, depth: u32) {
        unsafe { (self.function)(origin, depth) }
    }
}

/// Corners of the quad template, as a triangle strip.
const QUAD_CORNERS: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]];

/// The `best` sphere renderer (see the module documentation).
///
/// Make it with [`BestRenderer::new`] on a current context, feed it colours, radii and positions,
/// [`draw`](BestRenderer::draw) each frame, release it with [`destroy`](BestRenderer::destroy).
pub struct BestRenderer {
    vao_quad: glow::VertexArray,
    vao_cube: glow::VertexArray,
    quad_corners: glow::Buffer,
    cube_corners: glow::Buffer,
    cube_indices: glow::Buffer,
    couleurs_attribute: glow::Buffer,
    offsets_attribute: glow::Buffer,
    radius_attribute: glow::Buffer,
    index_attribute: glow::Buffer,
    chunk_buffer: glow::Buffer,
    chunk_texture: glow::Texture,
    program: glow::Program,
    header: GlslHeader,
    variant: Variant,
    clip_control: Option<ClipControl>,
    chunks: ChunkedPositions,
    colors: Vec<[f32; 3]>,
    radii: Radii,
    uploaded_static: bool,
    /// Whether the fast path has a newer frame than the forward buffers: while it draws, frames go to
    /// it alone, and the forward pass catches up from its chunks only if a forward draw comes.
    forward_stale: bool,
    stats: RenderStats,
    pending_bytes: u64,
    fast: Option<super::deferred::DeferredRenderer>,
    /// Where the shaders were last reloaded from (`None`: the built-in files); a fast path made later
    /// builds from there too.
    shader_dir: Option<PathBuf>,
}

impl BestRenderer {
    /// Make the buffers and build `variant`'s shaders on the current context. `clip_control` (from
    /// [`ClipControl::load`], e.g. through [`Headless::clip_control`](super::Headless::clip_control)) enables reversed-Z; without it a
    /// [`DepthMode::Reversed`] variant falls back to standard depth with fitted planes (logged).
    pub fn new(
        gl: &glow::Context,
        variant: Variant,
        clip_control: Option<ClipControl>,
    ) -> Result<BestRenderer, String> {
        let header = GlslHeader::for_context(gl);
        let effective = effective_variant(variant, clip_control.is_some());
        let program = build_variant(gl, header, &effective)?;
        let made = unsafe { Self::make_buffers(gl) };
        let (vaos, buffers, chunk_texture) = match made {
            Ok(m) => m,
            Err(e) => {
                unsafe { gl.delete_program(program) };
                return Err(e);
            }
        };
        let [vao_quad, vao_cube] = vaos;
        let [
            quad_corners,
            cube_corners,
            cube_indices,
            couleurs_attribute,
            offsets_attribute,
            radius_attribute,
            index_attribute,
            chunk_buffer,
        ] = buffers;
        let template = (std::mem::size_of_val(&QUAD_CORNERS)
            + std::mem::size_of_val(&CUBE_CORNERS)
            + std::mem::size_of_val(&CUBE_INDICES)) as u64;
        let mut renderer = BestRenderer {
            vao_quad,
            vao_cube,
            quad_corners,
            cube_corners,
            cube_indices,
            couleurs_attribute,
            offsets_attribute,
            radius_attribute,
            index_attribute,
            chunk_buffer,
            chunk_texture,
            program,
            header,
            variant: effective,
            clip_control,
            chunks: ChunkedPositions::default(),
            colors: Vec::new(),
            radii: Radii::Uniform(DEFAULT_RADIUS),
            uploaded_static: false,
            forward_stale: false,
            stats: RenderStats { bytes_uploaded: template, ..RenderStats::default() },
            pending_bytes: template,
            fast: None,
            shader_dir: None,
        };
        if variant == Variant::BEST && clip_control.is_some() {
            // the fast path by default (docs/performance.md); the forward pass stays for the others
            if let Err(e) = renderer.set_fast_path(gl, true) {
                log::warn!("best: the deferred fast path is unavailable, drawing forward: {e}");
            }
        }
        Ok(renderer)
    }

    unsafe fn make_buffers(
        gl: &glow::Context,
    ) -> Result<([glow::VertexArray; 2], [glow::Buffer; 8], glow::Texture), String> {
        unsafe {
            let vaos = [gl.create_vertex_array()?, gl.create_vertex_array()?];
            let mut b = Vec::new();
            for _ in 0..8 {
                b.push(gl.create_buffer()?);
            }
            let buffers = <[glow::Buffer; 8]>::try_from(b).map_err(|_| "buffer creation".to_string())?;
            let [quad, cube, indices, colors, offsets, radii, index, chunk] = buffers;
            for (vao, template) in [(vaos[0], quad), (vaos[1], cube)] {
                gl.bind_vertex_array(Some(vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(template));
                if template == quad {
                    gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(&QUAD_CORNERS), glow::STATIC_DRAW);
                } else {
                    gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(&CUBE_CORNERS), glow::STATIC_DRAW);
                    gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(indices));
                    gl.buffer_data_u8_slice(
                        glow::ELEMENT_ARRAY_BUFFER,
                        bytemuck::cast_slice(&CUBE_INDICES),
                        glow::STATIC_DRAW,
                    );
                }
                gl.enable_vertex_attrib_array(0);
                gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 12, 0);
                for (location, buffer, size) in [(1, colors, 3), (2, offsets, 3), (3, radii, 1)] {
                    gl.bind_buffer(glow::ARRAY_BUFFER, Some(buffer));
                    gl.vertex_attrib_pointer_f32(location, size, glow::FLOAT, false, size * 4, 0);
                    gl.vertex_attrib_divisor(location, 1);
                    gl.enable_vertex_attrib_array(location);
                }
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(index));
                gl.vertex_attrib_pointer_i32(4, 2, glow::UNSIGNED_INT, 8, 0);
                gl.vertex_attrib_divisor(4, 1);
                gl.enable_vertex_attrib_array(4);
            }
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            let texture = gl.create_texture()?;
            gl.bind_buffer(glow::TEXTURE_BUFFER, Some(chunk));
            gl.buffer_data_size(glow::TEXTURE_BUFFER, 16, glow::STREAM_DRAW);
            gl.bind_texture(glow::TEXTURE_BUFFER, Some(texture));
            gl.tex_buffer(glow::TEXTURE_BUFFER, glow::RGBA32F, Some(chunk));
            gl.bind_texture(glow::TEXTURE_BUFFER, None);
            gl.bind_buffer(glow::TEXTURE_BUFFER, None);
            Ok((vaos, buffers, texture))
        }
    }

    /// The variant that draws: the one asked for, with reversed depth replaced by fitted standard
    /// depth where `glClipControl` is missing.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// Whether depth is reversed-Z in a float buffer (`true`) or standard (`false`).
    pub fn reversed_z(&self) -> bool {
        self.variant.depth == DepthMode::Reversed
    }

    /// Set every atom's colour (linear RGB 0–1, file order). Uploaded only when it changed.
    pub fn set_colors(&mut self, gl: &glow::Context, colors: &[[f32; 3]]) {
        if colors == self.colors.as_slice() {
            return;
        }
        self.colors = colors.to_vec();
        if let Some(f) = &mut self.fast {
            f.set_colors(colors);
        }
        if !self.chunks.is_empty() {
            self.upload_colors(gl);
        }
    }

    /// One radius (Å) for every atom; the default is [`DEFAULT_RADIUS`].
    pub fn set_radius(&mut self, radius: f32) {
        self.radii = Radii::Uniform(radius);
        if let Some(f) = &mut self.fast {
            f.set_radius(radius);
        }
    }

    /// One radius per atom (Å, file order), e.g. van der Waals radii.
    pub fn set_radii(&mut self, gl: &glow::Context, radii: &[f32]) {
        self.radii = Radii::PerAtom(radii.to_vec());
        if let Some(f) = &mut self.fast {
            f.set_radii(radii);
        }
        if !self.chunks.is_empty() {
            self.upload_radii(gl);
        }
    }

    /// The largest radius in use (Å).
    pub fn max_radius(&self) -> f32 {
        self.radii.max()
    }

    /// One frame's positions (f32 Å, file order), as a [`Frame`](crate::io::Frame) holds them.
    pub fn set_positions(&mut self, gl: &glow::Context, positions: &[[f32; 3]]) {
        self.take_positions(gl, positions);
    }

    /// [`BestRenderer::set_positions`] of a frame kept as it was handed over: the fast path copies
    /// nothing (the forward pass uploads its offsets as ever).
    pub fn set_shared_positions(&mut self, gl: &glow::Context, positions: &SharedFrame) {
        self.take_positions(gl, positions);
    }

    /// One frame's positions in f64 Å (file order): far from the origin these keep what f32 loses.
    /// Re-chunks when needed (then colours, radii and indices are uploaded again, permuted). The
    /// forward pass uploads the f32 offsets (12 bytes per atom); the fast path uploads nothing here
    /// (its draw sends the atoms it draws).
    pub fn set_positions_f64(&mut self, gl: &glow::Context, positions: &[DVec3]) {
        self.take_positions(gl, positions);
    }

    fn take_positions<P: Positions + ?Sized>(&mut self, gl: &glow::Context, positions: &P) {
        if let Some(f) = &mut self.fast {
            let before = f.pending_upload();
            f.take_positions(gl, positions);
            let sent = f.pending_upload().saturating_sub(before);
            if self.variant == Variant::BEST {
                self.forward_stale = true;
                self.count_upload(sent as usize);
                self.stats.position_uploads += 1;
                return;
            }
        }
        self.forward_stale = false;
        self.upload_forward(gl, positions);
    }

    /// Chunk `positions` for the forward pass and upload their offsets (and, after a re-chunk, the
    /// permuted colours, radii and indices).
    fn upload_forward<P: Positions + ?Sized>(&mut self, gl: &glow::Context, positions: &P) {
        let rebuilt = if self.chunks.len() != positions.count() || !self.uploaded_static {
            self.chunks = ChunkedPositions::new(positions, DEFAULT_CHUNK_ATOMS);
            true
        } else {
            self.chunks.update(positions) == Update::Rebuilt
        };
        if rebuilt || !self.uploaded_static {
            self.upload_colors(gl);
            self.upload_radii(gl);
            let index: Vec<[u32; 2]> =
                self.chunks.chunk_of().iter().zip(self.chunks.order()).map(|(&c, &i)| [c, i]).collect();
            self.upload(gl, self.index_attribute, bytemuck::cast_slice(&index));
            self.uploaded_static = true;
        }
        self.upload_offsets(gl);
        self.stats.position_uploads += 1;
    }

    /// The chunks of the positions last set.
    pub fn chunks(&self) -> &ChunkedPositions {
        &self.chunks
    }

    /// Counters: bytes uploaded, draws, atoms.
    pub fn stats(&self) -> RenderStats {
        self.stats
    }

    /// Near and far planes that hold every atom for `camera`, from the chunks' bounding spheres.
    pub fn fitted_clip_planes(&self, camera: &Camera) -> (f64, f64) {
        let Some((z_lo, z_hi)) = self.depth_extent(camera) else {
            return (0.1, 100.0);
        };
        let near = z_lo.max(z_hi * 1e-4).max(1e-3);
        (near, z_hi.max(near * 2.0))
    }

    /// The nearest and farthest distances along the view axis of every atom's proxy, from the
    /// chunks' bounding spheres, behind the eye too; `None` with nothing to draw.
    fn depth_extent(&self, camera: &Camera) -> Option<(f64, f64)> {
        let pad = f64::from(self.max_radius()).max(0.5) * 3f64.sqrt() + 1e-3;
        let forward = camera.forward();
        let mut z_lo = f64::INFINITY;
        let mut z_hi = f64::NEG_INFINITY;
        for c in self.chunks.chunks() {
            let z = (c.center - camera.eye).dot(forward);
            z_lo = z_lo.min(z - c.radius - pad);
            z_hi = z_hi.max(z + c.radius + pad);
        }
        (z_lo.is_finite() && z_hi.is_finite()).then_some((z_lo, z_hi))
    }

    /// The near plane and the far plane (`None`: infinite, reversed-Z) that [`BestRenderer::draw`]
    /// uses for `params`. An orthographic view has both, fitted to the atoms along the view axis,
    /// behind the eye's plane too: parallel rays see what lies there.
    pub fn depth_planes(&self, params: &DrawParams) -> (f64, Option<f64>) {
        if let Projection::Orthographic { .. } = params.camera.projection {
            let fitted = || self.depth_extent(&params.camera).unwrap_or((0.1, 100.0));
            let (near, far) = params.clip_planes.unwrap_or_else(fitted);
            return (near, Some(far.max(near + 1e-3)));
        }
        match self.variant.depth {
            DepthMode::Reversed => (params.clip_planes.map_or(REVERSED_Z_NEAR, |(n, _)| n), None),
            DepthMode::Standard { near: fixed } => {
                let (fit_near, far) = params.clip_planes.unwrap_or_else(|| self.fitted_clip_planes(&params.camera));
                (fixed.unwrap_or(fit_near).min(far * 0.5), Some(far))
            }
        }
    }

    /// The projection [`BestRenderer::draw`] draws `params` with, forward or through the fast path:
    /// reversed-Z where the variant has it (an infinite far plane in perspective, linear between the
    /// planes in an orthographic view), else the standard depth of [`BestRenderer::depth_planes`].
    pub fn projected(&self, params: &DrawParams) -> Projected {
        let (near, far) = self.depth_planes(params);
        self.projected_with(params, near, far)
    }

    /// [`BestRenderer::projected`] with the planes of [`BestRenderer::depth_planes`] already at hand
    /// (fitting them reads every chunk).
    fn projected_with(&self, params: &DrawParams, near: f64, far: Option<f64>) -> Projected {
        let camera = params.camera;
        let aspect = params.aspect();
        let reversed = self.reversed_z();
        let far = far.unwrap_or(f64::INFINITY);
        let projection = match camera.projection {
            Projection::Perspective { fov_y_deg } if far.is_infinite() => infinite_reversed(fov_y_deg, aspect, near),
            Projection::Orthographic { height } if reversed => orthographic_reversed(height, aspect, near, far),
            _ => camera.projection_matrix(aspect, near, far).as_mat4().to_cols_array(),
        };
        // the fast path's orthographic depth is `near / s` from an eye behind every atom
        let depth_from_eye = match (&self.fast, camera.projection) {
            (Some(f), Projection::Orthographic { .. }) if self.variant == Variant::BEST => {
                f.view_volume(params).map(|v| (v.near as f32, (camera.eye - v.eye).dot(camera.forward()) as f32))
            }
            _ => None,
        };
        Projected { projection, reversed, depth_from_eye }
    }

    /// Draw every atom into the bound framebuffer with the current variant (`best` through its
    /// fast path where that is on, perspective or orthographic). Fails when colour or radius counts
    /// differ from the atoms.
    pub fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        let orthographic = matches!(params.camera.projection, Projection::Orthographic { .. });
        if self.variant == Variant::BEST
            && let Some(f) = &mut self.fast
        {
            f.draw(gl, params)?;
            let sent = f.report().bytes_uploaded;
            // positions were counted when they were set; add what the draw itself sent
            self.stats.bytes_uploaded += sent.saturating_sub(self.pending_bytes);
            self.stats.atoms = f.report().atoms_submitted;
            self.stats.draws += 1;
            self.stats.bytes_last_frame = sent;
            self.pending_bytes = 0;
            return Ok(());
        }
        self.catch_up_forward(gl);
        let n = self.chunks.len();
        self.radii.check_counts(self.colors.len(), n)?;
        let camera = params.camera;
        // perspective: the fields of view; orthographic: the view's half width and height, Å
        let ((tan_x, tan_y), half_extent) = match camera.projection {
            Projection::Perspective { fov_y_deg } => {
                let tan_y = (fov_y_deg.to_radians() * 0.5).tan();
                ((tan_y * params.aspect(), tan_y), (0.0, 0.0))
            }
            Projection::Orthographic { height } => ((0.0, 0.0), (height * 0.5 * params.aspect(), height * 0.5)),
        };
        let (near, far) = self.depth_planes(params);
        let projection = self.projected_with(params, near, far).projection;
        let rotation = DMat3::from_mat4(camera.view_rotation());
        let chunk_eye: Vec<[f32; 4]> = self
            .chunks
            .chunks()
            .iter()
            .map(|c| {
                let origin = if self.variant.eye_relative { c.origin } else { DVec3::ZERO };
                let e = if self.variant.eye_relative {
                    rotation * (origin - camera.eye)
                } else {
                    // what an f32 model-view matrix does: the eye's translation rounded to f32
                    let r32 = rotation.as_mat3();
                    (r32 * (-camera.eye.as_vec3())).as_dvec3()
                };
                [e.x as f32, e.y as f32, e.z as f32, 0.0]
            })
            .collect();
        let reversed = self.variant.depth == DepthMode::Reversed;
        unsafe {
            gl.bind_buffer(glow::TEXTURE_BUFFER, Some(self.chunk_buffer));
            gl.buffer_data_u8_slice(glow::TEXTURE_BUFFER, bytemuck::cast_slice(&chunk_eye), glow::STREAM_DRAW);
            gl.bind_buffer(glow::TEXTURE_BUFFER, None);
            if let Some(cc) = self.clip_control {
                cc.set(glow::LOWER_LEFT, if reversed { glow::ZERO_TO_ONE } else { glow::NEGATIVE_ONE_TO_ONE });
            }
            gl.viewport(0, 0, params.width as i32, params.height as i32);
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(if reversed { glow::GREATER } else { glow::LESS });
            gl.depth_mask(true);
            gl.disable(glow::BLEND);
            if self.variant.proxy == Proxy::Cube {
                gl.enable(glow::CULL_FACE);
                gl.cull_face(glow::BACK);
                gl.front_face(glow::CCW);
            } else {
                gl.disable(glow::CULL_FACE);
            }
            if let Some([r, g, b]) = params.background {
                gl.clear_buffer_f32_slice(glow::COLOR, 0, &[r, g, b, 1.0]);
                gl.clear_buffer_f32_slice(glow::DEPTH, 0, &[if reversed { 0.0 } else { 1.0 }]);
                if gl.get_parameter_i32(glow::DRAW_BUFFER1) != glow::NONE as i32 {
                    gl.clear_buffer_u32_slice(glow::COLOR, 1, &[0, 0, 0, 0]);
                }
            }
            let program = self.program;
            gl.use_program(Some(program));
            let loc = |name: &str| gl.get_uniform_location(program, name);
            gl.uniform_matrix_3_f32_slice(loc("ViewRotation").as_ref(), false, &rotation.as_mat3().to_cols_array());
            gl.uniform_matrix_4_f32_slice(loc("Projection").as_ref(), false, &projection);
            gl.uniform_1_f32(loc("Near").as_ref(), near as f32);
            gl.uniform_2_f32(loc("TanHalfFov").as_ref(), tan_x as f32, tan_y as f32);
            gl.uniform_1_i32(loc("Orthographic").as_ref(), i32::from(orthographic));
            gl.uniform_2_f32(loc("HalfExtent").as_ref(), half_extent.0 as f32, half_extent.1 as f32);
            gl.uniform_3_f32_slice(loc("LightDirection").as_ref(), &params.light.unit_direction());
            gl.uniform_1_f32(loc("LightIntensity").as_ref(), params.light.intensity);
            let (colour, range) = params.depth_cue.map_or(([0.0; 3], [0.0; 3]), |c| (c.colour, c.uniform(0.0)));
            gl.uniform_3_f32_slice(loc("CueColour").as_ref(), &colour);
            gl.uniform_3_f32_slice(loc("CueRange").as_ref(), &range);
            gl.uniform_1_i32(loc("ChunkEye").as_ref(), 0);
            gl.active_texture(glow::TEXTURE0);
            gl.bind_texture(glow::TEXTURE_BUFFER, Some(self.chunk_texture));
            let cube = self.variant.proxy == Proxy::Cube;
            gl.bind_vertex_array(Some(if cube { self.vao_cube } else { self.vao_quad }));
            if let Radii::Uniform(r) = self.radii {
                gl.disable_vertex_attrib_array(3);
                gl.vertex_attrib_1_f32(3, r);
            } else {
                gl.enable_vertex_attrib_array(3);
            }
            if n > 0 {
                if cube {
                    gl.draw_elements_instanced(
                        glow::TRIANGLES,
                        CUBE_INDICES.len() as i32,
                        glow::UNSIGNED_SHORT,
                        0,
                        n as i32,
                    );
                } else {
                    gl.draw_arrays_instanced(glow::TRIANGLE_STRIP, 0, 4, n as i32);
                }
            }
            gl.bind_vertex_array(None);
            gl.bind_texture(glow::TEXTURE_BUFFER, None);
            gl.use_program(None);
            gl.depth_func(glow::LESS);
            if let Some(cc) = self.clip_control {
                cc.set(glow::LOWER_LEFT, glow::NEGATIVE_ONE_TO_ONE);
            }
        }
        self.count_upload(chunk_eye.len() * 16);
        self.stats.atoms = n;
        self.stats.draws += 1;
        self.stats.bytes_last_frame = self.pending_bytes;
        self.pending_bytes = 0;
        Ok(())
    }

    /// Draw [`Variant::BEST`] through the fast path ([`DeferredRenderer`](super::deferred::DeferredRenderer):
    /// culled chunks, a geometry pass, one shading pass; same image, see docs/performance.md) when
    /// `on`, or through this renderer's forward pass. Needs `glClipControl`. Other variants always
    /// draw forward. While on, frames go to the fast path only; the forward pass catches up if it draws.
    pub fn set_fast_path(&mut self, gl: &glow::Context, on: bool) -> Result<(), String> {
        if !on {
            self.catch_up_forward(gl);
            if let Some(f) = self.fast.take() {
                f.destroy(gl);
            }
            return Ok(());
        }
        if self.fast.is_some() {
            return Ok(());
        }
        let mut f = super::deferred::DeferredRenderer::new(gl, self.clip_control, super::deferred::Culling::ALL)?;
        if let Some(dir) = &self.shader_dir
            && let Err(e) = f.reload_shaders(gl, Some(dir))
        {
            log::warn!("best: the fast path keeps its built-in shaders: {e}");
        }
        f.set_colors(&self.colors);
        match &self.radii {
            Radii::Uniform(r) => f.set_radius(*r),
            Radii::PerAtom(r) => f.set_radii(r),
        }
        if !self.chunks.is_empty() {
            f.set_positions_f64(gl, &self.chunks.positions_in_file_order());
        }
        self.fast = Some(f);
        Ok(())
    }

    /// Give the forward pass the frame that only the fast path has had (its chunks hold the
    /// positions), before the forward pass draws or the fast path goes away.
    fn catch_up_forward(&mut self, gl: &glow::Context) {
        if !std::mem::take(&mut self.forward_stale) {
            return;
        }
        if let Some(positions) = self.fast.as_ref().map(|f| f.chunks().positions_in_file_order()) {
            self.upload_forward(gl, &positions);
        }
    }

    /// The size of the fast path's G-buffer (`None` without the fast path or before it drew).
    pub fn fast_gbuffer_size(&self) -> Option<(u32, u32)> {
        self.fast.as_ref().and_then(|f| f.gbuffer_size())
    }

    /// Give back the fast path's G-buffer and per-pixel buffers
    /// ([`DeferredRenderer::release_gbuffer`](super::deferred::DeferredRenderer::release_gbuffer)).
    pub fn release_fast_gbuffer(&mut self, gl: &glow::Context) {
        if let Some(f) = &mut self.fast {
            f.release_gbuffer(gl);
        }
    }

    /// Whether [`Variant::BEST`] draws through the fast path ([`BestRenderer::set_fast_path`]).
    pub fn fast_path(&self) -> bool {
        self.fast.is_some()
    }

    /// Rebuild the shaders from `dir` (`None`: the built-in files): the forward pass from
    /// `dir/best/`, the fast path's geometry and shading passes from `dir/deferred_geometry/` and
    /// `dir/deferred_shade/`. A program that fails keeps its last good one; the error names the file
    /// and carries the driver's log.
    pub fn reload_shaders(&mut self, gl: &glow::Context, dir: Option<&Path>) -> Result<(), String> {
        let mut errors = Vec::new();
        let forward = super::shaders::ShaderVersion::Best
            .source(dir)
            .and_then(|source| build_variant_from(gl, self.header, &self.variant, source));
        match forward {
            Ok(p) => {
                unsafe { gl.delete_program(self.program) };
                self.program = p;
            }
            Err(e) => errors.push(e),
        }
        if let Some(f) = &mut self.fast
            && let Err(e) = f.reload_shaders(gl, dir)
        {
            errors.push(e);
        }
        self.shader_dir = dir.map(Path::to_path_buf);
        if errors.is_empty() { Ok(()) } else { Err(errors.join("\n")) }
    }

    /// Release every GL object. Call with the context current; the renderer is unusable after.
    pub fn destroy(self, gl: &glow::Context) {
        if let Some(f) = self.fast {
            f.destroy(gl);
        }
        unsafe {
            gl.delete_program(self.program);
            for b in [
                self.quad_corners,
                self.cube_corners,
                self.cube_indices,
                self.couleurs_attribute,
                self.offsets_attribute,
                self.radius_attribute,
                self.index_attribute,
                self.chunk_buffer,
            ] {
                gl.delete_buffer(b);
            }
            gl.delete_texture(self.chunk_texture);
            gl.delete_vertex_array(self.vao_quad);
            gl.delete_vertex_array(self.vao_cube);
        }
    }

    fn upload_colors(&mut self, gl: &glow::Context) {
        let permuted = self.chunks.permute(&self.colors);
        self.upload(gl, self.couleurs_attribute, bytemuck::cast_slice(&permuted));
        self.stats.color_uploads += 1;
    }

    fn upload_radii(&mut self, gl: &glow::Context) {
        if let Radii::PerAtom(r) = &self.radii {
            let permuted = self.chunks.permute(r);
            self.upload(gl, self.radius_attribute, bytemuck::cast_slice(&permuted));
        }
    }

    fn upload_offsets(&mut self, gl: &glow::Context) {
        if self.variant.eye_relative {
            let bytes: Vec<u8> = bytemuck::cast_slice(self.chunks.offsets()).to_vec();
            self.upload(gl, self.offsets_attribute, &bytes);
        } else {
            let world: Vec<[f32; 3]> = (0..self.chunks.len())
                .map(|k| {
                    let p = self.chunks.position(k).unwrap_or_default();
                    [p.x as f32, p.y as f32, p.z as f32]
                })
                .collect();
            self.upload(gl, self.offsets_attribute, bytemuck::cast_slice(&world));
        }
    }

    fn upload(&mut self, gl: &glow::Context, buffer: glow::Buffer, bytes: &[u8]) {
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(buffer));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes, glow::DYNAMIC_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.count_upload(bytes.len());
    }

    fn count_upload(&mut self, bytes: usize) {
        self.stats.bytes_uploaded += bytes as u64;
        self.pending_bytes += bytes as u64;
    }
}

/// The shader files of `best` built into the binary.
pub fn embedded_source() -> ShaderSource {
    ShaderSource {
        vertex: include_str!("../../shaders/best/VertexShader.vert").to_owned(),
        fragment: include_str!("../../shaders/best/FragmentShader.frag").to_owned(),
        vertex_path: "shaders/best/VertexShader.vert".into(),
        fragment_path: "shaders/best/FragmentShader.frag".into(),
    }
}

/// Compile `variant`'s program: the `#version` header, the variant's defines, then the files.
pub fn build_variant(gl: &glow::Context, header: GlslHeader, variant: &Variant) -> Result<glow::Program, String> {
    build_variant_from(gl, header, variant, embedded_source())
}

/// [`build_variant`] from the files `source`.
fn build_variant_from(
    gl: &glow::Context,
    header: GlslHeader,
    variant: &Variant,
    source: ShaderSource,
) -> Result<glow::Program, String> {
    let prefix = format!("{}{}#line 1\n", header.text(), variant.defines());
    let with = ShaderSource {
        vertex: format!("{prefix}{}", source.vertex),
        fragment: format!("{prefix}{}", source.fragment),
        ..source
    };
    build_program(gl, header, &with).map_err(|e| format!("{e} [variant {}]", variant.name()))
}

fn effective_variant(variant: Variant, clip_control: bool) -> Variant {
    if variant.depth == DepthMode::Reversed && !clip_control {
        log::warn!("best: glClipControl is missing: standard depth with fitted near/far planes instead of reversed-Z");
        Variant { depth: DepthMode::Standard { near: None }, ..variant }
    } else {
        if variant.depth == DepthMode::Reversed {
            log::info!("best: reversed-Z depth (glClipControl ZERO_TO_ONE, depth test GREATER, infinite far plane)");
        }
        variant
    }
}

/// −z (Å) of a window depth `depth` under reversed-Z (`far: None`: depth = near / −z) or the standard
/// GL projection with planes `near`, `far`.
pub fn eye_depth_of(depth: f64, near: f64, far: Option<f64>) -> f64 {
    match far {
        None => near / depth,
        Some(far) => {
            let ndc = 2.0 * depth - 1.0;
            2.0 * near * far / ((far + near) - ndc * (far - near))
        }
    }
}

/// The reversed-Z projection with an infinite far plane (DESIGN.md §2), column-major: clip depth
/// `near` and clip w `−z`, so that the depth is `near / (−z)`.
pub(crate) fn infinite_reversed(fov_y_deg: f64, aspect: f64, near: f64) -> [f32; 16] {
    let f = 1.0 / (fov_y_deg.to_radians() * 0.5).tan();
    #[rustfmt::skip]
    let m = [
        (f / aspect) as f32, 0.0, 0.0, 0.0,
        0.0, f as f32, 0.0, 0.0,
        0.0, 0.0, 0.0, -1.0,
        0.0, 0.0, near as f32, 0.0,
    ];
    m
}

/// The orthographic projection of a view `height` Å high with reversed depth (clip depth 0 to 1),
/// column-major: depth `(far + z) / (far − near)`, 1 at the near plane and 0 at the far one, linear.
pub(crate) fn orthographic_reversed(height: f64, aspect: f64, near: f64, far: f64) -> [f32; 16] {
    let (h, w) = (height * 0.5, height * 0.5 * aspect);
    let depth = 1.0 / (far - near);
    #[rustfmt::skip]
    let m = [
        (1.0 / w) as f32, 0.0, 0.0, 0.0,
        0.0, (1.0 / h) as f32, 0.0, 0.0,
        0.0, 0.0, depth as f32, 0.0,
        0.0, 0.0, (far * depth) as f32, 1.0,
    ];
    m
}
