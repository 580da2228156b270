//! atomcast: a molecular-dynamics trajectory viewer that ray-casts every atom as a sphere impostor.
//!
//! The crate has three layers, and the boundaries between them are the architecture:
//! - [`io`]: trajectory and topology readers. No GL in here, ever: parsers are fuzzed and benchmarked
//!   without a context.
//! - [`render`]: the only code that calls GL (through `glow`). The same renderer draws into the window
//!   and into a headless framebuffer.
//! - [`app`]: the window, mouse and keyboard input, and the egui panel.
//!
//! [`camera`] (view maths in f64) and [`reference`](mod@reference) (the f64 CPU ray caster used as
//! ground truth) are GL-free too, shared by `render`, `app` and the tests.

pub mod app;
pub mod camera;
pub mod cli;
pub mod culling;
pub mod fit;
pub mod generate;
pub mod intersect;
pub mod io;
pub mod pbc;
pub mod placement;
pub mod reference;
pub mod render;
pub mod scene;
pub mod select;
