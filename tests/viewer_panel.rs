//! The viewer's egui panel, driven through egui_kittest with no renderer: switching shader versions,
//! playback buttons at both ends in loop, once and bounce, seeking with the frame slider, the colour
//! modes, the orthographic and the periodic cell's toggles.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use std::time::{Duration, Instant};

use atomcast::app::appearance::ColorMode;
use atomcast::app::panel::{PanelState, show_side_panel};
use atomcast::app::playback::PlayMode;
use atomcast::render::ShaderVersion;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};

fn harness(frames: usize) -> Harness<'static, PanelState> {
    Harness::builder().with_size(egui::vec2(420.0, 1400.0)).build_ui_state(
        |ui, state: &mut PanelState| {
            show_side_panel(ui, state, Instant::now());
        },
        PanelState::new(frames),
    )
}

#[test]
fn clicking_a_version_switches_the_shader_and_shows_its_summary() {
    let mut h = harness(10);
    assert_eq!(h.state().version, ShaderVersion::Best, "best is the default");
    for &v in ShaderVersion::all() {
        h.get_by_label(v.name()).click();
        h.run();
        assert_eq!(h.state().version, v);
        // each version's one-line summary is on the panel
        h.get_by_label(v.summary());
    }
}

/// Back and Step stop at the ends playing once (or bouncing); looping they go round, as VMD's
/// prev and next do in its loop style: Back at the first frame shows the last, Step at the last
/// the first.
#[test]
fn step_buttons_stop_at_the_ends_or_go_round_a_loop() {
    let mut h = harness(3);
    h.get_by_label("once").click();
    h.run();
    h.get_by_label("Back").click();
    h.run();
    assert_eq!(h.state().playback.current(), 0, "no frame before the first");
    for _ in 0..4 {
        h.get_by_label("Step").click();
        h.run();
    }
    assert_eq!(h.state().playback.current(), 2, "no frame after the last");
    h.get_by_label("loop").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    assert_eq!(h.state().playback.current(), 0, "looping, the first frame comes after the last");
    h.get_by_label("Back").click();
    h.run();
    assert_eq!(h.state().playback.current(), 2, "and the last before the first");
    h.get_by_label("First").click();
    h.run();
    assert_eq!(h.state().playback.current(), 0);
    h.get_by_label("Last").click();
    h.run();
    assert_eq!(h.state().playback.current(), 2);
}

/// Press the mode's radio button, go to the last frame, press Play, and advance time by one period.
fn play_past_the_end(mode: &str) -> PanelState {
    let mut h = harness(3);
    h.get_by_label(mode).click();
    h.run();
    h.get_by_label("Last").click();
    h.run();
    h.get_by_label("Play").click();
    h.run();
    h.get_by_label("Pause"); // the button turns into Pause (get_by_label panics when absent)
    let mut state = h.state().clone();
    let due = state.playback.next_due();
    if let Some(due) = due {
        state.playback.tick(due + Duration::from_millis(1));
    }
    state
}

#[test]
fn playing_at_the_end_loops_stops_or_bounces() {
    let looped = play_past_the_end("loop");
    assert_eq!(looped.playback.mode(), PlayMode::Loop);
    assert_eq!(looped.playback.current(), 0, "loop wraps to the first frame");
    assert!(looped.playback.is_playing());

    // once, started at the last frame, starts over from the first and moves on
    let once = play_past_the_end("once");
    assert_eq!(once.playback.mode(), PlayMode::Once);
    assert_eq!(once.playback.current(), 1);

    let bounced = play_past_the_end("bounce");
    assert_eq!(bounced.playback.mode(), PlayMode::Bounce);
    assert_eq!(bounced.playback.current(), 1, "bounce turns back from the last frame");
    assert_eq!(bounced.playback.direction(), -1);
}

#[test]
fn once_stops_on_the_last_frame_and_the_button_says_play_again() {
    let mut h = harness(3);
    h.get_by_label("once").click();
    h.run();
    h.get_by_label("Play").click();
    h.run();
    let mut t = Instant::now();
    for _ in 0..5 {
        t += Duration::from_millis(150);
        h.state_mut().playback.tick(t);
    }
    h.run();
    assert_eq!(h.state().playback.current(), 2);
    assert!(!h.state().playback.is_playing());
    h.get_by_label("Play");
}

#[test]
fn the_frame_slider_seeks() {
    let mut h = harness(50);
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "frame").set_value_accesskit(37.0);
    h.run();
    assert_eq!(h.state().playback.current(), 37);
    h.get_by_label("frame 37 of 50");
}

/// A refused key's reason leaves the status line once the panel's version radio picks the version
/// that key needs: the refusal no longer holds.
#[test]
fn a_version_picked_in_the_panel_clears_a_refusal() {
    let mut h = harness(3);
    h.state_mut().version = ShaderVersion::V2;
    assert!(!h.state_mut().toggle_by_key("d"));
    h.run();
    assert!(h.state().status.contains("best's"), "{}", h.state().status);
    click(&mut h, "best");
    assert_eq!((h.state().version, h.state().status.as_str()), (ShaderVersion::Best, ""));
}

/// Click the widget labelled `label` and let the panel take it.
fn click(h: &mut Harness<'static, PanelState>, label: &str) {
    h.get_by_label(label).click();
    h.run();
}

#[test]
fn the_cell_toggle_works_only_where_the_file_gives_a_cell() {
    let mut h = harness(3);
    assert!(!h.state().show_cell, "off by default");
    click(&mut h, "periodic cell (C)");
    assert!(!h.state().show_cell, "no periodic cell: the toggle is disabled");
    h.state_mut().facts.cell = Some([[30.0, 0.0, 0.0], [0.0, 30.0, 0.0], [0.0, 0.0, 30.0]]);
    h.run();
    click(&mut h, "periodic cell (C)");
    assert!(h.state().show_cell);
    click(&mut h, "periodic cell (C)");
    assert!(!h.state().show_cell);
}

/// Where the file gives no cell the cell and whole-molecule boxes show unticked (nothing is drawn
/// or made whole), and the choice stays for the next file with a cell.
#[test]
fn without_a_cell_its_boxes_show_unticked_and_the_choice_stays() {
    let mut h = harness(3);
    (h.state_mut().show_cell, h.state_mut().whole) = (true, true);
    h.run();
    for label in ["periodic cell (C)", "whole molecules (W)"] {
        let shown = format!("{:?}", h.get_by_label(label).accesskit_node().toggled());
        assert!(shown.contains("False"), "{label}: {shown}");
    }
    assert!(h.state().show_cell && h.state().whole, "the choice is kept");
    h.state_mut().facts.cell = Some([[30.0, 0.0, 0.0], [0.0, 30.0, 0.0], [0.0, 0.0, 30.0]]);
    h.run();
    let shown = format!("{:?}", h.get_by_label("periodic cell (C)").accesskit_node().toggled());
    assert!(shown.contains("True"), "{shown}");
}

/// The depth cue is `best`'s alone: its toggle works there, shows the strength while on, and is
/// disabled under a teaching stage.
#[test]
fn the_depth_cue_toggle_works_for_best_only() {
    let mut h = harness(3);
    assert!(!h.state().depth_cue, "off by default");
    assert_eq!(h.query_all_by_label("strength").count(), 0, "no strength while off");
    click(&mut h, "depth cue (D)");
    assert!(h.state().depth_cue);
    assert!(h.query_all_by_label("strength").count() > 0, "the strength while on");
    click(&mut h, "depth cue (D)");
    assert!(!h.state().depth_cue);
    h.state_mut().version = ShaderVersion::V4;
    h.run();
    click(&mut h, "depth cue (D)");
    assert!(!h.state().depth_cue, "v4 draws no depth cue: the toggle is disabled");
}

/// A toggle's key obeys its checkbox's rule: no cell or whole molecules without a cell in the file,
/// no depth cue under a teaching stage, and the status line says why until a key does something;
/// with them, each key flips its toggle and back.
#[test]
fn keys_toggle_only_what_their_checkbox_could() {
    let mut s = PanelState::new(3);
    for key in ["c", "C", "w", "W"] {
        assert!(!s.toggle_by_key(key), "{key} without a cell");
    }
    assert!(!s.show_cell && !s.whole);
    assert!(s.status.contains("no periodic cell"), "{}", s.status);
    s.version = ShaderVersion::V2;
    assert!(!s.toggle_by_key("d") && !s.depth_cue, "D under v2");
    assert!(s.status.contains("best's") && s.status.contains("v2"), "{}", s.status);
    s.version = ShaderVersion::Best;
    s.facts.cell = Some([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]);
    // the refusal stays until a key does something, then goes: it no longer holds
    assert!(s.status.contains("best's"), "{}", s.status);
    for key in ["c", "d", "w", "o"] {
        assert!(s.toggle_by_key(key), "{key}");
        assert_eq!(s.status, "", "after {key}");
    }
    // other news is not a refusal: a key leaves it, even where it came after a refusal
    s.status = "saved atomcast-1.png".into();
    s.acted();
    assert_eq!(s.status, "saved atomcast-1.png");

    assert!(s.show_cell && s.depth_cue && s.whole && s.orthographic);
    for key in ["C", "D", "W", "O"] {
        assert!(s.toggle_by_key(key), "{key}");
    }
    assert!(!s.show_cell && !s.depth_cue && !s.whole && !s.orthographic);
    assert!(!s.toggle_by_key("x"));
    // news put on the line after a refusal stays when a key does something
    s.version = ShaderVersion::V2;
    assert!(!s.toggle_by_key("d"));
    s.status = "cannot read frame 5".into();
    s.version = ShaderVersion::Best;
    assert!(s.toggle_by_key("d"));
    assert_eq!(s.status, "cannot read frame 5");
}

#[test]
fn every_colour_mode_is_a_button() {
    let mut h = harness(3);
    for m in ColorMode::all() {
        click(&mut h, m.name());
        assert_eq!(h.state().color_mode, m);
    }
}

#[test]
fn the_orthographic_toggle_switches_the_projection_flag() {
    let mut h = harness(3);
    assert!(!h.state().orthographic, "perspective by default");
    click(&mut h, "orthographic (O)");
    assert!(h.state().orthographic);
}

#[test]
fn a_selection_is_applied_from_a_preset_or_by_enter_and_its_error_is_shown() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, applied): &mut (PanelState, usize)| {
            if show_side_panel(ui, state, Instant::now()).apply_selection {
                *applied += 1;
            }
        },
        (PanelState::new(3), 0),
    );
    assert_eq!(h.state().0.selection, "all");
    // a preset sets the expression and asks for it at once
    h.get_by_label("not water").click();
    h.run();
    assert_eq!((h.state().0.selection.as_str(), h.state().1), ("not water", 1));
    // an expression typed in applies with Enter
    h.state_mut().0.selection.clear();
    h.run();
    // the selection's field is the first text field (the files to open come last)
    h.get_all_by_role(egui::accesskit::Role::TextInput).next().unwrap().focus();
    h.run();
    h.get_all_by_role(egui::accesskit::Role::TextInput).next().unwrap().type_text("resid 1 to 9");
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!((h.state().0.selection.as_str(), h.state().1), ("resid 1 to 9", 2));
    // what the viewer answers: how many atoms it draws, or why it refused
    h.state_mut().0.facts.atoms = 47_681;
    h.state_mut().0.facts.shown = 3_341;
    h.state_mut().0.selection_error = Some("selection `x`: `x` at column 1: unknown word".into());
    h.run();
    h.get_by_label("3341 of 47681 atoms shown");
    h.get_by_label("selection `x`: `x` at column 1: unknown word");
    // VMD's "update selection every frame": off until asked for
    assert!(!h.state().0.update_selection);
    h.get_by_label("update every frame").click();
    h.run();
    assert!(h.state().0.update_selection);
}

/// A selection applied with Enter and refused keeps the keyboard, so that the keys typed next mend
/// it instead of working the scene's shortcuts (S saves an image, O turns the projection); one
/// taken lets it go, as Enter does.
#[test]
fn a_selection_refused_after_enter_keeps_the_keyboard() {
    use egui_kittest::kittest::NodeT;
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, state: &mut PanelState| {
            if show_side_panel(ui, state, Instant::now()).apply_selection {
                // what the viewer answers to the expression
                state.selection_error = (state.selection != "protein").then(|| "selection: unknown word".into());
            }
        },
        PanelState::new(3),
    );
    let field = |h: &Harness<'static, PanelState>| {
        h.get_all_by_role(egui::accesskit::Role::TextInput).next().unwrap().accesskit_node().is_focused()
    };
    for (typed, kept) in [("bogus stuff", true), ("protein", false)] {
        h.state_mut().selection.clear();
        h.run();
        h.get_all_by_role(egui::accesskit::Role::TextInput).next().unwrap().focus();
        h.run();
        h.get_all_by_role(egui::accesskit::Role::TextInput).next().unwrap().type_text(typed);
        h.run();
        h.key_press(egui::Key::Enter);
        h.run();
        assert_eq!(h.state().selection, typed);
        assert_eq!(field(&h), kept, "{typed}");
    }
}

#[test]
fn the_whole_molecules_toggle_works_only_where_the_file_gives_a_cell() {
    let mut h = harness(3);
    assert!(!h.state().whole, "off by default");
    click(&mut h, "whole molecules (W)");
    assert!(!h.state().whole, "no periodic cell: the toggle is disabled");
    h.state_mut().facts.cell = Some([[30.0, 0.0, 0.0], [0.0, 30.0, 0.0], [0.0, 0.0, 30.0]]);
    h.run();
    click(&mut h, "whole molecules (W)");
    assert!(h.state().whole);
}

/// The atoms the whole molecules are put around (`--center`) are typed on the panel, under whole
/// molecules, where the file gives a cell: Enter or *Centre* asks the viewer for them, and the
/// viewer's refusal shows in red.
#[test]
fn the_centre_of_whole_molecules_is_typed_and_applied_with_enter_or_its_button() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, applied): &mut (PanelState, usize)| {
            if show_side_panel(ui, state, Instant::now()).apply_center {
                *applied += 1;
            }
        },
        (PanelState::new(3), 0),
    );
    assert!(h.query_by_label("Centre").is_none(), "no cell: nothing to centre in");
    h.state_mut().0.facts.cell = Some([[30.0, 0.0, 0.0], [0.0, 30.0, 0.0], [0.0, 0.0, 30.0]]);
    h.run();
    h.get_by_label("Centre").click();
    h.run();
    assert_eq!((h.state().0.center.as_str(), h.state().1), ("", 1), "empty: as the file has them");
    // typed into its own text field, the first empty one (the selection's holds `all`, the files
    // to open come last), applied with Enter
    let empty = || egui_kittest::kittest::by().role(egui::accesskit::Role::TextInput).value("");
    h.get_all(empty()).next().unwrap().focus();
    h.run();
    h.get_all(empty()).next().unwrap().type_text("protein");
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!((h.state().0.center.as_str(), h.state().1), ("protein", 2));
    assert_eq!(h.state().0.selection, "all", "the selection's field is left as it was");
    h.state_mut().0.center_error = Some("`resname XYZ` matches no atom to centre on".into());
    h.run();
    h.get_by_label("`resname XYZ` matches no atom to centre on");
}

/// The atoms every frame is fitted on are typed under *Selection*: *Fit* asks the viewer for
/// them, the fit made shows as a line with the frame's RMSD, and the viewer's refusal in red.
#[test]
fn the_fit_is_typed_and_applied_with_its_button() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, applied): &mut (PanelState, usize)| {
            if show_side_panel(ui, state, Instant::now()).apply_fit {
                *applied += 1;
            }
        },
        (PanelState::new(3), 0),
    );
    h.state_mut().0.fit_atoms = "backbone".into();
    h.run();
    h.get_by_label("Fit").click();
    h.run();
    assert_eq!((h.state().0.fit_atoms.as_str(), h.state().1), ("backbone", 1));
    h.state_mut().0.facts.fit = Some(("backbone".into(), 4));
    h.state_mut().0.facts.fit_rmsd = Some(1.98123);
    h.state_mut().0.fit_error = Some("`name XX` matches fewer than three atoms to fit on".into());
    h.run();
    h.get_by_label("every frame fitted on `backbone` at frame 4");
    h.get_by_label("RMSD 1.981 Å from frame 4");
    h.get_by_label("`name XX` matches fewer than three atoms to fit on");
}

/// *Image (I)* asks the viewer for the scene alone, at the size its two fields hold (1920×1080
/// until changed) and the antialiasing of the third; the screenshot button asks for the window.
#[test]
fn the_image_button_asks_for_the_scene_at_the_size_of_its_fields() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, images, screenshots): &mut (PanelState, usize, usize)| {
            let actions = show_side_panel(ui, state, Instant::now());
            *images += usize::from(actions.image);
            *screenshots += usize::from(actions.screenshot);
        },
        (PanelState::new(3), 0, 0),
    );
    assert_eq!(h.state().0.image_size, [1920, 1080]);
    h.get_by_label("Image (I)").click();
    h.run();
    assert_eq!((h.state().1, h.state().2), (1, 0));
    h.get_by_label("Screenshot (S)").click();
    h.run();
    assert_eq!((h.state().1, h.state().2), (1, 1));
    // the fields show the size, and the antialiasing (none until changed)
    h.get_by_value("w 1920");
    h.get_by_value("h 1080");
    assert_eq!(h.state().0.image_antialias, 1);
    h.get_by_value("aa 1");
    h.state_mut().0.image_antialias = 3;
    h.run();
    h.get_by_value("aa 3");
}

/// The files to open are typed in the File section's field and asked for with Enter or *Open*;
/// Ctrl+O (the viewer sets `focus_open`) gives that field the keyboard. Why the viewer refused
/// them shows in red.
#[test]
fn files_to_open_are_typed_in_the_file_section_and_asked_for() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, opened): &mut (PanelState, usize)| {
            *opened += usize::from(show_side_panel(ui, state, Instant::now()).open);
        },
        (PanelState::new(3), 0),
    );
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().1, 1);
    // Ctrl+O: typing goes to the field at once
    h.state_mut().0.focus_open = true;
    h.run();
    assert!(h.get_all_by_role(egui::accesskit::Role::TextInput).last().unwrap().is_focused());
    h.event(egui::Event::Text("a".into()));
    h.run();
    assert_eq!(h.state().0.open, "a", "the field has the keyboard after focus_open");
    h.state_mut().0.open = "conf.gro traj.xtc".into();
    h.run();
    assert!(!h.state().0.focus_open, "asked for once");
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!((h.state().0.open.as_str(), h.state().1), ("conf.gro traj.xtc", 2));
    h.state_mut().0.open_error = Some("cannot open conf.gro".into());
    h.run();
    h.get_by_label("cannot open conf.gro");
}

/// The stride (VMD's step) is a field of the playback section: 1 until changed, and the step
/// buttons then move that many frames.
#[test]
fn the_stride_field_sets_the_frames_a_step_moves() {
    let mut h = harness(30);
    h.get_by_value("stride 1");
    h.state_mut().playback.set_stride(7);
    h.run();
    h.get_by_value("stride 7");
    h.get_by_label("Step").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    assert_eq!(h.state().playback.current(), 14);
    h.get_by_label("Back").click();
    h.run();
    assert_eq!(h.state().playback.current(), 7);
}

/// A stride longer than the file's frames (a 1-frame file opened on the way) is shown as it is and
/// kept: the field clamps what is typed, not what it is given.
#[test]
fn a_stride_past_the_frames_stays() {
    let mut h = harness(1);
    h.state_mut().playback.set_stride(5);
    h.run();
    h.run();
    h.get_by_value("stride 5");
    assert_eq!(h.state().playback.stride(), 5);
}

/// The picks over the scene: a ring on each atom, a dashed line between each two picked one after
/// the other with its length, and the angle at the middle one, as the terminal gives them; an atom
/// behind the eye is not drawn, and nothing lies outside the scene.
#[test]
fn picks_are_marked_over_the_scene_with_their_distances_and_angle() {
    use atomcast::app::panel::{PickMark, show_pick_marks};
    use glam::DVec3;
    let water = [DVec3::new(0.9572, 0.0, 0.0), DVec3::ZERO, DVec3::new(-0.2400, 0.9266, 0.0)];
    let at = [egui::pos2(500.0, 300.0), egui::pos2(420.0, 300.0), egui::pos2(400.0, 220.0)];
    let marks: Vec<Option<PickMark>> = (0..3).map(|k| Some(PickMark { at: at[k], position: water[k] })).collect();
    let scene = egui::Rect::from_min_max(egui::pos2(300.0, 0.0), egui::pos2(800.0, 600.0));
    let shapes_of = |marks: Vec<Option<PickMark>>| {
        let mut h = Harness::builder().with_size(egui::vec2(800.0, 600.0)).build_ui(move |ui| {
            show_pick_marks(ui.ctx(), scene, &marks, [0.0; 3]);
        });
        h.run();
        let texts: Vec<String> = h
            .output()
            .shapes
            .iter()
            .filter_map(|c| match &c.shape {
                egui::Shape::Text(t) => Some(t.galley.text().to_string()),
                _ => None,
            })
            .collect();
        let circles = h.output().shapes.iter().filter(|c| matches!(c.shape, egui::Shape::Circle(_))).count();
        // the marks' shapes (the harness paints a background of its own) are clipped to the scene
        let marks = |s: &egui::Shape| {
            matches!(s, egui::Shape::Circle(_) | egui::Shape::Text(_) | egui::Shape::LineSegment { .. })
        };
        let clipped = h.output().shapes.iter().filter(|c| marks(&c.shape)).all(|c| c.clip_rect == scene);
        (texts, circles, clipped)
    };
    let (texts, circles, clipped) = shapes_of(marks.clone());
    assert_eq!(circles, 3);
    assert!(clipped, "painted outside the scene");
    // a water's two O–H bonds and its H–O–H angle, each label twice (its shadow and itself)
    let count = |label: &str| texts.iter().filter(|t| *t == label).count();
    assert_eq!((count("0.96 Å"), count("104.5°"), texts.len()), (4, 2, 6), "{texts:?}");
    // the first atom behind the eye: no ring, no line to it, no angle
    let mut hidden = marks;
    hidden[0] = None;
    let (texts, circles, _) = shapes_of(hidden);
    assert_eq!(circles, 2);
    assert!(texts.iter().all(|t| !t.ends_with('°')) && texts.len() == 2, "{texts:?}");
    // yellow over a dark background, violet over a light one (the yellow vanished on white)
    use atomcast::app::panel::{PICK_COLOUR, PICK_COLOUR_ON_LIGHT, pick_colours};
    assert_eq!(pick_colours([0.1, 0.1, 0.12]).0, PICK_COLOUR);
    assert_eq!(pick_colours([1.0, 1.0, 1.0]), (PICK_COLOUR_ON_LIGHT, egui::Color32::WHITE));
}

/// In van der Waals mode the radius slider is the scale of the radii (VMD's sphere scale): the
/// 1.2 Å the window stores reads 1, 0.6 Å reads 0.5, and the fixed radius's label is gone. Each
/// mode keeps its own value: back to fixed, the fixed radius is the one left (a scale of 3 was a
/// fixed radius of 3.6 Å).
#[test]
fn the_van_der_waals_slider_reads_the_scale() {
    use atomcast::app::appearance::RadiusMode;
    let mut h = harness(1);
    let value_of = |h: &Harness<'static, PanelState>, label: &str| -> Vec<String> {
        h.query_all_by_label(label).filter_map(|n| n.value()).collect()
    };
    assert_eq!(value_of(&h, "radius (Å)"), ["1.20"]);
    h.get_by_label("van der Waals").click();
    h.run();
    assert_eq!(h.state().radius_mode, RadiusMode::VanDerWaals);
    assert!(h.query_by_label("radius (Å)").is_none());
    assert_eq!(value_of(&h, "× van der Waals"), ["1.00"]);
    h.state_mut().radius = 0.6;
    h.run();
    assert_eq!(value_of(&h, "× van der Waals"), ["0.50"]);
    h.get_by_label("fixed").click();
    h.run();
    assert_eq!(value_of(&h, "radius (Å)"), ["1.20"]);
    h.state_mut().radius = 2.0;
    h.get_by_label("van der Waals").click();
    h.run();
    assert_eq!(value_of(&h, "× van der Waals"), ["0.50"]);
    h.get_by_label("fixed").click();
    h.run();
    assert_eq!(h.state().radius, 2.0);
}

/// The panel can be hidden from a button (and P), the scene then taking the whole window.
#[test]
fn the_panel_hides_from_its_button() {
    let mut h = harness(3);
    assert!(h.state().show_panel);
    h.get_by_label("Hide panel (P)").click();
    h.run();
    assert!(!h.state().show_panel);
}

/// With the panel hidden, news (the status line, a refused file) shows over the scene for a few
/// seconds after it changes, then the scene is clear; with the panel shown it is on the panel.
#[test]
fn news_shows_over_the_scene_while_the_panel_is_hidden() {
    use atomcast::app::panel::show_status_over_scene;
    let t0 = Instant::now();
    let scene = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(800.0, 600.0));
    let mut h = Harness::builder().with_size(egui::vec2(800.0, 600.0)).build_ui_state(
        move |ui, (state, now): &mut (PanelState, Instant)| {
            show_status_over_scene(ui.ctx(), state, scene, *now);
        },
        (PanelState::new(3), t0),
    );
    h.state_mut().0.status = "saved atomcast-1.png".into();
    h.run();
    assert!(h.query_by_label("saved atomcast-1.png").is_none(), "shown over the scene with the panel there");
    h.state_mut().0.show_panel = false;
    h.state_mut().0.status = "saved atomcast-2.png".into();
    h.run();
    h.get_by_label("saved atomcast-2.png");
    h.state_mut().1 = t0 + Duration::from_secs(7);
    h.run();
    assert!(h.query_by_label("saved atomcast-2.png").is_none(), "still shown after seven seconds");
    h.state_mut().0.open_error = Some("cannot open: No such file (x.pdb)".into());
    h.run();
    h.get_by_label("cannot open: No such file (x.pdb)");
    // a new status later shows alone: the refusal, old news by then, does not come back with it
    h.state_mut().1 = t0 + Duration::from_secs(20);
    h.state_mut().0.status = "saved atomcast-3.png".into();
    h.run();
    h.get_by_label("saved atomcast-3.png");
    assert!(h.query_by_label("cannot open: No such file (x.pdb)").is_none(), "old news shown again");
}

/// The picked atom's section has a Clear button (as VMD's Delete All of its labels), and only
/// where there is a pick.
#[test]
fn the_picks_are_cleared_by_a_button() {
    let mut h = Harness::builder().with_size(egui::vec2(420.0, 1800.0)).build_ui_state(
        |ui, (state, cleared): &mut (PanelState, usize)| {
            *cleared += usize::from(show_side_panel(ui, state, Instant::now()).clear_picks);
        },
        (PanelState::new(3), 0),
    );
    h.run();
    assert!(h.query_by_label("Clear").is_none(), "a Clear button with no pick");
    h.state_mut().0.picked = Some("atom 1 N (N), ALA 1\nat (0.000, 0.000, 0.000) Å".into());
    h.run();
    h.get_by_label("Clear").click();
    h.run();
    assert_eq!(h.state().1, 1);
}

/// A radius given on the command line past the slider's range stays what was asked for, as
/// `atomcast render` draws it (the slider clamped `--radius 10` to 4 Å); the slider's own range
/// still bounds what is typed on it.
#[test]
fn a_radius_past_the_sliders_range_stays() {
    use atomcast::app::appearance::RadiusMode;
    let mut h = harness(1);
    h.state_mut().radius = 10.0;
    h.run();
    h.run();
    assert_eq!(h.state().radius, 10.0);
    h.get_by_label("van der Waals").click();
    h.run();
    assert_eq!(h.state().radius_mode, RadiusMode::VanDerWaals);
    h.state_mut().radius = 12.0;
    h.run();
    assert_eq!(h.state().radius, 12.0, "the scale past its slider stays too");
    h.get_by_label("fixed").click();
    h.run();
    assert_eq!(h.state().radius, 10.0, "and the fixed radius");
}

/// The File section counts atoms and frames in words that agree with the count.
#[test]
fn the_file_section_counts_in_the_singular_for_one() {
    let mut h = harness(1);
    h.state_mut().facts.atoms = 1890;
    h.run();
    h.get_by_label("1890 atoms, 1 frame");
    let mut h = harness(10);
    h.state_mut().facts.atoms = 1;
    h.run();
    h.get_by_label("1 atom, 10 frames");
}

/// What the readers warned of as the files were opened shows in the file section (a file cut
/// inside a frame: the frames after it are missing).
#[test]
fn what_the_reader_warned_of_shows_in_the_file_section() {
    let mut h = harness(1);
    h.state_mut().facts.warnings = vec!["incomplete frame at byte 165188 ignored (cut.xtc)".into()];
    h.run();
    h.get_by_label("warning: incomplete frame at byte 165188 ignored (cut.xtc)");
}

/// The window's rate shows only while it redraws: once it has not redrawn for a second the line
/// says so, as the scene's does, and the panel asks for the redraw that turns it idle.
#[test]
fn the_window_rate_is_shown_only_while_the_window_redraws() {
    for (ago, shown) in [
        (Duration::ZERO, "window: 82.9 redraws/s, last 3.00 ms"),
        (Duration::from_secs(5), "window: idle, its last redraw took 3.00 ms"),
    ] {
        let mut state = PanelState::new(10);
        state.stats.fps = 82.9;
        state.stats.frame_time = Duration::from_millis(3);
        state.stats.redrawn_at = Instant::now().checked_sub(ago);
        let h = Harness::builder().with_size(egui::vec2(420.0, 1400.0)).build_ui_state(
            |ui, state: &mut PanelState| {
                show_side_panel(ui, state, Instant::now());
            },
            state,
        );
        h.get_by_label(shown);
        // while it redraws, the panel asks for the redraw that will find it idle; idle, no more
        let asked = h.ctx.repaint_causes().iter().any(|c| c.file.ends_with("panel.rs"));
        assert_eq!(asked, ago.is_zero(), "{shown}: {:?}", h.ctx.repaint_causes());
    }
}

#[test]
fn the_scene_rate_is_shown_only_while_the_scene_is_drawn() {
    // a paused, unmoved scene is not drawn again: its last rate stayed on the panel as if it
    // were still being drawn
    for (ago, shown) in [
        (Duration::ZERO, "scene: 9.8 fps, 12.50 ms a frame"),
        (Duration::from_secs(5), "scene: idle, its last frame took 12.50 ms"),
    ] {
        let mut state = PanelState::new(10);
        state.stats.scene_fps = 9.8;
        state.stats.scene_time = Duration::from_micros(12_500);
        state.stats.scene_drawn_at = Instant::now().checked_sub(ago);
        let h = Harness::builder().with_size(egui::vec2(420.0, 1400.0)).build_ui_state(
            |ui, state: &mut PanelState| {
                show_side_panel(ui, state, Instant::now());
            },
            state,
        );
        h.get_by_label(shown);
        let other = if ago.is_zero() { "scene: idle" } else { "scene: 9.8 fps" };
        assert!(h.query_by_label_contains(other).is_none(), "{other:?} shown beside {shown:?}");
    }
}

#[test]
fn a_frame_that_cannot_be_read_is_named_beside_the_frame_the_image_shows() {
    let mut h = harness(10);
    h.state_mut().playback.seek(1);
    h.state_mut().facts.time = Some(0.0);
    h.state_mut().facts.frame_shown = Some(0);
    h.run();
    // not yet known to fail: the frame line is the plain one
    h.get_by_label("frame 1 of 10, t = 0.00 ps");
    h.state_mut().facts.unreadable = Some((1, "the compressed positions are damaged (x.xtc: byte 165188)".into()));
    h.run();
    h.get_by_label(
        "frame 1 of 10 cannot be read (the compressed positions are damaged (x.xtc: byte 165188)); the image shows frame 0, t = 0.00 ps",
    );
    // playback moved on to a frame that reads: the line is the plain one again
    h.state_mut().playback.seek(2);
    h.state_mut().facts.frame_shown = Some(2);
    h.state_mut().facts.time = Some(200.0);
    h.run();
    h.get_by_label("frame 2 of 10, t = 200.00 ps");
}

/// The help overlay sits in the middle of the scene, right of the panel, not of the whole window.
#[test]
fn the_help_sits_in_the_middle_of_the_scene() {
    let scene = egui::Rect::from_min_max(egui::pos2(300.0, 0.0), egui::pos2(1280.0, 800.0));
    let mut state = PanelState::new(3);
    state.show_help = true;
    let mut h = Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_ui_state(
        move |ui, state: &mut PanelState| atomcast::app::panel::show_help(ui.ctx(), state, scene),
        state,
    );
    h.run();
    let help = h.get_by_label_contains("Ctrl+Q").rect();
    let centre = help.center();
    assert!(
        (centre.x - scene.center().x).abs() < 40.0,
        "the help's centre {centre:?}, the scene's {:?}",
        scene.center()
    );
    assert!(
        (centre.y - scene.center().y).abs() < 40.0,
        "the help's centre {centre:?}, the scene's {:?}",
        scene.center()
    );
}

/// Numbers typed into the panel's fields: a light direction typed to 0, 0, 0 keeps the last one (it
/// lights nothing, and the image command's `--light` refuses it), and the status line says so; `NaN` is no number (it went to
/// the field's largest), and a van der Waals scale typed as `0.5` is 0.5 (each key's value went
/// back into the field, and `0` became the smallest scale).
#[test]
fn numbers_typed_into_the_fields_are_taken_as_typed_or_refused() {
    use atomcast::app::appearance::RadiusMode;
    use egui::accesskit::Role;
    let mut h = harness(3);
    h.state_mut().light.direction = [0.0, 0.0, 1.0];
    h.run();
    let typed = |h: &mut Harness<'static, PanelState>, label: &str, text: &str| {
        h.get_by_role_and_label(Role::SpinButton, label).focus();
        h.run();
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.run();
        h.get_by_role_and_label(Role::SpinButton, label).type_text(text);
        h.run();
        h.key_press(egui::Key::Enter);
        h.run();
    };
    typed(&mut h, "x", "0.5");
    assert_eq!(h.state().light.direction, [0.5, 0.0, 1.0], "a number typed is taken");
    typed(&mut h, "x", "0");
    typed(&mut h, "z", "0");
    assert_eq!(h.state().light.direction, [0.0, 0.0, 1.0], "no direction: the last one stays");
    assert!(h.state().status.contains("lights nothing"), "said on the status line: {}", h.state().status);
    typed(&mut h, "radius (Å)", "NaN");
    assert_eq!(h.state().radius, 1.2);
    typed(&mut h, "intensity", "nan");
    assert_eq!(h.state().light.intensity, 1.0);
    h.state_mut().radius_mode = RadiusMode::VanDerWaals;
    h.run();
    typed(&mut h, "× van der Waals", "0.5");
    assert!((h.state().radius - 0.6).abs() < 1e-6, "scale 0.5 of 1.2 Å: {}", h.state().radius);
    // a frame from the end, as --frame takes it: -1 is the last of the 3
    typed(&mut h, "frame", "-1");
    assert_eq!(h.state().playback.current(), 2);
    typed(&mut h, "frame", "-3");
    assert_eq!(h.state().playback.current(), 0);
}

/// A window made too narrow for the panel narrows it only while it is so narrow: with room again
/// the panel has the width it had (egui kept the narrow one: 278 of 300 points after a resize),
/// whether the window comes back at once or is dragged wider a few points at a time; a width the
/// user drags the panel to is the one that comes back. However narrow the window, the scene keeps
/// 100 points of it (down to a panel of 120).
#[test]
fn the_panel_gets_its_width_back_when_the_window_does() {
    let drawn = |h: &Harness<'static, PanelState>| h.state().panel_drawn.unwrap().0;
    let mut h = harness(10);
    h.set_size(egui::vec2(1100.0, 700.0));
    h.run();
    let wide = drawn(&h);
    assert!((wide - 300.0).abs() < 2.0, "{wide}");
    for steps in [false, true] {
        h.set_size(egui::vec2(200.0, 700.0));
        h.run();
        let narrow = drawn(&h);
        assert!(narrow < wide - 50.0, "the narrow window did not narrow the panel: {narrow}");
        // and the scene keeps a width of its own (the panel covered all of a 250-point window)
        h.set_size(egui::vec2(250.0, 700.0));
        h.run();
        assert!(drawn(&h) <= 150.5, "the panel leaves the scene {} of 250 points", 250.0 - drawn(&h));
        h.set_size(egui::vec2(200.0, 700.0));
        h.run();
        let widths: Vec<f32> = if steps { (21..=110).map(|k| 10.0 * k as f32).collect() } else { vec![1100.0] };
        for w in widths {
            h.set_size(egui::vec2(w, 700.0));
            h.run();
        }
        h.run();
        assert_eq!(drawn(&h), wide, "the width did not come back (in steps: {steps})");
    }
}
