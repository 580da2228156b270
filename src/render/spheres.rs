//! The sphere renderer of the teaching stages: the tutorial's four buffers, instanced, and one draw
//! call per frame. It draws into whatever framebuffer is bound and never knows about windows; it
//! never reads files except shader files handed to [`SphereRenderer::reload_shaders`].
//!
//! | buffer (field) | content | per |
//! |---|---|---|
//! | `coord_attribute` | the 8 corners of the unit cube (side 1, centred on the origin) | template, once |
//! | `lesindices` | its 12 triangles (36 `u16` indices) | template, once |
//! | `couleurs_attribute` | RGB colour, 3 × f32 | atom (divisor 1) |
//! | `positions_attribute` | atom centre, 3 × f32, in Å | atom (divisor 1) |
//! | `radius_attribute` | sphere radius, f32 (only with per-atom radii) | atom (divisor 1) |
//!
//! The tutorial keeps one copy of the corners and of the centre per proxy vertex (8 per atom); with
//! `glVertexAttribDivisor` one frame's upload is the centres alone, 12 bytes per atom.

#![allow(unsafe_code)]

use std::path::Path;

use glam::{DMat4, DVec3, Mat4};
use glow::HasContext;

use super::cell::{CellBox, Projected};
use super::shaders::{GlslHeader, ShaderVersion, build_program};
use crate::camera::{Camera, Projection};

/// Default sphere radius in Å (the exercise's value).
pub const DEFAULT_RADIUS: f32 = 1.2;

/// Corners of the shared proxy template: the unit cube, side 1, centred on the origin.
pub const CUBE_CORNERS: [[f32; 3]; 8] = [
    [-0.5, -0.5, -0.5],
    [0.5, -0.5, -0.5],
    [0.5, 0.5, -0.5],
    [-0.5, 0.5, -0.5],
    [-0.5, -0.5, 0.5],
    [0.5, -0.5, 0.5],
    [0.5, 0.5, 0.5],
    [-0.5, 0.5, 0.5],
];

/// The cube's 12 triangles, counter-clockwise seen from outside (back faces are culled).
pub const CUBE_INDICES: [u16; 36] = [
    4, 5, 6, 4, 6, 7, // +z
    1, 0, 3, 1, 3, 2, // -z
    5, 1, 2, 5, 2, 6, // +x
    0, 4, 7, 0, 7, 3, // -x
    7, 6, 2, 7, 2, 3, // +y
    0, 1, 5, 0, 5, 4, // -y
];

/// A directional light for v4, in eye space (so it turns with the camera).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Direction from the scene toward the light, eye space (need not be unit).
    pub direction: [f32; 3],
    /// Scale of the diffuse and specular terms; 1 by default.
    pub intensity: f32,
}

impl Default for Light {
    fn default() -> Self {
        Light { direction: [-0.4, 0.6, 1.0], intensity: 1.0 }
    }
}

impl Light {
    /// The direction as the shaders take it: made unit in f64, where a length of 10⁻²⁰ or 10²⁰
    /// (typed as such) squares past what f32 holds and `normalize` in the shader gave NaN or 0.
    /// The default's where the direction is zero or not finite.
    pub fn unit_direction(&self) -> [f32; 3] {
        let d = glam::DVec3::from_array(self.direction.map(f64::from));
        let unit = d / d.length();
        if unit.is_finite() { unit.as_vec3().to_array() } else { Light::default().unit_direction() }
    }
}

/// What one [`SphereRenderer::draw`] call draws and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawParams {
    /// The view, in f64; its matrices are rounded to f32 only when handed to the shaders.
    pub camera: Camera,
    /// Viewport width in pixels (the viewport starts at 0, 0).
    pub width: u32,
    /// Viewport height in pixels.
    pub height: u32,
    /// Which stage's shaders draw.
    pub version: ShaderVersion,
    /// Clear colour (linear RGB 0–1). `Some`: colour, depth and (if bound) the picking buffer are
    /// cleared first; `None`: nothing is cleared, the caller has done it.
    pub background: Option<[f32; 3]>,
    /// Light for v4.
    pub light: Light,
    /// Near and far planes; `None` fits them to the atoms last uploaded (the cell's edges are drawn
    /// with depth clamping: they never widen the atoms' depth range).
    pub clip_planes: Option<(f64, f64)>,
    /// The periodic cell to draw the edges of over the atoms; `None`: no cell.
    pub cell: Option<CellBox>,
    /// Depth cueing of `best` (VMD's depth cue, PyMOL's fog); `None`: off. The teaching stages
    /// ignore it.
    pub depth_cue: Option<DepthCue>,
    /// Width in pixels of the cell's edges (1; an image drawn N times larger, to be averaged down
    /// N × N pixels to one, draws them N wide, so that they keep their width).
    pub line_width: f32,
}

/// Depth cueing: a lit colour blends linearly toward `colour` with its distance from the eye
/// along the view, from none at `start` to `strength` at `end` and beyond (VMD's linear depth
/// cue, PyMOL's fog).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCue {
    /// Distance from the camera's eye along the view (Å) where the blend starts.
    pub start: f64,
    /// Distance where it reaches `strength`.
    pub end: f64,
    /// The share of `colour` at `end`, 0–1.
    pub strength: f32,
    /// The colour blended toward: the background.
    pub colour: [f32; 3],
}

impl DepthCue {
    /// The strength a user gets unless they ask for another: the farthest atoms keep a quarter of
    /// their colour.
    pub const DEFAULT_STRENGTH: f32 = 0.75;

    /// Over the depth that the box `lo`–`hi` grown by `pad` spans seen from `camera` (from its
    /// nearest corner, or the eye where the box holds it, to its farthest): the front of the atoms
    /// keeps its colour and the back takes `strength` of `colour`.
    pub fn spanning(camera: &Camera, (lo, hi): (DVec3, DVec3), pad: f64, strength: f32, colour: [f32; 3]) -> DepthCue {
        let forward = camera.forward();
        let (lo, hi) = (lo - DVec3::splat(pad), hi + DVec3::splat(pad));
        let (mut near, mut far) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..8 {
            let corner = DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let z = (corner - camera.eye).dot(forward);
            (near, far) = (near.min(z), far.max(z));
        }
        // a perspective view sees nothing behind its eye; parallel rays do
        if !camera.is_orthographic() {
            near = near.max(0.0);
        }
        DepthCue { start: near, end: far.max(near + 1e-6), strength: strength.clamp(0.0, 1.0), colour }
    }

    /// The shaders' `CueRange` uniform for an eye `shift` Å further along the view than the
    /// camera's: the start there, 1 / (end − start), the strength.
    pub fn uniform(&self, shift: f64) -> [f32; 3] {
        [(self.start - shift) as f32, (1.0 / (self.end - self.start)) as f32, self.strength]
    }
}

impl DrawParams {
    /// Parameters with a black background, the default light and fitted clip planes.
    pub fn new(camera: Camera, width: u32, height: u32, version: ShaderVersion) -> Self {
        DrawParams {
            camera,
            width,
            height,
            version,
            background: Some([0.0, 0.0, 0.0]),
            light: Light::default(),
            clip_planes: None,
            cell: None,
            depth_cue: None,
            line_width: 1.0,
        }
    }

    /// The same view drawn `n` times wider and higher (the cell's edges `n` pixels wide), for
    /// [`downsample`](super::downsample) to average back to this size: supersampling.
    pub fn supersampled(&self, n: u32) -> DrawParams {
        let n = n.max(1);
        DrawParams {
            width: self.width.saturating_mul(n),
            height: self.height.saturating_mul(n),
            line_width: self.line_width * n as f32,
            ..*self
        }
    }

    /// Width over height.
    pub fn aspect(&self) -> f64 {
        f64::from(self.width.max(1)) / f64::from(self.height.max(1))
    }
}

/// Counters a caller can show or benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RenderStats {
    /// Atoms drawn by the last draw.
    pub atoms: usize,
    /// Bytes sent to buffers since the renderer was made (template included).
    pub bytes_uploaded: u64,
    /// Bytes sent between the draw before last and the last draw: one frame's upload.
    pub bytes_last_frame: u64,
    /// Times the colour buffer was actually uploaded.
    pub color_uploads: u64,
    /// Times the centre buffer was uploaded.
    pub position_uploads: u64,
    /// Draw calls made.
    pub draws: u64,
}

/// Radii: one constant for every atom, or one per atom in `radius_attribute`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Radii {
    Uniform(f32),
    PerAtom { count: usize, max: f32 },
}

/// The instanced sphere renderer of the teaching stages v0–v4.
///
/// Make it with [`SphereRenderer::new`] on a current context, feed it colours, radii and centres,
/// [`draw`](SphereRenderer::draw) each frame, and release it with [`destroy`](SphereRenderer::destroy)
/// (never in `Drop`: the context may not be current then).
pub struct SphereRenderer {
    vao: glow::VertexArray,
    /// Proxy corners: the shared unit-cube template.
    coord_attribute: glow::Buffer,
    /// The template's triangle indices.
    lesindices: glow::Buffer,
    /// Per-atom colours.
    couleurs_attribute: glow::Buffer,
    /// Per-atom centres, streamed every frame.
    positions_attribute: glow::Buffer,
    /// Per-atom radii (with `--radius vdw`).
    radius_attribute: glow::Buffer,
    header: GlslHeader,
    programs: Vec<(ShaderVersion, glow::Program)>,
    colors: Vec<[f32; 3]>,
    positions_len: usize,
    positions_capacity: usize,
    radii: Radii,
    bounds: Option<(DVec3, DVec3)>,
    /// The centres last uploaded, kept to fit the near plane to the nearest atom ahead of the eye.
    centres: Vec<[f32; 3]>,
    stats: RenderStats,
    pending_bytes: u64,
}

impl SphereRenderer {
    /// Make the buffers and build every version's embedded shaders on the current context.
    pub fn new(gl: &glow::Context) -> Result<SphereRenderer, String> {
        let header = GlslHeader::for_context(gl);
        log::info!(
            "GLSL path: {} ({})",
            header.text().lines().next().unwrap_or_default(),
            match header {
                GlslHeader::Core450 => "4.x features on",
                GlslHeader::Core330 => "3.3 core floor",
            }
        );
        let mut programs = Vec::new();
        for &v in ShaderVersion::stages() {
            match build_program(gl, header, &v.embedded()) {
                Ok(p) => programs.push((v, p)),
                Err(e) => {
                    for (_, p) in programs {
                        unsafe { gl.delete_program(p) };
                    }
                    return Err(e);
                }
            }
        }
        unsafe {
            let vao = gl.create_vertex_array()?;
            let mut buffers = Vec::new();
            for _ in 0..5 {
                buffers.push(gl.create_buffer()?);
            }
            let [coord_attribute, lesindices, couleurs_attribute, positions_attribute, radius_attribute] =
                <[glow::Buffer; 5]>::try_from(buffers).map_err(|_| "buffer creation".to_string())?;
            gl.bind_vertex_array(Some(vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(coord_attribute));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(&CUBE_CORNERS), glow::STATIC_DRAW);
            gl.enable_vertex_attrib_array(0);
            gl.vertex_attrib_pointer_f32(0, 3, glow::FLOAT, false, 12, 0);
            gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(lesindices));
            gl.buffer_data_u8_slice(glow::ELEMENT_ARRAY_BUFFER, bytemuck::cast_slice(&CUBE_INDICES), glow::STATIC_DRAW);
            for (location, buffer, size) in
                [(1, couleurs_attribute, 3), (2, positions_attribute, 3), (3, radius_attribute, 1)]
            {
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(buffer));
                gl.vertex_attrib_pointer_f32(location, size, glow::FLOAT, false, size * 4, 0);
                gl.vertex_attrib_divisor(location, 1);
                gl.enable_vertex_attrib_array(location);
            }
            gl.disable_vertex_attrib_array(3); // uniform radius until set_radii
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            let template = (std::mem::size_of_val(&CUBE_CORNERS) + std::mem::size_of_val(&CUBE_INDICES)) as u64;
            Ok(SphereRenderer {
                vao,
                coord_attribute,
                lesindices,
                couleurs_attribute,
                positions_attribute,
                radius_attribute,
                header,
                programs,
                colors: Vec::new(),
                positions_len: 0,
                positions_capacity: 0,
                radii: Radii::Uniform(DEFAULT_RADIUS),
                bounds: None,
                centres: Vec::new(),
                stats: RenderStats { bytes_uploaded: template, ..RenderStats::default() },
                pending_bytes: template,
            })
        }
    }

    /// Rebuild every version's program from `dir/<version>/` (`None`: the embedded files). A version
    /// whose files fail to read, compile or link keeps its last good program; the error lists them.
    pub fn reload_shaders(&mut self, gl: &glow::Context, dir: Option<&Path>) -> Result<(), String> {
        self.reload_shaders_of(gl, dir, |_| true)
    }

    /// [`SphereRenderer::reload_shaders`] for the versions `which` takes only.
    pub fn reload_shaders_of(
        &mut self,
        gl: &glow::Context,
        dir: Option<&Path>,
        which: impl Fn(ShaderVersion) -> bool,
    ) -> Result<(), String> {
        let mut errors = Vec::new();
        for (version, program) in self.programs.iter_mut().filter(|(v, _)| which(*v)) {
            match version.source(dir).and_then(|s| build_program(gl, self.header, &s)) {
                Ok(p) => {
                    unsafe { gl.delete_program(*program) };
                    *program = p;
                }
                Err(e) => errors.push(e),
            }
        }
        if errors.is_empty() { Ok(()) } else { Err(errors.join("\n")) }
    }

    /// Set every atom's colour (linear RGB 0–1). Uploaded only when it differs from the last call.
    pub fn set_colors(&mut self, gl: &glow::Context, colors: &[[f32; 3]]) {
        if colors == self.colors.as_slice() {
            return;
        }
        self.colors.clear();
        self.colors.extend_from_slice(colors);
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.couleurs_attribute));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(colors), glow::STATIC_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.count_upload(std::mem::size_of_val(colors));
        self.stats.color_uploads += 1;
    }

    /// One radius (Å) for every atom; the default is [`DEFAULT_RADIUS`].
    pub fn set_radius(&mut self, radius: f32) {
        self.radii = Radii::Uniform(radius);
    }

    /// One radius per atom (Å), e.g. van der Waals radii, into `radius_attribute`.
    pub fn set_radii(&mut self, gl: &glow::Context, radii: &[f32]) {
        let max = radii.iter().copied().fold(0.0f32, f32::max);
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.radius_attribute));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytemuck::cast_slice(radii), glow::STATIC_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.count_upload(std::mem::size_of_val(radii));
        self.radii = Radii::PerAtom { count: radii.len(), max };
    }

    /// Stream one frame's atom centres (Å) into `positions_attribute`: 12 bytes per atom, nothing else.
    pub fn set_positions(&mut self, gl: &glow::Context, positions: &[[f32; 3]]) {
        let bytes: &[u8] = bytemuck::cast_slice(positions);
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.positions_attribute));
            if positions.len() == self.positions_capacity {
                gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, 0, bytes);
            } else {
                gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes, glow::STREAM_DRAW);
                self.positions_capacity = positions.len();
            }
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.positions_len = positions.len();
        self.bounds = bounds_of(positions);
        self.centres.clear();
        self.centres.extend_from_slice(positions);
        self.count_upload(bytes.len());
        self.stats.position_uploads += 1;
    }

    /// Counters: bytes uploaded in all and in the last frame, draws, atoms.
    pub fn stats(&self) -> RenderStats {
        self.stats
    }

    /// The largest radius in use (Å).
    pub fn max_radius(&self) -> f32 {
        match self.radii {
            Radii::Uniform(r) => r,
            Radii::PerAtom { max, .. } => max,
        }
    }

    /// Near and far planes that hold every proxy of the atoms last uploaded for `camera` (and, for
    /// `version` v0, its cube at the origin: the other stages draw nothing there).
    ///
    /// In perspective the near plane lies at the nearest proxy ahead of the eye, found atom by atom
    /// (a box around all of them says nothing of where they lie: one far outlier makes it wide,
    /// and from an eye inside it the near plane was put 10⁻³ of its size ahead, past the atoms by
    /// the eye). It comes no closer than 10⁻³ of the farthest proxy ahead, for the depth buffer's
    /// precision, unless an atom's sphere lies wholly between the two: such an atom is not cut.
    pub fn fitted_clip_planes(&self, camera: &Camera, version: ShaderVersion) -> (f64, f64) {
        let max_radius = f64::from(self.max_radius());
        let pad = max_radius.max(0.5) * 3f64.sqrt() + 1e-3;
        let origin = version == ShaderVersion::V0;
        match camera.projection {
            Projection::Perspective { .. } => {
                let Some(ahead) = self.depths_ahead(camera, pad, max_radius, origin) else {
                    return (0.1, 100.0); // nothing ahead of the eye: nothing to draw
                };
                let floor = (ahead.farthest * 1e-3).max(1e-3);
                let floor = if ahead.nearest_sphere > 0.0 { floor.min(ahead.nearest_sphere).max(1e-3) } else { floor };
                let near = ahead.nearest_proxy.max(floor);
                (near, ahead.farthest.max(near * 2.0))
            }
            Projection::Orthographic { .. } => {
                let (lo, hi) = match self.bounds {
                    Some((lo, hi)) if origin => (lo.min(DVec3::ZERO), hi.max(DVec3::ZERO)),
                    Some(bounds) => bounds,
                    None => (DVec3::ZERO, DVec3::ZERO),
                };
                let centre = (lo + hi) * 0.5;
                let radius = (hi - lo).length() * 0.5 + pad;
                let z = (centre - camera.eye).dot(camera.forward());
                (z - radius, (z + radius).max(z - radius + 1e-3))
            }
        }
    }

    /// Along the view axis: the nearest proxy (`pad` around its centre) and sphere (`radius`) of
    /// the atoms whose proxy reaches ahead of the eye, and the farthest proxy; `None` where none
    /// does. `origin` counts a centre at the origin too (v0's cube).
    fn depths_ahead(&self, camera: &Camera, pad: f64, radius: f64, origin: bool) -> Option<DepthsAhead> {
        let forward = camera.forward();
        let eye = camera.eye;
        let origin = origin.then_some([0.0f32; 3]);
        let mut ahead: Option<DepthsAhead> = None;
        for c in self.centres.iter().chain(origin.iter()) {
            let z = (DVec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2])) - eye).dot(forward);
            if !(z + pad > 0.0 && z.is_finite()) {
                continue; // behind the eye, or no number
            }
            let d = ahead.get_or_insert(DepthsAhead {
                nearest_proxy: f64::INFINITY,
                nearest_sphere: f64::INFINITY,
                farthest: f64::NEG_INFINITY,
            });
            d.nearest_proxy = d.nearest_proxy.min(z - pad);
            d.nearest_sphere = d.nearest_sphere.min(z - radius);
            d.farthest = d.farthest.max(z + pad);
        }
        ahead
    }

    /// The projection [`SphereRenderer::draw`] draws `params` with (standard depth).
    pub fn projected(&self, params: &DrawParams) -> Projected {
        let (near, far) = params.clip_planes.unwrap_or_else(|| self.fitted_clip_planes(&params.camera, params.version));
        let projection = to_f32(params.camera.projection_matrix(params.aspect(), near, far)).to_cols_array();
        Projected { projection, reversed: false, depth_from_eye: None }
    }

    /// Draw every atom with `params.version`'s shaders into the bound framebuffer. Fails only when
    /// the colour (or per-atom radius) count differs from the centre count.
    pub fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        let n = self.positions_len;
        if self.colors.len() != n {
            return Err(format!("{} colours for {n} atom centres", self.colors.len()));
        }
        if let Radii::PerAtom { count, .. } = self.radii
            && count != n
        {
            return Err(format!("{count} radii for {n} atom centres"));
        }
        let program = self
            .programs
            .iter()
            .find(|(v, _)| *v == params.version)
            .map(|(_, p)| *p)
            .ok_or_else(|| format!("no program for {}", params.version))?;
        let model_view = to_f32(params.camera.view_matrix());
        let projection = Mat4::from_cols_array(&self.projected(params).projection);
        let light = params.light;
        unsafe {
            gl.viewport(0, 0, params.width as i32, params.height as i32);
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::LESS);
            gl.depth_mask(true);
            gl.enable(glow::CULL_FACE);
            gl.cull_face(glow::BACK);
            gl.front_face(glow::CCW);
            gl.disable(glow::BLEND);
            if let Some([r, g, b]) = params.background {
                gl.clear_buffer_f32_slice(glow::COLOR, 0, &[r, g, b, 1.0]);
                gl.clear_buffer_f32_slice(glow::DEPTH, 0, &[1.0]);
                if gl.get_parameter_i32(glow::DRAW_BUFFER1) != glow::NONE as i32 {
                    gl.clear_buffer_u32_slice(glow::COLOR, 1, &[0, 0, 0, 0]);
                }
            }
            gl.use_program(Some(program));
            let loc = |name: &str| gl.get_uniform_location(program, name);
            gl.uniform_matrix_4_f32_slice(loc("ModelView").as_ref(), false, &model_view.to_cols_array());
            gl.uniform_matrix_4_f32_slice(loc("Projection").as_ref(), false, &projection.to_cols_array());
            gl.uniform_3_f32_slice(loc("LightDirection").as_ref(), &light.unit_direction());
            gl.uniform_1_f32(loc("LightIntensity").as_ref(), light.intensity);
            gl.uniform_1_i32(loc("Orthographic").as_ref(), i32::from(params.camera.is_orthographic()));
            gl.bind_vertex_array(Some(self.vao));
            match self.radii {
                Radii::Uniform(r) => {
                    // with attribute array 3 disabled every instance reads this constant
                    gl.disable_vertex_attrib_array(3);
                    gl.vertex_attrib_1_f32(3, r);
                }
                Radii::PerAtom { .. } => gl.enable_vertex_attrib_array(3),
            }
            if n > 0 {
                gl.draw_elements_instanced(
                    glow::TRIANGLES,
                    CUBE_INDICES.len() as i32,
                    glow::UNSIGNED_SHORT,
                    0,
                    n as i32,
                );
            }
            gl.bind_vertex_array(None);
            gl.use_program(None);
        }
        self.stats.atoms = n;
        self.stats.draws += 1;
        self.stats.bytes_last_frame = self.pending_bytes;
        self.pending_bytes = 0;
        Ok(())
    }

    /// Release every GL object. Call with the context current; the renderer is unusable after.
    pub fn destroy(self, gl: &glow::Context) {
        unsafe {
            for (_, p) in &self.programs {
                gl.delete_program(*p);
            }
            for b in [
                self.coord_attribute,
                self.lesindices,
                self.couleurs_attribute,
                self.positions_attribute,
                self.radius_attribute,
            ] {
                gl.delete_buffer(b);
            }
            gl.delete_vertex_array(self.vao);
        }
    }

    fn count_upload(&mut self, bytes: usize) {
        self.stats.bytes_uploaded += bytes as u64;
        self.pending_bytes += bytes as u64;
    }
}

/// What [`SphereRenderer::fitted_clip_planes`] needs of the atoms ahead of the eye (Å along the view).
struct DepthsAhead {
    nearest_proxy: f64,
    nearest_sphere: f64,
    farthest: f64,
}

fn bounds_of(positions: &[[f32; 3]]) -> Option<(DVec3, DVec3)> {
    let mut it = positions.iter().map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])));
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
}

fn to_f32(m: DMat4) -> Mat4 {
    m.as_mat4()
}
