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
    let dir = std::env::temp_dir().join(format!("atomcast-broken-shaders-{}", std::process::id()));
    let src = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders"));
    for &v in ShaderVersion::all() {
        std::fs::create_dir_all(dir.join(v.name())).unwrap();
        for f in [VERTEX_FILE, FRAGMENT_FILE] {
            std::fs::copy(src.join(v.name()).join(f), dir.join(v.name()).join(f)).unwrap();
        }
    }
    let bad = dir.join("v4").join(FRAGMENT_FILE);
    let text = std::fs::read_to_string(&bad).unwrap().replace("float t =", "float t = undefined_name +");
    std::fs::write(&bad, text).unwrap();

    let mut r = SphereRenderer::new(gl).unwrap();
    let err = r.reload_shaders(gl, Some(&dir)).unwrap_err();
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

    let missing = r.reload_shaders(gl, Some(&dir.join("nowhere"))).unwrap_err();
    assert!(missing.contains("nowhere"), "{missing}");
    r.destroy(gl);
    h.destroy();
    std::fs::remove_dir_all(&dir).ok();
}
