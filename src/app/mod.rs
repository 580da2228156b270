//! The viewer window: winit + glutin window and context, mouse and keyboard navigation, the egui panel,
//! and playback of frames streamed from disk by a background thread. GL is called only through
//! [`crate::render`], in `window.rs` (context, screenshots) and through egui's painter in
//! `egui_layer.rs`; everything else here — playback, streaming, input maths, panel logic — is
//! GL-free and unit-testable.

pub mod appearance;
pub mod egui_layer;
pub mod figure;
pub mod input;
pub mod panel;
pub mod playback;
pub mod stream;
pub mod window;

pub use window::{BenchFigures, BenchScript, RunReport, ViewerOptions, open_files, run};
