//! Every shipped shader compiles and links on the headless context, and a broken shader file loaded
//! through a shader folder is reported with its file name and the driver's log, keeping the last good
//! program.

#![allow(clippy::unwrap_used)] // unwrap is fine in tests, helpers included

use atomcast::render::shaders::{FRAGMENT_FILE, VERTEX_FILE, build_program, delete_program};
use atomcast::render::{GlslHeader, Headless, ShaderVersion, SphereRenderer};

fn headless() -> Headless {
    Headless::new(64, 48).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"))
}

#[test]
fn every_version_compiles_and_links_on_both_glsl_paths() {
    let h = headless();
    let gl = h.gl();
    for header in [GlslHeader::Core330, GlslHeader::for_context(gl)] {
        for &v in ShaderVersion::all() {
            let program = build_program(gl, header, &v.embedded()).unwrap_or_else(|e| panic!("{v} ({header:?}): {e}"));
            delete_program(gl, program);
        }
    }
    let r = SphereRenderer::new(gl).unwrap();
    r.destroy(gl);
    h.destroy();
}

#[test]
fn shipped_folders_match_the_embedded_files() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders"));
    for &v in ShaderVersion::all() {
        let from_disk = v.load_from_dir(dir).unwrap();
        let embedded = v.embedded();
        assert_eq!(from_disk.vertex, embedded.vertex, "{v}");
        assert_eq!(from_disk.fragment, embedded.fragment, "{v}");
    }
}

#[test]
fn version_names_round_trip() {
    for &v in ShaderVersion::all() {
        assert_eq!(v.name().parse::<ShaderVersion>().unwrap(), v);
        assert!(!v.summary().is_empty());
    }
    assert!("v9".parse::<ShaderVersion>().unwrap_err().contains("v0, v1, v2, v3, v4"));
}

#[test]
fn a_broken_shader_names_its_file_and_keeps_the_last_good_program() {
    let h = headless();
    let gl = h.gl();
    let dir = copy_of_shaders("broken-shaders");
    let bad = dir.path().join("v4").join(FRAGMENT_FILE);
    let text = std::fs::read_to_string(&bad).unwrap().replace("float t =", "float t = undefined_name +");
    std::fs::write(&bad, text).unwrap();

    let mut r = SphereRenderer::new(gl).unwrap();
    let err = r.reload_shaders(gl, Some(dir.path())).unwrap_err();
    assert!(err.contains("v4") && err.contains(FRAGMENT_FILE), "error names the file: {err}");
    assert!(err.contains("undefined_name"), "error carries the driver's log: {err}");
    for v in ["v0", "v1", "v2", "v3"] {
        assert!(!err.contains(&format!("/{v}/")), "only v4 failed: {err}");
    }

    // the renderer still draws v4 with its last good program
    r.set_colors(gl, &[[1.0, 0.0, 0.0]]);
    r.set_positions(gl, &[[0.0, 0.0, 0.0]]);
    let cam = atomcast::camera::Camera::fit(glam::DVec3::splat(-1.0), glam::DVec3::splat(1.0), 1.2, 64.0 / 48.0);
    r.draw(gl, &atomcast::render::DrawParams::new(cam, 64, 48, ShaderVersion::V4)).unwrap();
    let px = h.read_rgba();
    let centre = (24 * 64 + 32) * 4;
    assert!(px[centre] > 50, "the last good v4 program drew the red sphere: {:?}", &px[centre..centre + 4]);

    let missing = r.reload_shaders(gl, Some(&dir.path().join("nowhere"))).unwrap_err();
    assert!(missing.contains("nowhere"), "{missing}");
    r.destroy(gl);
    h.destroy();
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-{tag}-")).tempdir().unwrap()
}

/// A copy of every shipped shader folder (the versions and the fast path's passes) in a fresh temp dir.
fn copy_of_shaders(tag: &str) -> tempfile::TempDir {
    let temp = temp_dir(tag);
    let dir = temp.path();
    let src = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders"));
    let folders = ShaderVersion::all().iter().map(|v| v.name()).chain(atomcast::render::deferred::PASS_FOLDERS);
    for name in folders {
        std::fs::create_dir_all(dir.join(name)).unwrap();
        for f in [VERTEX_FILE, FRAGMENT_FILE] {
            std::fs::copy(src.join(name).join(f), dir.join(name).join(f)).unwrap();
        }
    }
    temp
}

/// Replace `from` by `to` in `dir/folder/file` (the text must be there).
fn rewrite(dir: &std::path::Path, folder: &str, file: &str, from: &str, to: &str) {
    let path = dir.join(folder).join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(from), "{} holds `{from}`", path.display());
    std::fs::write(&path, text.replace(from, to)).unwrap();
}

/// A `best` renderer of one red sphere at the origin, and the 64×48 fitted view of it.
fn red_sphere(h: &Headless) -> (atomcast::render::best::BestRenderer, atomcast::render::DrawParams) {
    use atomcast::render::best::{BestRenderer, Variant};
    let gl = h.gl();
    let mut r = BestRenderer::new(gl, Variant::BEST, h.clip_control()).unwrap();
    r.set_colors(gl, &[[1.0, 0.0, 0.0]]);
    r.set_positions(gl, &[[0.0, 0.0, 0.0]]);
    let cam = atomcast::camera::Camera::fit(glam::DVec3::splat(-1.0), glam::DVec3::splat(1.0), 1.2, 64.0 / 48.0);
    (r, atomcast::render::DrawParams::new(cam, 64, 48, ShaderVersion::Best))
}

/// Draw into the headless framebuffer; the colour of its centre pixel.
fn centre_colour(
    h: &Headless,
    r: &mut atomcast::render::best::BestRenderer,
    params: &atomcast::render::DrawParams,
) -> [u8; 3] {
    h.bind();
    r.draw(h.gl(), params).unwrap();
    let px = h.read_rgba();
    let i = (24 * 64 + 32) * 4;
    [px[i], px[i + 1], px[i + 2]]
}

#[test]
fn best_reloads_its_fast_path_and_forward_shaders_from_a_folder() {
    use atomcast::render::best::BestRenderer;
    let h = headless();
    let gl = h.gl();
    let dir = copy_of_shaders("best-shaders");
    // the fast path's shading pass and the forward pass paint every hit pure green and pure blue
    let shade = "FragColor = vec4(cued(light(texelFetch(Colors, k).rgb, view, normal), -S.z), 1.0);";
    rewrite(dir.path(), "deferred_shade", FRAGMENT_FILE, shade, "FragColor = vec4(0.0, 1.0, 0.0, 1.0);");
    let forward = "FragColor = vec4(cued(light(FlatColor, view, normal), -S.z), 1.0);";
    rewrite(dir.path(), "best", FRAGMENT_FILE, forward, "FragColor = vec4(0.0, 0.0, 1.0, 1.0);");

    let (mut r, params) = red_sphere(&h);
    assert!(r.fast_path(), "the fast path is on by default here");
    let centre = |r: &mut BestRenderer| centre_colour(&h, r, &params);
    let lit = centre(&mut r);
    assert!(lit[0] > 50 && lit[1] < 50, "the built-in shaders light the red sphere: {lit:?}");

    r.reload_shaders(gl, Some(dir.path())).unwrap();
    assert_eq!(centre(&mut r), [0, 255, 0], "the fast path draws with the folder's shading pass");
    r.set_fast_path(gl, false).unwrap();
    assert_eq!(centre(&mut r), [0, 0, 255], "the forward pass draws with the folder's best shader");

    // a fast path made after the reload builds from the folder too
    r.set_fast_path(gl, true).unwrap();
    assert_eq!(centre(&mut r), [0, 255, 0], "a new fast path keeps the folder's shaders");

    // a broken geometry pass is named, and the last good programs keep drawing
    rewrite(dir.path(), "deferred_geometry", FRAGMENT_FILE, "float t = 0.0;", "float t = undefined_name;");
    let err = r.reload_shaders(gl, Some(dir.path())).unwrap_err();
    assert!(err.contains("deferred_geometry") && err.contains(FRAGMENT_FILE), "error names the file: {err}");
    assert!(err.contains("undefined_name"), "error carries the driver's log: {err}");
    assert!(!err.contains("/best/"), "the forward pass built: {err}");
    assert_eq!(centre(&mut r), [0, 255, 0], "the last good programs draw");

    // and the built-in files come back with no folder
    r.reload_shaders(gl, None).unwrap();
    assert_eq!(centre(&mut r), lit, "built-in again");
    r.destroy(gl);
    h.destroy();
}

/// A shader folder need hold only the folders being edited: the others keep the built-in files. One
/// that holds none of them is an error, not a silent fall back to the built-in shaders.
#[test]
fn a_shader_folder_with_only_some_folders_keeps_the_built_in_rest() {
    use atomcast::render::MoleculeRenderer;
    use atomcast::render::best::BestRenderer;
    use atomcast::render::shaders::check_shader_dir;
    let h = headless();
    let gl = h.gl();
    let dir = copy_of_shaders("some-shaders");
    for name in ShaderVersion::all().iter().map(|v| v.name()).chain(["deferred_geometry"]) {
        std::fs::remove_dir_all(dir.path().join(name)).unwrap();
    }
    // what is left: the fast path's shading pass, painting every hit green
    let shade = "FragColor = vec4(cued(light(texelFetch(Colors, k).rgb, view, normal), -S.z), 1.0);";
    rewrite(dir.path(), "deferred_shade", FRAGMENT_FILE, shade, "FragColor = vec4(0.0, 1.0, 0.0, 1.0);");
    check_shader_dir(dir.path()).unwrap();

    let (mut r, params) = red_sphere(&h);
    let centre = |r: &mut BestRenderer| centre_colour(&h, r, &params);
    let lit = centre(&mut r);
    r.reload_shaders(gl, Some(dir.path())).unwrap();
    assert_eq!(centre(&mut r), [0, 255, 0], "the folder's shading pass draws");
    r.set_fast_path(gl, false).unwrap();
    assert_eq!(centre(&mut r), lit, "the forward pass keeps the built-in best shader");
    r.destroy(gl);
    // every teaching stage loads from the same folder (built in) without an error
    let mut m = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    m.reload_shaders(gl, Some(dir.path())).unwrap();
    m.destroy(gl);

    // a folder with none of them
    let empty = temp_dir("no-shaders");
    let err = check_shader_dir(empty.path()).unwrap_err();
    assert!(err.contains("holds none of the shader folders") && err.contains("deferred_shade"), "{err}");
    assert!(check_shader_dir(&empty.path().join("missing")).unwrap_err().contains("not a folder"));
    h.destroy();
}

/// The cell's edges come from `DIR/cell/` too: a copy whose fragment shader paints them pure green
/// draws green edges once reloaded (over a teaching stage and over `best`), the shipped files are
/// the built-in ones, and a folder holding only `cell/` is a shader folder.
#[test]
fn the_cell_edges_reload_from_a_shader_folder() {
    use atomcast::render::cell::{CELL_FOLDER, source};
    use atomcast::render::shaders::check_shader_dir;
    use atomcast::render::{CellBox, DrawParams, MoleculeRenderer};
    let shipped = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders")).join(CELL_FOLDER);
    assert_eq!(std::fs::read_to_string(shipped.join(FRAGMENT_FILE)).unwrap(), source().fragment);
    assert_eq!(std::fs::read_to_string(shipped.join(VERTEX_FILE)).unwrap(), source().vertex);

    let dir = temp_dir("cell-shaders");
    std::fs::create_dir_all(dir.path().join(CELL_FOLDER)).unwrap();
    std::fs::write(dir.path().join(CELL_FOLDER).join(VERTEX_FILE), source().vertex).unwrap();
    let green = source().fragment.replace("FragColor = vec4(Colour, 1.0);", "FragColor = vec4(0.0, 1.0, 0.0, 1.0);");
    assert_ne!(green, source().fragment);
    std::fs::write(dir.path().join(CELL_FOLDER).join(FRAGMENT_FILE), green).unwrap();
    check_shader_dir(dir.path()).unwrap();

    let h = headless();
    let gl = h.gl();
    let mut r = MoleculeRenderer::new(gl, h.clip_control()).unwrap();
    r.set_colors(&[[1.0, 0.0, 0.0]]);
    r.set_positions(&[[0.0, 0.0, 0.0]]);
    let cam = atomcast::camera::Camera::fit(glam::DVec3::splat(-8.0), glam::DVec3::splat(8.0), 1.2, 64.0 / 48.0);
    let cell = CellBox {
        origin: glam::DVec3::splat(-6.0),
        vectors: [glam::DVec3::X * 12.0, glam::DVec3::Y * 12.0, glam::DVec3::Z * 12.0],
    };
    let green_pixels = |r: &mut MoleculeRenderer, version: ShaderVersion| {
        let mut params = DrawParams::new(cam, 64, 48, version);
        params.cell = Some(cell);
        h.bind();
        r.draw(gl, &params).unwrap();
        h.read_rgba().chunks_exact(4).filter(|p| p[..3] == [0, 255, 0]).count()
    };
    for version in [ShaderVersion::V2, ShaderVersion::Best] {
        assert_eq!(green_pixels(&mut r, version), 0, "{version}: the built-in edges are grey");
    }
    r.reload_shaders(gl, Some(dir.path())).unwrap();
    for version in [ShaderVersion::V2, ShaderVersion::Best] {
        assert!(green_pixels(&mut r, version) > 20, "{version}: the reloaded edges are green");
    }
    r.destroy(gl);
    h.destroy();
}
