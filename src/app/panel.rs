//! The egui side panel: shader version, playback, appearance, light, statistics, file facts, shader
//! reload and follow. It only edits a [`PanelState`] and reports [`PanelActions`]; the window applies
//! them (uploads, reloads). No GL in here, so the panel's logic runs under `egui_kittest` with no
//! renderer.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::app::appearance::{ColorMode, DEFAULT_RADIUS, RadiusMode};
use crate::app::playback::{MAX_FPS, MIN_FPS, PlayMode, Playback};
use crate::render::{Light, ShaderVersion};

/// A scene not drawn for this long is idle in the statistics (no rate is shown for it).
pub const SCENE_IDLE_AFTER: Duration = Duration::from_secs(1);

/// The statistics section's figures change at most this often (the window holds them between), as
/// frame-rate readouts do: a redraw that changes nothing else on the panel paints the same panel.
pub const STATS_HELD: Duration = Duration::from_millis(500);

/// Figures the statistics section shows, filled in by the window (at most every [`STATS_HELD`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Statistics {
    /// Window redraws per second, averaged over the last redraws (a redraw for the panel alone
    /// copies the last image of the scene).
    pub fps: f64,
    /// CPU time of the last redraw (panel, upload, draw, swap).
    pub frame_time: Duration,
    /// Redraws per second that drew the scene (a new frame, camera, colour, …), averaged.
    pub scene_fps: f64,
    /// CPU time of the last redraw that drew the scene.
    pub scene_time: Duration,
    /// When the scene was last drawn: a rate is shown only while the scene is being drawn.
    pub scene_drawn_at: Option<Instant>,
    /// When the window last redrew: its rate is shown only while it is redrawing.
    pub redrawn_at: Option<Instant>,
    /// Time the reader took to decode the frame shown.
    pub decode_time: Duration,
    /// Bytes sent to the GPU by the last redraw that drew the scene.
    pub bytes_per_frame: u64,
    /// Atoms drawn by the last draw.
    pub atoms_drawn: usize,
    /// Trajectory frames skipped because playback asked for more than was delivered.
    pub skipped: u64,
}

/// What the file section shows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FileFacts {
    /// The files opened, as the user named them.
    pub files: Vec<PathBuf>,
    /// Atoms in the system.
    pub atoms: usize,
    /// Of those, the atoms the selection draws.
    pub shown: usize,
    /// Periodic cell of the frame shown (box vectors as rows, Å).
    pub cell: Option<[[f32; 3]; 3]>,
    /// Simulation time of the frame shown, ps.
    pub time: Option<f64>,
    /// The frame the image shows (`None` before the first; after a followed file was written
    /// again, the last frame read of it until the new one has a frame).
    pub frame_shown: Option<usize>,
    /// The frame playback is at, where it cannot be read, and why: the image then still shows
    /// [`FileFacts::frame_shown`].
    pub unreadable: Option<(usize, String)>,
    /// What every frame is fitted on (`--fit`): the selection's words and the frame fitted onto.
    pub fit: Option<(String, usize)>,
    /// The RMSD (Å) of the atoms fitted on, in the frame shown as fitted, from the frame fitted
    /// onto (VMD's RMSD trajectory tool, frame by frame).
    pub fit_rmsd: Option<f64>,
    /// What the readers warned of as the files were opened (a file cut inside a frame, a header
    /// that promises more frames than the file holds), as the terminal has it too.
    pub warnings: Vec<String>,
}

/// Everything the panel edits or shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelState {
    /// The shader stage drawing.
    pub version: ShaderVersion,
    /// Frame, play/pause, mode and rate.
    pub playback: Playback,
    /// The radius slider, Å (fixed radius, or the scale of van der Waals radii relative to 1.2 Å).
    pub radius: f32,
    /// Fixed or van der Waals radii.
    pub radius_mode: RadiusMode,
    /// The slider's value in the other radius mode, given back when it is chosen again: a
    /// van der Waals scale of 3 is no fixed radius of 3.6 Å.
    other_radius: f32,
    /// How atoms are coloured.
    pub color_mode: ColorMode,
    /// Light of v4.
    pub light: Light,
    /// Whether the trajectory is re-scanned periodically for appended frames.
    pub follow: bool,
    /// Whether the periodic cell's edges are drawn (where the frame has a cell).
    pub show_cell: bool,
    /// Whether `best` cues depth (VMD's depth cue, PyMOL's fog).
    pub depth_cue: bool,
    /// How strongly: the share of the background at the back of the atoms (0–1).
    pub depth_cue_strength: f32,
    /// Whether molecules are drawn whole across the periodic cell ([`crate::pbc`]).
    pub whole: bool,
    /// The expression, being edited, whose atoms' centre the whole molecules are put around
    /// (`--center`); empty: none, the molecules stay where the file puts them.
    pub center: String,
    /// Why the centre's expression last applied was refused.
    pub center_error: Option<String>,
    /// The expression, being edited, of the atoms every frame is fitted on (`--fit`); empty: no
    /// fit.
    pub fit_atoms: String,
    /// Why the last expression entered there could not fit the frames.
    pub fit_error: Option<String>,
    /// Width and height of the image *Image (I)* saves, pixels.
    pub image_size: [u32; 2],
    /// Samples a pixel of that image along each side (antialiasing; 1: none).
    pub image_antialias: u32,
    /// The files to open in place of those shown (*Open*): a structure or trajectory, or a
    /// topology then a trajectory, separated by spaces.
    pub open: String,
    /// Why the files last asked for could not be opened.
    pub open_error: Option<String>,
    /// The error last scrolled into view (a new one is brought into view once).
    open_error_seen: Option<String>,
    /// Give the keyboard to the field of files to open at the next frame (Ctrl+O).
    pub focus_open: bool,
    /// The text field whose Enter applied it in the frame before: where that was refused, it
    /// takes the keyboard back ([`keep_on_error`]).
    entered: Option<TextField>,
    /// Orthographic projection (parallel rays) instead of perspective.
    pub orthographic: bool,
    /// The atom selection being edited: an expression in VMD's words ([`crate::select`]).
    pub selection: String,
    /// Why the last selection applied was refused; `None` after a good one.
    pub selection_error: Option<String>,
    /// Make a selection that measures distances (`within`) again at every frame shown.
    pub update_selection: bool,
    /// The atom last double-clicked, described ([`describe_atom`]).
    pub picked: Option<String>,
    /// The distance and angle of the last picks ([`measurements`]).
    pub measured: Vec<String>,
    /// The scene's background, RGB 0–1 as the framebuffer holds it (no sRGB conversion).
    pub background: [f32; 3],
    /// Whether the help overlay is shown.
    pub show_help: bool,
    /// Whether the side panel is shown (P hides it, and the scene takes the whole window).
    pub show_panel: bool,
    /// The side panel's width as the user left it (points): a window made too narrow for it
    /// narrows it only while it is so narrow.
    pub panel_width: f32,
    /// The side panel's width as the last pass drew it, and the window's width then, points
    /// (`None` before the first).
    pub panel_drawn: Option<(f32, f32)>,
    /// The news last seen, a refused file's reason and the status line, each with since when
    /// ([`show_status_over_scene`]).
    news: [Option<(String, Instant)>; 2],
    /// The `--shader-dir` folder, when shaders are loaded from files (enables reloading).
    pub shader_dir: Option<PathBuf>,
    /// The driver's log of the last failed shader reload; `None` after a good one.
    pub shader_error: Option<String>,
    /// One line of news (a screenshot saved, a read error).
    pub status: String,
    /// Why a key or a pick did nothing, as [`PanelState::refuse`] put it on the status line: the
    /// next key, pick or version change that does something clears it there
    /// ([`PanelState::acted`]), unless other news took the line since.
    status_refusal: Option<String>,
    /// The statistics section.
    pub stats: Statistics,
    /// The file section.
    pub facts: FileFacts,
}

impl PanelState {
    /// The state for a system of `frame_count` frames: best, paused at frame 0, radius 1.2 Å, element
    /// colours, the default light.
    pub fn new(frame_count: usize) -> Self {
        PanelState {
            version: ShaderVersion::Best,
            playback: Playback::new(frame_count),
            radius: DEFAULT_RADIUS,
            radius_mode: RadiusMode::Fixed,
            other_radius: DEFAULT_RADIUS,
            color_mode: ColorMode::Element,
            light: Light::default(),
            follow: false,
            show_cell: false,
            depth_cue: false,
            depth_cue_strength: crate::render::DepthCue::DEFAULT_STRENGTH,
            whole: false,
            center: String::new(),
            center_error: None,
            fit_atoms: String::new(),
            fit_error: None,
            image_size: DEFAULT_IMAGE_SIZE,
            image_antialias: 1,
            open: String::new(),
            open_error: None,
            open_error_seen: None,
            focus_open: false,
            entered: None,
            orthographic: false,
            selection: "all".into(),
            selection_error: None,
            update_selection: false,
            picked: None,
            measured: Vec::new(),
            background: DEFAULT_BACKGROUND,
            show_help: false,
            show_panel: true,
            panel_width: PANEL_WIDTH,
            panel_drawn: None,
            news: [None, None],
            shader_dir: None,
            shader_error: None,
            status: String::new(),
            status_refusal: None,
            stats: Statistics::default(),
            facts: FileFacts::default(),
        }
    }

    /// What the view of `before` keeps when other files open in its place: the panel shown or
    /// hidden, and the other radius mode's value.
    pub fn keep_view_of(&mut self, before: &PanelState) {
        self.show_panel = before.show_panel;
        if self.radius_mode == before.radius_mode {
            self.other_radius = before.other_radius;
        }
    }

    /// The toggle a key stands for (C the periodic cell, D the depth cue, W whole molecules, O
    /// orthographic), under the same rule as its checkbox: the cell's and whole molecules' only where
    /// the file gives a cell, the depth cue only for best. Whether the key changed anything; where
    /// it cannot, the status line says why (the key would otherwise do nothing, silently).
    pub fn toggle_by_key(&mut self, key: &str) -> bool {
        let has_cell = self.facts.cell.is_some();
        let best = self.version == ShaderVersion::Best;
        let toggle = match key {
            "c" | "C" if has_cell => &mut self.show_cell,
            "d" | "D" if best => &mut self.depth_cue,
            "w" | "W" if has_cell => &mut self.whole,
            "o" | "O" => &mut self.orthographic,
            "c" | "C" | "w" | "W" => {
                self.refuse("the file gives no periodic cell: C and W need one".into());
                return false;
            }
            "d" | "D" => {
                self.refuse(format!("the depth cue is best's (key 5), not {}'s", self.version.name()));
                return false;
            }
            _ => return false,
        };
        *toggle = !*toggle;
        self.acted();
        true
    }

    /// Say on the status line why a key or a pick did nothing, until the next one that does.
    pub fn refuse(&mut self, why: String) {
        self.status.clone_from(&why);
        self.status_refusal = Some(why);
    }

    /// A key, pick or version change did something: a refusal on the status line no longer holds,
    /// and goes (other news stays, a read error or a screenshot saved since the refusal among it).
    pub fn acted(&mut self) {
        if self.status_refusal.take().is_some_and(|why| why == self.status) {
            self.status.clear();
        }
    }
}

/// The size of the image *Image (I)* saves until the panel changes it, pixels.
pub const DEFAULT_IMAGE_SIZE: [u32; 2] = [1920, 1080];

/// The largest side the panel offers for that image (GL may allow less), pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// What the user asked for that the panel cannot do itself.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PanelActions {
    /// Rebuild the shaders from `--shader-dir`.
    pub reload_shaders: bool,
    /// Return to the fitted view.
    pub fit_view: bool,
    /// Save a screenshot.
    pub screenshot: bool,
    /// Draw only the atoms that [`PanelState::selection`] matches.
    pub apply_selection: bool,
    /// Put the whole molecules around the atoms that [`PanelState::center`] matches (none where
    /// it is empty).
    pub apply_center: bool,
    /// Fit every frame onto the frame shown over the atoms that [`PanelState::fit_atoms`] matches
    /// (no fit where it is empty).
    pub apply_fit: bool,
    /// Save the scene alone at [`PanelState::image_size`].
    pub image: bool,
    /// Open the files [`PanelState::open`] names in place of those shown.
    pub open: bool,
    /// Forget the picked atoms, their marks and measurements.
    pub clear_picks: bool,
    /// Right edge of the side panel, points: the scene is drawn to the right of it.
    pub panel_right: f32,
}

/// A number typed into a panel field, where it is one and finite: `NaN` or `inf` is no value (it
/// went to the field's largest).
fn finite(text: &str) -> Option<f64> {
    text.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// The scene's background until the panel changes it (`--background` on the command line).
pub const DEFAULT_BACKGROUND: [f32; 3] = [0.08, 0.09, 0.11];

/// Selections one click away on the panel.
pub const SELECTION_PRESETS: [&str; 4] = ["all", "not water", "protein", "not hydrogen"];

/// The selection words, for the panel's tooltip.
const SELECTION_HELP: &str = "VMD's words: all, none, protein, backbone, sidechain, nucleic, ion, water, \
hydrogen; \
name, type, resname, element, chain (H* matches H1, HW2, …, HW? HW1 and HW2; 'O=C' in single quotes is one value \
as written; \"C[AB]\" in double quotes a regular expression; resname ne SOL, name eq CA: VMD's eq ne lt le \
gt ge; element ne H); \
index (from 0), serial (from 1), \
resid (N or A to B), and index, serial, resid, x, y, z with < <= > >= == != (z > 40); \
within D of …, exwithin D of … (… left out), pbwithin D of … (periodic images too), \
same residue as …, same F as … (F: resid, resname, name, type, chain, element, index, serial; at the frame shown); \
and, or, not, ( ). Enter applies.";

/// The panel's text fields that Enter applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TextField {
    Selection,
    Fit,
    Centre,
    Open,
}

/// For text field `field` (`edit`, with `error` the refusal of what it applied, if any): whether
/// Enter applied it now, noted in `entered`; and where Enter applied it in the frame before and
/// that was refused, the keyboard given back to it. So a mistake is mended without a click, and
/// the keys typed next are not taken for the scene's shortcuts (S saved an image, O turned the
/// projection).
fn keep_on_error(
    ui: &egui::Ui,
    edit: &egui::Response,
    field: TextField,
    error: bool,
    entered: &mut Option<TextField>,
    before: Option<TextField>,
) -> bool {
    if before == Some(field) && error {
        edit.request_focus();
    }
    let now = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
    if now {
        *entered = Some(field);
    }
    now
}

/// Width the side panel opens with, points.
pub const PANEL_WIDTH: f32 = 300.0;

/// Show the panel as a left side panel of `ui`, editing `state`; `now` schedules playback.
pub fn show_side_panel(ui: &mut egui::Ui, state: &mut PanelState, now: Instant) -> PanelActions {
    // egui keeps the width a narrow window clamped the panel to; with room again, the width the
    // user left it at comes back (one pass at that exact width, which egui then keeps)
    let room = ui.available_width();
    // in a window too narrow for both, the scene keeps its least width (the panel then scrolls
    // and wraps; P hides it), down to a panel of NARROWEST_PANEL
    let widest = (room - MIN_SCENE_WIDTH).max(NARROWEST_PANEL);
    let mut panel =
        egui::Panel::left("atomcast-panel").default_size(PANEL_WIDTH.min(widest)).max_size(widest).resizable(true);
    let roomy = |width: f32| room >= width + MIN_SCENE_WIDTH;
    if roomy(state.panel_width) && state.panel_drawn.is_some_and(|(w, _)| w + 0.5 < state.panel_width) {
        panel = panel.exact_size(state.panel_width);
    }
    let shown = panel.show(ui, |ui| {
        // the status line pinned below the scrolling controls: in view however they are scrolled
        if !state.status.is_empty() {
            egui::Panel::bottom("atomcast-status").show(ui, |ui| {
                // (not selectable: a click there took no field's keyboard, yet looked as if it had)
                ui.add(egui::Label::new(&state.status).wrap().selectable(false));
            });
        }
        egui::ScrollArea::vertical().show(ui, |ui| show_contents(ui, state, now)).inner
    });
    let width = shown.response.rect.width();
    // a width that changed while the window did not: the user's, dragged (a window resized
    // narrows the panel, or lets egui keep it narrow, and says nothing of the user's width)
    if let Some((before, window)) = state.panel_drawn
        && window == room
        && (before - width).abs() > 0.5
    {
        state.panel_width = width;
    }
    state.panel_drawn = Some((width, room));
    PanelActions { panel_right: shown.response.rect.right(), ..shown.inner }
}

/// The scene's width, points, below which a window is too narrow for the panel's own width.
const MIN_SCENE_WIDTH: f32 = 100.0;

/// The panel's least width, points, however narrow the window.
const NARROWEST_PANEL: f32 = 120.0;

/// The panel's contents, into any `ui`.
pub fn show_contents(ui: &mut egui::Ui, state: &mut PanelState, now: Instant) -> PanelActions {
    let mut actions = PanelActions::default();
    let before = state.entered.take();
    ui.heading("atomcast");

    egui::CollapsingHeader::new("Shader version")
        .default_open(true)
        .show(ui, |ui| {
            for &v in ShaderVersion::all() {
                if ui.radio_value(&mut state.version, v, v.name()).changed() {
                    state.acted();
                }
                ui.indent(v.name(), |ui| ui.small(v.summary()));
            }
            if let Some(dir) = &state.shader_dir {
                ui.separator();
                ui.label(format!("shaders from {}", dir.display()));
                if ui.button("Reload shaders").clicked() {
                    actions.reload_shaders = true;
                }
                match &state.shader_error {
                    None => {
                        ui.label("shaders compiled");
                    }
                    Some(log) => {
                        ui.colored_label(
                            egui::Color32::LIGHT_RED,
                            "compile error (the last good program keeps drawing):",
                        );
                        egui::ScrollArea::vertical().id_salt("shader-log").max_height(160.0).show(ui, |ui| {
                            ui.add(egui::Label::new(egui::RichText::new(log).monospace().small()).wrap());
                        });
                    }
                }
            }
        })
        .header_response
        .on_hover_text("keys 0-4, 5 for best");

    egui::CollapsingHeader::new("Playback").default_open(true).show(ui, |ui| playback_section(ui, state, now));

    egui::CollapsingHeader::new("Appearance").default_open(true).show(ui, |ui| {
        // van der Waals radii: the slider is their scale (VMD's sphere scale), 1 at 1.2 Å stored.
        // The sliders clamp what is dragged or typed on them, not a radius given on the command
        // line (`--radius 10` stays 10 Å, as `atomcast render` draws it)
        let edits = egui::SliderClamping::Edits;
        match state.radius_mode {
            RadiusMode::Fixed => ui.add(
                egui::Slider::new(&mut state.radius, 0.2..=4.0)
                    .clamping(edits)
                    .custom_parser(finite)
                    .text("radius (Å)"),
            ),
            RadiusMode::VanDerWaals => {
                let (radius, unit) = (&mut state.radius, f64::from(DEFAULT_RADIUS));
                let scale = egui::Slider::from_get_set(0.1..=3.0, |set: Option<f64>| {
                    if let Some(s) = set {
                        *radius = (s * unit) as f32;
                    }
                    f64::from(*radius) / unit
                });
                // applied when the typing ends: each key's value went through f32 and back, and the text
                // typed (`0.` of `0.5`) was put back as the clamped value
                ui.add(scale.clamping(edits).custom_parser(finite).update_while_editing(false).text("× van der Waals"))
            }
        };
        ui.horizontal(|ui| {
            let before = state.radius_mode;
            for m in [RadiusMode::Fixed, RadiusMode::VanDerWaals] {
                ui.radio_value(&mut state.radius_mode, m, m.name());
            }
            if state.radius_mode != before {
                std::mem::swap(&mut state.radius, &mut state.other_radius);
            }
        });
        ui.label("colour by");
        ui.horizontal_wrapped(|ui| {
            for m in ColorMode::all() {
                ui.radio_value(&mut state.color_mode, m, m.name());
            }
        });
        ui.horizontal(|ui| {
            // the value is what the framebuffer holds (no sRGB conversion): a display colour
            let mut bytes = state.background.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            if ui.color_edit_button_srgb(&mut bytes).changed() {
                state.background = bytes.map(|b| f32::from(b) / 255.0);
            }
            ui.label("background");
        });
        ui.add_enabled_ui(matches!(state.version, ShaderVersion::V4 | ShaderVersion::Best), |ui| {
            ui.label("light (v4 and best, eye space)");
            ui.horizontal(|ui| {
                // a direction of 0, 0, 0 lights nothing (and `--light` refuses it): the last one stays
                let before = state.light.direction;
                for (axis, v) in ["x", "y", "z"].iter().zip(state.light.direction.iter_mut()) {
                    let field = egui::DragValue::new(v).speed(0.02).range(-1.0..=1.0).custom_parser(finite);
                    ui.add(field.prefix(format!("{axis} ")));
                }
                if state.light.direction == [0.0; 3] {
                    state.light.direction = before;
                    state.refuse("a light direction of 0, 0, 0 lights nothing: the last one stays".into());
                }
            });
            ui.add(egui::Slider::new(&mut state.light.intensity, 0.0..=2.0).custom_parser(finite).text("intensity"));
        });
        let best = state.version == ShaderVersion::Best;
        ui.horizontal(|ui| {
            ui.checkbox(&mut state.orthographic, "orthographic (O)");
            ui.add_enabled(best, egui::Checkbox::new(&mut state.depth_cue, "depth cue (D)"))
                .on_hover_text("colours fade toward the background with depth, as VMD's depth cue and PyMOL's fog")
                .on_disabled_hover_text("best only");
        });
        if best && state.depth_cue {
            ui.add(egui::Slider::new(&mut state.depth_cue_strength, 0.0..=1.0).custom_parser(finite).text("strength"));
        }
        let has_cell = state.facts.cell.is_some();
        // without a cell the boxes show unticked, as nothing is drawn or made whole (the cell's
        // choice goes on to the next file opened)
        let (mut no_cell, mut no_whole) = (false, false);
        let (cell, whole) =
            if has_cell { (&mut state.show_cell, &mut state.whole) } else { (&mut no_cell, &mut no_whole) };
        ui.add_enabled(has_cell, egui::Checkbox::new(cell, "periodic cell (C)"))
            .on_disabled_hover_text("the file gives no periodic cell");
        ui.add_enabled(has_cell, egui::Checkbox::new(whole, "whole molecules (W)"))
            .on_hover_text("molecules that cross the cell's faces in one piece, as gmx trjconv -pbc whole")
            .on_disabled_hover_text("the file gives no periodic cell");
        if has_cell {
            ui.horizontal(|ui| {
                ui.label("  around");
                let edit = ui
                    .add(egui::TextEdit::singleline(&mut state.center).hint_text("as in the file").desired_width(110.0))
                    .on_hover_text(
                        "an expression (--center): each molecule in its periodic image nearest the centre of \
                         these atoms, and that centre in the middle of the cell, much as gmx trjconv -pbc mol \
                         -center -ur compact; whole molecules go on with it",
                    );
                // where it lies, for a test that types into it through the X server
                log::trace!("the centre's field at {:?} points", edit.rect.center());
                let error = state.center_error.is_some();
                let entered = keep_on_error(ui, &edit, TextField::Centre, error, &mut state.entered, before);
                if ui.small_button("Centre").clicked() || entered {
                    actions.apply_center = true;
                }
            });
            if let Some(e) = &state.center_error {
                ui.add(egui::Label::new(egui::RichText::new(e).color(egui::Color32::LIGHT_RED)).wrap());
            }
        }
        if ui.button("Fitted view (R)").clicked() {
            actions.fit_view = true;
        }
        if ui.button("Screenshot (S)").on_hover_text("the window as it is, panel and all").clicked() {
            actions.screenshot = true;
        }
        ui.horizontal(|ui| {
            let image = ui.button("Image (I)").on_hover_text(
                "the scene alone at this size, a PNG in the working folder; the terminal gets the \
                 `atomcast render` command that draws it again",
            );
            actions.image = image.clicked();
            let [w, h] = &mut state.image_size;
            ui.add(egui::DragValue::new(w).range(16..=MAX_IMAGE_SIDE).speed(8.0).custom_parser(finite).prefix("w "));
            ui.add(egui::DragValue::new(h).range(16..=MAX_IMAGE_SIDE).speed(8.0).custom_parser(finite).prefix("h "));
            let aa = ui
                .add(
                    egui::DragValue::new(&mut state.image_antialias)
                        .range(1..=8)
                        .speed(0.05)
                        .custom_parser(finite)
                        .prefix("aa "),
                )
                .on_hover_text("antialiasing: drawn N times wider and higher, each N × N pixels averaged into one");
            // where it lies, for a test that types into it through the X server
            log::trace!("the antialiasing's field at {:?} points", aa.rect.center());
        });
        ui.horizontal(|ui| {
            ui.checkbox(&mut state.show_help, "help (H)");
            if ui.button("Hide panel (P)").on_hover_text("the scene takes the whole window; P shows it again").clicked()
            {
                state.show_panel = false;
            }
        });
    });

    egui::CollapsingHeader::new("Selection")
        .default_open(true)
        .show(ui, |ui| {
            let edit =
                ui.add(egui::TextEdit::singleline(&mut state.selection).hint_text("all").desired_width(f32::INFINITY));
            let error = state.selection_error.is_some();
            let entered = keep_on_error(ui, &edit, TextField::Selection, error, &mut state.entered, before);
            ui.horizontal_wrapped(|ui| {
                if ui.button("Apply").clicked() || entered {
                    actions.apply_selection = true;
                }
                for preset in SELECTION_PRESETS {
                    if ui.small_button(preset).clicked() {
                        state.selection = preset.into();
                        actions.apply_selection = true;
                    }
                }
            });
            ui.checkbox(&mut state.update_selection, "update every frame").on_hover_text(
                "make a selection with `within` or x, y, z again at each frame, as VMD's \"update selection every frame\"",
            );
            let f = &state.facts;
            ui.label(format!("{} of {} atoms shown", f.shown, f.atoms));
            ui.horizontal(|ui| {
                ui.label("fit on");
                let edit = ui
                    .add(egui::TextEdit::singleline(&mut state.fit_atoms).hint_text("nothing").desired_width(130.0))
                    .on_hover_text(
                        "an expression (--fit): every frame turned and moved so that these atoms lie as close \
                         as they can to where they lie at the frame shown now (equal weights, as VMD's RMSD tool); \
                         empty: no fit",
                    );
                // where it lies, for a test that types into it through the X server
                log::trace!("the fit's field at {:?} points", edit.rect.center());
                let error = state.fit_error.is_some();
                let entered = keep_on_error(ui, &edit, TextField::Fit, error, &mut state.entered, before);
                if ui.small_button("Fit").clicked() || entered {
                    actions.apply_fit = true;
                }
            });
            if let Some(e) = &state.fit_error {
                ui.add(egui::Label::new(egui::RichText::new(e).color(egui::Color32::LIGHT_RED)).wrap());
            }
            if let Some((atoms, frame)) = &state.facts.fit {
                ui.label(format!("every frame fitted on `{atoms}` at frame {frame}"));
                if let Some(r) = state.facts.fit_rmsd {
                    ui.label(format!("RMSD {r:.3} Å from frame {frame}"));
                }
            }
            if let Some(e) = &state.selection_error {
                ui.add(egui::Label::new(egui::RichText::new(e).color(egui::Color32::LIGHT_RED)).wrap());
            }
        })
        .header_response
        .on_hover_text(SELECTION_HELP);

    egui::CollapsingHeader::new("Statistics").default_open(true).show(ui, |ui| {
        let s = state.stats;
        let ms = s.scene_time.as_secs_f64() * 1e3;
        // a paused, unmoved scene is not drawn again: the last rate would be stale; after a pause
        // the rate is 0 until two draws give an interval
        let recent = |t: Option<Instant>| t.is_some_and(|t| now.saturating_duration_since(t) <= SCENE_IDLE_AFTER);
        let (drawing, redrawing) = (recent(s.scene_drawn_at), recent(s.redrawn_at));
        if drawing || redrawing {
            // the lines turn idle of themselves: one redraw once a second has passed without one
            ui.ctx().request_repaint_after(SCENE_IDLE_AFTER + Duration::from_millis(50));
        }
        ui.label(match (drawing, s.scene_fps > 0.0) {
            (true, true) => format!("scene: {:.1} fps, {ms:.2} ms a frame", s.scene_fps),
            (true, false) => format!("scene: {ms:.2} ms a frame"),
            (false, _) => format!("scene: idle, its last frame took {ms:.2} ms"),
        });
        let last = s.frame_time.as_secs_f64() * 1e3;
        ui.label(if redrawing && s.fps > 0.0 {
            format!("window: {:.1} redraws/s, last {last:.2} ms", s.fps)
        } else if redrawing {
            format!("window: last redraw {last:.2} ms")
        } else {
            format!("window: idle, its last redraw took {last:.2} ms")
        });
        ui.label(format!("decode {:.2} ms per frame", s.decode_time.as_secs_f64() * 1e3));
        ui.label(format!("{} uploaded per frame", human_bytes(s.bytes_per_frame)));
        ui.label(format!("{} atoms drawn", s.atoms_drawn));
        ui.label(format!("{} frames skipped", s.skipped));
    });

    if let Some(p) = &state.picked {
        egui::CollapsingHeader::new("Picked atom").default_open(true).show(ui, |ui| {
            ui.label(p);
            for m in &state.measured {
                ui.label(m);
            }
            // as VMD's Delete All of its labels
            if ui.button("Clear").on_hover_text("forget the picks, their marks and measurements").clicked() {
                actions.clear_picks = true;
            }
        });
    }

    egui::CollapsingHeader::new("File").default_open(true).show(ui, |ui| {
        let f = &state.facts;
        for p in &f.files {
            ui.label(p.display().to_string());
        }
        let (atoms, frames) = (f.atoms, state.playback.frame_count());
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        ui.label(format!("{atoms} atom{}, {frames} frame{}", plural(atoms), plural(frames)));
        for w in f.warnings.iter().take(3) {
            ui.add(egui::Label::new(egui::RichText::new(format!("warning: {w}")).color(egui::Color32::YELLOW)).wrap());
        }
        if f.warnings.len() > 3 {
            ui.label(format!("and {} warnings more (the terminal has them)", f.warnings.len() - 3));
        }
        match f.cell {
            Some(c) => {
                for (name, row) in ["a", "b", "c"].iter().zip(c) {
                    ui.label(format!("{name} = ({:.2}, {:.2}, {:.2}) Å", row[0], row[1], row[2]));
                }
            }
            None => {
                ui.label("no periodic cell");
            }
        }
        ui.checkbox(&mut state.follow, "follow (look for appended frames)");
        ui.horizontal(|ui| {
            let output = egui::TextEdit::singleline(&mut state.open)
                .hint_text("conf.gro traj.xtc")
                .desired_width(170.0)
                .show(ui);
            let edit = output.response.response.on_hover_text(
                "a structure or trajectory, or a topology then a trajectory, separated by spaces (Ctrl+O); \
                 or drop a file on the window",
            );
            if std::mem::take(&mut state.focus_open) {
                edit.request_focus();
                edit.scroll_to_me(Some(egui::Align::Center));
                // the files shown selected, so that what is typed replaces them
                let mut text = output.state;
                let all = egui::text::CCursorRange::two(
                    egui::text::CCursor::new(0),
                    egui::text::CCursor::new(state.open.chars().count()),
                );
                text.cursor.set_char_range(Some(all));
                text.store(ui.ctx(), edit.id);
            }
            let error = state.open_error.is_some();
            let entered = keep_on_error(ui, &edit, TextField::Open, error, &mut state.entered, before);
            if ui.button("Open").clicked() || entered {
                actions.open = true;
            }
        });
        if let Some(e) = &state.open_error {
            let shown = ui.add(egui::Label::new(egui::RichText::new(e).color(egui::Color32::LIGHT_RED)).wrap());
            // a new error is brought into view, though the panel was scrolled elsewhere
            if state.open_error_seen.as_ref() != Some(e) {
                shown.scroll_to_me(None);
                state.open_error_seen = Some(e.clone());
            }
        }
    });

    actions
}

fn playback_section(ui: &mut egui::Ui, state: &mut PanelState, now: Instant) {
    let p = &mut state.playback;
    ui.horizontal(|ui| {
        if ui.button("First").clicked() {
            p.first();
        }
        if ui.button("Back").clicked() {
            p.step(-1);
        }
        // (waiting for a followed file's frames is playing: the button stops the wait)
        let label = if p.is_playing_or_waiting() { "Pause" } else { "Play" };
        if ui.button(label).clicked() {
            p.toggle(now);
        }
        if ui.button("Step").clicked() {
            p.step(1);
        }
        if ui.button("Last").clicked() {
            p.last();
        }
    });
    ui.horizontal(|ui| {
        for m in PlayMode::all() {
            if ui.radio(p.mode() == m, m.name()).clicked() {
                p.set_mode(m);
            }
        }
    });
    let mut fps = p.fps();
    if ui
        .add(egui::Slider::new(&mut fps, MIN_FPS..=MAX_FPS).logarithmic(true).custom_parser(finite).text("fps"))
        .changed()
    {
        p.set_fps(fps, now);
    }
    let mut stride = p.stride();
    // up to the last frame: a stride of it goes from end to end
    let most = p.frame_count().saturating_sub(1).max(1);
    ui.horizontal(|ui| {
        // (a stride longer than this file's frames stays what it was for the next file: clamped
        // only as it is edited)
        let drag = egui::DragValue::new(&mut stride)
            .range(1..=most)
            .clamp_existing_to_range(false)
            .custom_parser(finite)
            .prefix("stride ");
        let hover = "the frames a tick and the step buttons move (VMD's step): 10 plays every tenth frame";
        if ui.add(drag).on_hover_text(hover).changed() {
            p.set_stride(stride);
        }
        ui.label("frames a step");
    });
    let mut skip = p.skips_frames();
    if ui
        .checkbox(&mut skip, "skip frames to keep the rate")
        .on_hover_text("off: every frame is shown, a slow one delays the next (as VMD plays)")
        .changed()
    {
        p.set_skip_frames(skip);
    }
    let last = p.frame_count().saturating_sub(1);
    let mut frame = p.current();
    // a frame typed from the end (`-1` the last), as `--frame` takes it
    let from_end = move |text: &str| finite(text).map(|v| if v < 0.0 { v + last as f64 + 1.0 } else { v });
    if ui.add_enabled(last > 0, egui::Slider::new(&mut frame, 0..=last).custom_parser(from_end).text("frame")).changed()
    {
        p.seek(frame);
    }
    ui.label(frame_line(&state.facts, p.current(), p.frame_count()));
}

/// The frame line under the playback controls: the frame playback is at and the time of the frame
/// shown; where the frame cannot be read, that and why, and which frame the image still shows.
fn frame_line(facts: &FileFacts, current: usize, count: usize) -> String {
    let time = match facts.time {
        Some(t) => format!(", t = {t:.2} ps"),
        None => String::new(),
    };
    if count == 0 {
        // a followed file written again from its start, its first frame not yet whole
        return match facts.frame_shown {
            Some(_) => format!("the file holds no whole frame now; the image shows the last one read{time}"),
            None => "the file holds no whole frame yet".to_string(),
        };
    }
    match (&facts.unreadable, facts.frame_shown) {
        (Some((f, why)), shown) if *f == current => {
            let image = shown.map_or("no frame".to_string(), |s| format!("frame {s}{time}"));
            format!("frame {current} of {count} cannot be read ({why}); the image shows {image}")
        }
        _ => format!("frame {current} of {count}{time}"),
    }
}

/// A picked atom as the scene shows it: where its centre lands over the scene (egui points) and
/// its position (Å).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PickMark {
    /// Where its centre lands, points.
    pub at: egui::Pos2,
    /// Its centre, Å.
    pub position: glam::DVec3,
}

/// The colour of the picks' marks: the yellow of PyMOL's distance dashes.
pub const PICK_COLOUR: egui::Color32 = egui::Color32::from_rgb(255, 214, 10);

/// The marks' colour over a light background, where the yellow all but vanishes: a deep violet,
/// apart from the elements' colours.
pub const PICK_COLOUR_ON_LIGHT: egui::Color32 = egui::Color32::from_rgb(110, 0, 190);

/// The marks' colour and their labels' shadow over `background` (RGB 0–1): yellow on black, or,
/// where the background is light ([`crate::render::cell::is_light`], as for the cell's edges),
/// violet on white.
pub fn pick_colours(background: [f32; 3]) -> (egui::Color32, egui::Color32) {
    if crate::render::cell::is_light(background) {
        (PICK_COLOUR_ON_LIGHT, egui::Color32::WHITE)
    } else {
        (PICK_COLOUR, egui::Color32::BLACK)
    }
}

/// Over the scene, the picked atoms as VMD's and PyMOL's labels show them: a ring on each, a
/// dashed line between each two picked one after the other with its length, and the angle at the
/// middle one of three (`marks` oldest first; `None`: behind the eye, not drawn). They are painted
/// over the atoms, never hidden by them, and only over the scene (`scene`, points), in colours
/// that stand out from `background` ([`pick_colours`]).
pub fn show_pick_marks(ctx: &egui::Context, scene: egui::Rect, marks: &[Option<PickMark>], background: [f32; 3]) {
    if marks.is_empty() {
        return;
    }
    let layer = egui::LayerId::new(egui::Order::Background, egui::Id::unique("atomcast-picks"));
    let painter = ctx.layer_painter(layer).with_clip_rect(scene);
    let (colour, shadow) = pick_colours(background);
    let stroke = egui::Stroke::new(2.0, colour);
    let font = egui::FontId::proportional(14.0);
    let label = |at: egui::Pos2, text: String| {
        // a shadow under the text, for atoms of any colour under it
        painter.text(at + egui::vec2(1.0, 1.0), egui::Align2::CENTER_BOTTOM, &text, font.clone(), shadow);
        painter.text(at, egui::Align2::CENTER_BOTTOM, text, font.clone(), colour);
    };
    for m in marks.iter().flatten() {
        painter.circle_stroke(m.at, 6.0, stroke);
    }
    for pair in marks.windows(2) {
        if let [Some(a), Some(b)] = pair {
            painter.extend(egui::Shape::dashed_line(&[a.at, b.at], stroke, 6.0, 4.0));
            label(
                a.at + (b.at - a.at) * 0.5 - egui::vec2(0.0, 4.0),
                format!("{:.2} Å", a.position.distance(b.position)),
            );
        }
    }
    if let [Some(a), Some(b), Some(c)] = marks {
        let angle = (a.position - b.position).angle_between(c.position - b.position).to_degrees();
        label(b.at - egui::vec2(0.0, 10.0), format!("{angle:.1}°"));
    }
}

/// One line on atom `index` (0-based, file order) of `topology` at `position` (Å), as VMD prints a
/// picked atom: its number (1-based), name, element, residue, chain, temperature factor (where the
/// file gives one that is not 0) and position.
pub fn describe_atom(topology: &crate::io::Topology, index: usize, position: [f32; 3]) -> String {
    let [x, y, z] = position;
    let mut s = format!("atom {}", index + 1);
    if let Some(a) = topology.atoms.get(index) {
        // a LAMMPS dump names its atoms by their type, a number of no element
        match a.name.as_str() {
            "" => {}
            n if !a.element.is_known() && n.bytes().all(|b| b.is_ascii_digit()) => s.push_str(&format!(", type {n}")),
            n => s.push_str(&format!(" {n}")),
        }
        if a.element.is_known() {
            s.push_str(&format!(" ({})", a.element.symbol()));
        }
        if !a.residue_name.is_empty() {
            s.push_str(&format!(", {} {}", a.residue_name, a.residue_number));
            s.extend(a.insertion_code.map(|c| char::from(c.get())));
        }
        if !a.chain.is_empty() {
            s.push_str(&format!(", chain {}", a.chain));
        }
        if a.beta != 0.0 {
            s.push_str(&format!(", beta {:.2}", a.beta));
        }
    }
    s.push_str(&format!("\nat ({x:.3}, {y:.3}, {z:.3}) Å"));
    s
}

/// The help overlay: every key and mouse action.
pub const HELP: &str = "\
left drag      turn the scene about the target
right/middle   pan (drag)
wheel          zoom toward the atom under the cursor
double-click   name and mark the atom (distances, angles)
F              centre on the last atom picked
Space          play / pause
Left / Right   step one stride, a frame unless set (held: scrub)
Home / End     first / last frame
0-4, 5         shader version v0-v4, best
C              periodic cell on / off
D              depth cue on / off (best)
W              whole molecules on / off
O              orthographic / perspective
R              fitted view
S              screenshot (PNG)
I              image of the scene at the panel's size,
               and the atomcast render command for it
Ctrl+O         open other files (or drop one on the window)
H or F1        this help (Esc closes it)
P              hide / show the panel
Ctrl+Q         quit";

/// How long news shows over the scene with the panel hidden ([`show_status_over_scene`]).
const NEWS_SHOWN: std::time::Duration = std::time::Duration::from_secs(6);

/// With the panel hidden, its status line and a refused file's reason over the scene's bottom left
/// corner (`scene`, points), for [`NEWS_SHOWN`] after they change (`now`): then the scene is clear.
pub fn show_status_over_scene(ctx: &egui::Context, state: &mut PanelState, scene: egui::Rect, now: Instant) {
    // each line shown for its own while after it changed: an old refusal does not come back
    // with a new status
    let mut lines = Vec::new();
    let mut until_gone = NEWS_SHOWN;
    for (seen, line) in state.news.iter_mut().zip([state.open_error.clone().unwrap_or_default(), state.status.clone()])
    {
        if seen.as_ref().is_none_or(|(text, _)| *text != line) {
            *seen = Some((line.clone(), now));
        }
        let shown_for = seen.as_ref().map_or(NEWS_SHOWN, |(_, at)| now.saturating_duration_since(*at));
        if !line.is_empty() && shown_for < NEWS_SHOWN {
            until_gone = until_gone.min(NEWS_SHOWN - shown_for);
            lines.push(line);
        }
    }
    if state.show_panel || lines.is_empty() {
        return;
    }
    // drawn again when the first of them is to go
    ctx.request_repaint_after(until_gone);
    egui::Area::new(egui::Id::unique("atomcast-status-over-scene"))
        .fixed_pos(scene.left_bottom() + egui::vec2(8.0, -8.0))
        .pivot(egui::Align2::LEFT_BOTTOM)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.set_max_width((scene.width() - 32.0).max(100.0));
                for line in lines {
                    ui.add(egui::Label::new(line).wrap());
                }
            });
        });
}

/// Show the help overlay in the middle of the scene when `state.show_help`.
pub fn show_help(ctx: &egui::Context, state: &mut PanelState, scene: egui::Rect) {
    if !state.show_help {
        return;
    }
    egui::Window::new("Help")
        .collapsible(false)
        .resizable(false)
        .pivot(egui::Align2::CENTER_CENTER)
        .fixed_pos(scene.center())
        .open(&mut state.show_help)
        // its lines are columns: never wrapped into each other
        .show(ctx, |ui| ui.add(egui::Label::new(egui::RichText::new(HELP).monospace()).extend()));
}

fn human_bytes(b: u64) -> String {
    if b >= 1 << 20 {
        format!("{:.2} MiB", b as f64 / f64::from(1u32 << 20))
    } else if b >= 1 << 10 {
        format!("{:.1} KiB", b as f64 / 1024.0)
    } else {
        format!("{b} B")
    }
}

/// What the last picks measure, as VMD's labels do: the distance between the last two (each atom
/// by its number, 1-based, and its position when picked, Å), and the angle at the middle one of
/// the last three. Nothing for a single pick.
pub fn measurements(picks: &[(usize, [f32; 3])]) -> Vec<String> {
    let at = |k: usize| {
        picks
            .len()
            .checked_sub(k)
            .and_then(|i| picks.get(i))
            .map(|&(a, p)| (a + 1, glam::DVec3::from_array(p.map(f64::from))))
    };
    let mut out = Vec::new();
    // a measurement of one atom with itself (the same atom picked twice) measures nothing
    if let (Some((b, pb)), Some((a, pa))) = (at(2), at(1))
        && a != b
    {
        out.push(format!("distance atom {b} – atom {a}: {:.3} Å", pa.distance(pb)));
        if let Some((c, pc)) = at(3).filter(|&(c, _)| c != a && c != b) {
            let angle = (pc - pb).angle_between(pa - pb).to_degrees();
            out.push(format!("angle atom {c} – atom {b} – atom {a}: {angle:.2}°"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{Atom, Element, Topology};

    /// A followed file written again from its start holds no whole frame for a while: the line
    /// says so, and that the image is the last frame read, not a "frame 0 of 0".
    #[test]
    fn the_frame_line_of_a_file_with_no_whole_frame_says_so() {
        let mut facts = FileFacts { time: Some(12.5), frame_shown: Some(4), ..FileFacts::default() };
        assert_eq!(frame_line(&facts, 4, 9), "frame 4 of 9, t = 12.50 ps");
        assert_eq!(
            frame_line(&facts, 0, 0),
            "the file holds no whole frame now; the image shows the last one read, t = 12.50 ps"
        );
        facts.frame_shown = None;
        assert_eq!(frame_line(&facts, 0, 0), "the file holds no whole frame yet");
    }

    #[test]
    fn a_picked_atom_is_described_as_vmd_would() {
        let ca = Atom {
            name: "CA".into(),
            element: Element::C,
            residue_name: "ALA".into(),
            residue_number: 45,
            chain: "A".into(),
            ..Atom::default()
        };
        let t = Topology { atoms: vec![Atom::default(), ca], bonds: vec![] };
        assert_eq!(
            describe_atom(&t, 1, [1.0, -2.5, 3.25]),
            "atom 2 CA (C), ALA 45, chain A\nat (1.000, -2.500, 3.250) Å"
        );
        // what a bare trajectory knows: the number and the position
        assert_eq!(describe_atom(&t, 0, [0.0; 3]), "atom 1\nat (0.000, 0.000, 0.000) Å");
        // a PDB's temperature factor
        let hot = Topology { atoms: vec![Atom { beta: 39.83, ..t.atoms[1].clone() }], bonds: vec![] };
        assert_eq!(
            describe_atom(&hot, 0, [0.0; 3]),
            "atom 1 CA (C), ALA 45, chain A, beta 39.83\nat (0.000, 0.000, 0.000) Å"
        );
        // a LAMMPS dump's atom: its type, said as one
        let typed = Topology { atoms: vec![Atom { name: "2".into(), ..Atom::default() }], bonds: vec![] };
        assert_eq!(describe_atom(&typed, 0, [0.0; 3]), "atom 1, type 2\nat (0.000, 0.000, 0.000) Å");
    }

    #[test]
    fn the_last_picks_give_a_distance_and_an_angle() {
        assert!(measurements(&[]).is_empty());
        assert!(measurements(&[(4, [0.0; 3])]).is_empty());
        // a 3-4-5 triangle: atom 11 at the right angle
        let two = [(4, [3.0, 0.0, 0.0]), (10, [0.0, 0.0, 0.0])];
        assert_eq!(measurements(&two), ["distance atom 5 – atom 11: 3.000 Å"]);
        let three = [(4, [3.0, 0.0, 0.0]), (10, [0.0, 0.0, 0.0]), (7, [0.0, 4.0, 0.0])];
        assert_eq!(
            measurements(&three),
            ["distance atom 11 – atom 8: 4.000 Å", "angle atom 5 – atom 11 – atom 8: 90.00°"]
        );
        // only the last three count; a water's H–O–H
        let (o, h1, h2) = ([0.0f32, 0.0, 0.0], [0.9572f32, 0.0, 0.0], [-0.239_987f32, 0.926_627, 0.0]);
        let m = measurements(&[(0, [9.0; 3]), (1, h1), (0, o), (2, h2)]);
        assert_eq!(m, ["distance atom 1 – atom 3: 0.957 Å", "angle atom 2 – atom 1 – atom 3: 104.52°"]);
        // an atom with itself measures nothing: no distance of 0, no angle of NaN (or of 0° for
        // an atom, another and the first again)
        assert!(measurements(&[(4, [3.0, 0.0, 0.0]), (4, [3.0, 0.0, 0.0])]).is_empty());
        let back = [(4, [3.0, 0.0, 0.0]), (10, [0.0, 0.0, 0.0]), (4, [3.0, 0.0, 0.0])];
        assert_eq!(measurements(&back), ["distance atom 11 – atom 5: 3.000 Å"]);
        let again = [(7, [0.0, 4.0, 0.0]), (4, [3.0, 0.0, 0.0]), (4, [3.0, 0.0, 0.0])];
        assert!(measurements(&again).is_empty());
    }
}
