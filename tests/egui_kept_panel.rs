//! The side panel's pixels kept between redraws (`KeptPanel`): a paint puts the panel's strip back
//! from a copy, paints again only the part of it where shapes changed, and paints what egui draws
//! over the scene, and that gives the same pixels as painting everything, over any scene.
//! Headless: the real panel and an egui label across its edge over the scene, painted by
//! egui_glow's painter into a framebuffer object.

#![allow(unsafe_code)] // the test's own framebuffer and its read-back
#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too: a failure is a test failure

use std::time::Instant;

use atomcast::app::egui_layer::{KeptPanel, PaintSetting};
use atomcast::app::panel::{PanelState, show_side_panel};
use atomcast::render::Headless;
use egui::epaint::ClippedShape;
use glow::HasContext;

const W: u32 = 900;
/// Tall enough that at 1.5 pixels per point the panel's frame line (≈ 490 points down) shows.
const H: u32 = 900;
const BACKGROUND: [f32; 3] = [0.1, 0.1, 0.12];
/// What the window's back buffer holds under the panel's strip before egui paints (it is not
/// cleared there: the kept panel puts its copy back, or clears and paints the strip whole).
const STALE: [f32; 3] = [1.0, 0.0, 1.0];

/// One run of the real panel and a label over the scene: its shapes, texture changes and the
/// panel's right edge (points).
fn run(ctx: &egui::Context, state: &mut PanelState, over_scene: &str) -> (Vec<ClippedShape>, egui::TexturesDelta, f32) {
    let ppp = ctx.pixels_per_point();
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(W as f32 / ppp, H as f32 / ppp))),
        ..Default::default()
    };
    let mut right = 0.0;
    let out = ctx.run_ui(input, |ui| {
        right = show_side_panel(ui, state, Instant::now()).panel_right;
        // across the panel's edge, on a translucent fill: the part over the panel is the kept
        // strip's, the rest is painted again, and a fill painted twice would show
        egui::Area::new(egui::Id::unique("over the scene")).fixed_pos(egui::pos2(240.0, 300.0)).show(ui.ctx(), |ui| {
            egui::Frame::new()
                .fill(egui::Color32::from_rgba_unmultiplied(255, 255, 0, 90))
                .inner_margin(8.0)
                .show(ui, |ui| ui.label(over_scene));
        });
    });
    (out.shapes, out.textures_delta, right)
}

/// A framebuffer to paint egui into, with egui's painter and context.
struct Canvas {
    h: Headless,
    fbo: glow::Framebuffer,
    painter: egui_glow::Painter,
    ctx: egui::Context,
    pixels_per_point: f32,
}

impl Canvas {
    /// The framebuffer as the window stands before egui paints: the scene (`scene`, flat) right
    /// of `panel_px`, and left of it whatever the back buffer held ([`STALE`]: the window clears
    /// nothing there); then `kept` paints `frame`; the pixels, RGBA8. No pixel of the strip may
    /// keep the stale colour.
    fn paint(
        &mut self,
        kept: &mut KeptPanel,
        frame: (Vec<ClippedShape>, egui::TexturesDelta),
        panel_px: u32,
        scene: [f32; 3],
    ) -> Vec<u8> {
        let gl = self.h.gl();
        unsafe {
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(self.fbo));
            gl.viewport(0, 0, W as i32, H as i32);
            gl.disable(glow::SCISSOR_TEST);
            gl.clear_color(scene[0], scene[1], scene[2], 1.0);
            gl.clear(glow::COLOR_BUFFER_BIT);
            gl.enable(glow::SCISSOR_TEST);
            gl.scissor(0, 0, panel_px as i32, H as i32);
            gl.clear_color(STALE[0], STALE[1], STALE[2], 1.0);
            gl.clear(glow::COLOR_BUFFER_BIT);
            gl.disable(glow::SCISSOR_TEST);
        }
        let pixels_per_point = self.pixels_per_point;
        let setting = PaintSetting { size: [W, H], pixels_per_point, panel_px, background: BACKGROUND };
        kept.paint(&self.ctx, &mut self.painter, Some(self.fbo), frame.0, frame.1, setting);
        let mut pixels = vec![0u8; (W * H * 4) as usize];
        unsafe {
            gl.disable(glow::SCISSOR_TEST);
            gl.bind_framebuffer(glow::READ_FRAMEBUFFER, Some(self.fbo));
            gl.read_buffer(glow::COLOR_ATTACHMENT0);
            gl.read_pixels(
                0,
                0,
                W as i32,
                H as i32,
                glow::RGBA,
                glow::UNSIGNED_BYTE,
                glow::PixelPackData::Slice(Some(&mut pixels)),
            );
        }
        let stale = STALE.map(|c| (c * 255.0).round() as u8);
        let left = pixels.chunks(4).enumerate().filter(|(i, _)| (*i as u32 % W) < panel_px);
        let kept_stale = left.filter(|(_, p)| p[..3] == stale).count();
        assert_eq!(kept_stale, 0, "{kept_stale} pixels of the panel's strip kept what the back buffer held");
        pixels
    }
}

fn differing(a: &[u8], b: &[u8]) -> usize {
    a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count()
}

#[test]
fn a_kept_panel_paints_the_pixels_of_a_full_paint_over_any_scene() {
    kept_panel_at_scale(1.0);
}

/// The same at 1.5 pixels per point (a fractional desktop scale): the changed part's edges fall
/// between points, and are rounded out to whole pixels.
#[test]
fn a_kept_panel_paints_the_pixels_of_a_full_paint_at_a_fractional_scale() {
    kept_panel_at_scale(1.5);
}

fn kept_panel_at_scale(ppp: f32) {
    let h = Headless::new(W, H).unwrap_or_else(|e| panic!("no headless OpenGL context: {e}"));
    let gl = h.gl_handle();
    let fbo = unsafe {
        let fbo = gl.create_framebuffer().unwrap();
        let color = gl.create_renderbuffer().unwrap();
        gl.bind_renderbuffer(glow::RENDERBUFFER, Some(color));
        gl.renderbuffer_storage(glow::RENDERBUFFER, glow::RGBA8, W as i32, H as i32);
        gl.bind_framebuffer(glow::FRAMEBUFFER, Some(fbo));
        gl.framebuffer_renderbuffer(glow::FRAMEBUFFER, glow::COLOR_ATTACHMENT0, glow::RENDERBUFFER, Some(color));
        assert_eq!(gl.check_framebuffer_status(glow::FRAMEBUFFER), glow::FRAMEBUFFER_COMPLETE);
        fbo
    };
    let painter = egui_glow::Painter::new(gl.clone(), "", None, true).unwrap();
    let mut kept = KeptPanel::new(&gl).unwrap();
    let mut c = Canvas { h, fbo, painter, ctx: egui::Context::default(), pixels_per_point: ppp };
    let ctx = c.ctx.clone();
    ctx.set_pixels_per_point(ppp);
    let mut state = PanelState::new(10);
    // the first runs lay the panel out, make the font atlas (every frame's line once) and run
    // egui's animations (one predicted 1/60 s a run) to their end: from then on a run repeats
    let mut textures = egui::TexturesDelta::default();
    for frame in (0..10).rev() {
        state.playback.seek(frame);
        let (_, t, _) = run(&ctx, &mut state, "over the scene");
        textures.append(t);
    }
    let (mut shapes, t, mut right) = run(&ctx, &mut state, "over the scene");
    textures.append(t);
    let mut runs = 1;
    loop {
        let (again, t, r) = run(&ctx, &mut state, "over the scene");
        textures.append(t);
        runs += 1;
        if again == shapes {
            break;
        }
        assert!(runs < 300, "the panel's shapes still change from one run to the next after {runs} runs");
        (shapes, right) = (again, r);
    }
    let panel_px = (right * ppp).round() as u32;
    assert!((100..W * 3 / 5).contains(&panel_px), "the panel ends at {panel_px} px");
    let scene = [0.2, 0.4, 0.8];
    let none = egui::TexturesDelta::default;

    // the pixels of painting everything, by a panel with nothing kept
    let reference = |c: &mut Canvas, frame: Vec<ClippedShape>, panel_px: u32, scene: [f32; 3]| {
        let mut k = KeptPanel::new(&gl).unwrap();
        let image = c.paint(&mut k, (frame, egui::TexturesDelta::default()), panel_px, scene);
        assert_eq!((k.reused, k.patched), (0, 0));
        k.destroy(&gl);
        image
    };

    // a first paint paints everything and keeps the strip; its repeat puts the strip back
    let first = c.paint(&mut kept, (shapes.clone(), textures), panel_px, scene);
    assert_eq!((kept.reused, kept.patched), (0, 0));
    let second = c.paint(&mut kept, (shapes.clone(), none()), panel_px, scene);
    assert_eq!(kept.reused, 1, "the second paint of the same shapes did not reuse the strip");
    assert_eq!(differing(&first, &second), 0, "the kept strip differs from the panel painted");

    // the panel is there (its pixels are not the background), and so is the label over the scene
    let at = |img: &[u8], x: u32, y: u32| -> [u8; 4] {
        let i = (((H - 1 - y) * W + x) * 4) as usize;
        [img[i], img[i + 1], img[i + 2], img[i + 3]]
    };
    let panel_pixels =
        (0..panel_px).flat_map(|x| (0..H).map(move |y| (x, y))).filter(|&(x, y)| at(&second, x, y)[0] > 100);
    assert!(panel_pixels.count() > 2000, "no panel text in the kept strip");
    let flat = scene.map(|c| (c * 255.0).round() as u8);
    let rows = (300.0 * ppp) as u32..(316.0 * ppp) as u32;
    let over: usize = (panel_px + 1..panel_px + 100)
        .flat_map(|x| rows.clone().map(move |y| (x, y)))
        .filter(|&(x, y)| at(&second, x, y)[..3] != flat[..])
        .count();
    assert!(over > 300, "the label over the scene is missing ({over} pixels)");

    // the scene changed under the same panel (an orbit): the strip is put back, and the label
    // painted over the new scene
    let moved = [0.7, 0.3, 0.1];
    let turned = c.paint(&mut kept, (shapes.clone(), none()), panel_px, moved);
    assert_eq!(kept.reused, 2);
    let full = reference(&mut c, shapes.clone(), panel_px, moved);
    assert_eq!(differing(&turned, &full), 0, "a kept panel over a new scene differs from painting it all");
    assert!(differing(&full, &second) > 10_000, "the scene did not change");

    // playback moved on: the frame line and the slider changed, and only their part of the strip
    // is painted again
    state.playback.seek(3);
    let (playing, t, _) = run(&ctx, &mut state, "over the scene");
    assert!(t.is_empty(), "frame 3's line needed new glyphs");
    let (again, _, _) = run(&ctx, &mut state, "over the scene");
    assert!(again == playing, "the panel at frame 3 still changes from one run to the next");
    let patched = c.paint(&mut kept, (playing.clone(), none()), panel_px, moved);
    assert_eq!((kept.reused, kept.patched), (2, 1), "the frame line's change was not painted alone");
    let full = reference(&mut c, playing.clone(), panel_px, moved);
    assert_eq!(differing(&patched, &full), 0, "a panel painted again in part differs from painting it all");
    assert!(differing(&patched, &turned) > 50, "the panel did not change with the frame");
    // the copy kept holds the part painted again: the next paint of the same shapes puts it back
    let kept_again = c.paint(&mut kept, (playing.clone(), none()), panel_px, moved);
    assert_eq!((kept.reused, kept.patched), (3, 1));
    assert_eq!(differing(&kept_again, &full), 0, "the copy of a panel painted again in part is stale");

    // the label across the panel's edge says something else: the part of it over the strip is
    // painted again (any new glyphs go to the painter first: then all is painted)
    let (other, t, _) = run(&ctx, &mut state, "something else over the scene");
    let relabelled = c.paint(&mut kept, (other.clone(), t), panel_px, moved);
    let full = reference(&mut c, other.clone(), panel_px, moved);
    assert_eq!(differing(&relabelled, &full), 0);
    let before = kept.patched;
    let back = c.paint(&mut kept, (playing.clone(), none()), panel_px, moved);
    assert_eq!(kept.patched, before + 1, "the label's change was not painted alone");
    assert_eq!(differing(&back, &patched), 0);

    // the same shapes with the panel's strip narrower: painted anew, then kept
    let narrower = c.paint(&mut kept, (shapes.clone(), none()), panel_px - 10, moved);
    let (reused, patched) = (kept.reused, kept.patched);
    let again = c.paint(&mut kept, (shapes.clone(), none()), panel_px - 10, moved);
    assert_eq!((kept.reused, kept.patched), (reused + 1, patched), "a strip of another width was put back");
    assert_eq!(differing(&narrower, &reference(&mut c, shapes.clone(), panel_px - 10, moved)), 0);
    assert_eq!(differing(&narrower, &again), 0);
    c.painter.destroy();
    kept.destroy(&gl);
}
