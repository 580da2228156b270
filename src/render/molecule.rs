//! [`MoleculeRenderer`]: one front for every shader version. The teaching stages v0–v4 draw through
//! [`SphereRenderer`] (the tutorial's four buffers), `best` through [`BestRenderer`] (eye-relative
//! chunks, tangent-plane quads, reversed-Z). Callers — `atomcast render`, the viewer, the benchmarks —
//! feed colours, radii and frames once and switch versions freely; only the renderer that draws gets
//! the data, so a frame still costs one upload of its positions (12 bytes per atom).
//!
//! Like the renderers it wraps, it draws into whatever framebuffer is bound and is released by an
//! explicit [`destroy`](MoleculeRenderer::destroy). A window that redraws for its panel alone can
//! skip the scene: [`draw_if_changed`](MoleculeRenderer::draw_if_changed) draws only when the
//! parameters or anything set since the last such draw differ (a paused million-atom system then
//! costs the panel's redraws nothing but a blit).

use std::path::Path;
use std::sync::Arc;

use super::Radii;
use super::best::{BestRenderer, ClipControl, Variant};
use super::cell::CellLines;
use super::shaders::ShaderVersion;
use super::spheres::{DEFAULT_RADIUS, DepthCue, DrawParams, RenderStats, SphereRenderer};
use super::target::RenderTarget;
use crate::scene::SharedFrame;
use glam::DVec3;

/// Which of the two renderers has the current data.
#[derive(Debug, Clone, Copy, Default)]
struct Fresh {
    colors: bool,
    radii: bool,
    positions: bool,
}

/// Draws atoms with any [`ShaderVersion`] (see the module documentation).
pub struct MoleculeRenderer {
    stages: SphereRenderer,
    best: BestRenderer,
    cell: CellLines,
    clip_control: Option<ClipControl>,
    colors: Vec<[f32; 3]>,
    radii: Radii,
    /// The frame drawn, shared with `best`'s fast path, which keeps it instead of a copy.
    positions: SharedFrame,
    /// The frame before, until the fast path lets go of it (as it takes the next): then its
    /// allocation goes back to the caller of [`MoleculeRenderer::swap_positions`].
    spare: Option<SharedFrame>,
    stages_fresh: Fresh,
    best_fresh: Fresh,
    last: ShaderVersion,
    /// Counts the changes of what a draw shows: atoms, colours, radii, shaders.
    revision: u64,
    /// The parameters and revision of the last [`MoleculeRenderer::draw_if_changed`] that drew.
    drawn: Option<(DrawParams, u64)>,
    /// The strength of `best`'s depth cue (0: off), and the box it spans (`None`: off).
    depth_cue: (f32, Option<(DVec3, DVec3)>),
}

impl MoleculeRenderer {
    /// Build both renderers on the current context. `clip_control` (from [`ClipControl::load`])
    /// enables reversed-Z for `best`; without it `best` falls back to fitted standard depth.
    pub fn new(gl: &glow::Context, clip_control: Option<ClipControl>) -> Result<MoleculeRenderer, String> {
        let stages = SphereRenderer::new(gl)?;
        let best = match BestRenderer::new(gl, Variant::BEST, clip_control) {
            Ok(b) => b,
            Err(e) => {
                stages.destroy(gl);
                return Err(e);
            }
        };
        let cell = match CellLines::new(gl) {
            Ok(c) => c,
            Err(e) => {
                stages.destroy(gl);
                best.destroy(gl);
                return Err(e);
            }
        };
        Ok(MoleculeRenderer {
            stages,
            best,
            cell,
            clip_control,
            colors: Vec::new(),
            radii: Radii::Uniform(DEFAULT_RADIUS),
            positions: SharedFrame::default(),
            spare: None,
            stages_fresh: Fresh::default(),
            best_fresh: Fresh::default(),
            last: ShaderVersion::Best,
            revision: 0,
            drawn: None,
            depth_cue: (0.0, None),
        })
    }

    /// Set every atom's colour (linear RGB 0–1). Nothing is uploaded until a draw needs it, and
    /// nothing at all when the colours did not change.
    pub fn set_colors(&mut self, colors: &[[f32; 3]]) {
        if colors != self.colors.as_slice() {
            self.colors = colors.to_vec();
            self.revision += 1;
            self.stages_fresh.colors = false;
            self.best_fresh.colors = false;
        }
    }

    /// One radius (Å) for every atom.
    pub fn set_radius(&mut self, radius: f32) {
        self.set_radii_choice(Radii::Uniform(radius));
    }

    /// One radius per atom (Å), e.g. van der Waals radii.
    pub fn set_radii(&mut self, radii: &[f32]) {
        self.set_radii_choice(Radii::PerAtom(radii.to_vec()));
    }

    fn set_radii_choice(&mut self, radii: Radii) {
        if radii != self.radii {
            self.radii = radii;
            self.revision += 1;
            self.stages_fresh.radii = false;
            self.best_fresh.radii = false;
        }
    }

    /// One frame's atom centres (Å). Uploaded (12 bytes per atom) by the next draw.
    pub fn set_positions(&mut self, positions: &[[f32; 3]]) {
        match Arc::get_mut(&mut self.positions) {
            Some(mine) => {
                mine.clear();
                mine.extend_from_slice(positions);
            }
            None => self.positions = SharedFrame::new(positions.to_vec()),
        }
        self.revision += 1;
        self.stages_fresh.positions = false;
        self.best_fresh.positions = false;
    }

    /// [`MoleculeRenderer::set_positions`] without the copy: the renderer takes `positions` and
    /// leaves in their place an allocation to read the next frame into: its last frame's, or, where
    /// `best`'s fast path still holds that (it lets go as it takes the next), the one before. A
    /// million-atom frame is 12 MB, and neither this nor the fast path copies it.
    pub fn swap_positions(&mut self, positions: &mut Vec<[f32; 3]>) {
        let old = std::mem::replace(&mut self.positions, SharedFrame::new(std::mem::take(positions)));
        *positions = match Arc::try_unwrap(old) {
            Ok(free) => free,
            Err(held) => {
                let before = self.spare.replace(held);
                before.and_then(|b| Arc::try_unwrap(b).ok()).unwrap_or_default()
            }
        };
        self.revision += 1;
        self.stages_fresh.positions = false;
        self.best_fresh.positions = false;
    }

    /// The atom centres last set.
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.positions
    }

    /// Depth cueing for `best` (VMD's depth cue, PyMOL's fog) of this `strength` (0–1; 0 is off)
    /// over the box `over` (`None`: off): from its front, as the camera sees it, where colours
    /// are as lit, to its back, where they take `strength` of the background
    /// ([`DepthCue::spanning`], the box grown by the largest radius). The caller keeps the box (the
    /// one the view was fitted to), so that the cue holds still while a trajectory plays, as
    /// VMD's cue and PyMOL's fog do: a box taken anew at every frame makes the scene brighten and
    /// darken as the atoms wander. A draw whose parameters carry a cue of their own keeps that one.
    pub fn set_depth_cue(&mut self, strength: f32, over: Option<(DVec3, DVec3)>) {
        let strength = if strength.is_finite() { strength.clamp(0.0, 1.0) } else { 0.0 };
        if (strength, over) != self.depth_cue {
            self.depth_cue = (strength, over);
            self.revision += 1;
        }
    }

    /// The depth cue a draw with `params` makes (`None`: off, or not `best`): the parameters' own,
    /// or the one [`MoleculeRenderer::set_depth_cue`] asked for, as `params.camera` sees it.
    pub fn depth_cue(&self, params: &DrawParams) -> Option<DepthCue> {
        if params.version != ShaderVersion::Best {
            return None;
        }
        match self.depth_cue {
            _ if params.depth_cue.is_some() => params.depth_cue,
            (strength, Some(over)) if strength > 0.0 => {
                let pad = f64::from(self.radii.max());
                let colour = params.background.unwrap_or_default();
                Some(DepthCue::spanning(&params.camera, over, pad, strength, colour))
            }
            _ => None,
        }
    }

    /// The largest radius in use (Å).
    pub fn max_radius(&self) -> f32 {
        self.radii.max()
    }

    /// Rebuild every program from `dir` (`None`: the embedded files): the teaching stages from
    /// `dir/<version>/`, `best` from `dir/best/` and its fast path from `dir/deferred_geometry/` and
    /// `dir/deferred_shade/`, keeping each program's last good one on error.
    pub fn reload_shaders(&mut self, gl: &glow::Context, dir: Option<&Path>) -> Result<(), String> {
        self.revision += 1;
        let errors: Vec<String> =
            [self.stages.reload_shaders(gl, dir), self.best.reload_shaders(gl, dir), self.cell.reload_shaders(gl, dir)]
                .into_iter()
                .filter_map(Result::err)
                .collect();
        if errors.is_empty() { Ok(()) } else { Err(errors.join("\n")) }
    }

    /// [`MoleculeRenderer::reload_shaders`] of what one image needs: `version`'s programs (best's
    /// fast path with best's) and, where `cell`, the cell's edges. The others keep the built-in
    /// files, so that a folder whose other versions do not build still draws this one.
    pub fn reload_shaders_for(
        &mut self,
        gl: &glow::Context,
        dir: &Path,
        version: ShaderVersion,
        cell: bool,
    ) -> Result<(), String> {
        self.revision += 1;
        let drawn = if version == ShaderVersion::Best {
            self.best.reload_shaders(gl, Some(dir))
        } else {
            self.stages.reload_shaders_of(gl, Some(dir), |v| v == version)
        };
        let edges = if cell { self.cell.reload_shaders(gl, Some(dir)) } else { Ok(()) };
        let errors: Vec<String> = [drawn, edges].into_iter().filter_map(Result::err).collect();
        if errors.is_empty() { Ok(()) } else { Err(errors.join("\n")) }
    }

    /// Draw every atom with `params.version` into the bound framebuffer, uploading first whatever that
    /// version's renderer lacks, then `params.cell`'s edges over them.
    pub fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
        // this draw may go anywhere: whatever `draw_if_changed` left is no longer known to be there
        self.drawn = None;
        self.last = params.version;
        let best = params.version == ShaderVersion::Best;
        let cued = DrawParams { depth_cue: self.depth_cue(params), ..*params };
        let data = (&self.colors, &self.radii, &self.positions);
        if best {
            sync_and_draw(&mut self.best, &mut self.best_fresh, data, gl, &cued)?;
        } else {
            sync_and_draw(&mut self.stages, &mut self.stages_fresh, data, gl, params)?;
        }
        if let Some(cell) = &params.cell {
            let projected = if best { self.best.projected(params) } else { self.stages.projected(params) };
            let size = (params.width, params.height);
            let line = (params.line_width, super::cell::edge_colour(params.background));
            self.cell.draw(gl, cell, &params.camera, size, line, projected, self.clip_control);
        }
        Ok(())
    }

    /// Draw as [`MoleculeRenderer::draw`] does into a target of its own, `params.width` ×
    /// `params.height` (the window's view at any size, for a figure), and read it back: RGBA8, row
    /// 0 at the top. The framebuffer bound before is bound again. An error where GL cannot make a
    /// target that large. Where the image's size is not the window's, `best`'s fast path gives
    /// back the buffers it made at that size once it has drawn (the window's next frame makes its
    /// own again), so that a 16384² image keeps no gigabytes after.
    pub fn draw_image(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<Vec<u8>, String> {
        let before = self.best.fast_gbuffer_size();
        let image = RenderTarget::draw_once(gl, params.width, params.height, || self.draw(gl, params));
        if self.best.fast_gbuffer_size() != before {
            self.best.release_fast_gbuffer(gl);
        }
        image
    }

    /// [`MoleculeRenderer::draw`], unless the last call of this drew the same `params` and nothing
    /// was set since: then the bound framebuffer must still hold that image, and nothing is drawn.
    /// Returns whether it drew. For a target that only these calls draw into (a window's scene).
    pub fn draw_if_changed(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<bool, String> {
        if self.drawn == Some((*params, self.revision)) {
            return Ok(false);
        }
        self.draw(gl, params)?;
        self.drawn = Some((*params, self.revision));
        Ok(true)
    }

    /// Make the next [`MoleculeRenderer::draw_if_changed`] draw (say, to time a full frame).
    pub fn redraw_next(&mut self) {
        self.drawn = None;
    }

    /// Counters of the renderer that drew last.
    pub fn stats(&self) -> RenderStats {
        if self.last == ShaderVersion::Best { self.best.stats() } else { self.stages.stats() }
    }

    /// The teaching stages' renderer.
    pub fn stages(&self) -> &SphereRenderer {
        &self.stages
    }

    /// The `best` renderer.
    pub fn best(&self) -> &BestRenderer {
        &self.best
    }

    /// Release every GL object (context current).
    pub fn destroy(self, gl: &glow::Context) {
        self.stages.destroy(gl);
        self.best.destroy(gl);
        self.cell.destroy(gl);
    }
}

/// What [`MoleculeRenderer`] needs of the renderers it wraps (both have these methods).
trait Backend {
    fn set_colors(&mut self, gl: &glow::Context, colors: &[[f32; 3]]);
    fn set_radius(&mut self, radius: f32);
    fn set_radii(&mut self, gl: &glow::Context, radii: &[f32]);
    fn set_positions(&mut self, gl: &glow::Context, positions: &SharedFrame);
    fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String>;
}

macro_rules! backend {
    ($t:ty, $set_positions:ident) => {
        impl Backend for $t {
            fn set_colors(&mut self, gl: &glow::Context, colors: &[[f32; 3]]) {
                <$t>::set_colors(self, gl, colors)
            }
            fn set_radius(&mut self, radius: f32) {
                <$t>::set_radius(self, radius)
            }
            fn set_radii(&mut self, gl: &glow::Context, radii: &[f32]) {
                <$t>::set_radii(self, gl, radii)
            }
            fn set_positions(&mut self, gl: &glow::Context, positions: &SharedFrame) {
                <$t>::$set_positions(self, gl, positions)
            }
            fn draw(&mut self, gl: &glow::Context, params: &DrawParams) -> Result<(), String> {
                <$t>::draw(self, gl, params)
            }
        }
    };
}
backend!(SphereRenderer, set_positions);
backend!(BestRenderer, set_shared_positions);

/// Give `backend` whatever of (colours, radii, positions) it has not had yet, then draw.
fn sync_and_draw(
    backend: &mut impl Backend,
    fresh: &mut Fresh,
    (colors, radii, positions): (&Vec<[f32; 3]>, &Radii, &SharedFrame),
    gl: &glow::Context,
    params: &DrawParams,
) -> Result<(), String> {
    if !fresh.colors {
        backend.set_colors(gl, colors);
        fresh.colors = true;
    }
    if !fresh.radii {
        match radii {
            Radii::Uniform(r) => backend.set_radius(*r),
            Radii::PerAtom(r) => backend.set_radii(gl, r),
        }
        fresh.radii = true;
    }
    if !fresh.positions {
        backend.set_positions(gl, positions);
        fresh.positions = true;
    }
    backend.draw(gl, params)
}
