//! The viewer window: a winit 0.30 event loop, a glutin 0.32 context made through glutin-winit, egui
//! through egui_glow, and the `Viewer` that ties input, panel, playback and streaming to the
//! renderer. GL is called here only to make the context (the `unsafe` below); clearing the
//! window and reading it back for screenshots are [`crate::render::target`]'s, and spheres are
//! drawn by [`crate::render::MoleculeRenderer`] into an offscreen
//! [`RenderTarget`] with a 32-bit float depth buffer (what `best`'s reversed-Z needs; the window's own
//! depth buffer has 24 bits), whose colour is copied into the window to the right of the panel. No
//! file parsing in here.
//!
//! Redraws happen only on input, when egui asks, when a playing frame is due (`WaitUntil`) or when the
//! reader delivers a frame that is wanted; a paused, idle window sleeps in `ControlFlow::Wait`.

#![allow(unsafe_code)]

use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context as _, anyhow};
use glam::DVec3;
use glutin::config::{ConfigTemplateBuilder, GlConfig};
use glutin::context::{ContextApi, ContextAttributesBuilder, GlProfile, NotCurrentGlContext, PossiblyCurrentContext};
use glutin::display::{GetGlDisplay, GlDisplay};
use glutin::surface::{GlSurface, Surface, SwapInterval, WindowSurface};
use glutin_winit::{DisplayBuilder, GlWindow};
use raw_window_handle::HasWindowHandle;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::{Key, KeyCode, NamedKey, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::app::appearance::{self, ColorMode, RadiusMode};
use crate::app::egui_layer::EguiLayer;
use crate::app::figure::{self, RenderCommand};
use crate::app::input::{self, DoubleClick};
use crate::app::panel::{self, PanelState, STATS_HELD, Statistics};
use crate::app::playback::PlayMode;
use crate::app::stream::{DEFAULT_CAPACITY, FrameStream};
use crate::camera::Camera;
use crate::io::{Frame, System};
use crate::pbc;
use crate::render::best::ClipControl;
use crate::render::target::{ColorFormat, DepthFormat, RenderTarget};
use crate::render::{CellBox, DrawParams, MoleculeRenderer, ShaderVersion};
use crate::select::Selection;

/// A scripted run for `atomcast bench playback`: draw static, then playing, then sit paused and idle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchScript {
    /// Redraws to time in the static phase, and trajectory frames to show in the playing phase.
    pub frames: u32,
    /// How long to sit paused and idle while measuring CPU time.
    pub idle: Duration,
}

/// Figures a [`BenchScript`] run measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BenchFigures {
    /// Mean redraw interval with the view static (the same frame redrawn), seconds.
    pub static_frame: f64,
    /// Mean time per trajectory frame while playing every frame in turn, each as soon as the last is
    /// on screen (read by the stream, uploaded and drawn), seconds.
    pub playing_frame: f64,
    /// Trajectory frames shown during the playing phase.
    pub playing_shown: u64,
    /// Redraws during the playing phase (a frame still being read is waited for, not redrawn for).
    pub playing_redraws: u64,
    /// CPU seconds (user + system, the whole process) used while paused and idle.
    pub idle_cpu: f64,
    /// Wall seconds of the idle phase.
    pub idle_wall: f64,
    /// Redraws during the idle phase.
    pub idle_redraws: u64,
}

/// How the viewer starts and, for tests and benchmarks, when it stops.
#[derive(Debug, Clone)]
pub struct ViewerOptions {
    /// The files, for the title and the panel.
    pub files: Vec<PathBuf>,
    /// Inner size of the window in physical pixels.
    pub size: (u32, u32),
    /// The shader stage to start with.
    pub version: ShaderVersion,
    /// Start playing.
    pub play: bool,
    /// Frame to start at.
    pub frame: usize,
    /// The frame whose positions the window opens with (`frame`, or 0 where `frame` could not be
    /// read for them): the frame on screen until another is taken.
    pub first_frame: usize,
    /// Playback rate, frames per second.
    pub fps: f64,
    /// Keep the rate by skipping frames, instead of showing every frame.
    pub skip_frames: bool,
    /// The view to start with, in place of the fitted one's parts (`--eye`, `--target`, `--up`,
    /// `--fov`).
    pub view: crate::camera::ViewChoice,
    /// Frames each step of playback moves (1: every frame).
    pub stride: usize,
    /// Loop, once or bounce.
    pub mode: PlayMode,
    /// Radius slider value, Å.
    pub radius: f32,
    /// Fixed or van der Waals radii.
    pub radius_mode: RadiusMode,
    /// Colour mode; `None`: [`ColorMode::for_topology`].
    pub color_mode: Option<ColorMode>,
    /// Load shaders from this folder (and watch it) instead of the embedded ones.
    pub shader_dir: Option<PathBuf>,
    /// Save the window's image here after `after_frames` redraws, then exit.
    pub screenshot: Option<PathBuf>,
    /// Redraws before the screenshot.
    pub after_frames: u32,
    /// Run a benchmark script instead of waiting for the user.
    pub bench: Option<BenchScript>,
    /// Start in follow mode: pick up frames a running simulation appends.
    pub follow: bool,
    /// Start with the periodic cell's edges drawn.
    pub cell: bool,
    /// Start with `best`'s depth cue on, of this strength.
    pub depth_cue: Option<f32>,
    /// Start in an orthographic projection.
    pub ortho: bool,
    /// Start with molecules made whole across the periodic cell.
    pub whole: bool,
    /// Draw only these atoms (`None`: every atom).
    pub selection: Option<Selection>,
    /// The frame the selection was made at (`--select-frame`, else the frame started at).
    pub selection_frame: usize,
    /// Put each molecule, made whole, in its periodic image nearest the centre of these atoms
    /// (`--center`), while molecules are made whole.
    pub center: Option<Selection>,
    /// Make a selection that measures distances (`within`) again at every frame shown.
    pub update_selection: bool,
    /// Fit every frame onto a frame over these atoms (`--fit`), after the molecules are arranged.
    pub fit: Option<crate::fit::FitTo>,
    /// The scene's background, RGB 0–1 as written to the framebuffer (`None`:
    /// [`panel::DEFAULT_BACKGROUND`]).
    pub background: Option<[f32; 3]>,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        ViewerOptions {
            files: Vec::new(),
            size: (1280, 800),
            version: ShaderVersion::Best,
            play: false,
            frame: 0,
            first_frame: 0,
            fps: crate::app::playback::DEFAULT_FPS,
            skip_frames: false,
            view: crate::camera::ViewChoice::default(),
            stride: 1,
            mode: PlayMode::Loop,
            radius: appearance::DEFAULT_RADIUS,
            radius_mode: RadiusMode::Fixed,
            color_mode: None,
            shader_dir: None,
            screenshot: None,
            after_frames: 3,
            bench: None,
            follow: false,
            cell: false,
            depth_cue: None,
            ortho: false,
            selection: None,
            selection_frame: 0,
            center: None,
            update_selection: false,
            fit: None,
            background: None,
            whole: false,
        }
    }
}

/// What a run of the viewer reports when its window closes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunReport {
    /// Redraws made.
    pub redraws: u64,
    /// Trajectory frames put on screen after the first.
    pub frames_shown: u64,
    /// Benchmark figures, when a [`BenchScript`] ran.
    pub bench: Option<BenchFigures>,
}

/// Events the event loop receives from other threads.
#[derive(Debug, Clone, Copy)]
enum UserEvent {
    /// The reader thread decoded a frame or found new ones.
    Stream,
    /// egui wants a repaint after this delay.
    Repaint(Duration),
}

/// Open `files` (one file, or a topology then a trajectory; `top` names the topology instead)
/// and read their first frame, as the viewer opens them: an error naming the file where they
/// cannot be read or hold no complete frame. What the readers warned of is in the system's
/// warnings, which the viewer that shows it logs.
pub fn open_files(files: &[PathBuf], top: Option<&Path>) -> anyhow::Result<(System, Frame)> {
    let (topology, trajectory) = crate::io::split_files(files, top).map_err(|e| anyhow!(e))?;
    let system = crate::io::open_system(topology, trajectory)?;
    // what the readers warned of, where nothing is shown to log it (a DCD header's frames that
    // are not there, with no frame to show)
    let refused = |e: anyhow::Error| {
        for w in &system.warnings {
            log::warn!("{w}");
        }
        e
    };
    if system.trajectory.frame_count() == 0 {
        return Err(refused(anyhow!("no complete frame in {}", trajectory.display())));
    }
    let mut first = Frame::default();
    if let Err(e) = system.trajectory.read_frame(0, &mut first) {
        return Err(refused(anyhow::Error::from(e).context("cannot read the first frame")));
    }
    Ok((system, first))
}

/// What a file dropped on a window showing `shown` (its files, the topology first) opens, and
/// the files it was opened from: a bare trajectory (XTC, TRR, DCD) that fits the topology shown
/// is opened with it, as VMD loads data into a molecule; anything else, or a trajectory that does
/// not fit, is opened alone ([`open_files`]'s error where that fails too).
pub fn open_dropped_files(shown: &[PathBuf], path: &Path) -> (Vec<PathBuf>, anyhow::Result<(System, Frame)>) {
    let bare = matches!(
        crate::io::Format::from_extension(path),
        Some(crate::io::Format::Xtc | crate::io::Format::Trr | crate::io::Format::Dcd)
    );
    if let Some(top) = shown.first().filter(|_| bare) {
        let files = vec![top.clone(), path.to_path_buf()];
        if let Ok(opened) = open_files(&files, None) {
            return (files, Ok(opened));
        }
    }
    let files = vec![path.to_path_buf()];
    let opened = open_files(&files, None);
    (files, opened)
}

/// An error that says what to do where there is no display to open a window on (winit's own
/// names a line of its source).
pub fn no_display_check() -> anyhow::Result<()> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "cannot open a window: no display (neither DISPLAY nor WAYLAND_DISPLAY is set); run it under \
             `xvfb-run`, or draw images headless with `atomcast render`"
        );
    }
    Ok(())
}

/// Open the window on `system` (its first frame already read into `first`) and run until it closes.
pub fn run(system: System, first: Frame, options: ViewerOptions) -> anyhow::Result<RunReport> {
    no_display_check()?;
    let event_loop = EventLoop::<UserEvent>::with_user_event().build().context("cannot open a window")?;
    let proxy = event_loop.create_proxy();
    let mut viewer = Viewer::of_system(system, first, options, proxy);
    event_loop.run_app(&mut viewer).context("the window's event loop failed")?;
    if let Some(e) = viewer.fatal.take() {
        return Err(e);
    }
    Ok(RunReport { redraws: viewer.redraws, frames_shown: viewer.shown_count, bench: viewer.bench.map(|b| b.figures) })
}

/// The window, context, egui and renderer: made when the event loop resumes.
///
/// Fields drop in order: the GL surface and context go before the window they were made on.
struct Gfx {
    renderer: MoleculeRenderer,
    /// Where the scene is drawn before it is copied into the window.
    target: RenderTarget,
    egui: EguiLayer,
    gl: Arc<glow::Context>,
    surface: Surface<WindowSurface>,
    context: PossiblyCurrentContext,
    window: Window,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum BenchPhase {
    Warmup(u32),
    Static(u32),
    Playing,
    Idle,
}

#[derive(Debug, Clone, Copy)]
struct BenchState {
    script: BenchScript,
    phase: BenchPhase,
    phase_start: Instant,
    cpu_start: f64,
    shown_start: u64,
    redraws_start: u64,
    /// Redraws of the playing phase.
    playing_redraws: u64,
    figures: BenchFigures,
}

struct Viewer {
    options: ViewerOptions,
    topology: crate::io::Topology,
    stream: FrameStream,
    proxy: EventLoopProxy<UserEvent>,
    gfx: Option<Gfx>,
    state: PanelState,
    camera: Camera,
    /// Bounding box of the atoms drawn when the view was last fitted (the first frame shown, or the
    /// frame shown at R), for the fitted view and the depth cue.
    fit_box: (DVec3, DVec3),
    /// The periodic cell of the frame shown.
    cell: Option<CellBox>,
    /// The molecules of the topology, for making them whole across the cell.
    molecules: pbc::Molecules,
    /// Whether the positions drawn have their molecules made whole (what the panel asked for at
    /// the last upload).
    applied_whole: bool,
    /// The panel's "update every frame" as last applied.
    applied_update: bool,
    /// Every atom's positions made whole, where a selection is drawn of them (a buffer kept).
    whole_positions: Vec<[f32; 3]>,
    /// The last three atoms double-clicked (file index) and their positions then.
    picks: Vec<(usize, [f32; 3])>,
    /// The atoms drawn; `None` while every atom is.
    selection: Option<Selection>,
    /// The frame the selection was made at: where one that measures the frame (`within`) took
    /// its atoms, unless it is made again at every frame.
    selection_frame: usize,
    /// The atoms whose centre the molecules are put around while they are made whole.
    center: Option<Selection>,
    /// The positions of the selection's atoms, gathered from `frame` (swapped with the
    /// renderer's, so the buffer is reused).
    shown_positions: Vec<[f32; 3]>,
    /// The frame on screen and its index. Its positions are those of every atom while some are
    /// left out; otherwise they moved to the renderer (and this holds a buffer for the stream).
    frame: Frame,
    shown: Option<usize>,
    shown_count: u64,
    /// Appearance last uploaded: colours and radii go to the GPU only when these change.
    applied_colors: Option<ColorMode>,
    applied_radii: Option<(RadiusMode, f32)>,
    radii: Vec<f32>,
    cursor: (f64, f64),
    /// Physical pixels covered by the side panel on the left; the scene starts here.
    scene_left: u32,
    /// Whether the view was fitted to the scene area (the panel's width is known after a frame).
    fitted_to_scene: bool,
    drag: Option<MouseButton>,
    double_click: DoubleClick,
    egui_repaint_at: Option<Instant>,
    last_redraw: Option<Instant>,
    fps_avg: f64,
    /// The statistics as of the last redraw: the panel's copy ([`PanelState::stats`]) takes them at
    /// most every [`STATS_HELD`].
    live_stats: Statistics,
    /// The frame whose read error the status line tells of, where it tells of one, and whether
    /// playback has been at that frame since.
    read_error_of: Option<(usize, bool)>,
    /// The frames whose read error went to the terminal: once each, however often playback comes
    /// back to them (the status line says it each time).
    logged_read_errors: std::collections::HashSet<usize>,
    /// The last redraw that drew the scene, and the scene draws per second (averaged).
    last_scene_draw: Option<Instant>,
    scene_fps_avg: f64,
    redraws: u64,
    drawn_frames: u32,
    shader_stamp: Vec<Option<SystemTime>>,
    next_shader_poll: Option<Instant>,
    next_refresh: Option<Instant>,
    /// The stream's restarts seen ([`FrameStream::restarts`]): a frame shown before another is
    /// another file's, and is read again.
    stream_restarts: u64,
    /// The stream's restarts when the frame on screen was taken: of which version of the file it is.
    shown_restarts: u64,
    bench: Option<BenchState>,
    pending_screenshot: Option<PathBuf>,
    /// Save the scene alone at the panel's image size at the next redraw (I, *Image*).
    pending_image: bool,
    /// The fitted view was asked for (R) while the frame playback is on was not yet on screen: it
    /// fits that frame once it is ([`Viewer::ask_fitted_view`]).
    fit_when_shown: bool,
    /// Whether a Ctrl key is held.
    ctrl: bool,
    /// The topology (where it is a file of its own) and the trajectory, as `atomcast render`
    /// takes them.
    render_files: Vec<PathBuf>,
    idle_start_redraws: u64,
    fatal: Option<anyhow::Error>,
}

/// The bounding box of `positions` (the origin for none), f64 Å: what the fitted view frames.
fn fitted_box(positions: &[[f32; 3]]) -> (DVec3, DVec3) {
    let lo = positions.iter().fold(DVec3::INFINITY, |m, p| m.min(DVec3::from_array(p.map(f64::from))));
    let hi = positions.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(DVec3::from_array(p.map(f64::from))));
    if lo.cmple(hi).all() { (lo, hi) } else { (DVec3::ZERO, DVec3::ZERO) }
}

/// How often the shader folder is checked for changed files.
const SHADER_POLL: Duration = Duration::from_millis(500);
/// How often follow mode looks for appended frames.
const FOLLOW_POLL: Duration = Duration::from_secs(1);

/// How the status line starts where it tells of a frame that could not be read.
const READ_ERROR: &str = "read error: ";

impl Viewer {
    /// The viewer of `system` (its first frame read into `first`), its frames read by a thread
    /// of their own that wakes the event loop through `proxy`.
    fn of_system(system: System, first: Frame, options: ViewerOptions, proxy: EventLoopProxy<UserEvent>) -> Viewer {
        let trajectory = system.trajectory.path().to_path_buf();
        let render_files = match system.topology_path {
            Some(top) if top != trajectory => vec![top, trajectory],
            _ => vec![trajectory],
        };
        // what the readers warned of, on the panel and the terminal (a followed file's last frame
        // still being written is no damage: the stream reports what is, as it follows; the
        // terminal said it "ignored" a frame taken a second later)
        let mut warnings = system.warnings.clone();
        if options.follow {
            crate::io::drop_cut_tail_warnings(&mut warnings);
        }
        for w in &warnings {
            log::warn!("{w}");
        }
        let stream_proxy = proxy.clone();
        let stream = FrameStream::new(
            system.trajectory,
            DEFAULT_CAPACITY,
            Box::new(move || {
                let _ = stream_proxy.send_event(UserEvent::Stream);
            }),
        );
        let mut viewer = Viewer::new(system.topology, render_files, first, stream, options, proxy);
        viewer.state.facts.warnings = warnings;
        viewer
    }

    /// Open `files` in this window in place of what it shows (the panel's *Open*, Ctrl+O, a file
    /// dropped on it): the view fitted to them, every atom shown, at frame 0, playing where the
    /// files before were playing (and the new ones have frames to play). The shader version,
    /// radius, projection, cell, background and playback settings stay. Files that
    /// cannot be opened are refused on the panel, and what was shown stays. One file alone is
    /// opened as a dropped one is: a bare trajectory that fits the topology shown goes with it.
    fn open(&mut self, files: &[PathBuf]) {
        if let [one] = files {
            self.open_dropped(one.clone());
            return;
        }
        match open_files(files, None) {
            Ok((system, first)) => self.show_system(files, system, first),
            Err(e) => self.refuse_open(&e),
        }
    }

    /// Files that cannot be opened: the panel says why (and no longer what was opened before).
    fn refuse_open(&mut self, e: &anyhow::Error) {
        self.state.open_error = Some(format!("{e:#}"));
        self.state.status.clear();
    }

    /// Show `system`, opened from `files` (its first frame read into `first`), in place of what
    /// this window shows ([`Viewer::open`]).
    fn show_system(&mut self, files: &[PathBuf], mut system: System, first: Frame) {
        if self.state.follow && system.trajectory.frame_count() > 1 {
            // a last frame still being written waits for a refresh ([`crate::cli::view`] too)
            system.trajectory.hold_unfinished_last_frame();
        }
        let p = &self.state.playback;
        let playing = p.is_playing();
        let options = ViewerOptions {
            files: files.to_vec(),
            size: self.options.size,
            version: self.state.version,
            fps: p.fps(),
            skip_frames: p.skips_frames(),
            stride: p.stride(),
            mode: p.mode(),
            radius: self.state.radius,
            radius_mode: self.state.radius_mode,
            shader_dir: self.options.shader_dir.clone(),
            cell: self.state.show_cell,
            depth_cue: self.state.depth_cue.then_some(self.state.depth_cue_strength),
            ortho: self.state.orthographic,
            background: Some(self.state.background),
            // a file followed and opened again (written anew by a restarted job) is followed still
            follow: self.state.follow,
            // a colouring chosen stays; the one a file starts with (by element, or by type where
            // it names no element) is the new file's
            color_mode: (self.state.color_mode != ColorMode::for_topology(&self.topology))
                .then_some(self.state.color_mode),
            ..ViewerOptions::default()
        };
        let mut opened = Viewer::of_system(system, first, options, self.proxy.clone());
        opened.gfx = self.gfx.take();
        opened.scene_left = self.scene_left;
        // where the pointer is and the keys held: winit says so again only when they change (the
        // wheel did nothing over the new file until the pointer moved)
        (opened.cursor, opened.ctrl) = (self.cursor, self.ctrl);
        opened.state.image_size = self.state.image_size;
        opened.state.image_antialias = self.state.image_antialias;
        opened.state.light = self.state.light;
        opened.state.keep_view_of(&self.state);
        opened.state.status = format!("opened {}", files_line(files));
        if playing && opened.state.playback.frame_count() > 1 {
            opened.state.playback.play(Instant::now());
        }
        // the old viewer's reader thread stops as it is dropped
        *self = opened;
        if let Some(g) = &mut self.gfx {
            g.renderer.set_positions(&self.frame.positions);
            g.window.set_title(&window_title(files));
        }
        self.fit_view();
        self.request_redraw();
    }

    /// A file dropped on the window ([`open_dropped_files`]); where it cannot be opened, the
    /// panel says why and what was shown stays.
    fn open_dropped(&mut self, path: PathBuf) {
        match open_dropped_files(&self.render_files, &path) {
            (files, Ok((system, first))) => self.show_system(&files, system, first),
            (_, Err(e)) => self.refuse_open(&e),
        }
    }

    fn new(
        topology: crate::io::Topology,
        render_files: Vec<PathBuf>,
        first: Frame,
        stream: FrameStream,
        options: ViewerOptions,
        proxy: EventLoopProxy<UserEvent>,
    ) -> Viewer {
        let has_frames = stream.frame_count() > 0;
        let first_frame = options.first_frame;
        let mut state = PanelState::new(stream.frame_count());
        state.version = options.version;
        state.radius = options.radius;
        state.radius_mode = options.radius_mode;
        state.color_mode = options.color_mode.unwrap_or_else(|| ColorMode::for_topology(&topology));
        state.show_cell = options.cell;
        if let Some(strength) = options.depth_cue {
            (state.depth_cue, state.depth_cue_strength) = (true, strength);
        }
        state.whole = options.whole;
        state.center = options.center.as_ref().map_or_else(String::new, |c| c.text().to_string());
        state.background = options.background.unwrap_or(panel::DEFAULT_BACKGROUND);
        state.orthographic = options.ortho;
        state.shader_dir = options.shader_dir.clone();
        state.follow = options.follow;
        state.playback.set_mode(options.mode);
        state.playback.set_skip_frames(options.skip_frames);
        state.playback.set_stride(options.stride);
        state.playback.set_fps(options.fps, Instant::now());
        state.playback.seek(options.frame);
        state.facts.files = options.files.clone();
        state.open = files_line(&options.files);
        state.facts.atoms = topology.len();
        state.facts.shown = options.selection.as_ref().map_or(topology.len(), Selection::len);
        if let Some(s) = &options.selection {
            state.selection = s.text().to_string();
        }
        state.update_selection = options.update_selection;
        let update_selection = options.update_selection;
        let center = options.center.clone();
        state.facts.cell = first.cell;
        state.facts.fit = options.fit.as_ref().map(|f| (f.atoms.text().to_string(), f.frame));
        state.fit_atoms = options.fit.as_ref().map_or_else(String::new, |f| f.atoms.text().to_string());
        state.facts.time = first.time;
        if options.play {
            state.playback.play(Instant::now());
        }
        let selection_frame = options.selection_frame;
        let fit_box = fitted_box(&first.positions);
        let aspect = f64::from(options.size.0.max(1)) / f64::from(options.size.1.max(1));
        let camera = Camera::fit(fit_box.0, fit_box.1, f64::from(options.radius), aspect);
        let bench = options.bench.map(|script| BenchState {
            script,
            phase: BenchPhase::Warmup(5),
            phase_start: Instant::now(),
            cpu_start: 0.0,
            shown_start: 0,
            redraws_start: 0,
            playing_redraws: 0,
            figures: BenchFigures::default(),
        });
        let molecules = pbc::Molecules::of(&topology);
        Viewer {
            options,
            topology,
            stream,
            proxy,
            gfx: None,
            state,
            camera,
            fit_box,
            cell: CellBox::of_frame(&first),
            molecules,
            applied_whole: false,
            applied_update: update_selection,
            whole_positions: Vec::new(),
            picks: Vec::new(),
            selection: None,
            selection_frame,
            center,
            shown_positions: Vec::new(),
            // none of the trajectory's where it has no frame yet (a followed job's: `first` is
            // then its topology's), so that its first is taken once it comes; else the one `first`
            // is (`--frame N`'s: a play that starts again from frame 0 must take frame 0)
            shown: has_frames.then_some(first_frame),
            frame: first,
            shown_count: 0,
            applied_colors: None,
            applied_radii: None,
            radii: Vec::new(),
            cursor: (0.0, 0.0),
            scene_left: 0,
            fitted_to_scene: false,
            drag: None,
            double_click: DoubleClick::default(),
            egui_repaint_at: None,
            last_redraw: None,
            fps_avg: 0.0,
            live_stats: Statistics::default(),
            read_error_of: None,
            logged_read_errors: std::collections::HashSet::new(),
            last_scene_draw: None,
            scene_fps_avg: 0.0,
            redraws: 0,
            drawn_frames: 0,
            shader_stamp: Vec::new(),
            next_shader_poll: None,
            next_refresh: None,
            stream_restarts: 0,
            shown_restarts: 0,
            bench,
            pending_screenshot: None,
            pending_image: false,
            fit_when_shown: false,
            ctrl: false,
            render_files,
            idle_start_redraws: 0,
            fatal: None,
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.fatal.get_or_insert(e);
        event_loop.exit();
    }

    fn size(&self) -> (u32, u32) {
        match &self.gfx {
            Some(g) => g.window.inner_size().into(),
            None => self.options.size,
        }
    }

    /// Size of the scene area: the window less the side panel.
    fn scene_size(&self) -> (u32, u32) {
        let (w, h) = self.size();
        (w.saturating_sub(self.scene_left).max(1), h)
    }

    /// The fitted view of the frame playback is on: at once where that frame is on screen (or
    /// cannot be read, or frames go by while playing), else once it is; R right after Home fitted
    /// the frame still on screen, not the first.
    fn ask_fitted_view(&mut self) {
        if self.wanted_on_screen() || self.state.playback.is_playing() {
            self.fit_view();
        } else {
            self.fit_when_shown = true;
        }
    }

    fn fit_view(&mut self) {
        // the atoms as the frame shown has them (VMD's reset view, OVITO's zoom all): a frame whose
        // atoms moved far from the first is framed too
        self.fit_box = fitted_box(self.positions());
        let (w, h) = self.scene_size();
        let aspect = f64::from(w.max(1)) / f64::from(h.max(1));
        let max_r = self.radii.iter().copied().fold(self.state.radius, f32::max);
        // perspective; the redraw turns it orthographic where the panel asks
        let fov = self.options.view.fov.unwrap_or(crate::camera::DEFAULT_FOV_Y_DEG);
        self.camera = Camera::fit_with_fov(self.fit_box.0, self.fit_box.1, f64::from(max_r), aspect, fov);
    }

    /// Draw only the atoms the panel's selection matches (every atom for an empty one); a
    /// selection that makes no sense or matches nothing is refused on the panel, and the atoms
    /// drawn stay as they were. The camera stays too; the fitted view (R) frames the new atoms.
    fn apply_selection(&mut self) {
        let text = self.state.selection.trim().to_string();
        self.select(&text);
    }

    /// Draw only the atoms `text` matches at the frame shown, as it is shown ([`Viewer::apply_selection`]).
    fn select(&mut self, text: &str) {
        // every atom's positions of the frame shown (`within` measures there)
        if let Err(e) = self.read_every_atom() {
            self.state.selection_error = Some(format!("cannot read every atom of the frame shown: {e}"));
            return;
        }
        let (all, cell) = self.all_positions_shown();
        let parsed = Selection::parse(if text.is_empty() { "all" } else { text }, &self.topology, &all, cell);
        match parsed {
            Ok(s) if s.is_empty() => {
                // one that measures the frame may match atoms at another
                let at = if s.moves() { format!(" at frame {}", self.shown.unwrap_or(0)) } else { String::new() };
                self.state.selection_error = Some(format!("selection `{}` matches no atom{at}", s.text()));
            }
            Ok(s) => {
                self.state.selection_error = None;
                self.selection_frame = self.shown.unwrap_or(0);
                self.show_atoms(s);
            }
            Err(e) => self.state.selection_error = Some(e),
        }
    }

    /// After the molecules were made whole, centred or fitted otherwise: a selection that measures
    /// the frame (`within 3 of protein`) is made again at the frame shown, as it is shown now, as
    /// `atomcast render` makes it with `--whole`, `--center` and `--fit` (and so the command the
    /// image prints draws what the window does). The status line says so.
    fn remake_measuring_selection(&mut self) {
        let Some(text) = self.selection.as_ref().filter(|s| s.moves()).map(|s| s.text().to_string()) else {
            return;
        };
        self.select(&text);
        if self.state.selection_error.is_none() {
            self.state.status = format!(
                "selection `{text}` made again at frame {}, with the molecules as now shown",
                self.shown.unwrap_or(0)
            );
        }
    }

    /// Put the whole molecules around the atoms the panel's centre expression matches, as
    /// `--center` does, and turn whole molecules on; an empty expression puts them back where the
    /// file has them. The expression is made on the frame shown with its molecules made whole. One
    /// that makes no sense or matches nothing is refused on the panel, and the centre stays as it
    /// was.
    fn apply_center(&mut self) {
        let text = self.state.center.trim().to_string();
        self.keep_full_frame();
        let center = if text.is_empty() {
            None
        } else {
            let Some(cell) = self.frame.cell else {
                self.state.center_error = Some("the frame shown has no periodic cell to centre in".into());
                return;
            };
            if let Err(e) = self.read_every_atom() {
                self.state.center_error = Some(format!("cannot read every atom of the frame shown: {e}"));
                return;
            }
            let mut whole = self.frame.positions.clone();
            pbc::arrange(&mut whole, cell, self.frame.cell_origin, &self.molecules, None);
            match Selection::parse(&text, &self.topology, &whole, Some(cell)) {
                Ok(s) if s.is_empty() => {
                    self.state.center_error = Some(format!("`{}` matches no atom to centre on", s.text()));
                    return;
                }
                Ok(s) => Some(s),
                Err(e) => {
                    self.state.center_error = Some(e);
                    return;
                }
            }
        };
        self.state.center_error = None;
        self.center = center;
        self.stream.set_atoms(self.atoms_decoded());
        if self.center.is_some() {
            // as --center, which makes the molecules whole first
            self.state.whole = true;
        }
        if self.applied_whole {
            // otherwise whole molecules, turned on above, present the frame at the next upload
            // (which makes a measuring selection again)
            self.present();
            self.fit_box = fitted_box(self.positions());
            self.remake_measuring_selection();
        }
        self.request_redraw();
    }

    /// Fit every frame onto the frame shown over the atoms that the panel's expression matches
    /// there, as `--fit` with `--fit-frame` at that frame does (the frame as shown: molecules made
    /// whole and centred where they are); an empty expression turns the fit off.
    fn apply_fit(&mut self) {
        let text = self.state.fit_atoms.trim().to_string();
        self.keep_full_frame();
        let fit = if text.is_empty() {
            None
        } else {
            if let Err(e) = self.read_every_atom() {
                self.state.fit_error = Some(format!("cannot read every atom of the frame shown: {e}"));
                return;
            }
            let mut shown = self.frame.positions.clone();
            if let Some(cell) = self.frame.cell.filter(|_| self.applied_whole) {
                pbc::arrange(
                    &mut shown,
                    cell,
                    self.frame.cell_origin,
                    &self.molecules,
                    self.center.as_ref().map(Selection::atoms),
                );
            }
            let made = Selection::parse(&text, &self.topology, &shown, self.frame.cell).and_then(|s| {
                let fit = crate::fit::Fit::new(&shown, s.atoms())
                    .ok_or_else(|| format!("`{}` matches fewer than three atoms to fit on", s.text()))?;
                Ok(crate::fit::FitTo { atoms: s, frame: self.shown.unwrap_or(0), fit })
            });
            match made {
                Ok(f) => Some(f),
                Err(e) => {
                    self.state.fit_error = Some(e);
                    return;
                }
            }
        };
        self.state.fit_error = None;
        self.state.facts.fit = fit.as_ref().map(|f| (f.atoms.text().to_string(), f.frame));
        self.state.facts.fit_rmsd = None;
        self.options.fit = fit;
        self.stream.set_atoms(self.atoms_decoded());
        self.present();
        self.remake_measuring_selection();
        self.request_redraw();
    }

    /// Draw the atoms of `selection` alone (every atom where it matches them all), from the frame
    /// shown on.
    fn show_atoms(&mut self, selection: Selection) {
        if self.gfx.is_none() {
            return;
        }
        self.keep_full_frame();
        self.selection = (!selection.is_everything()).then_some(selection);
        self.stream.set_atoms(self.atoms_decoded());
        self.present();
        // colours and radii of the new atoms at the next upload
        self.applied_colors = None;
        self.applied_radii = None;
        self.state.facts.shown = self.selection.as_ref().map_or(self.topology.len(), Selection::len);
        self.fit_box = fitted_box(self.positions());
        self.request_redraw();
    }

    /// How many atoms of each frame the stream decodes: up to the end of the molecule of the last
    /// atom drawn (so that W can make it whole), every atom where none is left out or the
    /// selection is made again at every frame.
    fn atoms_decoded(&self) -> usize {
        let update = self.state.update_selection;
        let read = |s: &Selection| s.atoms_read(update, Some(&self.molecules));
        let atoms = self.selection.as_ref().map_or(usize::MAX, read).max(self.center.as_ref().map_or(0, read));
        atoms.max(self.options.fit.as_ref().map_or(0, |f| read(&f.atoms)))
    }

    /// Where the frame shown was decoded only in part ([`Viewer::atoms_decoded`]), read every
    /// atom of it now: before a new selection measures it, or one is made again at every frame.
    /// An error where that frame cannot be read whole (damaged after the atoms drawn).
    fn read_every_atom(&mut self) -> Result<(), String> {
        if self.frame.positions.len() >= self.topology.len() {
            return Ok(());
        }
        let Some(index) = self.shown else { return Ok(()) };
        self.stream.read_now(index, &mut self.frame)
    }

    /// Whether the renderer draws positions made from `frame` (molecules made whole, a selection)
    /// rather than the frame's own, which then moved to it.
    fn transformed(&self) -> bool {
        self.selection.is_some() || self.applied_whole || self.options.fit.is_some()
    }

    /// Before a change of what is drawn: where the frame's positions moved to the renderer, the
    /// frame takes a copy of them back (from then on it keeps every atom's, as the file gives them).
    fn keep_full_frame(&mut self) {
        if let Some(g) = &self.gfx
            && !self.transformed()
        {
            self.frame.positions.clear();
            self.frame.positions.extend_from_slice(g.renderer.positions());
        }
    }

    /// Hand the renderer what it draws of `frame`: its positions, with the molecules made whole
    /// where the panel asks (and the frame has a cell), then the selection's atoms. Where the panel
    /// asks for it, a selection that measures distances (`within`) is first made again at those
    /// positions (VMD's "update selection every frame"): the atoms it takes are drawn, their
    /// colours and radii with them, and the camera stays; no atom taken draws none. The expression,
    /// where it was made again.
    fn present(&mut self) -> Option<String> {
        let Viewer {
            gfx,
            options,
            shown: shown_index,
            frame,
            selection,
            whole_positions,
            shown_positions: shown,
            molecules,
            center,
            topology,
            state,
            applied_colors,
            applied_radii,
            applied_whole,
            ..
        } = self;
        let g = gfx.as_mut()?;
        let cell = frame.cell.filter(|_| *applied_whole).map(|c| (c, frame.cell_origin));
        let fit = options.fit.as_ref().map(|f| &f.fit);
        let mut again = None;
        match selection {
            Some(s) => {
                // the cell as the atoms lie in it: turned with them where they were fitted
                let mut turned = frame.cell;
                let all: &[[f32; 3]] = if cell.is_some() || fit.is_some() {
                    let motion =
                        arranged_and_fitted(whole_positions, &frame.positions, cell, molecules, center.as_ref(), fit);
                    turned = turned.map(|c| motion.map_or(c, |m| m.turned(c)));
                    if let Some(fit) = fit {
                        state.facts.fit_rmsd = fitted_rmsd(fit, whole_positions, *shown_index);
                    }
                    whole_positions
                } else {
                    &frame.positions
                };
                // (not on a frame decoded in part before the update was asked for: the update
                // reads that frame again whole)
                if state.update_selection
                    && s.moves()
                    && all.len() >= topology.len()
                    && let Ok(made) = s.at(topology, all, turned)
                {
                    again = Some(made.text().to_string());
                    if made.atoms() != s.atoms() {
                        state.facts.shown = made.len();
                        *s = made;
                        *applied_colors = None;
                        *applied_radii = None;
                    }
                }
                if s.atoms_read(false, None) > all.len() {
                    // a frame read in part, short of the atoms drawn: keep the positions drawn
                    log::warn!("frame of {} atoms, short of the {} atoms drawn: not drawn", all.len(), s.len());
                    return again;
                }
                s.gather(all, shown);
            }
            None => {
                arranged_and_fitted(shown, &frame.positions, cell, molecules, center.as_ref(), fit);
                if let Some(fit) = fit {
                    state.facts.fit_rmsd = fitted_rmsd(fit, shown, *shown_index);
                }
            }
        }
        g.renderer.swap_positions(shown);
        again
    }

    /// Every atom's positions as drawn (molecules made whole where they are, fitted), for `within`.
    fn all_positions_shown(&self) -> (std::borrow::Cow<'_, [[f32; 3]]>, Option<crate::io::Cell>) {
        let fit = self.options.fit.as_ref().map(|f| &f.fit);
        let cell = self.frame.cell.filter(|_| self.applied_whole).map(|c| (c, self.frame.cell_origin));
        match (&self.selection, &self.gfx) {
            _ if cell.is_none() && fit.is_none() => {
                return (std::borrow::Cow::Borrowed(&self.frame.positions), self.frame.cell);
            }
            // every atom drawn, as arranged: the renderer holds them (unfitted: the file's cell)
            (None, Some(g)) if fit.is_none() => {
                return (std::borrow::Cow::Borrowed(g.renderer.positions()), self.frame.cell);
            }
            _ => {}
        }
        // fitted: made again here, so that the cell is turned as the atoms were
        let mut shown = Vec::new();
        let motion =
            arranged_and_fitted(&mut shown, &self.frame.positions, cell, &self.molecules, self.center.as_ref(), fit);
        (std::borrow::Cow::Owned(shown), self.frame.cell.map(|c| motion.map_or(c, |m| m.turned(c))))
    }

    fn request_redraw(&self) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    /// Whether redraws should follow each other without waiting (scripted runs).
    fn continuous(&self) -> bool {
        // while playing, a scripted screenshot and the benchmark's playing phase redraw when a frame
        // is due or arrives, as playback does: redraws in between would only take the reader's time
        let still_screenshot = self.options.screenshot.is_some() && !self.state.playback.is_playing();
        still_screenshot || self.bench.is_some_and(|b| matches!(b.phase, BenchPhase::Warmup(_) | BenchPhase::Static(_)))
    }

    /// The positions of the frame shown (the renderer holds them once the window has one).
    fn positions(&self) -> &[[f32; 3]] {
        self.gfx.as_ref().map_or(&self.frame.positions, |g| g.renderer.positions())
    }

    /// Whether the frame playback wants is on screen, or cannot be read (playback then moves past
    /// it). Until it is, playback waits for it: a reader slower than the rate then sets the pace.
    /// Without the wait the wanted frame ran ahead of every decode, and a trajectory whose frames
    /// take longer to read than a period (a million atoms at 10 fps here) showed almost none.
    fn wanted_on_screen(&self) -> bool {
        let wanted = self.state.playback.current();
        self.shown == Some(wanted) || self.stream.has_failed(wanted)
    }

    /// When playback wants the next redraw: its next frame's due time, once the frame it wants now
    /// is on screen (until then the reader wakes the loop when that frame arrives).
    fn next_playback_wake(&self) -> Option<Instant> {
        self.state.playback.next_due().filter(|_| self.wanted_on_screen())
    }

    /// The frame the reader should deliver, and the direction to read ahead.
    fn request_wanted(&self) {
        let p = &self.state.playback;
        let wrap = p.is_playing() && p.mode() == PlayMode::Loop;
        self.stream.request(p.current(), p.direction() * p.effective_stride() as isize, wrap);
    }

    /// The last picked atom's centre (where the frame shown draws it: [`Self::refresh_picks`])
    /// becomes the target, the point the view turns about; the eye keeps its offset. Nothing
    /// without a pick.
    fn centre_on_last_pick(&mut self) {
        let Some(&(_, c)) = self.picks.last() else { return };
        let shift = DVec3::from_array(c.map(f64::from)) - self.camera.target;
        self.camera.target += shift;
        self.camera.eye += shift;
    }

    /// The atom drawn under the cursor, as the version shown draws it (v1's cubes, v2's discs, the
    /// spheres of v4 and best), read from the picking ids of the scene's image, and the point of
    /// its sphere there (its centre where the ray misses its sphere). None in v0, whose cubes all
    /// sit at the origin.
    fn pick_at_cursor(&self) -> Option<(usize, DVec3)> {
        let g = self.gfx.as_ref()?;
        let x = self.cursor.0 - f64::from(self.scene_left);
        if x < 0.0 || self.state.version == ShaderVersion::V0 {
            return None;
        }
        let pixel = (x as u32, self.cursor.1.max(0.0) as u32);
        let i = g.target.id_at(&g.gl, pixel.0, pixel.1)?.checked_sub(1)? as usize;
        let &centre = self.positions().get(i)?;
        let radius = self.radii.get(i).copied().unwrap_or(self.state.radius);
        Some((i, input::point_on_atom(&self.camera, centre, radius, pixel, self.scene_size())))
    }

    fn handle_key(&mut self, key: &Key) {
        let now = Instant::now();
        let p = &mut self.state.playback;
        match key {
            Key::Named(NamedKey::Space) => p.toggle(now),
            Key::Named(NamedKey::ArrowLeft) => p.step(-1),
            Key::Named(NamedKey::ArrowRight) => p.step(1),
            Key::Named(NamedKey::Home) => p.first(),
            Key::Named(NamedKey::End) => p.last(),
            Key::Named(NamedKey::F1) => self.state.show_help = !self.state.show_help,
            // Esc only closes what is open over the scene: the window closes with Ctrl+Q or its
            // close button, never by a key pressed to dismiss something (as VMD and PyMOL keep it)
            Key::Named(NamedKey::Escape) => self.state.show_help = false,
            Key::Character(c) => match c.as_str() {
                "0" | "1" | "2" | "3" | "4" | "5" => {
                    let k = usize::from(c.as_bytes().first().copied().unwrap_or(b'0') - b'0');
                    if let Some(&v) = ShaderVersion::all().get(k) {
                        self.state.version = v;
                    }
                }
                "c" | "C" | "d" | "D" | "w" | "W" | "o" | "O" => {
                    // a key refused says why on the status line, which needs a redraw
                    if !self.state.toggle_by_key(c) {
                        self.request_redraw();
                        return;
                    }
                }
                "r" | "R" => self.ask_fitted_view(),
                "f" | "F" => self.centre_on_last_pick(),
                "s" | "S" => self.save_screenshot_now(),
                "i" | "I" => self.pending_image = true,
                "h" | "H" => self.state.show_help = !self.state.show_help,
                "p" | "P" => self.state.show_panel = !self.state.show_panel,
                _ => return,
            },
            _ => return,
        }
        // a key that did something: a refusal the status line still tells of no longer holds
        self.state.acted();
        self.request_redraw();
    }

    fn save_screenshot_now(&mut self) {
        // Draw once more so the image is of a complete frame, then read the back buffer.
        self.pending_screenshot = Some(screenshot_path(unix_seconds(), "", |p| p.exists()));
    }
}

impl Viewer {
    /// Make the window, the GL context, egui and the renderer.
    fn create_gfx(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<Gfx> {
        let (w, h) = self.options.size;
        let attributes = Window::default_attributes()
            .with_title(window_title(&self.options.files))
            .with_inner_size(winit::dpi::PhysicalSize::new(w.max(1), h.max(1)));
        let template = ConfigTemplateBuilder::new().with_depth_size(24).with_alpha_size(8);
        let (window, config) = DisplayBuilder::new()
            .with_window_attributes(Some(attributes.clone()))
            .build(event_loop, template, |configs| {
                configs
                    .reduce(|a, b| if b.depth_size() > a.depth_size() && b.num_samples() == 0 { b } else { a })
                    .ok_or(())
                    .unwrap_or_else(|()| unreachable_config())
            })
            .map_err(|e| anyhow!("no OpenGL configuration for a window: {e}"))?;
        let display = config.display();
        let window = match window {
            Some(w) => w,
            None => glutin_winit::finalize_window(event_loop, attributes, &config)
                .map_err(|e| anyhow!("cannot create the window: {e}"))?,
        };
        let handle = window.window_handle().map_err(|e| anyhow!("no window handle: {e}"))?.as_raw();
        let core = ContextAttributesBuilder::new()
            .with_profile(GlProfile::Core)
            .with_context_api(ContextApi::OpenGl(Some(glutin::context::Version::new(3, 3))))
            .build(Some(handle));
        let any = ContextAttributesBuilder::new().build(Some(handle));
        let not_current =
            unsafe { display.create_context(&config, &core).or_else(|_| display.create_context(&config, &any)) }
                .map_err(|e| anyhow!("cannot create an OpenGL 3.3 context: {e}"))?;
        let surface_attributes =
            window.build_surface_attributes(Default::default()).map_err(|e| anyhow!("no window surface: {e}"))?;
        let surface = unsafe { display.create_window_surface(&config, &surface_attributes) }
            .map_err(|e| anyhow!("cannot create the window surface: {e}"))?;
        let context =
            not_current.make_current(&surface).map_err(|e| anyhow!("cannot make the context current: {e}"))?;
        // Vsync where the driver offers it; Xvfb's llvmpipe may not, which is fine.
        let _ = surface.set_swap_interval(&context, SwapInterval::Wait(NonZeroU32::MIN));
        let gl = unsafe { glow::Context::from_loader_function_cstr(|s| display.get_proc_address(s)) };
        let gl = Arc::new(gl);
        let egui = EguiLayer::new(event_loop, &gl).map_err(|e| anyhow!("cannot set up egui: {e}"))?;
        let repaint_proxy = egui::mutex::Mutex::new(self.proxy.clone());
        egui.ctx().set_request_repaint_callback(move |info| {
            let _ = repaint_proxy.lock().send_event(UserEvent::Repaint(info.delay));
        });
        let clip_control = ClipControl::load(&gl, |s| display.get_proc_address(s));
        let mut renderer =
            MoleculeRenderer::new(&gl, clip_control).map_err(|e| anyhow!("cannot build the shaders: {e}"))?;
        let target = RenderTarget::new(&gl, w.max(1), h.max(1), ColorFormat::Rgba8, DepthFormat::Float32)
            .map_err(|e| anyhow!("cannot make the scene's framebuffer: {e}"))?;
        if let Some(dir) = &self.options.shader_dir {
            self.state.shader_error = renderer.reload_shaders(&gl, Some(dir)).err();
            self.shader_stamp = shader_stamp(dir);
            self.next_shader_poll = Some(Instant::now() + SHADER_POLL);
        }
        renderer.set_positions(&self.frame.positions);
        Ok(Gfx { window, surface, context, gl, egui, renderer, target })
    }

    /// Upload what changed: the frame shown (centres only), colours and radii when their choice did.
    fn upload(&mut self) {
        if self.gfx.is_none() {
            return;
        }
        if self.applied_whole != self.state.whole {
            // molecules made whole (W, the panel), or as the file gives them again; before a new
            // frame is taken, which is then shown so at once (`--whole --fit` fitted the first
            // frame once as the file gives it, 22 Å from the frame fitted onto, then again)
            self.keep_full_frame();
            self.applied_whole = self.state.whole;
            if self.transformed() {
                self.present();
            } else if let Some(g) = &mut self.gfx {
                g.renderer.set_positions(&self.frame.positions);
            }
            self.fit_box = fitted_box(self.positions());
            if self.redraws > 0 {
                // W (or the panel) after the first image: the command line's `--whole` made the
                // selection as it asked (at its `--select-frame`)
                self.remake_measuring_selection();
            }
        }
        let wanted = self.state.playback.current();
        if self.fit_when_shown && self.stream.has_failed(wanted) {
            // the frame R waited for cannot be read: the frame on screen is fitted instead
            self.fit_when_shown = false;
            self.fit_view();
        }
        if self.shown != Some(wanted)
            && let Some(d) = self.stream.take_frame(wanted, &mut self.frame)
        {
            // the frame moves from the stream to the renderer without a copy, or what is drawn of
            // it is made from it; its old positions go back to the stream with the next take
            let mut again = None;
            self.shown = Some(wanted);
            self.shown_restarts = d.restarts;
            if self.transformed() {
                again = self.present();
            } else if let Some(g) = &mut self.gfx {
                g.renderer.swap_positions(&mut self.frame.positions);
            }
            if let Some(text) = again {
                log::debug!("selection `{text}` made again at frame {wanted}: {} atoms drawn", self.positions().len());
            }
            self.shown_count += 1;
            self.live_stats.decode_time = d.decode;
            self.state.facts.cell = self.frame.cell;
            self.state.facts.time = self.frame.time;
            self.cell = CellBox::of_frame(&self.frame);
            if std::mem::take(&mut self.fit_when_shown) {
                self.fit_view();
            }
        }
        if self.applied_update != self.state.update_selection {
            // "update every frame" turned on while paused: the selection is made again at once
            if self.state.update_selection
                && self.selection.is_some()
                && let Err(e) = self.read_every_atom()
            {
                // `within` cannot measure a frame it cannot read whole: the selection stays
                self.state.update_selection = false;
                self.state.status = format!("cannot make the selection again: {e}");
            }
            self.applied_update = self.state.update_selection;
            self.stream.set_atoms(self.atoms_decoded());
            if self.selection.is_some() {
                self.present();
            }
        }
        self.refresh_picks();
        let Some(g) = &mut self.gfx else { return };
        if self.applied_colors != Some(self.state.color_mode) {
            // coloured as a whole, so that a residue or type keeps its colour in any selection
            // (the spectrum spans the atoms drawn)
            let mode = self.state.color_mode;
            let colours = match &self.selection {
                Some(s) => {
                    let drawn = || std::borrow::Cow::Owned(s.topology(&self.topology));
                    appearance::colours_drawn(&self.topology, mode, drawn, |all| s.gathered(all))
                }
                None => appearance::colours(&self.topology, mode),
            };
            g.renderer.set_colors(&colours);
            self.applied_colors = Some(self.state.color_mode);
        }
        let radii_choice = (self.state.radius_mode, self.state.radius);
        if self.applied_radii != Some(radii_choice) {
            match self.state.radius_mode {
                RadiusMode::Fixed => {
                    g.renderer.set_radius(self.state.radius);
                    self.radii.clear();
                }
                RadiusMode::VanDerWaals => {
                    self.radii = appearance::radii(&self.topology, RadiusMode::VanDerWaals, self.state.radius);
                    if let Some(s) = &self.selection {
                        self.radii = s.gathered(&self.radii);
                    }
                    g.renderer.set_radii(&self.radii);
                }
            }
            self.applied_radii = Some(radii_choice);
        }
    }

    /// The picked atoms where the frame shown draws them (they follow the trajectory and whole
    /// molecules, as VMD's labels do), and their distance and angle measured again there. An atom
    /// no longer drawn keeps the position it had.
    fn refresh_picks(&mut self) {
        let Some(g) = &self.gfx else { return };
        let drawn = g.renderer.positions();
        let mut moved = false;
        for (atom, p) in &mut self.picks {
            let k = match &self.selection {
                Some(s) => u32::try_from(*atom).ok().and_then(|a| s.atoms().binary_search(&a).ok()),
                None => Some(*atom),
            };
            if let Some(&q) = k.and_then(|k| drawn.get(k))
                && q != *p
            {
                *p = q;
                moved = true;
            }
        }
        if moved {
            // the panel names the last pick where it is now, as the marks and measurements show it
            if let Some(&(atom, p)) = self.picks.last() {
                let line = panel::describe_atom(&self.topology, atom, p);
                log::debug!("picked {} at frame {}", line.replace('\n', " "), self.shown.unwrap_or(0));
                self.state.picked = Some(line);
            }
            self.state.measured = panel::measurements(&self.picks);
            for m in &self.state.measured {
                log::debug!("{m} at frame {}", self.shown.unwrap_or(0));
            }
        }
    }

    /// Where the picked atoms' centres land over the scene, in egui's points (oldest first;
    /// `None` behind the eye).
    fn pick_marks(&self, scene: (u32, u32), pixels_per_point: f32) -> Vec<Option<panel::PickMark>> {
        if self.state.version == ShaderVersion::V0 {
            // v0 draws every atom at the origin: a mark at an atom's centre would mark nothing drawn
            return Vec::new();
        }
        let ppp = f64::from(pixels_per_point.max(1e-3));
        self.picks
            .iter()
            .map(|&(_, p)| {
                let position = DVec3::from_array(p.map(f64::from));
                let [x, y] = self.camera.project(position, scene.0, scene.1)?;
                let at = egui::pos2(((x + f64::from(self.scene_left)) / ppp) as f32, (y / ppp) as f32);
                Some(panel::PickMark { at, position })
            })
            .collect()
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let started = Instant::now();
        let on_screen = self.wanted_on_screen();
        if let Some(b) = &mut self.bench {
            bench_before_redraw(b, &mut self.state, started, self.shown_count, on_screen);
        }
        // (not before the first image is fitted: the window opens fitted to the frame it starts
        // at, and a frame played to meanwhile was fitted instead)
        if on_screen && self.fitted_to_scene {
            self.state.playback.tick(started);
        }
        self.request_wanted();
        self.upload();
        if let Some((e, frame)) = self.stream.take_error_of_frame() {
            if frame.is_none_or(|i| self.logged_read_errors.insert(i)) {
                log::warn!("{e}");
            }
            self.read_error_of = frame.map(|i| (i, false));
            self.state.status = match frame {
                Some(i) => format!("{READ_ERROR}frame {i}: {e}"),
                None => format!("{READ_ERROR}{e}"),
            };
        }
        if let Some(n) = self.stream.take_notice() {
            log::info!("{n}");
            self.state.status = n;
        }
        // a frame that cannot be read: the panel says so, and which frame the image still shows
        let wanted = self.state.playback.current();
        // a followed file written again shows nothing new yet: the image is still its last frame
        self.state.facts.frame_shown = self.shown.or(self.state.facts.frame_shown);
        self.state.facts.unreadable =
            self.stream.failure(wanted).filter(|_| self.shown != Some(wanted)).map(|why| (wanted, why));
        // a frame's read error is news of that frame: once playback has been there and shows
        // another frame, the line no longer stands for what the image shows (damage found while
        // following, of no one frame, stays)
        if let Some((failed, been_there)) = &mut self.read_error_of {
            if wanted == *failed {
                *been_there = true;
            } else if *been_there && self.shown == Some(wanted) {
                self.read_error_of = None;
                if self.state.status.starts_with(READ_ERROR) {
                    self.state.status.clear();
                }
            }
        }
        let Some(g) = &mut self.gfx else { return };
        let (w, h): (u32, u32) = g.window.inner_size().into();
        if w == 0 || h == 0 {
            return; // minimised: nothing to draw into
        }
        let mut actions = panel::PanelActions::default();
        let ppp = g.egui.ctx().pixels_per_point();
        let marks = self.pick_marks(self.scene_size(), ppp);
        let scene = egui::Rect::from_min_max(
            egui::pos2(self.scene_left as f32 / ppp, 0.0),
            egui::pos2(w as f32 / ppp, h as f32 / ppp),
        );
        // a screenshot (S) taken this redraw holds no news over the scene (the last one's
        // "saved …"): what a user hides the panel for is a clean image
        let screenshot_now = self.pending_screenshot.is_some();
        let Some(g) = &mut self.gfx else { return };
        let state = &mut self.state;
        g.egui.run(&g.window, |ui| {
            if state.show_panel {
                actions = panel::show_side_panel(ui, state, started);
            }
            panel::show_pick_marks(ui.ctx(), scene, &marks, state.background);
            panel::show_help(ui.ctx(), state, scene);
            if !screenshot_now {
                panel::show_status_over_scene(ui.ctx(), state, scene, Instant::now());
            }
        });
        let ppp = f64::from(g.egui.ctx().pixels_per_point());
        let panel_px = (f64::from(actions.panel_right) * ppp).round().clamp(0.0, f64::from(w.saturating_sub(1)));
        if self.scene_left != panel_px as u32 {
            self.scene_left = panel_px as u32;
            // the marks and the words over the scene were laid out for the old edge: once more
            // (a resize gives the panel its width back in this run, and nothing else may come)
            g.window.request_redraw();
            if !self.fitted_to_scene {
                self.fit_view();
                // the view the command line gave, in place of the fitted one's parts (once: R
                // fits again)
                match self.options.view.applied_to(self.camera) {
                    Ok(camera) => self.camera = camera,
                    Err(e) => {
                        log::warn!("{e}: the fitted view instead");
                        self.state.status = format!("{e}: the fitted view instead");
                    }
                }
            }
        }
        self.fitted_to_scene = true;
        if actions.reload_shaders {
            self.reload_shaders();
        }
        if actions.fit_view {
            self.ask_fitted_view();
        }
        if actions.screenshot {
            self.save_screenshot_now();
        }
        self.pending_image |= actions.image;
        if actions.apply_selection {
            self.apply_selection();
        }
        if actions.apply_fit {
            self.apply_fit();
        }
        if actions.apply_center {
            self.apply_center();
        }
        if actions.clear_picks {
            self.picks.clear();
            self.state.picked = None;
            self.state.measured.clear();
            self.request_redraw();
        }
        if actions.open {
            let files = typed_files(&self.state.open);
            if files.len() > 2 {
                let e = anyhow::anyhow!(
                    "give at most two files: a topology and a trajectory (a path with a space goes in quotes: \
                     \"my dir/conf.gro\")"
                );
                self.refuse_open(&e);
            } else {
                self.open(&files);
            }
        }
        let shown_to_panel = self.shown;
        self.upload();
        if self.shown != shown_to_panel {
            // a frame that came in after the panel was laid out (the last one of a film that
            // plays once, say): the panel shows its time at the next redraw, not a frame late
            self.request_redraw();
        }
        let Some(g) = &mut self.gfx else { return };
        // the panel, the O key and --ortho set the projection; the camera follows it here, once
        if self.camera.is_orthographic() != self.state.orthographic {
            let fov = self.options.view.fov.unwrap_or(crate::camera::DEFAULT_FOV_Y_DEG);
            self.camera = self.camera.toggled_projection_with(fov);
        }
        let scene_w = w.saturating_sub(self.scene_left).max(1);
        let mut params = DrawParams::new(self.camera, scene_w, h, self.state.version);
        params.background = Some(self.state.background);
        params.light = self.state.light;
        params.cell = self.cell.filter(|_| self.state.show_cell);
        // over the box the view was fitted to, not each frame's: the cue holds still while playing
        let strength = if self.state.depth_cue { self.state.depth_cue_strength } else { 0.0 };
        g.renderer.set_depth_cue(strength, Some(self.fit_box));
        crate::render::target::reset_after_ui(&g.gl);
        if self.bench.is_some_and(|b| matches!(b.phase, BenchPhase::Static(_))) {
            g.renderer.redraw_next(); // the benchmark times a full static frame
        }
        // the scene is drawn again only when something it shows changed: a redraw for the panel
        // alone (hover, a slider, the help) reuses the target's image
        let drawn = g.target.resize(&g.gl, scene_w, h).and_then(|()| g.renderer.draw_if_changed(&g.gl, &params));
        let scene_drawn = match drawn {
            Ok(d) => d,
            Err(e) => {
                self.state.status = format!("draw error: {e}");
                false
            }
        };
        if std::mem::take(&mut self.pending_image) {
            // the scene alone at the panel's size, and the command that draws it again
            let [width, height] = self.state.image_size;
            let path = screenshot_path(unix_seconds(), &format!("-{width}x{height}"), |p| p.exists());
            let update = self.state.update_selection;
            let whole = self.applied_whole && self.frame.cell.is_some();
            let command = RenderCommand {
                files: &self.render_files,
                frame: self.shown.unwrap_or(0),
                size: (width, height),
                camera: params.camera,
                version: params.version,
                radius_mode: self.state.radius_mode,
                radius: self.state.radius,
                color: self.state.color_mode,
                light: params.light,
                background: self.state.background,
                cell: params.cell.is_some(),
                // only best draws the depth cue: the image of another version has none to say
                depth_cue: (self.state.depth_cue && params.version == ShaderVersion::Best)
                    .then_some(self.state.depth_cue_strength),
                depth_cue_range: g.renderer.depth_cue(&params).map(|c| (c.start, c.end)),
                fit: self.options.fit.as_ref().map(|f| (f.atoms.text(), f.frame)),
                selection: self.selection.as_ref().map(Selection::text),
                selection_frame: self.selection.as_ref().filter(|s| s.moves() && !update).map(|_| self.selection_frame),
                update_selection: update,
                whole,
                center: self.center.as_ref().filter(|_| whole).map(Selection::text),
                output: &path,
                antialias: self.state.image_antialias.clamp(1, 8),
            };
            // the film of every frame playback steps through, in the same view
            let frames = self.state.playback.frame_count();
            let film = film_of(frames, self.state.playback.stride());
            self.state.status = save_image(g, &params, &command, film, self.state.playback.mode());
        }
        // the scene's image covers the window right of the panel, and egui's layer the panel's
        // strip (put back from its copy, or cleared and painted whole): nothing is cleared here
        g.target.blit_color_to_window_at(&g.gl, self.scene_left, 0);
        g.egui.paint(&g.window, self.scene_left, self.state.background);
        self.redraws += 1;
        self.drawn_frames += 1;
        if self.redraws == 1 {
            // `--play` counts its periods from the first frame on screen, not from the start
            self.state.playback.restart_clock(Instant::now());
        }
        // screenshots read the back buffer before it is swapped
        let scripted = self.options.screenshot.clone().filter(|_| self.drawn_frames > self.options.after_frames);
        if let Some(path) = self.pending_screenshot.take() {
            self.state.status = match save_png(&g.gl, w, h, &path) {
                Ok(()) => format!("saved {}", path.display()),
                Err(e) => format!("screenshot failed: {e:#}"),
            };
        }
        if scripted.is_some()
            && !self.state.playback.is_playing()
            && let Some((frame, why)) = self.state.facts.unreadable.clone()
        {
            // a screenshot of a frame that cannot be read is an error, not a wait without end
            // (playing, the playback moves past it: the frame shown before it is drawn)
            self.fail(event_loop, anyhow::anyhow!("frame {frame} cannot be read: {why}"));
            return;
        }
        if let Some(path) = &scripted
            && (self.shown == Some(self.state.playback.current())
                || self.state.playback.is_playing()
                // a followed trajectory with no frame yet: its topology's frame, as the window shows
                || self.state.playback.frame_count() == 0)
        {
            let result = save_png(&g.gl, w, h, path);
            if let Err(e) = result {
                self.fail(event_loop, e);
            } else {
                event_loop.exit();
            }
            return;
        }
        if let Err(e) = g.surface.swap_buffers(&g.context) {
            log::warn!("swap failed: {e}");
        }
        let s = g.renderer.stats();
        self.fps_avg = averaged_rate(self.fps_avg, self.last_redraw, started);
        self.last_redraw = Some(started);
        let stats = &mut self.live_stats;
        stats.fps = self.fps_avg;
        stats.frame_time = started.elapsed();
        stats.redrawn_at = Some(started);
        if scene_drawn {
            // the scene's own rate: a redraw for the panel alone only copies the last image
            self.scene_fps_avg = averaged_rate(self.scene_fps_avg, self.last_scene_draw, started);
            self.last_scene_draw = Some(started);
            stats.scene_fps = self.scene_fps_avg;
            stats.scene_time = stats.frame_time;
            stats.scene_drawn_at = Some(started);
            stats.bytes_per_frame = s.bytes_last_frame;
        }
        stats.atoms_drawn = s.atoms;
        stats.skipped = self.state.playback.skipped();
        // the figures on the panel change at most every STATS_HELD: a redraw that changes nothing
        // else on it (an orbit, a zoom) then paints the same panel, which is kept (`EguiLayer`)
        if self.state.stats.redrawn_at.is_none_or(|t| started.saturating_duration_since(t) >= STATS_HELD) {
            self.state.stats = *stats;
        }
        if let Some(b) = &mut self.bench {
            let arming = b.phase == BenchPhase::Idle && b.redraws_start != u64::MAX;
            if bench_after_redraw(b, started) {
                event_loop.exit();
            }
            if arming {
                self.idle_start_redraws = self.redraws;
            }
            if matches!(b.phase, BenchPhase::Playing) && self.shown == Some(self.state.playback.current()) {
                // on to the next frame (a frame still being read wakes the loop when it is)
                self.request_redraw();
            }
        }
    }

    fn reload_shaders(&mut self) {
        let (Some(g), Some(dir)) = (&mut self.gfx, &self.options.shader_dir) else { return };
        self.state.shader_error = g.renderer.reload_shaders(&g.gl, Some(dir)).err();
        self.state.status = match &self.state.shader_error {
            None => "shaders reloaded".into(),
            Some(_) => "shader reload failed; the last good program keeps drawing".into(),
        };
        self.shader_stamp = shader_stamp(dir);
    }

    /// Periodic work (shader folder, follow) and the control flow until the next thing is due.
    fn schedule(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        if let (Some(t), Some(dir)) = (self.next_shader_poll, self.options.shader_dir.clone())
            && now >= t
        {
            if shader_stamp(&dir) != self.shader_stamp {
                self.reload_shaders();
                self.request_redraw();
            }
            self.next_shader_poll = Some(now + SHADER_POLL);
        }
        self.stream.set_following(self.state.follow);
        if self.state.follow {
            let t = *self.next_refresh.get_or_insert(now + FOLLOW_POLL);
            if now >= t {
                self.stream.refresh();
                self.next_refresh = Some(now + FOLLOW_POLL);
                // what the readers said as the file was opened of its last frame (cut) may be a
                // frame still being written: from here the stream tells of what is damage, as it
                // follows (what they said of the rest stays)
                if crate::io::drop_cut_tail_warnings(&mut self.state.facts.warnings) {
                    self.request_redraw();
                }
            }
        } else {
            self.next_refresh = None;
        }
        if self.continuous() {
            self.request_redraw();
            event_loop.set_control_flow(ControlFlow::Poll);
            return;
        }
        let mut wake: Option<Instant> = None;
        let mut consider = |t: Option<Instant>| {
            if let Some(t) = t {
                wake = Some(wake.map_or(t, |w| w.min(t)));
            }
        };
        consider(self.next_playback_wake());
        consider(self.egui_repaint_at);
        consider(self.next_shader_poll);
        consider(self.next_refresh);
        if let Some(b) = &self.bench {
            consider(Some(b.phase_start + b.script.idle));
        }
        event_loop.set_control_flow(match wake {
            Some(t) => ControlFlow::WaitUntil(t),
            None => ControlFlow::Wait,
        });
    }
}

fn unreachable_config() -> glutin::config::Config {
    // glutin-winit never calls the picker with no configurations; it reports an error instead.
    panic!("glutin offered no OpenGL configuration")
}

impl ApplicationHandler<UserEvent> for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.create_gfx(event_loop) {
            Ok(g) => {
                self.gfx = Some(g);
                // `--select` takes the panel's way, so that the fitted view frames its atoms
                if let Some(s) = self.options.selection.take() {
                    self.show_atoms(s);
                }
                self.fit_view();
                self.request_redraw();
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if matches!(event, WindowEvent::RedrawRequested) {
            // not handed to egui: it answers every redraw with a request for another
            self.redraw(event_loop);
            return;
        }
        let Some(g) = &mut self.gfx else { return };
        let response = g.egui.on_window_event(&g.window, &event);
        if response.repaint {
            g.window.request_redraw();
        }
        let ctx = g.egui.ctx().clone();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let (Some(w), Some(h)) = (NonZeroU32::new(size.width), NonZeroU32::new(size.height)) {
                    g.surface.resize(&g.context, w, h);
                    g.window.request_redraw();
                }
            }
            WindowEvent::ScaleFactorChanged { .. } => g.window.request_redraw(),
            WindowEvent::CursorMoved { position, .. } => {
                let (dx, dy) = (position.x - self.cursor.0, position.y - self.cursor.1);
                self.cursor = (position.x, position.y);
                let h = g.window.inner_size().height;
                if self.drag.is_some() {
                    // the view the user turns or moves is no longer one R waits to fit
                    self.fit_when_shown = false;
                }
                match self.drag {
                    Some(MouseButton::Left) => input::orbit_drag(&mut self.camera, dx, dy),
                    Some(MouseButton::Right | MouseButton::Middle) => input::pan_drag(&mut self.camera, dx, dy, h),
                    _ => return,
                }
                g.window.request_redraw();
            }
            WindowEvent::MouseInput { state, button, .. } => match state {
                ElementState::Pressed if over_scene(self.cursor, self.scene_left, &ctx) => {
                    self.drag = Some(button);
                    let double = button == MouseButton::Left && self.double_click.click(Instant::now(), self.cursor);
                    if double && self.state.version == ShaderVersion::V0 {
                        // on the panel too: its picked atom is still the last one, from a later stage
                        let said = "v0 draws every atom's cube at the origin: picks need v1 or later";
                        println!("{said}");
                        self.state.refuse(said.to_string());
                        g.window.request_redraw();
                    }
                    if double
                        && let Some((i, _)) = self.pick_at_cursor()
                        && let Some(&c) = self.positions().get(i)
                    {
                        // the view stays where it is, as VMD's and PyMOL's picks leave it, so that
                        // the next atom is where it was seen (F centres on the last pick)
                        let atom = self.selection.as_ref().and_then(|s| s.atoms().get(i)).map_or(i, |&a| a as usize);
                        let picked = panel::describe_atom(&self.topology, atom, c);
                        // on the terminal too, as VMD prints a picked atom
                        println!("picked {}", picked.replace('\n', " "));
                        self.state.picked = Some(picked);
                        self.state.acted();
                        // the last three picks, for their distance and angle (the same atom picked
                        // again is one pick: a distance of 0 and an angle of NaN measure nothing)
                        if self.picks.last().is_some_and(|&(last, _)| last == atom) {
                            self.picks.pop();
                        }
                        self.picks.push((atom, c));
                        let old = self.picks.len().saturating_sub(3);
                        self.picks.drain(..old);
                        self.state.measured = panel::measurements(&self.picks);
                        for m in &self.state.measured {
                            println!("{m}");
                        }
                        self.request_redraw();
                    }
                }
                ElementState::Released => {
                    self.drag = None;
                    if ctx.egui_is_using_pointer() {
                        // the release that ends a drag of the panel's (its edge, a slider) is taken
                        // in a pass of its own, where the pointer was let go: egui ends a drag at
                        // its pass's last pointer position, and a move that comes with the release
                        // in one batch of events would otherwise carry the panel's edge along
                        self.redraw(event_loop);
                    }
                }
                ElementState::Pressed => {}
            },
            WindowEvent::MouseWheel { delta, .. } if over_scene(self.cursor, self.scene_left, &ctx) => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                log::debug!("wheel {delta:?}: {lines} lines");
                self.fit_when_shown = false;
                let toward = self.pick_at_cursor().map_or(self.camera.target, |(_, p)| p);
                input::wheel_zoom(&mut self.camera, lines, toward);
                self.request_redraw();
            }
            WindowEvent::ModifiersChanged(m) => self.ctrl = m.state().control_key(),
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && self.ctrl
                    && event.physical_key == PhysicalKey::Code(KeyCode::KeyQ) =>
            {
                event_loop.exit();
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && self.ctrl
                    && event.physical_key == PhysicalKey::Code(KeyCode::KeyO) =>
            {
                // Ctrl+O: the keyboard to the panel's field of files to open
                self.state.focus_open = true;
                self.state.show_panel = true;
                g.window.request_redraw();
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed && !response.consumed && !ctx.egui_wants_keyboard_input() =>
            {
                // a held key repeats: the frame steps scrub on, every other key acts once (held,
                // S saved 21 screenshots in 2 s, and O flipped the projection back and forth)
                let steps = matches!(event.logical_key, Key::Named(NamedKey::ArrowLeft | NamedKey::ArrowRight));
                if !event.repeat || steps {
                    self.handle_key(&event.logical_key);
                }
            }
            WindowEvent::DroppedFile(path) => self.open_dropped(path),
            _ => {}
        }
    }

    fn user_event(&mut self, _event_loop: &ActiveEventLoop, event: UserEvent) {
        match event {
            UserEvent::Stream => {
                let restarts = self.stream.restarts();
                if restarts != self.stream_restarts {
                    // the file was written again: the frame on screen is another file's, unless
                    // a redraw took one of the new file's before this event came (its slot is
                    // then taken: forgetting it left the playback waiting for a frame the stream
                    // would not read again)
                    self.stream_restarts = restarts;
                    if self.shown_restarts != restarts {
                        self.shown = None;
                    }
                    // its frames are new: a damaged one is news again, once
                    self.logged_read_errors.clear();
                    self.request_redraw();
                }
                let n = self.stream.frame_count();
                if n != self.state.playback.frame_count() {
                    self.state.playback.set_frame_count(n);
                    self.request_redraw();
                }
                let wanted = self.state.playback.current();
                if self.shown != Some(wanted) && self.stream.has_frame(wanted) {
                    self.request_redraw();
                }
                // a read error or a notice (damage appended to a followed file, its restart) shows
                // at once, not at the next move of the mouse
                if self.stream.has_news() {
                    self.request_redraw();
                }
            }
            UserEvent::Repaint(delay) => {
                if delay.is_zero() {
                    self.request_redraw();
                } else {
                    self.egui_repaint_at = Instant::now().checked_add(delay);
                }
            }
        }
    }

    fn new_events(&mut self, event_loop: &ActiveEventLoop, cause: winit::event::StartCause) {
        if let winit::event::StartCause::ResumeTimeReached { .. } = cause {
            let now = Instant::now();
            let due = |t: Option<Instant>| t.is_some_and(|t| t <= now);
            if due(self.next_playback_wake()) || due(self.egui_repaint_at) {
                self.egui_repaint_at = None;
                self.request_redraw();
            }
            let redraws = self.redraws;
            if let Some(b) = &mut self.bench
                && bench_idle_done(b, now, redraws, self.idle_start_redraws)
            {
                event_loop.exit();
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.schedule(event_loop);
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(g) = self.gfx.take() {
            g.egui.destroy();
            g.renderer.destroy(&g.gl);
            g.target.destroy(&g.gl);
        }
    }
}

/// Longest playing phase of the benchmark script (a reader that fails ends it early).
const BENCH_PLAYING_LIMIT: Duration = Duration::from_secs(120);

/// Advance the benchmark script before a redraw (`on_screen`: the frame playback wants is shown).
fn bench_before_redraw(b: &mut BenchState, state: &mut PanelState, now: Instant, shown: u64, on_screen: bool) {
    match b.phase {
        BenchPhase::Warmup(0) => {
            b.phase = BenchPhase::Static(b.script.frames);
            b.phase_start = now;
            state.playback.pause();
        }
        BenchPhase::Static(0) => {
            b.figures.static_frame = now.duration_since(b.phase_start).as_secs_f64() / f64::from(b.script.frames);
            b.phase = BenchPhase::Playing;
            b.phase_start = now;
            b.shown_start = shown;
            b.playing_redraws = 0;
        }
        BenchPhase::Playing => {
            let played = shown - b.shown_start;
            let single = state.playback.frame_count() < 2; // nothing to play
            if single || played >= u64::from(b.script.frames) || now.duration_since(b.phase_start) > BENCH_PLAYING_LIMIT
            {
                b.figures.playing_frame = now.duration_since(b.phase_start).as_secs_f64() / played.max(1) as f64;
                b.figures.playing_shown = played;
                b.figures.playing_redraws = b.playing_redraws;
                b.phase = BenchPhase::Idle;
                b.phase_start = now;
                b.redraws_start = 0;
            } else if on_screen {
                // every frame in turn, each as soon as the last is on screen
                let p = &mut state.playback;
                p.seek((p.current() + 1) % p.frame_count().max(1));
            }
        }
        BenchPhase::Idle => {}
        _ => {}
    }
}

/// Count a redraw of the benchmark script; true when the script is done.
fn bench_after_redraw(b: &mut BenchState, now: Instant) -> bool {
    match &mut b.phase {
        BenchPhase::Warmup(n) | BenchPhase::Static(n) => {
            *n = n.saturating_sub(1);
            false
        }
        BenchPhase::Playing => {
            b.playing_redraws += 1;
            false
        }
        BenchPhase::Idle => {
            if b.redraws_start == u64::MAX {
                return false;
            }
            // the idle clock starts once the paused frame is on screen
            b.phase_start = Instant::now().max(now);
            b.cpu_start = process_cpu_seconds();
            b.redraws_start = u64::MAX;
            false
        }
    }
}

/// End the benchmark's idle phase when its time is up: true when the script is done.
fn bench_idle_done(b: &mut BenchState, now: Instant, redraws: u64, idle_start_redraws: u64) -> bool {
    if b.phase != BenchPhase::Idle || b.redraws_start != u64::MAX {
        return false;
    }
    let wall = now.duration_since(b.phase_start);
    if wall < b.script.idle {
        return false;
    }
    b.figures.idle_cpu = process_cpu_seconds() - b.cpu_start;
    b.figures.idle_wall = wall.as_secs_f64();
    b.figures.idle_redraws = redraws - idle_start_redraws;
    true
}

/// CPU seconds (user + system) this process has used, from `/proc/self/stat` (what `getrusage`
/// reports for RUSAGE_SELF, at clock-tick resolution); 0 where it cannot be read.
pub fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    // fields after the command name, which is in parentheses and may contain spaces
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { return 0.0 };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the whole line: 12 and 13 after the name
    let ticks = |k: usize| fields.get(k).and_then(|f| f.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// Modification times of every version's shader files under `dir`.
fn shader_stamp(dir: &Path) -> Vec<Option<SystemTime>> {
    crate::render::shaders::shader_folders()
        .into_iter()
        .flat_map(|name| ["VertexShader.vert", "FragmentShader.frag"].map(|f| dir.join(name).join(f)))
        .map(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok())
        .collect()
}

/// Save the window's back buffer (`w`×`h`) as a PNG ([`crate::render::write_png`]: written whole
/// or not at all).
fn save_png(gl: &glow::Context, w: u32, h: u32, path: &Path) -> anyhow::Result<()> {
    crate::render::write_png(path, w, h, &crate::render::target::read_window_rgba(gl, w, h))
}

/// A rate (per second) averaged over the intervals between events: `average` after one more event at
/// `now`, the last at `last`. An interval longer than [`LONGEST_AVERAGED_INTERVAL`] is no rate (the
/// viewer sleeps while nothing changes; that pause is not a slow frame), and the rate before it is
/// forgotten: 0, until the next interval sets it again.
fn averaged_rate(average: f64, last: Option<Instant>, now: Instant) -> f64 {
    let Some(last) = last else { return average };
    let dt = now.duration_since(last).as_secs_f64();
    if dt > LONGEST_AVERAGED_INTERVAL {
        return 0.0;
    }
    if dt <= 0.0 {
        return average;
    }
    let inst = 1.0 / dt;
    if average == 0.0 { inst } else { 0.9 * average + 0.1 * inst }
}

/// The window's title: the trajectory shown (the last of `files`).
fn window_title(files: &[PathBuf]) -> String {
    match files.last() {
        Some(f) => format!("atomcast — {}", f.display()),
        None => "atomcast".to_string(),
    }
}

/// Seconds since 1970, as screenshots are named (0 on a clock set before it).
fn unix_seconds() -> u64 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// The files typed into the panel's field, split as a shell splits them (a path with a space is
/// written in quotes); where the whole text, unquoted, names a file, that file alone.
fn typed_files(typed: &str) -> Vec<PathBuf> {
    let whole = Path::new(typed.trim());
    if whole.is_file() {
        // (a quote in it, as in `Bob's run/conf.gro`, would otherwise run to the end of the line)
        return vec![whole.to_path_buf()];
    }
    figure::shell_words(typed).into_iter().map(PathBuf::from).collect()
}

/// The files as one line, separated by spaces, each quoted as a shell would need it (the panel's
/// field of files to open, which reads them back as a shell splits them).
fn files_line(files: &[PathBuf]) -> String {
    files.iter().map(|f| figure::shell_quoted(&f.display().to_string())).collect::<Vec<_>>().join(" ")
}

/// Where S saves: `atomcast-<unix seconds><suffix>.png` in the working folder (I's suffix is the
/// image's size, `-1920x1080`), or, where that file is `taken` (a second one within the same
/// second), the first free of `atomcast-<seconds><suffix>-2.png`, `-3`, … (after 999 taken names,
/// the last is written over).
fn screenshot_path(stamp: u64, suffix: &str, taken: impl Fn(&Path) -> bool) -> PathBuf {
    let mut path = PathBuf::from(format!("atomcast-{stamp}{suffix}.png"));
    for k in 2..1000 {
        if !taken(&path) {
            break;
        }
        path = PathBuf::from(format!("atomcast-{stamp}{suffix}-{k}.png"));
    }
    path
}

/// Into `shown`, `positions` as the window draws them: the molecules made whole in `cell` (where
/// there is one) around `center`'s atoms, then fitted; the fit's motion, where it moved them.
fn arranged_and_fitted(
    shown: &mut Vec<[f32; 3]>,
    positions: &[[f32; 3]],
    cell: Option<(crate::io::Cell, [f32; 3])>,
    molecules: &pbc::Molecules,
    center: Option<&Selection>,
    fit: Option<&crate::fit::Fit>,
) -> Option<crate::fit::Motion> {
    shown.clear();
    shown.extend_from_slice(positions);
    if let Some((cell, origin)) = cell {
        pbc::arrange(shown, cell, origin, molecules, center.map(Selection::atoms));
    }
    fit.and_then(|fit| fit.apply(shown))
}

/// The RMSD of the fitted atoms in `positions` (a frame as fitted) from the frame fitted onto,
/// logged (`debug`) with the frame's index, as VMD's RMSD trajectory tool lists it frame by frame.
fn fitted_rmsd(fit: &crate::fit::Fit, positions: &[[f32; 3]], frame: Option<usize>) -> Option<f64> {
    let r = fit.rmsd(positions)?;
    log::debug!("fitted RMSD {r:.4} Å at frame {}", frame.unwrap_or(0));
    Some(r)
}

/// Draw the scene alone with `params` (the window's view) at `command`'s size into a target of its
/// own (drawn `command.antialias` times larger and averaged down, as `atomcast render` does), write
/// it to `command`'s output, and print the command that draws it again, the one that draws `film`
/// (its frames, as `--frames` takes them) in the same view, and what they cannot say; the panel's
/// status line.
fn save_image(
    g: &mut Gfx,
    params: &DrawParams,
    command: &RenderCommand,
    film: Option<(usize, usize, usize)>,
    mode: PlayMode,
) -> String {
    let ((width, height), n) = (command.size, command.antialias.max(1));
    let path = command.output;
    let drawn = DrawParams { width, height, ..*params }.supersampled(n);
    if drawn.width > panel::MAX_IMAGE_SIDE || drawn.height > panel::MAX_IMAGE_SIDE {
        let most = panel::MAX_IMAGE_SIDE;
        return format!("image of {width}×{height} with antialiasing {n} is too large: at most {most} a side drawn");
    }
    let saved = g
        .renderer
        .draw_image(&g.gl, &drawn)
        .map_err(anyhow::Error::msg)
        .map(|rgba| if n > 1 { crate::render::downsample(&rgba, drawn.width, drawn.height, n) } else { rgba })
        .and_then(|rgba| crate::render::write_png(path, width, height, &rgba));
    match saved {
        Ok(()) => {
            println!("image {} ({width}×{height}), drawn again by: {}", path.display(), command.line());
            if let Some(frames) = film {
                let stem = path.file_stem().map_or_else(|| "atomcast".into(), |s| s.to_string_lossy());
                let folder = path.with_file_name(format!("{stem}-film"));
                println!("  a film of its frames, one PNG each: {}", command.film_line(frames, &folder));
                if let Some(last) = film_passes_over_the_last(frames, mode) {
                    let step = frames.2;
                    if mode == PlayMode::Once {
                        println!(
                            "  (playing once, the window ends on frame {last}, which the stride passes over: \
                             `--frame {last}` draws it)"
                        );
                    } else {
                        println!(
                            "  (playing back and forth, the window turns at frame {last} and shows {last}, {}, … \
                             on the way back, which the stride passes over: `--frames {last}::-{step}` draws them, \
                             into a folder of their own, since a film numbers its images from 000000.png)",
                            last.saturating_sub(step)
                        );
                    }
                }
            }
            for missing in command.left_out() {
                println!("  (which draws it without {missing})");
            }
            format!("saved {} ({width}×{height}); the terminal has the command that draws it again", path.display())
        }
        Err(e) => format!("image of {width}×{height} failed: {e:#}"),
    }
}

/// The film of the frames playback steps through by `stride` in a trajectory of `frames`, as
/// `--frames` takes it (`start`, `end`, `step`): none for a single frame. A stride past the last
/// frame steps to it, as playback does.
fn film_of(frames: usize, stride: usize) -> Option<(usize, usize, usize)> {
    (frames > 1).then(|| (0, frames, crate::app::playback::stride_within(stride, frames)))
}

/// The last frame, where playback in `mode` shows it and the film `(start, end, step)` passes over
/// it: playing once or bouncing, a stride that does not divide the frames ends on the last one
/// (0, 10, …, 90, then 97; bouncing, 87, …, 7 on the way back), which no `--frames` slice from 0
/// by that stride holds.
fn film_passes_over_the_last((start, end, step): (usize, usize, usize), mode: PlayMode) -> Option<usize> {
    let last = end.checked_sub(1)?;
    (mode != PlayMode::Loop && step > 0 && (last - start.min(last)) % step != 0).then_some(last)
}

/// Whether the cursor (`cursor`, physical pixels) lies over the scene: right of the panel's
/// `scene_left` pixels and of its resize handle, with no egui window under it and egui not dragging.
/// Both by the cursor's own position: egui places the pointer only when it runs a frame, so a wheel
/// turned just after the cursor moved onto the panel zoomed the scene, and a double-click just after
/// it moved off the panel was lost.
fn over_scene(cursor: (f64, f64), scene_left: u32, ctx: &egui::Context) -> bool {
    let ppp = f64::from(ctx.pixels_per_point().max(1e-3));
    // the panel's resize handle reaches this far into the scene: a press there resizes the panel
    let grab = f64::from(ctx.global_style().interaction.resize_grab_radius_side) * ppp;
    if cursor.0 < f64::from(scene_left) + grab || ctx.egui_is_using_pointer() {
        return false;
    }
    // an egui window over the scene (the help, a colour picker) where the cursor is now: egui's own
    // hover state is its last frame's, and a press right after a jump off the panel was taken as
    // one on the panel
    let at = egui::pos2((cursor.0 / ppp) as f32, (cursor.1 / ppp) as f32);
    ctx.layer_id_at(at).is_none_or(|l| l.order == egui::Order::Background)
}

/// The longest interval, in seconds, that [`averaged_rate`] takes in.
const LONGEST_AVERAGED_INTERVAL: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The panel's field of files (Ctrl+O) holds the files shown, each quoted as a shell needs it,
    /// and reads back as a shell splits it: a folder with a space in its name opened as "dir/…".
    #[test]
    fn the_field_of_files_reads_back_the_files_it_shows() {
        let files = ["/tmp/my dir/1hvr.pdb", "it's.xtc", "plain.gro"].map(PathBuf::from);
        let line = files_line(&files);
        assert_eq!(line, "'/tmp/my dir/1hvr.pdb' 'it'\\''s.xtc' plain.gro");
        let back: Vec<PathBuf> = figure::shell_words(&line).into_iter().map(PathBuf::from).collect();
        assert_eq!(back, files);
        let typed: Vec<String> = figure::shell_words("\"/tmp/my dir/1hvr.pdb\"  b.xtc");
        assert_eq!(typed, ["/tmp/my dir/1hvr.pdb", "b.xtc"]);
        // a path with spaces typed without quotes is that file, where it is one
        let dir = tempfile::tempdir().unwrap();
        let spaced = dir.path().join("two water.gro");
        std::fs::write(&spaced, "").unwrap();
        assert_eq!(typed_files(&format!(" {} ", spaced.display())), [spaced]);
        assert_eq!(typed_files("a.gro b.xtc").len(), 2);
        let quoted = dir.path().join("Bob's run.gro");
        std::fs::write(&quoted, "").unwrap();
        assert_eq!(typed_files(&quoted.display().to_string()), [quoted]);
    }

    /// Played once or bouncing by a stride that does not divide the frames, the window ends on the
    /// last frame, which the film's slice passes over; looping, it never shows it.
    #[test]
    fn a_film_that_passes_over_the_last_frame_shown_says_so() {
        assert_eq!(film_passes_over_the_last((0, 98, 10), PlayMode::Once), Some(97));
        assert_eq!(film_passes_over_the_last((0, 98, 7), PlayMode::Bounce), Some(97));
        assert_eq!(film_passes_over_the_last((0, 98, 10), PlayMode::Loop), None);
        assert_eq!(film_passes_over_the_last((0, 99, 7), PlayMode::Once), None, "98 is 14 × 7");
        assert_eq!(film_passes_over_the_last((0, 10, 1), PlayMode::Once), None);
        // a stride past the last frame: 0 and the last, as playback alternates them
        assert_eq!(film_of(98, 500), Some((0, 98, 97)));
        assert_eq!(film_of(98, 10), Some((0, 98, 10)));
        assert_eq!(film_of(98, 0), Some((0, 98, 1)));
        assert_eq!(film_of(1, 10), None);
    }

    #[test]
    fn a_screenshot_within_the_same_second_gets_a_name_of_its_own() {
        let taken = ["atomcast-100.png", "atomcast-100-2.png"].map(PathBuf::from);
        assert_eq!(screenshot_path(100, "", |p| taken.iter().any(|t| t == p)), PathBuf::from("atomcast-100-3.png"));
        assert_eq!(screenshot_path(101, "", |p| taken.iter().any(|t| t == p)), PathBuf::from("atomcast-101.png"));
        assert_eq!(screenshot_path(7, "", |_| true), PathBuf::from("atomcast-7-999.png"));
        let sized = |p: &Path| p == Path::new("atomcast-100-640x480.png");
        assert_eq!(screenshot_path(100, "-640x480", sized), PathBuf::from("atomcast-100-640x480-2.png"));
    }

    #[test]
    fn a_dropped_file_is_opened_with_the_topology_shown_where_it_fits_and_alone_otherwise() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
        let (gro, xtc, dcd) = (data.join("adk_oplsaa.gro"), data.join("adk_oplsaa.xtc"), data.join("adk_dims.dcd"));
        let shown = [gro.clone(), xtc.clone()];
        // a trajectory of the system shown: loaded into it (47,681 atoms, names from the GRO, 10 frames)
        let (files, opened) = open_dropped_files(&shown, &xtc);
        let (system, first) = opened.unwrap();
        assert_eq!(files, [gro.clone(), xtc.clone()]);
        assert_eq!((system.topology.len(), system.trajectory.frame_count(), first.positions.len()), (47681, 10, 47681));
        assert_eq!(system.topology.atoms.first().map(|a| a.name.as_str()), Some("N"));
        // a trajectory of another system (3,341 atoms): opened alone, its own atoms
        let (files, opened) = open_dropped_files(&shown, &dcd);
        let (system, first) = opened.unwrap();
        assert_eq!(files, std::slice::from_ref(&dcd));
        assert_eq!((system.topology.len(), system.trajectory.frame_count(), first.positions.len()), (3341, 98, 3341));
        // a structure: alone, whatever is shown
        let pdb = data.join("1hvr.pdb");
        let (files, opened) = open_dropped_files(&shown, &pdb);
        assert_eq!(files, std::slice::from_ref(&pdb));
        assert!(opened.is_ok_and(|(s, _)| s.topology.len() > 1000));
        // a damaged file: the error names it (the window keeps what it showed)
        let bad = data.join("bad/empty.dcd");
        let (files, opened) = open_dropped_files(&shown, &bad);
        assert_eq!(files, std::slice::from_ref(&bad));
        let error = format!("{:#}", opened.err().unwrap());
        assert!(error.contains("empty.dcd"), "{error}");
    }

    #[test]
    fn the_averaged_rate_follows_the_intervals_and_leaves_out_a_pause() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        assert_eq!(averaged_rate(0.0, None, t0), 0.0, "one event is no rate yet");
        assert!((averaged_rate(0.0, Some(t0), at(50)) - 20.0).abs() < 1e-9, "the first interval sets it");
        // events every 100 ms after a rate of 20/s: the average moves towards 10/s
        let mut rate = 20.0;
        for k in 1..=60 {
            rate = averaged_rate(rate, Some(at(100 * (k - 1))), at(100 * k));
        }
        assert!((rate - 10.0).abs() < 0.05, "{rate}");
        assert_eq!(averaged_rate(rate, Some(at(6000)), at(6000)), rate, "no interval");
        // five seconds asleep, then a draw: not a rate of 0.2/s, nor the rate of before the pause
        // (it stayed on the panel as if the window still redrew at it); the next interval sets it
        assert_eq!(averaged_rate(rate, Some(at(6000)), at(11_000)), 0.0);
        assert!((averaged_rate(0.0, Some(at(11_000)), at(11_040)) - 25.0).abs() < 1e-9);
    }
}
