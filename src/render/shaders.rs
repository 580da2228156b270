//! The teaching stages' shaders: which versions exist, their source (embedded in the binary or read
//! from a folder a student edits), the `#version` header chosen at run time, and compiling and linking
//! them into a program. Compile and link errors come back as `Err` naming the file and carrying the
//! driver's info log; nothing here panics on a bad shader.

#![allow(unsafe_code)]

use std::fmt;
use std::path::{Path, PathBuf};

use glow::HasContext;

/// File name of every version's vertex shader inside its folder.
pub const VERTEX_FILE: &str = "VertexShader.vert";
/// File name of every version's fragment shader inside its folder.
pub const FRAGMENT_FILE: &str = "FragmentShader.frag";

/// Attribute locations bound before linking, so shader files need no `layout(location)` on inputs.
/// (name in the shaders, location). Names a shader does not declare are simply unused.
pub const ATTRIBUTE_LOCATIONS: [(&str, u32); 4] = [("Corner", 0), ("Color", 1), ("Trans", 2), ("Radius", 3)];

/// One stage of the tutorial (DESIGN.md §1). Adding a stage: a variant here, its arm in each method,
/// and a `shaders/<name>/` folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ShaderVersion {
    /// The corner passed through: every proxy is the unit cube at the origin.
    V0,
    /// Corners translated by the atom centre `Trans`: one unit cube per atom.
    V1,
    /// Proxy scaled to enclose the sphere; ray-sphere test, `discard` on a miss; flat discs.
    V2,
    /// The v2 shaders fed by streamed frames: the molecule moves.
    V3,
    /// Nearest hit, normal, lighting, `gl_FragDepth`: lit spheres that intersect correctly.
    V4,
    /// The state of the art (DESIGN.md §2): eye-relative chunks, tangent-plane quad, cancellation-free
    /// roots, reversed-Z float depth. Drawn by [`BestRenderer`](super::best::BestRenderer).
    Best,
}

impl ShaderVersion {
    /// Every version: the teaching stages in order, then `best`.
    pub fn all() -> &'static [ShaderVersion] {
        &[
            ShaderVersion::V0,
            ShaderVersion::V1,
            ShaderVersion::V2,
            ShaderVersion::V3,
            ShaderVersion::V4,
            ShaderVersion::Best,
        ]
    }

    /// The tutorial's stages v0–v4, which [`SphereRenderer`](super::SphereRenderer) draws.
    pub fn stages() -> &'static [ShaderVersion] {
        &[ShaderVersion::V0, ShaderVersion::V1, ShaderVersion::V2, ShaderVersion::V3, ShaderVersion::V4]
    }

    /// The short name, which is also the shader folder's name: `v0` … `v4`.
    pub fn name(self) -> &'static str {
        match self {
            ShaderVersion::V0 => "v0",
            ShaderVersion::V1 => "v1",
            ShaderVersion::V2 => "v2",
            ShaderVersion::V3 => "v3",
            ShaderVersion::V4 => "v4",
            ShaderVersion::Best => "best",
        }
    }

    /// One line on what this stage adds (shown in the viewer's panel).
    pub fn summary(self) -> &'static str {
        match self {
            ShaderVersion::V0 => {
                "corners passed through: every atom's unit cube sits at the origin (\"only one\" cube)"
            }
            ShaderVersion::V1 => "corners translated by the atom centre `Trans`: one unit cube per atom",
            ShaderVersion::V2 => "cube scaled to enclose the sphere, ray-sphere test, discard on a miss: flat discs",
            ShaderVersion::V3 => "the v2 shaders fed a new frame each step: the molecule moves",
            ShaderVersion::V4 => "nearest hit, normal and Blinn-Phong light, gl_FragDepth: lit, intersecting spheres",
            ShaderVersion::Best => {
                "tangent-plane quad, cancellation-free roots, reversed-Z float depth, eye-relative: exact anywhere"
            }
        }
    }

    /// The shader files built into the binary (`shaders/<name>/` at build time).
    pub fn embedded(self) -> ShaderSource {
        let (vertex, fragment) = match self {
            ShaderVersion::V0 => (
                include_str!("../../shaders/v0/VertexShader.vert"),
                include_str!("../../shaders/v0/FragmentShader.frag"),
            ),
            ShaderVersion::V1 => (
                include_str!("../../shaders/v1/VertexShader.vert"),
                include_str!("../../shaders/v1/FragmentShader.frag"),
            ),
            ShaderVersion::V2 => (
                include_str!("../../shaders/v2/VertexShader.vert"),
                include_str!("../../shaders/v2/FragmentShader.frag"),
            ),
            ShaderVersion::V3 => (
                include_str!("../../shaders/v3/VertexShader.vert"),
                include_str!("../../shaders/v3/FragmentShader.frag"),
            ),
            ShaderVersion::V4 => (
                include_str!("../../shaders/v4/VertexShader.vert"),
                include_str!("../../shaders/v4/FragmentShader.frag"),
            ),
            ShaderVersion::Best => return super::best::embedded_source(),
        };
        let place = |file: &str| PathBuf::from(format!("shaders/{}/{file}", self.name()));
        ShaderSource {
            vertex: vertex.to_owned(),
            fragment: fragment.to_owned(),
            vertex_path: place(VERTEX_FILE),
            fragment_path: place(FRAGMENT_FILE),
        }
    }

    /// The shader files of this version under `dir` (`dir/<name>/VertexShader.vert` and
    /// `FragmentShader.frag`), as `--shader-dir` names them.
    pub fn load_from_dir(self, dir: &Path) -> Result<ShaderSource, String> {
        load_folder(dir, self.name())
    }

    /// [`ShaderVersion::load_from_dir`] when `dir` is given and holds this version's folder, else
    /// [`ShaderVersion::embedded`] ([`folder_or_embedded`]).
    pub fn source(self, dir: Option<&Path>) -> Result<ShaderSource, String> {
        folder_or_embedded(dir, self.name(), || self.embedded())
    }
}

/// The two files of `dir/<name>/` when `dir` holds that folder, else `embedded()`: a `--shader-dir`
/// need hold only the folders being edited (see [`check_shader_dir`] for one that holds none). An
/// error when `dir` is not a folder at all.
pub fn folder_or_embedded(
    dir: Option<&Path>,
    name: &str,
    embedded: impl FnOnce() -> ShaderSource,
) -> Result<ShaderSource, String> {
    match dir {
        Some(d) if !d.is_dir() => Err(format!("shader folder {}: not a folder", d.display())),
        Some(d) if d.join(name).exists() => load_folder(d, name),
        _ => Ok(embedded()),
    }
}

/// Every shader folder a `--shader-dir` may hold: one per version, the fast path's two passes, and
/// the cell's edges.
pub fn shader_folders() -> Vec<&'static str> {
    let mut names: Vec<&str> = ShaderVersion::all().iter().map(|v| v.name()).collect();
    names.extend(super::deferred::PASS_FOLDERS);
    names.push(super::cell::CELL_FOLDER);
    names
}

/// An error unless `dir` is a folder that holds at least one of [`shader_folders`] (a mistyped
/// `--shader-dir` would otherwise load nothing from it, silently).
pub fn check_shader_dir(dir: &Path) -> Result<(), String> {
    if !dir.is_dir() {
        return Err(format!("--shader-dir {}: not a folder", dir.display()));
    }
    let names = shader_folders();
    if names.iter().any(|n| dir.join(n).exists()) {
        Ok(())
    } else {
        Err(format!("--shader-dir {} holds none of the shader folders {}", dir.display(), names.join(", ")))
    }
}

/// The two shader files of the folder `dir/<name>/` (`VertexShader.vert`, `FragmentShader.frag`).
pub fn load_folder(dir: &Path, name: &str) -> Result<ShaderSource, String> {
    let folder = dir.join(name);
    let read = |file: &str| -> Result<(String, PathBuf), String> {
        let path = folder.join(file);
        std::fs::read_to_string(&path)
            .map(|s| (s, path.clone()))
            .map_err(|e| format!("cannot read the {name} shader: {e} ({})", path.display()))
    };
    let (vertex, vertex_path) = read(VERTEX_FILE)?;
    let (fragment, fragment_path) = read(FRAGMENT_FILE)?;
    Ok(ShaderSource { vertex, fragment, vertex_path, fragment_path })
}

impl fmt::Display for ShaderVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ShaderVersion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let wanted = s.trim().to_ascii_lowercase();
        ShaderVersion::all().iter().copied().find(|v| v.name() == wanted).ok_or_else(|| {
            let names: Vec<&str> = ShaderVersion::all().iter().map(|v| v.name()).collect();
            format!("unknown shader version `{s}`: expected one of {}", names.join(", "))
        })
    }
}

/// The text of one version's two shader files (without the `#version` line) and where each came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShaderSource {
    /// Vertex shader text.
    pub vertex: String,
    /// Fragment shader text.
    pub fragment: String,
    /// Where the vertex shader came from (for error messages).
    pub vertex_path: PathBuf,
    /// Where the fragment shader came from (for error messages).
    pub fragment_path: PathBuf,
}

/// The GLSL dialect a context offers: GLSL 4.50 on a GL 4.5 context, else the 3.30 core floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GlslHeader {
    /// `#version 330 core`: every shader must work on this.
    Core330,
    /// `#version 450 core` and `#define ATOMCAST_GL4`, so a shader may use 4.x features under
    /// `#ifdef ATOMCAST_GL4` (v4 declares `layout(depth_greater)` there).
    Core450,
}

impl GlslHeader {
    /// The header a context supports, from its GL version.
    pub fn for_context(gl: &glow::Context) -> GlslHeader {
        let v = gl.version();
        if !v.is_embedded && (v.major, v.minor) >= (4, 5) { GlslHeader::Core450 } else { GlslHeader::Core330 }
    }

    /// The lines put before a shader file's text.
    pub fn text(self) -> &'static str {
        match self {
            GlslHeader::Core330 => "#version 330 core\n",
            GlslHeader::Core450 => "#version 450 core\n#define ATOMCAST_GL4 1\n",
        }
    }

    /// `file` with this header in front, unless the file already starts with its own `#version`.
    pub fn apply(self, file: &str) -> String {
        if file.trim_start().starts_with("#version") {
            file.to_owned()
        } else {
            // `#line 1` keeps the driver's line numbers equal to the file's.
            format!("{}#line 1\n{file}", self.text())
        }
    }
}

/// Compile and link `source` into a program, binding [`ATTRIBUTE_LOCATIONS`] first. The error names
/// the file (or the pair, for link errors) and carries the driver's info log.
pub fn build_program(gl: &glow::Context, header: GlslHeader, source: &ShaderSource) -> Result<glow::Program, String> {
    unsafe {
        let vs = compile(gl, glow::VERTEX_SHADER, &header.apply(&source.vertex), &source.vertex_path)?;
        let fs = match compile(gl, glow::FRAGMENT_SHADER, &header.apply(&source.fragment), &source.fragment_path) {
            Ok(fs) => fs,
            Err(e) => {
                gl.delete_shader(vs);
                return Err(e);
            }
        };
        let program = match gl.create_program() {
            Ok(p) => p,
            Err(e) => {
                gl.delete_shader(vs);
                gl.delete_shader(fs);
                return Err(format!("glCreateProgram failed: {e}"));
            }
        };
        gl.attach_shader(program, vs);
        gl.attach_shader(program, fs);
        for (name, location) in ATTRIBUTE_LOCATIONS {
            gl.bind_attrib_location(program, location, name);
        }
        gl.bind_frag_data_location(program, 0, "FragColor");
        gl.bind_frag_data_location(program, 1, "AtomId");
        gl.link_program(program);
        let linked = gl.get_program_link_status(program);
        let log = gl.get_program_info_log(program);
        gl.detach_shader(program, vs);
        gl.detach_shader(program, fs);
        gl.delete_shader(vs);
        gl.delete_shader(fs);
        if linked {
            if !log.trim().is_empty() {
                log::debug!("linking {} + {}: {}", source.vertex_path.display(), source.fragment_path.display(), log);
            }
            Ok(program)
        } else {
            gl.delete_program(program);
            Err(format!(
                "cannot link the shaders: {} ({} + {})",
                log.trim(),
                source.vertex_path.display(),
                source.fragment_path.display()
            ))
        }
    }
}

unsafe fn compile(gl: &glow::Context, kind: u32, text: &str, path: &Path) -> Result<glow::Shader, String> {
    unsafe {
        let shader = gl.create_shader(kind).map_err(|e| format!("glCreateShader failed: {e} ({})", path.display()))?;
        gl.shader_source(shader, text);
        gl.compile_shader(shader);
        if gl.get_shader_compile_status(shader) {
            Ok(shader)
        } else {
            let log = gl.get_shader_info_log(shader);
            gl.delete_shader(shader);
            Err(format!("cannot compile the shader: {} ({})", log.trim(), path.display()))
        }
    }
}

/// Delete a program made by [`build_program`].
pub fn delete_program(gl: &glow::Context, program: glow::Program) {
    unsafe { gl.delete_program(program) };
}
