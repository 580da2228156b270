//! The layers the README names, checked in the source: `render` is the only code that calls GL
//! (glow's `HasContext` is the trait every GL call goes through), `io` knows no GL at all, and
//! `unsafe` lives only where GL is called, plus the window's context creation in `app`.

use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, with its text.
fn sources(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())) {
            let path = entry.unwrap_or_else(|e| panic!("cannot list {}: {e}", d.display())).path();
            if path.is_dir() {
                todo.push(path);
            } else if path.extension().is_some_and(|x| x == "rs") {
                let text =
                    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
                out.push((path, text));
            }
        }
    }
    out.sort();
    out
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The code of a line: what comes before a `//` comment.
fn code(line: &str) -> &str {
    line.split("//").next().unwrap_or_default()
}

#[test]
fn only_render_calls_gl() {
    let all = sources(&src());
    assert!(all.len() > 20, "the crate's sources were not found under {}", src().display());
    let render = src().join("render");
    // glow's `HasContext` is the trait every GL call goes through: outside `render` it is neither
    // named nor brought in by a glob (`use glow::*`), and nothing else of glow is imported
    let mut calling = Vec::new();
    for (path, text) in all.iter().filter(|(p, _)| !p.starts_with(&render)) {
        for line in text.lines().map(code) {
            if line.contains("HasContext") || line.contains("use glow") || line.contains("glow::*") {
                calling.push(format!("{}: {}", path.display(), line.trim()));
            }
        }
    }
    assert!(calling.is_empty(), "GL called outside src/render: {calling:#?}");
    let io_with_gl: Vec<_> = sources(&src().join("io"))
        .into_iter()
        .filter(|(_, text)| text.contains("glow"))
        .map(|(p, _)| p.display().to_string())
        .collect();
    assert!(io_with_gl.is_empty(), "io names GL: {io_with_gl:?}");
}

#[test]
fn unsafe_only_in_render_and_the_window_context() {
    let render = src().join("render");
    let window = src().join("app").join("window.rs");
    for (path, text) in sources(&src()) {
        if path.starts_with(&render) {
            continue;
        }
        // every use of the word in code, whatever follows it (`unsafe{`, a brace on the next line),
        // but for the lint's name (`#![allow(unsafe_code)]`)
        let blocks: Vec<&str> =
            text.lines().map(code).filter(|l| l.replace("unsafe_code", "").contains("unsafe")).collect();
        if path == window {
            // the glutin context, its surface and glow's loader: the three calls that make the context
            assert!(blocks.len() <= 3, "{}: unsafe beyond making the context: {blocks:#?}", path.display());
            assert!(
                blocks.iter().all(|l| l.contains("create_context")
                    || l.contains("create_window_surface")
                    || l.contains("from_loader_function")),
                "{}: unsafe beyond making the context: {blocks:#?}",
                path.display()
            );
        } else {
            assert!(blocks.is_empty(), "{}: unsafe outside src/render: {blocks:#?}", path.display());
        }
    }
}
