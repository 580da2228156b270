//! Atom positions grouped into spatial chunks, for the `best` renderer's eye-relative coordinates and
//! for culling. No GL in here, and nothing here reads files: it takes a frame's positions and returns
//! numbers.
//!
//! # What a chunk is
//! A run of the file that is compact already is a chunk as it stands: up to half of `max_atoms`
//! consecutive atoms within [`RUN_REACH`] of their box's centre, as a protein, a lipid or a polymer
//! lists its bonded atoms one after the other (32 of a protein's atoms span 6–9 Å). Those chunks come
//! first, in the file's order, so that a new frame's positions are read into them as they lie in the
//! frame, not fetched one cache line an atom. Every other atom (a water box's, whose waters no file
//! lists by place, or a random box's) is sorted along a Morton (Z-order) curve of a cubic grid over
//! the bounding box (a heavy atom and the hydrogens the file lists after it as one key, so that a
//! water stays together and a solvated system sorts a third to a quarter of the keys), and the
//! sorted list is cut like an octree: a run of more than `max_atoms` atoms is cut where the highest
//! bit in which its first and last codes differ flips, that is at the middle plane of the grid cell
//! that holds it. So each such chunk is the atoms of one cell (or half-cell) of the grid: compact,
//! at most `max_atoms` atoms, and fewer where the cell is sparse. A radix sort orders a million
//! codes in ≈ 8–10 ms on two cores (rayon's `par_sort_unstable` took 17–29 ms, a k-d tree of median
//! cuts 3–5 times longer still), so a trajectory whose atoms move far between frames can afford a
//! re-chunk per frame.
//! (Runs of equal codes, atoms closer than a grid cell, fall back to median cuts across the longest
//! side.) Each [`Chunk`] holds
//! - `origin`, in f64 Å: the position of one of its atoms when the chunks were built. It stays fixed
//!   while the chunks are [updated](ChunkedPositions::update), so the offsets keep their meaning;
//! - its atoms as one contiguous range `start .. start + len` of the *chunk order* (every per-atom
//!   array of [`ChunkedPositions`] is in chunk order; [`ChunkedPositions::order`] maps back to the
//!   file's order);
//! - a bounding sphere (`center`, `radius`) of the atom centres, in f64 Å, and their bounding box
//!   (`center` ± `half_extent`). Add the largest atom radius before testing either against a frustum
//!   or an occluder.
//!
//! Per atom, [`ChunkedPositions::offsets`] holds `position − origin` of its chunk in f32. Offsets are
//! a few Å, so f32 keeps them to ~1e-6 Å wherever the molecule sits; the renderer adds the origin
//! *relative to the eye* (computed in f64 each frame), so an atom 10⁵ Å from the world origin is drawn
//! as precisely as one at the origin.
//!
//! # Eager and lazy chunks
//! [`ChunkedPositions::new`] makes every offset of every frame (the forward pass uploads them all).
//! [`ChunkedPositions::new_lazy`] is for a renderer that reads the atoms of only some chunks: it
//! keeps a copy of the frame and bounds each new one in a pass over the atoms in the *file's* order
//! (a box per chunk, which stays in cache), and a chunk's offsets are made from the copy only where
//! they are read. Gathering every atom in chunk order from a frame in the file's order misses the
//! cache once per atom: a million atoms of a random box took 16.5–20.9 ms to update eagerly and
//! 4.8–5.0 ms lazily (`cargo bench --bench culling -- update_chunks`). The lazy box is the box of the
//! positions grown by 2⁻²³ of the offsets, so that it holds the centres as drawn, and its sphere is
//! the box's circumscribed one.
//!
//! # Culling (for whoever adds it)
//! A chunk is a unit of drawing: its atoms are one range of the per-atom GPU buffers, so drawing the
//! visible chunks is drawing a list of ranges. Test `center` ± (`radius` + largest atom radius)
//! against the frustum; for occlusion, draw the bounding spheres of the chunks first.

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

/// Default largest number of atoms in one chunk.
pub const DEFAULT_CHUNK_ATOMS: usize = 2048;

/// A chunk grows this many times its radius at build time (plus [`REBUILD_SLACK`]) before
/// [`ChunkedPositions::update`] rebuilds every chunk.
pub const REBUILD_GROWTH: f64 = 2.0;

/// Absolute slack, Å, of the rebuild rule (so that tiny chunks do not rebuild on thermal motion).
pub const REBUILD_SLACK: f64 = 2.0;

/// [`ChunkedPositions::update`] rebuilds only when the chunks grown past the rule hold more than
/// this fraction of the atoms. A few grown chunks (a water molecule wrapped through the periodic box
/// makes its chunk span the box) only cull worse; re-splitting a million atoms every frame for them
/// costs far more.
pub const REBUILD_FRACTION: f64 = 0.125;

/// [`ChunkedPositions::update`] first measures every this-many-th chunk only, to see whether the
/// chunks must be rebuilt anyway.
pub const SAMPLE_STRIDE: usize = 16;

/// Fewest chunks in that sample for it to decide anything.
pub const SAMPLE_MIN: usize = 64;

/// Positions the chunks can be built from: a frame's f32 Å or f64 Å, in the file's order, read in
/// place (no widened copy).
pub trait Positions: Sync {
    /// Number of atoms.
    fn count(&self) -> usize;
    /// Position of atom `i` in f64 Å; `None` past the end.
    fn at(&self, i: usize) -> Option<DVec3>;
    /// Copy every position into `into`, in the precision they have (its allocation is reused).
    fn store(&self, into: &mut StoredFrame);
    /// The positions as f32 Å, where they are held so.
    fn f32s(&self) -> Option<&[[f32; 3]]> {
        None
    }
    /// The positions as a [`SharedFrame`], where they were handed over so: lazy chunks keep it
    /// instead of a copy.
    fn shared(&self) -> Option<&SharedFrame> {
        None
    }
}

/// A frame's positions as they were given (f32 or f64 Å, file order): what chunks built by
/// [`ChunkedPositions::new_lazy`] keep, to make offsets from only when a chunk's atoms are read.
#[derive(Debug, Clone, PartialEq)]
pub enum StoredFrame {
    /// f32 Å, as a trajectory file holds them; shared with whoever handed them over as a
    /// [`SharedFrame`] (then nothing was copied), or the chunks' own copy.
    F32(SharedFrame),
    /// f64 Å.
    F64(Vec<DVec3>),
}

impl Default for StoredFrame {
    fn default() -> Self {
        StoredFrame::F32(SharedFrame::default())
    }
}

impl Positions for StoredFrame {
    fn count(&self) -> usize {
        match self {
            StoredFrame::F32(v) => v.len(),
            StoredFrame::F64(v) => v.len(),
        }
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        match self {
            StoredFrame::F32(v) => v.as_slice().at(i),
            StoredFrame::F64(v) => v.get(i).copied(),
        }
    }
    fn store(&self, into: &mut StoredFrame) {
        match self {
            StoredFrame::F32(v) => v.as_slice().store(into),
            StoredFrame::F64(v) => v.as_slice().store(into),
        }
    }
}

/// `into` made a copy of `from` (a million positions: two cores copy faster than one).
fn copy_in_parallel<T: Copy + Default + Send + Sync>(from: &[T], into: &mut Vec<T>) {
    into.resize(from.len(), T::default());
    into.par_chunks_mut(1 << 16).zip(from.par_chunks(1 << 16)).for_each(|(to, part)| to.copy_from_slice(part));
}

impl Positions for [DVec3] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.get(i).copied()
    }
    fn store(&self, into: &mut StoredFrame) {
        match into {
            StoredFrame::F64(v) => copy_in_parallel(self, v),
            other => *other = StoredFrame::F64(self.to_vec()),
        }
    }
}

impl<T: Sync> Positions for Vec<T>
where
    [T]: Positions,
{
    fn count(&self) -> usize {
        self.as_slice().count()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.as_slice().at(i)
    }
    fn store(&self, into: &mut StoredFrame) {
        self.as_slice().store(into)
    }
    fn f32s(&self) -> Option<&[[f32; 3]]> {
        self.as_slice().f32s()
    }
}

impl Positions for [[f32; 3]] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.get(i).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
    }
    fn store(&self, into: &mut StoredFrame) {
        copy_in_parallel(self, own_f32s(into));
    }
    fn f32s(&self) -> Option<&[[f32; 3]]> {
        Some(self)
    }
}

/// A frame's f32 positions (Å, file order) that their reader hands over without a copy: the lazy
/// chunks keep the same allocation ([`Positions::shared`]). A million atoms are 12 MB, whose copy
/// (its write) is a fifth of what a new frame costs the chunks.
pub type SharedFrame = Arc<Vec<[f32; 3]>>;

impl Positions for SharedFrame {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.as_slice().at(i)
    }
    fn store(&self, into: &mut StoredFrame) {
        *into = StoredFrame::F32(Arc::clone(self));
    }
    fn f32s(&self) -> Option<&[[f32; 3]]> {
        Some(self)
    }
    fn shared(&self) -> Option<&SharedFrame> {
        Some(self)
    }
}

/// The f32 positions `frame` holds as its own to write into: its allocation where no one else
/// shares it, else a new one (what was there stays with whoever shares it).
fn own_f32s(frame: &mut StoredFrame) -> &mut Vec<[f32; 3]> {
    match frame {
        StoredFrame::F32(v) => {
            if Arc::get_mut(v).is_none() {
                *v = SharedFrame::default();
            }
            // not shared now: no copy is made
            Arc::make_mut(v)
        }
        StoredFrame::F64(_) => {
            *frame = StoredFrame::F32(SharedFrame::default());
            own_f32s(frame)
        }
    }
}

/// One spatial chunk of atoms (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chunk {
    /// Reference point of the chunk, f64 Å; every offset of its atoms is relative to it.
    pub origin: DVec3,
    /// First atom of the chunk in chunk order.
    pub start: usize,
    /// Number of atoms in the chunk.
    pub len: usize,
    /// Centre of the bounding sphere of the atom centres, f64 Å (current frame).
    pub center: DVec3,
    /// Radius of that bounding sphere, Å (current frame; atom radii not included).
    pub radius: f64,
    /// Half the sides of the bounding box of the atom centres, which is centred on `center`, Å
    /// (current frame; atom radii not included).
    pub half_extent: DVec3,
    /// The radius when the chunks were built (drives the rebuild rule).
    pub built_radius: f64,
}

/// What [`ChunkedPositions::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Same chunks and order; only offsets and bounds changed (lazy chunks: the bounds, and the
    /// offsets are made when read).
    Offsets,
    /// The chunks were rebuilt: the order changed, so every per-atom array must be permuted again.
    Rebuilt,
}

/// A frame's positions split into spatial chunks (see the module documentation).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChunkedPositions {
    chunks: Vec<Chunk>,
    order: Vec<u32>,
    chunk_of: Vec<u32>,
    offsets: Vec<[f32; 3]>,
    max_atoms: usize,
    /// How many chunks, the first, are runs of the file as it stands (`molecular_runs`): each
    /// chunk's atoms are consecutive in the file, and the chunks follow each other in its order.
    runs: usize,
    /// Chunks built by [`ChunkedPositions::new_lazy`]: the frame, and which chunks hold its offsets.
    lazy: Option<Lazy>,
}

/// What lazy chunks keep: a new frame is bounded in one pass in the file's order, and a chunk's
/// offsets are made only where they are asked for.
#[derive(Debug, Clone, Default, PartialEq)]
struct Lazy {
    frame: StoredFrame,
    /// Per atom in the file's order: the index of its chunk.
    chunk_of_file: Vec<u32>,
    /// Per chunk: whether its entries of `offsets` are those of `frame`.
    made: Vec<bool>,
    /// Per run of the file: a box per chunk (kept between frames, to reuse the allocation).
    boxes: Vec<Vec<(DVec3, DVec3)>>,
    /// The last update rebuilt the chunks (or there was none yet): the next measures a sample
    /// first, as eager chunks always do, since a trajectory whose atoms moved far tends to go on.
    rebuilt: bool,
    /// The frame (f32) at which `exact` was measured, and per chunk its exact box then (lo, hi):
    /// a later frame whose atoms all lie within [`DRIFT_MAX`] of it is bounded by those boxes grown
    /// by the drift, without the pass in the file's order. Empty: none yet.
    reference: Vec<[f32; 3]>,
    exact: Vec<(DVec3, DVec3)>,
    /// Frames to bound exactly before the drift is measured again: a trajectory whose atoms moved
    /// past [`DRIFT_MAX`] tends to go on doing so, and then measuring it (and keeping a reference)
    /// only costs.
    drift_backoff: u32,
    /// The wait after the next drift measured too large: [`DRIFT_BACKOFF`] frames after one within
    /// [`DRIFT_MAX`] (0 stands for it), doubled after each too large, up to [`DRIFT_BACKOFF_MAX`].
    next_backoff: u32,
    /// The drift the chunks' boxes were grown by at the last update (0 for exact boxes).
    drift: f64,
}

/// Frames bounded exactly, without measuring the drift, after the drift was too large (the first
/// time since it was small: the wait doubles each time it is too large again, up to
/// [`DRIFT_BACKOFF_MAX`]). A protein's trajectory drifts past [`DRIFT_MAX`] from any frame within a
/// few frames, and each measure copies a reference (12 MB for a million atoms) and reads it again
/// with the next frame: ≈ 2.5 ms on the DIMS adk system, every ninth frame with a fixed wait.
const DRIFT_BACKOFF: u32 = 8;

/// The longest wait between two measures of the drift ([`DRIFT_BACKOFF`]).
const DRIFT_BACKOFF_MAX: u32 = 256;

/// How far (Å, per axis) every atom may have moved from the reference frame for the chunks to be
/// bounded by the reference's boxes grown by that much ([`ChunkedPositions::update`] of lazy chunks).
pub const DRIFT_MAX: f64 = 1.0;

/// Into `frame`, `new`: the frame `shared` itself where it is one (nothing copied), else a copy of
/// `new`. Returns the largest move of any atom from `reference` along any axis (∞ where a
/// coordinate is not a number), measured in the same pass over the atoms as the copy.
fn store_with_drift(
    new: &[[f32; 3]],
    shared: Option<&SharedFrame>,
    reference: &[[f32; 3]],
    frame: &mut StoredFrame,
) -> f64 {
    const PART: usize = 1 << 16;
    let difference =
        |part: &[[f32; 3]], old: &[[f32; 3]]| largest_difference(bytemuck::cast_slice(part), bytemuck::cast_slice(old));
    let drift = if let Some(shared) = shared {
        *frame = StoredFrame::F32(Arc::clone(shared));
        new.par_chunks(PART)
            .zip(reference.par_chunks(PART))
            .map(|(part, old)| difference(part, old))
            .reduce(|| 0.0, f32::max)
    } else {
        let into = own_f32s(frame);
        into.resize(new.len(), [0.0; 3]);
        into.par_chunks_mut(PART)
            .zip(new.par_chunks(PART))
            .zip(reference.par_chunks(PART))
            .map(|((to, part), old)| {
                to.copy_from_slice(part);
                difference(part, old)
            })
            .reduce(|| 0.0, f32::max)
    };
    drift.into()
}

/// The largest |a − b| over the coordinates, infinite where either is not finite; in lanes of 8,
/// so that it compiles to vector code (a `max` that passes NaN over, and a sum of 0 × d that is
/// NaN where d is infinite or NaN, in place of a branch per coordinate).
fn largest_difference(a: &[f32], b: &[f32]) -> f32 {
    const LANES: usize = 8;
    let (mut max, mut bad) = ([0.0f32; LANES], [0.0f32; LANES]);
    let mut lanes = |a: &[f32], b: &[f32]| {
        for ((m, n), (x, y)) in max.iter_mut().zip(&mut bad).zip(a.iter().zip(b)) {
            let d = (x - y).abs();
            *m = if d > *m { d } else { *m };
            *n += d * 0.0;
        }
    };
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        lanes(x, y);
    }
    lanes(ra, rb);
    if bad.iter().any(|n| n.is_nan()) { f32::INFINITY } else { max.into_iter().fold(0.0, f32::max) }
}

/// Relative rounding of a position's offset to f32 (2⁻²⁴), doubled for the f64 subtraction before
/// it: the bounds of lazy chunks, taken of the positions, are grown by this much of each offset so
/// that they hold the centres as drawn (origin + f32 offset).
const OFFSET_ROUNDING: f64 = 1.0 / (1u64 << 23) as f64;

impl ChunkedPositions {
    /// Chunks of at most `max_atoms` atoms (at least 1) over `positions` (file order), with every
    /// offset made and exact bounding spheres.
    pub fn new<P: Positions + ?Sized>(positions: &P, max_atoms: usize) -> ChunkedPositions {
        let mut chunked = ChunkedPositions::cut_into_chunks(positions, max_atoms);
        let t0 = std::time::Instant::now();
        chunked.refresh(positions);
        for c in &mut chunked.chunks {
            c.built_radius = c.radius;
        }
        log::trace!("chunks: refreshed {:?}", t0.elapsed());
        chunked
    }

    /// Chunks as [`ChunkedPositions::new`] builds them (every offset made), whose later frames
    /// are taken lazily: [`ChunkedPositions::update`] keeps a copy of the frame and bounds it in one
    /// pass over the atoms in the file's order (each chunk's box, and the sphere round it), and a
    /// chunk's offsets are made from the copy only where they are read
    /// ([`ChunkedPositions::offset`], [`ChunkedPositions::gather_offsets`]) or all at once
    /// ([`ChunkedPositions::make_offsets`]). This is for a renderer that reads the atoms of only
    /// some chunks: gathering every atom in chunk order from a frame in the file's order is the
    /// costly part of a new frame. A rebuild makes every offset, as `new` does: it gathers the
    /// atoms in chunk order anyway.
    pub fn new_lazy<P: Positions + ?Sized>(positions: &P, max_atoms: usize) -> ChunkedPositions {
        let mut chunked = ChunkedPositions::new(positions, max_atoms);
        for c in &mut chunked.chunks {
            // what the lazy bounds of later frames measure: the box's circumscribed sphere
            c.built_radius = c.half_extent.length();
        }
        chunked.lazy = Some(Lazy { made: vec![true; chunked.chunks.len()], rebuilt: true, ..Lazy::default() });
        chunked
    }

    /// The chunks, order and `chunk_of` of `positions`, with each chunk's origin; no offsets and no
    /// bounds yet.
    fn cut_into_chunks<P: Positions + ?Sized>(positions: &P, max_atoms: usize) -> ChunkedPositions {
        let t0 = std::time::Instant::now();
        let max_atoms = max_atoms.max(1);
        let n = positions.count();
        let (starts, bbox) = groups(positions);
        // the runs of the file that are compact chunks already come first, in the file's order;
        // the other atoms after them, sorted and cut
        let (runs, in_run) = molecular_runs(positions, &starts, max_atoms / 2);
        let in_runs: usize = runs.iter().map(|&(first, end)| (end - first) as usize).sum();
        let mut order = vec![0u32; n];
        let (in_order, rest) = order.split_at_mut(in_runs.min(n));
        let mut ranges = Vec::with_capacity(runs.len() + rest.len() / max_atoms + 1);
        let mut start = 0;
        for &(first, end) in &runs {
            let len = (end - first) as usize;
            ranges.push((start, len));
            for (slot, atom) in in_order.iter_mut().skip(start).zip(first..end) {
                *slot = atom;
            }
            start += len;
        }
        let codes = morton_order(positions, &starts, &in_run, bbox, rest);
        let t1 = t0.elapsed();
        let grid = Grid { finest: (bbox.1 - bbox.0).max_element().max(1e-9) / f64::from((1u32 << MORTON_BITS) - 1) };
        cut(positions, rest, &codes, in_runs, (max_atoms, grid), &mut ranges);
        ranges.sort_unstable();
        // each chunk's origin: one of its atoms (any point near them keeps the offsets small)
        let chunks: Vec<Chunk> = ranges
            .par_iter()
            .map(|&(start, len)| {
                let members = order.get(start..start + len).unwrap_or_default();
                let origin = members
                    .iter()
                    .filter_map(|&i| positions.at(i as usize))
                    .find(|p| p.is_finite())
                    .unwrap_or_default();
                Chunk { origin, start, len, center: origin, radius: 0.0, half_extent: DVec3::ZERO, built_radius: 0.0 }
            })
            .collect();
        let mut chunk_of = vec![0u32; positions.count()];
        let mut rest = chunk_of.as_mut_slice();
        let mut parts = Vec::with_capacity(chunks.len());
        for (k, c) in chunks.iter().enumerate() {
            let (mine, tail) = rest.split_at_mut(c.len.min(rest.len()));
            rest = tail;
            parts.push((k as u32, mine));
        }
        parts.into_par_iter().with_min_len(256).for_each(|(k, slots)| slots.fill(k));
        log::trace!(
            "chunks: {} atoms in {} runs, groups, runs and sorted codes in {t1:?}, cut into chunks in {:?}",
            in_runs,
            runs.len(),
            t0.elapsed() - t1
        );
        ChunkedPositions { chunks, order, chunk_of, offsets: Vec::new(), max_atoms, runs: runs.len(), lazy: None }
    }

    /// Take a new frame's positions (file order). With the same atom count, the chunks and order
    /// are kept and only the offsets and bounding spheres change (one pass over the atoms, on every
    /// core, no allocation per atom; lazy chunks make no offset here, and bound an f32 frame whose
    /// atoms all lie within [`DRIFT_MAX`] of their last exactly bounded frame by its boxes grown
    /// by that drift, measured while the frame is copied), unless the chunks grown past
    /// [`REBUILD_GROWTH`] × their built radius + [`REBUILD_SLACK`] hold more than
    /// [`REBUILD_FRACTION`] of the atoms: then the chunks are rebuilt, eager or lazy as they were.
    /// For eager chunks, where every [`SAMPLE_STRIDE`]-th chunk alone already shows twice that
    /// fraction grown, the chunks are rebuilt at once, without the pass over every atom that would
    /// only be thrown away. Lazy chunks sample only right after a rebuild: their own pass costs
    /// less than the sample's gather.
    pub fn update<P: Positions + ?Sized>(&mut self, positions: &P) -> Update {
        // lazy chunks are bounded in one pass cheaper than the sample's gather: they sample only
        // after a rebuild
        let sample = self.lazy.as_ref().is_none_or(|l| l.rebuilt);
        if positions.count() == self.order.len() && !(sample && self.sample_says_rebuild(positions)) {
            if let Some(lazy) = &mut self.lazy {
                let t0 = std::time::Instant::now();
                if lazy.chunk_of_file.len() != self.order.len() {
                    lazy.chunk_of_file = vec![0; self.order.len()];
                    for (&i, &c) in self.order.iter().zip(&self.chunk_of) {
                        if let Some(slot) = lazy.chunk_of_file.get_mut(i as usize) {
                            *slot = c;
                        }
                    }
                }
                let same = lazy.reference.len() == self.order.len() && lazy.exact.len() == self.chunks.len();
                // without a reference to measure the drift from, an f32 frame is bounded exactly in
                // the pass that copies it
                let mut boxed = false;
                let drift = match positions.f32s() {
                    Some(new) if same => store_with_drift(new, positions.shared(), &lazy.reference, &mut lazy.frame),
                    Some(new) if self.runs > 0 => {
                        // the runs' chunks are bounded as their offsets are made, the rest after
                        store_f32s(new, positions.shared(), &mut lazy.frame);
                        f64::INFINITY
                    }
                    Some(new) => {
                        let (of, chunks) = (&lazy.chunk_of_file, self.chunks.len());
                        store_with_boxes(new, positions.shared(), &mut lazy.frame, of, chunks, &mut lazy.boxes);
                        boxed = true;
                        f64::INFINITY
                    }
                    None => {
                        positions.store(&mut lazy.frame);
                        f64::INFINITY
                    }
                };
                if same && drift > DRIFT_MAX {
                    lazy.drift_backoff = lazy.next_backoff.max(DRIFT_BACKOFF);
                    lazy.next_backoff = (lazy.drift_backoff * 2).min(DRIFT_BACKOFF_MAX);
                } else if same {
                    lazy.next_backoff = DRIFT_BACKOFF;
                }
                // a reference for the next frame, unless the chunks are new (they may be rebuilt at
                // once) or the drift was too large of late
                let keep_reference = !lazy.rebuilt && lazy.drift_backoff == 0;
                lazy.drift_backoff = lazy.drift_backoff.saturating_sub(1);
                lazy.made.fill(false);
                lazy.rebuilt = false;
                let t1 = t0.elapsed();
                lazy.drift = if drift <= DRIFT_MAX { drift } else { 0.0 };
                if drift <= DRIFT_MAX {
                    self.bound_by_drift(drift);
                } else {
                    self.bound_in_file_order(keep_reference, boxed);
                }
                log::trace!("chunks: frame stored {t1:?}, bounded {:?} (drift {drift:.3})", t0.elapsed() - t1);
            } else {
                self.refresh(positions);
            }
            // boxes grown by the drift are larger than the atoms' own by up to √3 × the drift
            let loose = self.lazy.as_ref().map_or(0.0, |l| l.drift * 3f64.sqrt());
            let grown: usize = self
                .chunks
                .iter()
                .filter(|c| c.radius.is_nan() || c.radius - loose > c.built_radius * REBUILD_GROWTH + REBUILD_SLACK)
                .map(|c| c.len)
                .sum();
            if grown as f64 <= REBUILD_FRACTION * self.order.len() as f64 {
                return Update::Offsets;
            }
        }
        *self = if self.lazy.is_some() {
            ChunkedPositions::new_lazy(positions, self.max_atoms)
        } else {
            ChunkedPositions::new(positions, self.max_atoms)
        };
        Update::Rebuilt
    }

    /// Whether every [`SAMPLE_STRIDE`]-th chunk, measured at `positions`, has more than twice
    /// [`REBUILD_FRACTION`] of its atoms in chunks grown past the rebuild rule (`false` with fewer
    /// than [`SAMPLE_MIN`] chunks in the sample: then the full pass is cheap).
    fn sample_says_rebuild<P: Positions + ?Sized>(&self, positions: &P) -> bool {
        let sample: Vec<&Chunk> = self.chunks.iter().step_by(SAMPLE_STRIDE).collect();
        if sample.len() < SAMPLE_MIN {
            return false;
        }
        let (grown, total) = sample
            .par_iter()
            .map(|c| {
                let members = self.order.get(c.start..c.start + c.len).unwrap_or_default();
                let at = |&i: &u32| positions.at(i as usize).unwrap_or(c.origin);
                let (lo, hi) = bounds(members.iter().map(at)).unwrap_or((c.origin, c.origin));
                let mid = (lo + hi) * 0.5;
                // the radius as this kind of chunks measures it (lazy: the box's circumscribed sphere)
                let radius = if self.lazy.is_some() {
                    (hi - lo).length() * 0.5
                } else {
                    members.iter().map(|i| at(i).distance_squared(mid)).fold(0.0f64, f64::max).sqrt()
                };
                let grown = radius.is_nan() || radius > c.built_radius * REBUILD_GROWTH + REBUILD_SLACK;
                (if grown { c.len } else { 0 }, c.len)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        grown as f64 > 2.0 * REBUILD_FRACTION * total as f64
    }

    /// The chunks, in chunk order.
    pub fn chunks(&self) -> &[Chunk] {
        &self.chunks
    }

    /// Per atom in chunk order: its index in the file's order.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Per atom in chunk order: the index of its chunk in [`ChunkedPositions::chunks`].
    pub fn chunk_of(&self) -> &[u32] {
        &self.chunk_of
    }

    /// Per atom in chunk order: its position minus its chunk's origin, f32 Å. For lazy chunks
    /// ([`ChunkedPositions::new_lazy`]) only the entries of chunks whose offsets are made hold it:
    /// read those through [`ChunkedPositions::chunk_offsets`] or [`ChunkedPositions::offset`].
    pub fn offsets(&self) -> &[[f32; 3]] {
        &self.offsets
    }

    /// The offsets of chunk `index`'s atoms, if they are made (always, unless the chunks are lazy).
    pub fn chunk_offsets(&self, index: usize) -> Option<&[[f32; 3]]> {
        let chunk = self.chunks.get(index)?;
        if let Some(lazy) = &self.lazy
            && lazy.made.get(index) != Some(&true)
        {
            return None;
        }
        self.offsets.get(chunk.start..chunk.start + chunk.len)
    }

    /// The offset of the atom at chunk-order index `k` (position − its chunk's origin, f32 Å), made
    /// or not.
    pub fn offset(&self, k: usize) -> Option<[f32; 3]> {
        let c = *self.chunk_of.get(k)? as usize;
        match self.chunk_offsets(c) {
            Some(made) => made.get(k.checked_sub(self.chunks.get(c)?.start)?).copied(),
            None => self.atom_offset(self.chunks.get(c)?, *self.order.get(k)? as usize),
        }
    }

    /// The offset from `chunk`'s origin of atom `index` (file order) in the frame lazy chunks keep,
    /// as [`ChunkedPositions::make_offsets`] makes it; `None` for eager chunks (read
    /// [`ChunkedPositions::offsets`]) or past the end.
    pub fn atom_offset(&self, chunk: &Chunk, index: usize) -> Option<[f32; 3]> {
        let p = self.lazy.as_ref()?.frame.at(index)?;
        Some(offset_from(chunk.origin, Some(p)))
    }

    /// Into `into` (cleared first), the offsets of chunk `index`'s atoms, made or not, in one tight
    /// loop: a gather from the frame keeps many reads in flight, where reading each atom inside
    /// the work done with it keeps one.
    pub fn gather_offsets(&self, index: usize, into: &mut Vec<[f32; 3]>) {
        into.clear();
        let Some(chunk) = self.chunks.get(index) else { return };
        if let Some(made) = self.chunk_offsets(index) {
            into.extend_from_slice(made);
            return;
        }
        let members = self.order.get(chunk.start..chunk.start + chunk.len).unwrap_or_default();
        self.gather_into(chunk, members, into);
    }

    /// Into `into` (appended), the offsets from `chunk`'s origin of the atoms `members` (file order)
    /// in the frame lazy chunks keep; nothing for eager chunks.
    fn gather_into(&self, chunk: &Chunk, members: &[u32], into: &mut Vec<[f32; 3]>) {
        let Some(lazy) = &self.lazy else { return };
        let start = into.len();
        into.resize(start + members.len(), [0.0; 3]);
        offsets_in_frame(&lazy.frame, chunk.origin, members, into.get_mut(start..).unwrap_or_default());
    }

    /// Into `into` (cleared first), the offsets of the atoms at chunk-order indices `slots`, made or
    /// not (NaN past the end), gathered as [`ChunkedPositions::gather_offsets`] does.
    pub fn gather_slot_offsets(&self, slots: &[u32], into: &mut Vec<[f32; 3]>) {
        into.clear();
        into.extend(slots.iter().map(|&k| {
            let k = k as usize;
            let c = self.chunk_of.get(k).map_or(usize::MAX, |&c| c as usize);
            match (self.chunk_offsets(c), self.chunks.get(c)) {
                (Some(_), _) => self.offsets.get(k).copied().unwrap_or([f32::NAN; 3]),
                (None, Some(chunk)) => self
                    .atom_offset(chunk, self.order.get(k).map_or(usize::MAX, |&i| i as usize))
                    .unwrap_or([f32::NAN; 3]),
                (None, None) => [f32::NAN; 3],
            }
        }));
    }

    /// Whether every chunk's offsets are made.
    pub fn offsets_made(&self) -> bool {
        self.lazy.as_ref().is_none_or(|l| l.made.iter().all(|&m| m))
    }

    /// Make the offsets of every lazy chunk that lacks them (one gather in chunk order, on every
    /// core); the bounds stay as they are. Nothing to do for eager chunks.
    pub fn make_offsets(&mut self) {
        let Some(lazy) = &mut self.lazy else { return };
        let mut work = Vec::with_capacity(self.chunks.len());
        let mut rest = self.offsets.as_mut_slice();
        for (chunk, made) in self.chunks.iter().zip(&mut lazy.made) {
            let (mine, tail) = rest.split_at_mut(chunk.len.min(rest.len()));
            rest = tail;
            if !*made {
                work.push((chunk, mine));
                *made = true;
            }
        }
        let (order, frame) = (&self.order, &lazy.frame);
        work.into_par_iter().with_min_len(64).for_each(|(chunk, offsets)| {
            let members = order.get(chunk.start..chunk.start + chunk.len).unwrap_or_default();
            offsets_in_frame(frame, chunk.origin, members, offsets);
        });
    }

    /// Number of atoms.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether there are no atoms.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Largest number of atoms per chunk asked for.
    pub fn max_atoms(&self) -> usize {
        self.max_atoms
    }

    /// A per-atom array in the file's order, put into chunk order (entries past its end: default).
    pub fn permute<T: Copy + Default>(&self, file_order: &[T]) -> Vec<T> {
        self.order.iter().map(|&i| file_order.get(i as usize).copied().unwrap_or_default()).collect()
    }

    /// Position of the atom at chunk-order index `k`, f64 Å (origin + offset).
    pub fn position(&self, k: usize) -> Option<DVec3> {
        let chunk = self.chunks.get(*self.chunk_of.get(k)? as usize)?;
        let o = self.offset(k)?;
        Some(chunk.origin + widen_one(&o))
    }

    /// Every atom centre in the file's order, f64 Å (chunk origin + f32 offset: what the GPU draws).
    pub fn positions_in_file_order(&self) -> Vec<DVec3> {
        let mut positions = vec![DVec3::ZERO; self.len()];
        for (k, &i) in self.order().iter().enumerate() {
            if let (Some(slot), Some(p)) = (positions.get_mut(i as usize), self.position(k)) {
                *slot = p;
            }
        }
        positions
    }

    /// Bounding box of every atom centre, f64 Å; `None` when empty.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        bounds(self.chunks.iter().flat_map(|c| [c.center - DVec3::splat(c.radius), c.center + DVec3::splat(c.radius)]))
    }

    /// Bound every chunk of lazy chunks at their frame, in one pass over the atoms in the file's
    /// order: each core takes a run of the file and keeps a box per chunk (a few hundred kB for a
    /// million atoms: it stays in cache, where the gather in chunk order would miss it once per
    /// atom), then the boxes are merged per chunk. The box is grown by [`OFFSET_ROUNDING`] of the
    /// offsets so that it holds the centres as drawn, and the sphere is the box's circumscribed one.
    /// `boxed`: the boxes per run are made already ([`store_with_boxes`]). An f32 frame's runs
    /// ([`ChunkedPositions::runs`]: chunks whose atoms the file lists together, in its order) are
    /// bounded chunk by chunk instead, and their offsets made in the same pass ([`bound_runs`]):
    /// their atoms are read in the file's order either way, and a playing frame reads most of them
    /// again when it gathers their offsets (the DIMS adk system, 993k of its 1M atoms in runs: the
    /// rounds' gathers from the frame took ≈ 10 ns an atom).
    fn bound_in_file_order(&mut self, keep_reference: bool, boxed: bool) {
        let Some(lazy) = &mut self.lazy else { return };
        let chunks = self.chunks.len();
        let runs = match &lazy.frame {
            StoredFrame::F32(_) if !boxed => self.runs.min(chunks),
            _ => 0,
        };
        let boxes = &mut lazy.boxes;
        let (run_chunks, rest) = self.chunks.split_at_mut(runs);
        match &lazy.frame {
            _ if boxed => {}
            StoredFrame::F32(v) if runs > 0 => {
                loose_boxes(v, &lazy.chunk_of_file, run_chunks, &self.order, chunks, boxes)
            }
            StoredFrame::F32(v) => f32_boxes(v, &lazy.chunk_of_file, chunks, boxes),
            StoredFrame::F64(v) => file_order_boxes(v.as_slice(), &lazy.chunk_of_file, chunks, boxes),
        }
        lazy.exact.resize(chunks, (DVec3::ZERO, DVec3::ZERO));
        lazy.made.resize(chunks, false);
        let (run_exact, rest_exact) = lazy.exact.split_at_mut(runs);
        if let StoredFrame::F32(v) = &lazy.frame
            && runs > 0
        {
            let made = lazy.made.get_mut(..runs).unwrap_or_default();
            bound_runs(v, run_chunks, &self.order, &mut self.offsets, run_exact, made);
        }
        rest.par_iter_mut().zip(rest_exact.par_iter_mut()).enumerate().with_min_len(256).for_each(
            |(k, (chunk, exact))| {
                let k = k + runs;
                let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
                for part in boxes.iter() {
                    if let Some(&(l, h)) = part.get(k) {
                        lo = lo.min(l);
                        hi = hi.max(h);
                    }
                }
                if !lo.cmple(hi).all() {
                    // no atom, or none with a number for a position
                    (lo, hi) = (chunk.origin, chunk.origin);
                }
                *exact = (lo, hi);
                bound_chunk(chunk, lo, hi);
            },
        );
        // this frame is the reference of the next ones (f32 frames only)
        match &lazy.frame {
            StoredFrame::F32(v) if keep_reference => copy_in_parallel(v, &mut lazy.reference),
            _ => lazy.reference.clear(),
        }
    }

    /// Bound every chunk of lazy chunks by its exact box at the reference frame grown by `drift` Å
    /// on every side: every atom moved at most that much along each axis since.
    fn bound_by_drift(&mut self, drift: f64) {
        let Some(lazy) = &self.lazy else { return };
        let grow = DVec3::splat(drift);
        self.chunks.par_iter_mut().zip(lazy.exact.par_iter()).with_min_len(256).for_each(|(chunk, &(lo, hi))| {
            bound_chunk(chunk, lo - grow, hi + grow);
        });
    }

    fn refresh<P: Positions + ?Sized>(&mut self, positions: &P) {
        self.offsets.resize(self.order.len(), [0.0; 3]);
        // the chunks are consecutive ranges of the chunk order: pair each with its offsets
        let mut work = Vec::with_capacity(self.chunks.len());
        let mut rest = self.offsets.as_mut_slice();
        for chunk in &mut self.chunks {
            let (mine, tail) = rest.split_at_mut(chunk.len.min(rest.len()));
            rest = tail;
            work.push((chunk, mine));
        }
        let order = &self.order;
        work.into_par_iter().with_min_len(64).for_each(|(chunk, offsets)| {
            let members = order.get(chunk.start..chunk.start + chunk.len).unwrap_or_default();
            // one gather from the frame (file order, scattered), then passes over the chunk's own
            // offsets (contiguous): the bounds are those of the centres as drawn, origin + f32 offset
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            let mut bound = |slot: &[f32; 3]| {
                let o = widen_one(slot);
                // a coordinate that is not a number is passed over (see file_order_boxes)
                lo = o.min(lo);
                hi = o.max(hi);
            };
            if let Some(frame) = positions.f32s() {
                // the gather alone, a bare copy, keeps many reads in flight; fused with the
                // arithmetic below it kept few (a million atoms, both ways in turn in one process:
                // 5.0–7.6 ms a refresh so, 6.5–12.5 fused)
                gather_f32s(frame, members, offsets);
                for slot in offsets.iter_mut() {
                    *slot = offset_from(chunk.origin, Some(widen_one(slot)));
                    bound(slot);
                }
            } else {
                for (slot, &i) in offsets.iter_mut().zip(members) {
                    *slot = offset_from(chunk.origin, positions.at(i as usize));
                    bound(slot);
                }
            }
            if members.is_empty() {
                (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
            }
            let mid = (lo + hi) * 0.5;
            let radius2 = offsets.iter().fold(0.0f64, |r, o| r.max(widen_one(o).distance_squared(mid)));
            chunk.center = chunk.origin + mid;
            chunk.radius = radius2.sqrt();
            chunk.half_extent = (hi - lo) * 0.5;
        });
    }
}

/// Into `frame`, `new`: the frame `shared` itself where it is one (nothing copied), else a copy.
fn store_f32s(new: &[[f32; 3]], shared: Option<&SharedFrame>, frame: &mut StoredFrame) {
    match shared {
        Some(shared) => *frame = StoredFrame::F32(Arc::clone(shared)),
        None => copy_in_parallel(new, own_f32s(frame)),
    }
}

/// Bound the chunks `runs` ([`ChunkedPositions::runs`], each a run of consecutive atoms of the
/// file, the first chunks of the chunk order) at `frame`, as [`bound_chunk`] bounds a chunk from
/// its atoms' box, and make their offsets, marking them `made`: one pass over each run, which lies
/// in the frame as it lies in the chunk order. `exact` receives each box (see [`Lazy`]).
fn bound_runs(
    frame: &[[f32; 3]],
    runs: &mut [Chunk],
    order: &[u32],
    offsets: &mut [[f32; 3]],
    exact: &mut [(DVec3, DVec3)],
    made: &mut [bool],
) {
    let mut work = Vec::with_capacity(runs.len());
    let mut rest = offsets;
    for ((chunk, exact), made) in runs.iter_mut().zip(exact).zip(made) {
        let (mine, tail) = rest.split_at_mut(chunk.len.min(rest.len()));
        rest = tail;
        *made = true;
        work.push((chunk, exact, mine));
    }
    work.into_par_iter().with_min_len(64).for_each(|(chunk, exact, offsets)| {
        let first = order.get(chunk.start).map_or(frame.len(), |&i| i as usize);
        let atoms = frame.get(first..first + offsets.len()).unwrap_or_default();
        // the pass is bound by reading the frame: the offsets are made as the gather makes them
        let (mut l, mut h) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (o, p) in offsets.iter_mut().zip(atoms) {
            *o = offset_from(chunk.origin, Some(widen_one(p)));
            l = [lower(p[0], l[0]), lower(p[1], l[1]), lower(p[2], l[2])];
            h = [higher(p[0], h[0]), higher(p[1], h[1]), higher(p[2], h[2])];
        }
        offsets.iter_mut().skip(atoms.len()).for_each(|o| *o = [f32::NAN; 3]);
        let (mut l, mut h) = (widen_one(&l), widen_one(&h));
        if !l.cmple(h).all() {
            // no atom, or none with a number for a position
            (l, h) = (chunk.origin, chunk.origin);
        }
        *exact = (l, h);
        bound_chunk(chunk, l, h);
    });
}

/// Into `boxes`, per part of the file (one per core), the box of each of the `chunks` chunks'
/// atoms among those of `frame` that lie in none of the chunks `runs` ([`bound_runs`] bounds
/// those), as [`f32_boxes`] takes them of every atom.
fn loose_boxes(
    frame: &[[f32; 3]],
    chunk_of_file: &[u32],
    runs: &[Chunk],
    order: &[u32],
    chunks: usize,
    boxes: &mut Vec<Vec<(DVec3, DVec3)>>,
) {
    // the atoms between the runs (which follow each other in the file's order), as ranges
    let mut gaps = Vec::new();
    let mut next = 0;
    for run in runs {
        let first = order.get(run.start).map_or(next, |&i| i as usize);
        if first > next {
            gaps.push(next..first);
        }
        next = next.max(first + run.len);
    }
    if next < frame.len() {
        gaps.push(next..frame.len());
    }
    // cut into one part per core of about as many atoms each
    let loose: usize = gaps.iter().map(|g| g.len()).sum();
    let per_part = loose.div_ceil(rayon::current_num_threads().max(1)).max(1);
    let (mut parts, mut part, mut filled) = (Vec::new(), Vec::new(), 0);
    for mut gap in gaps {
        while !gap.is_empty() {
            let take = (per_part - filled).min(gap.len());
            part.push(gap.start..gap.start + take);
            gap.start += take;
            filled += take;
            if filled == per_part {
                parts.push(std::mem::take(&mut part));
                filled = 0;
            }
        }
    }
    if !part.is_empty() {
        parts.push(part);
    }
    boxes.resize_with(parts.len(), Vec::new);
    boxes.par_iter_mut().zip(&parts).for_each(|(mine, ranges)| {
        let atoms = ranges.iter().flat_map(|r| {
            let positions = frame.get(r.clone()).unwrap_or_default();
            positions.iter().zip(chunk_of_file.get(r.clone()).unwrap_or_default())
        });
        box_run(atoms, chunks, mine);
    });
}

/// `chunk`'s bounds from the box `lo`–`hi` of its atoms' positions, grown by [`OFFSET_ROUNDING`] of
/// the offsets so that it holds the centres as drawn; the sphere is the box's circumscribed one.
fn bound_chunk(chunk: &mut Chunk, lo: DVec3, hi: DVec3) {
    let reach = (lo - chunk.origin).abs().max((hi - chunk.origin).abs());
    chunk.center = (lo + hi) * 0.5;
    chunk.half_extent = (hi - lo) * 0.5 + reach * OFFSET_ROUNDING;
    chunk.radius = chunk.half_extent.length();
}

/// The atoms of each run of the file that the per-run boxes are taken over (one run per core), for
/// `atoms` atoms; `boxes` is given one entry per run.
fn split_into_runs(atoms: usize, boxes: &mut Vec<Vec<(DVec3, DVec3)>>) -> usize {
    let per_run = atoms.div_ceil(rayon::current_num_threads().max(1)).max(1);
    boxes.resize_with(atoms.div_ceil(per_run), Vec::new);
    per_run
}

/// Into `boxes`, per run of the file (one per core): the box of each of the `chunks` chunks' atoms
/// in that run, (∞, −∞) where the run holds none. A coordinate that is not a number is passed over.
/// For f64 frames; an f32 frame's are taken in f32 ([`f32_boxes`]).
fn file_order_boxes<P: Positions + ?Sized>(
    positions: &P,
    chunk_of_file: &[u32],
    chunks: usize,
    boxes: &mut Vec<Vec<(DVec3, DVec3)>>,
) {
    let per_run = split_into_runs(chunk_of_file.len(), boxes);
    boxes.par_iter_mut().zip(chunk_of_file.par_chunks(per_run)).enumerate().for_each(|(r, (mine, run))| {
        mine.clear();
        mine.resize(chunks, (DVec3::INFINITY, DVec3::NEG_INFINITY));
        for (i, &c) in (r * per_run..).zip(run) {
            if let (Some(b), Some(p)) = (mine.get_mut(c as usize), positions.at(i)) {
                // glam's min and max give their argument where a comparison fails: the box's own
                // coordinate then, where the position's is not a number
                b.0 = p.min(b.0);
                b.1 = p.max(b.1);
            }
        }
    });
}

/// Into `frame`, `new` (the frame `shared` itself where it is one, else a copy), and into `boxes`
/// what [`file_order_boxes`] makes of it, in one pass over the atoms (each read once, copied and
/// boxed): per run of the file (one per core), the box of each of the `chunks` chunks' atoms in
/// that run. The boxes are taken in f32, exactly (a min or max of f32s is one of them), so a run's
/// boxes take half the cache.
fn store_with_boxes(
    new: &[[f32; 3]],
    shared: Option<&SharedFrame>,
    frame: &mut StoredFrame,
    chunk_of_file: &[u32],
    chunks: usize,
    boxes: &mut Vec<Vec<(DVec3, DVec3)>>,
) {
    if let Some(shared) = shared {
        *frame = StoredFrame::F32(Arc::clone(shared));
        f32_boxes(new, chunk_of_file, chunks, boxes);
    } else {
        let per_run = split_into_runs(new.len(), boxes);
        let parts = boxes.par_iter_mut().zip(new.par_chunks(per_run)).zip(chunk_of_file.par_chunks(per_run));
        let into = own_f32s(frame);
        into.resize(new.len(), [0.0; 3]);
        parts.zip(into.par_chunks_mut(per_run)).for_each(|(((mine, from), chunk_of), to)| {
            let copied = from.iter().zip(to).map(|(p, t)| {
                *t = *p;
                p
            });
            box_run(copied.zip(chunk_of), chunks, mine);
        });
    }
}

/// [`file_order_boxes`] of an f32 frame, the boxes taken in f32 ([`box_run`]).
fn f32_boxes(positions: &[[f32; 3]], chunk_of_file: &[u32], chunks: usize, boxes: &mut Vec<Vec<(DVec3, DVec3)>>) {
    let per_run = split_into_runs(positions.len(), boxes);
    let parts = boxes.par_iter_mut().zip(positions.par_chunks(per_run)).zip(chunk_of_file.par_chunks(per_run));
    parts.for_each(|((mine, from), chunk_of)| box_run(from.iter().zip(chunk_of), chunks, mine));
}

/// The lower of a coordinate `p` and a box's bound `b`: `b` where `p` is not a number (the
/// comparison fails), as in [`file_order_boxes`]; one instruction, where `f32::min` takes three.
#[inline]
fn lower(p: f32, b: f32) -> f32 {
    if p < b { p } else { b }
}

/// The higher of `p` and `b`, passing a `p` that is not a number over ([`lower`]).
#[inline]
fn higher(p: f32, b: f32) -> f32 {
    if p > b { p } else { b }
}

/// Into `boxes` (cleared first), the box of each of the `chunks` chunks' atoms of `atoms` (position,
/// chunk), (∞, −∞) for a chunk with none; a coordinate that is not a number is passed over.
fn box_run<'a>(atoms: impl Iterator<Item = (&'a [f32; 3], &'a u32)>, chunks: usize, boxes: &mut Vec<(DVec3, DVec3)>) {
    const EMPTY: [f32; 6] =
        [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    let mut b = vec![EMPTY; chunks];
    // the box of the chunk of the atoms just seen, held here while the next atoms are of the
    // same chunk (a file lists neighbours together): not stored and loaded again for each
    let (mut current, mut held) = (usize::MAX, EMPTY);
    for (p, &c) in atoms {
        let c = c as usize;
        if c != current {
            if let Some(stored) = b.get_mut(current) {
                *stored = held;
            }
            (current, held) = (c, b.get(c).copied().unwrap_or(EMPTY));
        }
        held = [
            lower(p[0], held[0]),
            lower(p[1], held[1]),
            lower(p[2], held[2]),
            higher(p[0], held[3]),
            higher(p[1], held[4]),
            higher(p[2], held[5]),
        ];
    }
    if let Some(stored) = b.get_mut(current) {
        *stored = held;
    }
    let widen = |x: f32, y: f32, z: f32| DVec3::new(f64::from(x), f64::from(y), f64::from(z));
    boxes.clear();
    boxes.extend(b.iter().map(|b| (widen(b[0], b[1], b[2]), widen(b[3], b[4], b[5]))));
}

/// Into `out`, one per atom of `members` (file order), the offsets from `origin` of those atoms in
/// `frame`: one tight loop per precision (a gather keeps many reads in flight).
fn offsets_in_frame(frame: &StoredFrame, origin: DVec3, members: &[u32], out: &mut [[f32; 3]]) {
    match frame {
        StoredFrame::F32(v) => {
            for (o, &i) in out.iter_mut().zip(members) {
                *o = offset_from(origin, v.as_slice().at(i as usize));
            }
        }
        StoredFrame::F64(v) => {
            for (o, &i) in out.iter_mut().zip(members) {
                *o = offset_from(origin, v.get(i as usize).copied());
            }
        }
    }
}

/// Into `out`, one per atom of `members` (file order), its position in `frame` (NaN past the end):
/// a bare copy, so that a gather in a scattered order keeps many reads in flight.
fn gather_f32s(frame: &[[f32; 3]], members: &[u32], out: &mut [[f32; 3]]) {
    for (o, &i) in out.iter_mut().zip(members) {
        *o = frame.get(i as usize).copied().unwrap_or([f32::NAN; 3]);
    }
}

/// The f32 offset of position `p` from `origin` (NaN where there is no position), as every lazy
/// offset is made.
fn offset_from(origin: DVec3, p: Option<DVec3>) -> [f32; 3] {
    let o = p.unwrap_or(DVec3::NAN) - origin;
    [o.x as f32, o.y as f32, o.z as f32]
}

/// f32 positions widened to f64 (exactly).
pub fn widen(positions: &[[f32; 3]]) -> Vec<DVec3> {
    positions.iter().map(widen_one).collect()
}

fn widen_one(p: &[f32; 3]) -> DVec3 {
    DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
}

/// Bits per axis of the Morton codes the chunks are cut by (a 1024³ grid over the bounding box).
const MORTON_BITS: u32 = 10;

/// A group (see [`groups`]) holds at most this many atoms (its sort key has two bits for the count).
const GROUP_ATOMS: usize = 4;
const _: () = assert!(GROUP_ATOMS >= 1 && GROUP_ATOMS <= 4 && CODE_SHIFT >= 34);

/// Every atom of a group lies within this distance, Å, of the group's first atom: a bond to a
/// hydrogen (≈ 1 Å), not one between heavy atoms (C=O 1.23 Å, C–N 1.47 Å, C–C 1.53 Å).
const GROUP_REACH: f64 = 1.2;

/// Atoms per part of the file that [`groups`] takes on one core (each part starts a group).
const GROUP_PART: usize = 1 << 16;

/// The first atom (file index) of each group, ascending, then the atom count; and the bounding box
/// of the finite positions (zero where none is). A group is up to [`GROUP_ATOMS`] consecutive atoms
/// of the file within [`GROUP_REACH`] of the first: a heavy atom and the hydrogens a file lists
/// after it, as GROMACS lists a water (O, H, H and TIP4P's M) or a CH₃. A group is sorted as one
/// key and stays together in the chunk order, so a solvated system sorts a third (TIP3P) to a
/// quarter (TIP4P) of the keys and gathers each water's atoms from one place in the frame (the
/// tiled adk system: 1,001,301 atoms in 267,662 groups). An atom without a finite position is a
/// group of its own; each core's part of the file starts a group.
fn groups<P: Positions + ?Sized>(positions: &P) -> (Vec<u32>, (DVec3, DVec3)) {
    let n = positions.count();
    let parts: Vec<(Vec<u32>, DVec3, DVec3)> = (0..n.div_ceil(GROUP_PART))
        .into_par_iter()
        .map(|part| {
            let (from, to) = (part * GROUP_PART, ((part + 1) * GROUP_PART).min(n));
            let mut starts = Vec::with_capacity((to - from) / 2 + 1);
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            let mut at_first: Option<DVec3> = None;
            for i in from..to {
                let p = positions.at(i).filter(|p| p.is_finite());
                if let Some(p) = p {
                    (lo, hi) = (lo.min(p), hi.max(p));
                }
                let joins = starts.last().is_some_and(|&first| i - (first as usize) < GROUP_ATOMS)
                    && matches!((at_first, p), (Some(a), Some(b)) if a.distance_squared(b) <= GROUP_REACH * GROUP_REACH);
                if !joins {
                    starts.push(i as u32);
                    at_first = p;
                }
            }
            (starts, lo, hi)
        })
        .collect();
    let mut starts = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum::<usize>() + 1);
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for (part, l, h) in parts {
        starts.extend(part);
        (lo, hi) = (lo.min(l), hi.max(h));
    }
    starts.push(n as u32);
    if !lo.cmple(hi).all() {
        (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
    }
    (starts, (lo, hi))
}

/// A run of the file ([`molecular_runs`]) is a chunk of its own where its atoms' box has a
/// half-diagonal of at most this, Å: 32 consecutive atoms of a protein lie within 6–9 Å (adk with
/// its hydrogens 6.9 Å, the median; 1hvr without them 8.7 Å), about what a cut chunk of the same
/// atoms spans (6.4 Å), where 32 consecutive atoms of a water box, the waters listed in no order of
/// place, span 50 Å.
pub const RUN_REACH: f64 = 10.0;

/// Runs of the file, (first atom, end atom) each, and per group whether it lies in one.
type Runs = (Vec<(u32, u32)>, Vec<bool>);

/// Groups per part of the file that [`molecular_runs`] takes on one core (a run ends with its part).
const RUN_PART: usize = 1 << 14;

/// The runs of the file that are chunks as they stand, and per group ([`groups`], whose `starts`
/// are given) whether it lies in one. A run is consecutive groups of at least half and at most
/// `run_atoms` atoms, taken greedily from the start of each part of the file, whose every position
/// is a number and whose box's half-diagonal is at most [`RUN_REACH`]: (first atom, end atom),
/// ascending. A molecule listed atom after bonded atom, as a protein, a lipid or a polymer is,
/// makes such runs, and its chunks then need no sort, and are read from the frame in its own
/// order: a frame's positions gathered into chunk order are then copied, not fetched one cache
/// line each. Waters, which no file lists by place, are left to the sort.
fn molecular_runs<P: Positions + ?Sized>(positions: &P, starts: &[u32], run_atoms: usize) -> Runs {
    let groups = starts.len().saturating_sub(1);
    let start = |g: usize| starts.get(g).map_or(0, |&s| s as usize);
    let compact = |first: usize, end: usize| {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for i in first..end {
            let Some(p) = positions.at(i).filter(|p| p.is_finite()) else { return false };
            (lo, hi) = (lo.min(p), hi.max(p));
            // a side longer than the diagonal may be: no need to read the rest (a run of waters
            // is told after a few)
            if (hi - lo).max_element() > 2.0 * RUN_REACH {
                return false;
            }
        }
        (hi - lo).length() * 0.5 <= RUN_REACH
    };
    let parts: Vec<Runs> = (0..groups.div_ceil(RUN_PART))
        .into_par_iter()
        .map(|part| {
            let (from, to) = (part * RUN_PART, ((part + 1) * RUN_PART).min(groups));
            let (mut runs, mut in_run) = (Vec::new(), vec![false; to - from]);
            let mut g = from;
            while g < to {
                let first = start(g);
                let mut end_group = g;
                while end_group < to && start(end_group + 1).saturating_sub(first) <= run_atoms {
                    end_group += 1;
                }
                let end = start(end_group);
                if end_group == g {
                    // a group larger than a run: the sort's
                    g += 1;
                    continue;
                }
                if 2 * (end - first) >= run_atoms && compact(first, end) {
                    runs.push((first as u32, end as u32));
                    if let Some(flags) = in_run.get_mut(g - from..end_group - from) {
                        flags.fill(true);
                    }
                }
                g = end_group;
            }
            (runs, in_run)
        })
        .collect();
    let mut runs = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
    let mut in_run = Vec::with_capacity(groups);
    for (r, flags) in parts {
        runs.extend(r);
        in_run.extend(flags);
    }
    (runs, in_run)
}

/// The atoms (file indices) of the groups ([`groups`]: `starts`, and the box of the positions) that
/// lie in no run (`in_run`, per group), into `order` (one slot per such atom), sorted by the
/// Morton code, on a cubic grid over the box, of the first atom of their group (a group keeps its
/// file order); returns the sorted codes. Groups whose first atom has a non-finite position get
/// code 0.
fn morton_order<P: Positions + ?Sized>(
    positions: &P,
    starts: &[u32],
    in_run: &[bool],
    (lo, hi): (DVec3, DVec3),
    order: &mut [u32],
) -> Vec<u32> {
    let cells = f64::from((1u32 << MORTON_BITS) - 1);
    let scale = cells / (hi - lo).max_element().max(1e-9);
    // a key per group left to sort: its code, its atoms less one (two bits), its first atom
    let keys: Vec<u64> = starts
        .par_windows(2)
        .zip(in_run.par_iter())
        .with_min_len(4096)
        .filter(|&(_, &in_run)| !in_run)
        .map(|(group, _)| {
            let (first, end) = (group.first().copied().unwrap_or(0), group.last().copied().unwrap_or(0));
            let code = positions.at(first as usize).filter(|p| p.is_finite()).map_or(0, |p| {
                let q = ((p - lo) * scale).clamp(DVec3::ZERO, DVec3::splat(cells));
                spread(q.x as u32) << 2 | spread(q.y as u32) << 1 | spread(q.z as u32)
            });
            let extra = u64::from(end.saturating_sub(first).clamp(1, GROUP_ATOMS as u32) - 1);
            u64::from(code) << CODE_SHIFT | extra << 32 | u64::from(first)
        })
        .collect();
    let keys = sort_keys(keys);
    // each sorted group's atoms, in blocks of groups on every core: a block's atoms are one range
    let group_of = |k: u64| (k as u32, ((k >> 32) & 3) as usize + 1, (k >> CODE_SHIFT) as u32);
    let mut codes = vec![0u32; order.len()];
    let mut blocks = Vec::with_capacity(keys.len().div_ceil(4096));
    let (mut rest_order, mut rest_codes) = (order, codes.as_mut_slice());
    for block in keys.chunks(4096) {
        let atoms: usize = block.iter().map(|&k| group_of(k).1).sum();
        let atoms = atoms.min(rest_order.len());
        let (o, tail_o) = rest_order.split_at_mut(atoms);
        let (c, tail_c) = rest_codes.split_at_mut(atoms);
        (rest_order, rest_codes) = (tail_o, tail_c);
        blocks.push((block, o, c));
    }
    blocks.into_par_iter().for_each(|(block, order, codes)| {
        let mut slots = order.iter_mut().zip(codes.iter_mut());
        for &k in block {
            let (first, len, code) = group_of(k);
            for (atom, (o, c)) in (first..).zip(slots.by_ref().take(len)) {
                *o = atom;
                *c = code;
            }
        }
    });
    codes
}

/// A sort key holds the Morton code from this bit up (its top [`MORTON_BITS`] × 3 bits).
const CODE_SHIFT: u32 = 64 - 3 * MORTON_BITS;

/// Bits of a Morton code by which [`sort_keys`] first splits the keys into buckets.
const TOP_BITS: u32 = 8;

/// Bits of a Morton code sorted per pass within a bucket by [`sort_keys`] (two passes).
const LOW_BITS: u32 = (3 * MORTON_BITS - TOP_BITS).div_ceil(2);

/// `keys` (a Morton code in the top 3 × [`MORTON_BITS`] bits, from [`CODE_SHIFT`] up; below it
/// what the code sorts, here a group's atoms and first atom) sorted by the code: a radix sort,
/// stable, so equal codes keep the order the keys were made in (ascending first atoms), which for
/// keys whose low bits ascend is exactly what sorting the whole keys gives. One
/// pass by the code's top [`TOP_BITS`] into buckets (each core scatters its run of the keys into
/// its own part of every bucket), then each bucket (a few thousand keys, which stay in cache) by
/// the rest in two passes, the buckets on every core.
fn sort_keys(keys: Vec<u64>) -> Vec<u64> {
    let low = |k: u64, pass: u32| (k >> (CODE_SHIFT + pass * LOW_BITS)) as usize & ((1 << LOW_BITS) - 1);
    let top = |k: u64| (k >> (CODE_SHIFT + 2 * LOW_BITS)) as usize & ((1 << TOP_BITS) - 1);
    let runs = rayon::current_num_threads().max(1);
    let per_run = keys.len().div_ceil(runs).max(1);
    let counts: Vec<Vec<usize>> = keys.par_chunks(per_run).map(|run| histogram(run, top, TOP_BITS)).collect();
    // bucket-major: bucket 0 of run 0, of run 1, …, then bucket 1
    let mut sorted = vec![0u64; keys.len()];
    let mut parts: Vec<Vec<&mut [u64]>> = counts.iter().map(|_| Vec::with_capacity(1 << TOP_BITS)).collect();
    let mut bucket_lengths = vec![0usize; 1 << TOP_BITS];
    let mut rest = sorted.as_mut_slice();
    for (b, length) in bucket_lengths.iter_mut().enumerate() {
        for (run, mine) in counts.iter().zip(&mut parts) {
            let n = run.get(b).copied().unwrap_or(0).min(rest.len());
            let (part, tail) = rest.split_at_mut(n);
            rest = tail;
            mine.push(part);
            *length += n;
        }
    }
    keys.par_chunks(per_run).zip(parts).for_each(|(run, mut mine)| {
        let mut next = vec![0usize; mine.len()];
        for &k in run {
            let b = top(k);
            if let (Some(n), Some(part)) = (next.get_mut(b), mine.get_mut(b))
                && let Some(slot) = part.get_mut(*n)
            {
                *slot = k;
                *n += 1;
            }
        }
    });
    let mut buckets = Vec::with_capacity(bucket_lengths.len());
    let mut rest = sorted.as_mut_slice();
    for len in bucket_lengths {
        let (bucket, tail) = rest.split_at_mut(len.min(rest.len()));
        rest = tail;
        if bucket.len() > 1 {
            buckets.push(bucket);
        }
    }
    buckets.into_par_iter().for_each_init(Vec::new, |scratch, bucket| {
        scratch.resize(bucket.len(), 0);
        scatter_by_digit(bucket, scratch, |k| low(k, 0));
        scatter_by_digit(scratch, bucket, |k| low(k, 1));
    });
    sorted
}

/// Keys per value of `digit` (below `1 << bits`).
fn histogram(keys: &[u64], digit: impl Fn(u64) -> usize, bits: u32) -> Vec<usize> {
    let mut counts = vec![0usize; 1 << bits];
    for &k in keys {
        if let Some(c) = counts.get_mut(digit(k)) {
            *c += 1;
        }
    }
    counts
}

/// One stable counting-sort pass: `from` into `to` (as long) by `digit` (below `1 << LOW_BITS`).
fn scatter_by_digit(from: &[u64], to: &mut [u64], digit: impl Fn(u64) -> usize) {
    let mut next = Vec::with_capacity(1 << LOW_BITS);
    let mut sum = 0;
    for c in histogram(from, &digit, LOW_BITS) {
        next.push(sum);
        sum += c;
    }
    for &k in from {
        if let Some(n) = next.get_mut(digit(k))
            && let Some(slot) = to.get_mut(*n)
        {
            *slot = k;
            *n += 1;
        }
    }
}

/// The low [`MORTON_BITS`] bits of `v`, two zero bits after each (`b9 0 0 b8 0 0 … b0`).
fn spread(v: u32) -> u32 {
    let mut x = v & 0x3ff;
    x = (x | x << 16) & 0x0300_00ff;
    x = (x | x << 8) & 0x0300_f00f;
    x = (x | x << 4) & 0x030c_30c3;
    x = (x | x << 2) & 0x0924_9249;
    x
}

/// A chunk's atoms lie within this many Å of each other (the diagonal of their box), wherever
/// they lie: an atom is drawn at its chunk's origin (one of its atoms) plus an f32 offset, whose
/// rounding, 2⁻²⁴ of its length, stays below 4·10⁻⁶ Å so. A chunk cut by count alone held atoms
/// any distance apart (51 atoms in one chunk, one of them 10⁶ Å from the rest: their offsets were
/// rounded to 0.06 Å, and the image changed by pixels).
pub const MAX_CHUNK_SPAN: f64 = 64.0;

/// The grid the Morton codes quantize positions to: the side (Å) of its finest cell.
#[derive(Clone, Copy)]
struct Grid {
    finest: f64,
}

impl Grid {
    /// The longest distance between two atoms of a run whose codes lie from `first` to `last`
    /// (sorted): the diagonal of the grid cell of the bits they share, grown by a group's reach
    /// on either side (a group's atoms take its first atom's code).
    fn span(self, first: u32, last: u32) -> f64 {
        // the codes' top 3 × MORTON_BITS bits, x first: bits shared from the top, per axis
        let shared = ((first ^ last).leading_zeros().saturating_sub(32 - 3 * MORTON_BITS)).min(3 * MORTON_BITS);
        let side = |bits: u32| self.finest * f64::from(1u32 << (MORTON_BITS - bits.min(MORTON_BITS)));
        let cell = DVec3::new(side(shared.div_ceil(3)), side((shared + 1) / 3), side(shared / 3));
        cell.length() + 2.0 * GROUP_REACH
    }
}

/// Cut the Morton-sorted `order` (whose first element sits at `offset` of the whole order; `codes`
/// its codes) into runs of at most `max_atoms` within [`MAX_CHUNK_SPAN`], pushing (start, len) of
/// each: at the middle plane of the grid cell that holds a run, or, for a run of equal codes, by
/// median cuts.
fn cut<P: Positions + ?Sized>(
    positions: &P,
    order: &mut [u32],
    codes: &[u32],
    offset: usize,
    (max_atoms, grid): (usize, Grid),
    out: &mut Vec<(usize, usize)>,
) {
    let (Some(&first), Some(&last)) = (codes.first(), codes.last()) else { return };
    if order.len() <= max_atoms && grid.span(first, last) <= MAX_CHUNK_SPAN {
        out.push((offset, order.len()));
        return;
    }
    if first == last {
        split(positions, order, offset, max_atoms, out);
        return;
    }
    // every code of the run shares the bits above the highest differing one, so the codes with it
    // clear come first
    let bit = 1u32 << (31 - (first ^ last).leading_zeros());
    let mid = codes.partition_point(|&c| c & bit == 0);
    let (left, right) = order.split_at_mut(mid);
    let (codes_left, codes_right) = codes.split_at(mid);
    let limits = (max_atoms, grid);
    if mid.min(codes.len() - mid) >= PARALLEL_CUT {
        // the two halves on two cores (a million atoms: 4.3–4.6 ms on one, 3.1 on two)
        let mut right_out = Vec::new();
        rayon::join(
            || cut(positions, left, codes_left, offset, limits, out),
            || cut(positions, right, codes_right, offset + mid, limits, &mut right_out),
        );
        out.append(&mut right_out);
    } else {
        cut(positions, left, codes_left, offset, limits, out);
        cut(positions, right, codes_right, offset + mid, limits, out);
    }
}

/// [`cut`] takes the two halves of a run on two cores when each holds at least this many atoms.
const PARALLEL_CUT: usize = 1 << 15;

fn bounds(points: impl Iterator<Item = DVec3>) -> Option<(DVec3, DVec3)> {
    points.fold(None, |acc, p| match acc {
        None => Some((p, p)),
        Some((lo, hi)) => Some((lo.min(p), hi.max(p))),
    })
}

/// Median-split `order` (whose first element sits at `offset` of the whole order) into ranges of at
/// most `max_atoms` within [`MAX_CHUNK_SPAN`], pushing (start, len) of each leaf.
fn split<P: Positions + ?Sized>(
    positions: &P,
    order: &mut [u32],
    offset: usize,
    max_atoms: usize,
    out: &mut Vec<(usize, usize)>,
) {
    let at = |i: u32| positions.at(i as usize).unwrap_or(DVec3::ZERO);
    let (lo, hi) = bounds(order.iter().map(|&i| at(i)).filter(|p| p.is_finite())).unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let extent = hi - lo;
    if order.len() <= 1 || (order.len() <= max_atoms && extent.length() <= MAX_CHUNK_SPAN) {
        if !order.is_empty() {
            out.push((offset, order.len()));
        }
        return;
    }
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| at(a)[axis].total_cmp(&at(b)[axis]));
    let (left, right) = order.split_at_mut(mid);
    split(positions, left, offset, max_atoms, out);
    split(positions, right, offset + mid, max_atoms, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Numbers uniform in [0, 1) from a xorshift generator started at `state` (not 0).
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// `n` atoms of a chain round a helix of radius 2.3 Å about `axis` (3.6 atoms and 1.5 Å a turn,
    /// 3.5 Å from atom to atom: 32 atoms lie within 7.4 Å of their box's centre), in the file's order.
    fn helix(n: usize, axis: DVec3) -> Vec<DVec3> {
        (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 3.6;
                axis + DVec3::new(2.3 * a.cos(), 2.3 * a.sin(), i as f64 * 1.5 / 3.6)
            })
            .collect()
    }

    fn cloud(n: usize, shift: DVec3) -> Vec<DVec3> {
        (0..n)
            .map(|i| {
                let f = i as f64;
                shift + DVec3::new((f * 0.618).fract() * 60.0, (f * 0.414).fract() * 40.0, (f * 0.732).fract() * 20.0)
            })
            .collect()
    }

    #[test]
    fn a_large_cut_on_several_cores_partitions_the_atoms_in_order() {
        // 200k atoms: the first cuts run their halves on two cores
        let pos = cloud(200_000, DVec3::ZERO);
        let c = ChunkedPositions::new(&pos, 64);
        let mut next = 0;
        for ch in c.chunks() {
            assert_eq!(ch.start, next, "the chunks follow each other in the order");
            assert!(ch.len > 0 && ch.len <= 64);
            next += ch.len;
        }
        assert_eq!(next, pos.len());
        let mut seen = vec![false; pos.len()];
        for &i in c.order() {
            assert!(!std::mem::replace(&mut seen[i as usize], true), "atom {i} twice");
        }
    }

    #[test]
    fn an_f32_frame_is_chunked_as_the_same_frame_widened_to_f64() {
        // the build gathers an f32 frame apart from its arithmetic (see `refresh`), an f64 one in
        // the same loop: the two must give the same chunks, offsets and bounds, bit for bit, far
        // from the origin and with atoms that have no number for a position
        let mut narrow: Vec<[f32; 3]> =
            cloud(30_000, DVec3::new(3e4, -1e3, 2e2)).iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        narrow[7] = [f32::NAN, 1.0, 2.0];
        narrow[20_000] = [0.0, f32::INFINITY, 0.0];
        let from_f32 = ChunkedPositions::new(narrow.as_slice(), 64);
        let from_f64 = ChunkedPositions::new(&widen(&narrow), 64);
        assert_eq!(from_f32.order(), from_f64.order());
        assert_eq!(from_f32.chunks(), from_f64.chunks());
        let (a, b): (Vec<[u32; 3]>, Vec<[u32; 3]>) = (
            from_f32.offsets().iter().map(|o| o.map(f32::to_bits)).collect(),
            from_f64.offsets().iter().map(|o| o.map(f32::to_bits)).collect(),
        );
        assert_eq!(a, b);
        let slot = |c: &ChunkedPositions, i| c.order().iter().position(|&k| k == i).unwrap();
        assert!(from_f32.offsets()[slot(&from_f32, 7)][0].is_nan());
    }

    #[test]
    fn chunks_partition_the_atoms_and_offsets_restore_positions() {
        let pos = cloud(10_000, DVec3::splat(1e5));
        let c = ChunkedPositions::new(&pos, 1000);
        let mut seen = vec![false; pos.len()];
        for &i in c.order() {
            assert!(!seen[i as usize], "atom {i} twice");
            seen[i as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert!(c.chunks().iter().all(|ch| ch.len <= 1000), "{:?}", c.chunks().len());
        assert!(c.chunks().len() <= 40, "cells of a uniform cloud are not far from full: {}", c.chunks().len());
        let total: usize = c.chunks().iter().map(|ch| ch.len).sum();
        assert_eq!(total, pos.len());
        for k in 0..c.len() {
            let p = c.position(k).unwrap();
            let want = pos[c.order()[k] as usize];
            assert!((p - want).length() < 1e-5, "atom {k}: {p} vs {want}");
            let ch = c.chunks()[c.chunk_of()[k] as usize];
            // the sphere holds every centre as drawn (origin + f32 offset)
            assert!(p.distance(ch.center) <= ch.radius + 1e-9);
        }
    }

    #[test]
    fn the_sample_rebuilds_only_when_many_chunks_grew() {
        // random positions: in `cloud`'s quasi-lattice every atom of a chunk can be among those
        // moved, which moves the chunk whole instead of growing it
        let mut random = uniform(0x9e37_79b9_7f4a_7c15);
        let pos: Vec<DVec3> = (0..100_000).map(|_| DVec3::new(random(), random(), random()) * 100.0).collect();
        let c = ChunkedPositions::new(&pos, 64);
        assert!(c.chunks().len() >= SAMPLE_MIN * SAMPLE_STRIDE, "{} chunks", c.chunks().len());
        let moved: Vec<DVec3> = pos.iter().map(|p| *p + DVec3::new(0.3, -0.2, 0.1)).collect();
        assert!(!c.sample_says_rebuild(&moved));
        let mut jumped = moved.clone();
        jumped[0] += DVec3::splat(500.0);
        assert!(!c.sample_says_rebuild(&jumped), "one wrapped atom");
        for p in jumped.iter_mut().step_by(4) {
            *p += DVec3::splat(500.0);
        }
        assert!(c.sample_says_rebuild(&jumped), "every fourth atom wrapped");
        let mut d = c.clone();
        assert_eq!(d.update(&jumped), Update::Rebuilt);
        assert!((d.position(0).unwrap() - jumped[d.order()[0] as usize]).length() < 1e-4);
    }

    #[test]
    fn small_moves_keep_the_chunks_and_a_jump_rebuilds() {
        let pos = cloud(20_000, DVec3::ZERO);
        let mut c = ChunkedPositions::new(&pos, 1024);
        let order = c.order().to_vec();
        let moved: Vec<DVec3> = pos.iter().map(|p| *p + DVec3::new(0.3, -0.2, 0.1)).collect();
        assert_eq!(c.update(&moved), Update::Offsets);
        assert_eq!(c.order(), order.as_slice());
        assert!((c.position(7).unwrap() - moved[c.order()[7] as usize]).length() < 1e-5);
        // one atom wrapped through the box: its chunk grows, the others are kept
        let mut jumped = moved.clone();
        jumped[0] += DVec3::splat(500.0);
        assert_eq!(c.update(&jumped), Update::Offsets);
        let k = c.order().iter().position(|&i| i == 0).unwrap();
        assert!((c.position(k).unwrap() - jumped[0]).length() < 1e-4);
        let grown = c.chunks()[c.chunk_of()[k] as usize];
        let drawn = c.position(k).unwrap();
        assert!(drawn.distance(grown.center) <= grown.radius + 1e-9, "the bounds still hold the atom");
        // every fourth atom wrapped: more than REBUILD_FRACTION of the atoms in grown chunks
        for p in jumped.iter_mut().step_by(4) {
            *p += DVec3::splat(500.0);
        }
        assert_eq!(c.update(&jumped), Update::Rebuilt);
        assert!((c.position(0).unwrap() - jumped[c.order()[0] as usize]).length() < 1e-4);
        // f32 input reads the same positions
        let narrow: Vec<[f32; 3]> = jumped.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        let mut d = c.clone();
        assert_eq!(d.update(narrow.as_slice()), Update::Offsets);
        assert!((d.position(5).unwrap() - c.position(5).unwrap()).length() < 1e-3);
        assert_eq!(c.update(&jumped[..10]), Update::Rebuilt);
        assert_eq!(c.len(), 10);
    }

    #[test]
    fn compact_runs_of_the_file_are_chunks_in_its_order_and_the_rest_is_sorted() {
        // a chain round a helix, then 2000 atoms scattered over a 200 Å box in no order of place
        let mut next = uniform(7);
        let mut pos = helix(1000, DVec3::ZERO);
        pos.extend((0..2000).map(|_| DVec3::new(next(), next(), next()) * 200.0));
        // an atom of no position: its run is not a run (it goes to the sort, with code 0)
        pos[40] = DVec3::NAN;
        let c = ChunkedPositions::new(&pos, 64);
        let runs: Vec<&Chunk> = c
            .chunks()
            .iter()
            .take_while(|ch| {
                let atoms = &c.order()[ch.start..ch.start + ch.len];
                ch.len >= 16 && atoms.windows(2).all(|w| w[1] == w[0] + 1)
            })
            .collect();
        let in_runs: Vec<u32> = runs.iter().flat_map(|ch| c.order()[ch.start..ch.start + ch.len].to_vec()).collect();
        // every run of 32 of the chain but the one with the NaN (and the last, whose 8 atoms of the
        // chain and 24 scattered ones are not compact), in the file's order, first in the chunk
        // order
        let expected: Vec<u32> = (0..992).filter(|i| !(32..64).contains(i)).collect();
        assert_eq!(in_runs, expected);
        assert!(runs.iter().all(|ch| ch.len == 32 && ch.radius <= RUN_REACH));
        // the rest sorted and cut: each atom once
        let mut seen = vec![false; pos.len()];
        for &i in c.order() {
            assert!(!std::mem::replace(&mut seen[i as usize], true), "atom {i} twice");
        }
        assert!(seen.iter().all(|&s| s));
        assert_bounds_hold(&c);
        // chunks of one atom take runs of none: every atom is its own chunk
        let one = ChunkedPositions::new(&pos[..100], 1);
        assert_eq!(one.chunks().len(), 100);
    }

    #[test]
    fn chunks_are_compact_and_equal_positions_still_split() {
        // two clouds 1000 Å apart: no chunk spans the gap, and each is about as wide as a chunk of
        // its density can be
        let mut pos = cloud(6000, DVec3::ZERO);
        pos.extend(cloud(6000, DVec3::new(1000.0, 0.0, 0.0)));
        let c = ChunkedPositions::new(&pos, 512);
        for ch in c.chunks() {
            assert!(ch.len <= 512 && ch.len > 0);
            assert!(ch.radius < 40.0, "a chunk spans {} Å", ch.radius);
        }
        // every atom at one of two points 1000 Å apart, in turn (so that no run of the file is
        // compact): at each point median cuts, chunks of 256..=512
        let same: Vec<DVec3> = (0..5000).map(|i| DVec3::splat(3.0 + 1000.0 * (i % 2) as f64)).collect();
        let c = ChunkedPositions::new(&same, 512);
        assert!(c.chunks().iter().all(|ch| (256..=512).contains(&ch.len)));
        assert_eq!(c.chunks().iter().map(|ch| ch.len).sum::<usize>(), 5000);
        // every atom at one point, in one run of the file: runs of 256 (and the last of 136)
        let c = ChunkedPositions::new(&vec![DVec3::splat(3.0); 5000], 512);
        assert_eq!(c.chunks().iter().map(|ch| ch.len).collect::<Vec<_>>(), [[256; 19].as_slice(), &[136]].concat());
        assert_eq!(c.order(), (0..5000).collect::<Vec<u32>>());
        // non-finite positions do not break the cut
        let mut bad = cloud(3000, DVec3::ZERO);
        bad[17] = DVec3::new(f64::NAN, 0.0, f64::INFINITY);
        let c = ChunkedPositions::new(&bad, 256);
        assert_eq!(c.chunks().iter().map(|ch| ch.len).sum::<usize>(), 3000);
    }

    /// Every centre as drawn (origin + f32 offset) lies in its chunk's box and sphere (to 10⁻⁹ Å:
    /// the f64 differences of this check round by 10⁻¹¹ Å at 10⁵ Å; the offsets' f32 rounding there
    /// is 10⁻⁷ Å). Atoms with a coordinate that is not a number have no place to check, and an
    /// infinite chunk (one of its atoms infinitely far) holds every atom.
    fn assert_bounds_hold(c: &ChunkedPositions) {
        for k in 0..c.len() {
            let p = c.position(k).unwrap();
            let ch = c.chunks()[c.chunk_of()[k] as usize];
            if !p.is_finite() || ch.radius == f64::INFINITY {
                continue;
            }
            let outside = ((p - ch.center).abs() - ch.half_extent).max_element();
            assert!(outside <= 1e-9, "atom {k} is {outside:e} Å outside its chunk's box");
            assert!(p.distance(ch.center) <= ch.radius + 1e-9, "atom {k} outside its chunk's sphere");
        }
    }

    /// A lazy frame of f32 makes the offsets of the chunks that are runs of the file as it bounds
    /// them: those chunks' offsets are made, equal the ones gathered from the frame, and every
    /// chunk is bounded as an f64 frame (which has no such pass) bounds it.
    #[test]
    fn a_frames_runs_are_bounded_as_their_offsets_are_made() {
        // a chain round a helix (runs of the file), then scattered atoms (sorted and cut), far
        // from the origin
        let mut next = uniform(11);
        let mut pos = helix(2000, DVec3::new(4e3, -900.0, 0.0));
        pos.extend((0..3000).map(|_| DVec3::new(next(), next(), next()) * 150.0));
        let narrow =
            |v: &[DVec3]| -> Vec<[f32; 3]> { v.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect() };
        let first = narrow(&pos);
        let mut a = ChunkedPositions::new_lazy(first.as_slice(), 64);
        let mut b = ChunkedPositions::new_lazy(&widen(&first), 64);
        assert!(a.runs > 50, "{} runs", a.runs);
        for step in 1..4 {
            let mut moved: Vec<[f32; 3]> =
                first.iter().enumerate().map(|(i, p)| p.map(|x| x + ((i * step) % 13) as f32 * 0.04)).collect();
            moved[100 + step] = [f32::NAN, 0.0, f32::NAN];
            let shared = SharedFrame::new(moved.clone());
            assert_eq!(a.update(&shared), Update::Offsets);
            assert_eq!(b.update(&widen(&moved)), Update::Offsets);
            assert_eq!(a.chunks(), b.chunks(), "frame {step}: bounded otherwise");
            assert_bounds_hold(&a);
            for k in 0..a.chunks().len() {
                let made = a.chunk_offsets(k);
                assert_eq!(made.is_some(), k < a.runs, "frame {step}, chunk {k}");
                // b's offsets, gathered from its f64 frame
                let mut gathered = Vec::new();
                b.gather_offsets(k, &mut gathered);
                if let Some(made) = made {
                    let same = made
                        .iter()
                        .zip(&gathered)
                        .all(|(x, y)| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
                    assert!(same, "frame {step}, chunk {k}: offsets");
                }
            }
        }
    }

    /// A trajectory that drifts past [`DRIFT_MAX`] frame after frame measures its drift ever more
    /// rarely (each wait twice the last, from [`DRIFT_BACKOFF`]); one that stays within it is
    /// measured at every frame again, and its next drift too large waits [`DRIFT_BACKOFF`] again.
    #[test]
    fn a_drift_too_large_again_and_again_is_measured_ever_more_rarely() {
        let base: Vec<[f32; 3]> =
            cloud(20_000, DVec3::new(40.0, -10.0, 5.0)).iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        let shifted = |d: f32| -> Vec<[f32; 3]> { base.iter().map(|p| [p[0] + d, p[1], p[2] - d]).collect() };
        let mut c = ChunkedPositions::new_lazy(base.as_slice(), 64);
        // a frame whose update will measure the drift: one with a reference kept before it
        let measures = |c: &ChunkedPositions| c.lazy.as_ref().is_some_and(|l| l.reference.len() == base.len());
        let (mut measured, mut at) = (0, Vec::new());
        // every frame 2 Å on (the chunks move whole: no rebuild)
        for k in 1..=130 {
            if measures(&c) {
                measured += 1;
                at.push(k);
            }
            assert_eq!(c.update(shifted(2.0 * k as f32).as_slice()), Update::Offsets, "frame {k}");
        }
        // with a fixed wait of 8 it measured 15 times; now at waits of 8, 16, 32, 64
        assert!((3..=5).contains(&measured), "measured {measured} times, at frames {at:?}");
        let gaps: Vec<usize> = at.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.windows(2).all(|g| g[1] > g[0]), "the waits do not grow: frames {at:?}");
        // the same frame again until it is measured (drift 0), then every frame measured
        let still = shifted(260.0);
        let mut waited = 0;
        while !measures(&c) {
            assert_eq!(c.update(still.as_slice()), Update::Offsets);
            waited += 1;
            assert!(waited <= DRIFT_BACKOFF_MAX as usize + 2, "never measured again");
        }
        for _ in 0..3 {
            assert_eq!(c.update(still.as_slice()), Update::Offsets);
            assert!(measures(&c), "a frame within the drift is not measured at the next");
        }
        // a drift too large once more waits the first wait again
        assert_eq!(c.update(shifted(262.0).as_slice()), Update::Offsets);
        assert_eq!(c.lazy.as_ref().map(|l| l.drift_backoff), Some(DRIFT_BACKOFF - 1));
    }

    /// f32 frames whose atoms stay within [`DRIFT_MAX`] of a reference frame are bounded by its
    /// boxes grown by the drift: they hold every atom, hold each exact box (as f64 frames, which
    /// are always bounded exactly, measure it), and are no more than twice the largest drift larger
    /// on any side. A position that is not a number, or a larger move, is bounded exactly again.
    #[test]
    fn small_moves_are_bounded_by_the_reference_boxes_grown_by_the_drift() {
        // a grid of 20,000 atoms 1.5 Å apart, each nudged off it (no two alike)
        let base: Vec<[f32; 3]> = (0..20_000)
            .map(|i| {
                let g = |n: usize, a: usize| (n as f32) * 1.5 + ((i * 7 + a * 13) % 10) as f32 * 0.03;
                [300.0 + g(i % 40, 0), -50.0 + g(i / 40 % 25, 1), 20.0 + g(i / 1000, 2)]
            })
            .collect();
        let frame = |k: usize, amplitude: f32| -> Vec<[f32; 3]> {
            let f = |i: usize, a: usize| (((i * 31 + a * 17 + k * 7) % 11) as f32 / 10.0 - 0.5) * 2.0 * amplitude;
            base.iter().enumerate().map(|(i, p)| [p[0] + f(i, 0), p[1] + f(i, 1), p[2] + f(i, 2)]).collect()
        };
        let mut fast = ChunkedPositions::new_lazy(base.as_slice(), 64);
        let mut exact = ChunkedPositions::new_lazy(base.as_slice(), 64);
        let mut grown = 0;
        for k in 0..6 {
            let f = frame(k, 0.4);
            assert_eq!(fast.update(f.as_slice()), Update::Offsets);
            assert_eq!(exact.update(&widen(&f)), Update::Offsets);
            assert_bounds_hold(&fast);
            for (a, b) in fast.chunks().iter().zip(exact.chunks()) {
                let (lo_a, hi_a) = (a.center - a.half_extent, a.center + a.half_extent);
                let (lo_b, hi_b) = (b.center - b.half_extent, b.center + b.half_extent);
                assert!(lo_a.cmple(lo_b + 1e-9).all() && hi_a.cmpge(hi_b - 1e-9).all(), "frame {k}: a box lost atoms");
                // the drift (≤ 0.8 Å here) on each side, plus what the exact box shrank since the
                // reference (as much again)
                assert!((lo_b - lo_a).max_element() <= 1.6 + 1e-6 && (hi_a - hi_b).max_element() <= 1.6 + 1e-6);
                grown += usize::from(a.half_extent != b.half_extent);
            }
        }
        assert!(grown > 1000, "the drift's boxes were taken ({grown} chunk-frames grown)");
        // an atom without a number, then a move past DRIFT_MAX: exact again
        let mut holed = frame(9, 0.4);
        holed[5] = [f32::NAN; 3];
        fast.update(holed.as_slice());
        exact.update(&widen(&holed));
        for (a, b) in fast.chunks().iter().zip(exact.chunks()) {
            assert_eq!((a.center, a.half_extent), (b.center, b.half_extent));
        }
        let far = frame(10, 3.0);
        fast.update(far.as_slice());
        exact.update(&widen(&far));
        assert_bounds_hold(&fast);
        for (a, b) in fast.chunks().iter().zip(exact.chunks()) {
            assert_eq!((a.center, a.half_extent), (b.center, b.half_extent));
        }
    }

    #[test]
    fn the_largest_difference_is_the_scalar_one_and_infinite_past_a_non_number() {
        let a: Vec<f32> = (0..1003).map(|i| (i as f32 * 0.37).sin() * 50.0).collect();
        let b: Vec<f32> =
            (0..1003).map(|i| (i as f32 * 0.37).sin() * 50.0 + ((i * 7919) % 101) as f32 * 1e-3).collect();
        let scalar = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, |m, d| if d.is_finite() { m.max(d) } else { f32::INFINITY })
        };
        for n in [0, 1, 7, 8, 9, 1003] {
            let (a, b) = (&a[..n], &b[..n]);
            assert_eq!(largest_difference(a, b), scalar(a, b), "{n} coordinates");
        }
        // a NaN or an infinity anywhere, in either frame, in a full lane or the remainder
        for (at, bad) in [(0, f32::NAN), (5, f32::INFINITY), (640, f32::NEG_INFINITY), (1002, f32::NAN)] {
            for which in 0..2 {
                let (mut x, mut y) = (a.clone(), b.clone());
                if which == 0 {
                    x[at] = bad
                } else {
                    y[at] = bad
                }
                assert_eq!(largest_difference(&x, &y), f32::INFINITY, "{bad} at {at}");
            }
        }
    }

    #[test]
    fn lazy_chunks_give_the_eager_offsets_and_bounds_that_hold_them() {
        // far from the origin, where the offsets' f32 rounding would put the extreme atoms of a
        // chunk outside a box taken of the positions alone
        let pos = cloud(20_000, DVec3::new(1e5, -3e4, 7e4));
        let mut eager = ChunkedPositions::new(&pos, 64);
        let mut lazy = ChunkedPositions::new_lazy(&pos, 64);
        assert_eq!(lazy.order(), eager.order());
        assert_eq!(lazy.chunk_of(), eager.chunk_of());
        assert!(lazy.offsets_made(), "a build makes every offset");
        let check = |eager: &ChunkedPositions, lazy: &ChunkedPositions| {
            for k in 0..lazy.len() {
                assert_eq!(lazy.offset(k), Some(eager.offsets()[k]), "slot {k}");
            }
            let mut a = Vec::new();
            let mut b = Vec::new();
            for i in 0..lazy.chunks().len() {
                lazy.gather_offsets(i, &mut a);
                eager.gather_offsets(i, &mut b);
                assert_eq!(a, b, "chunk {i}");
            }
            let slots: Vec<u32> = (0..lazy.len() as u32).rev().step_by(7).collect();
            lazy.gather_slot_offsets(&slots, &mut a);
            assert!(slots.iter().zip(&a).all(|(&k, o)| eager.offsets()[k as usize] == *o));
            assert_bounds_hold(lazy);
        };
        check(&eager, &lazy);
        // a new frame: bounded again, offsets not made until asked for
        let moved: Vec<DVec3> = pos.iter().enumerate().map(|(i, p)| *p + DVec3::splat((i % 7) as f64 * 0.05)).collect();
        assert_eq!(eager.update(&moved), Update::Offsets);
        assert_eq!(lazy.update(&moved), Update::Offsets);
        assert!(lazy.chunk_offsets(3).is_none());
        check(&eager, &lazy);
        lazy.make_offsets();
        assert!(lazy.offsets_made());
        assert_eq!(lazy.offsets(), eager.offsets());
        assert_eq!(lazy.chunk_offsets(3), eager.chunk_offsets(3));
        // a frame of f32, then a jump that rebuilds: the lazy chunks stay lazy
        let narrow: Vec<[f32; 3]> = moved.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        assert_eq!(lazy.update(narrow.as_slice()), Update::Offsets);
        assert!((lazy.position(9).unwrap() - moved[lazy.order()[9] as usize]).length() < 0.02);
        assert_bounds_hold(&lazy);
        // a random half of the atoms jump (in `cloud`'s quasi-lattice a stride of the file can be
        // whole chunks, which move instead of growing)
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let jumped: Vec<DVec3> = moved
            .iter()
            .map(|p| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                if state & 1 == 1 { *p + DVec3::splat(500.0) } else { *p }
            })
            .collect();
        assert_eq!(lazy.update(&jumped), Update::Rebuilt);
        assert!(lazy.offsets_made(), "a rebuild makes every offset");
        assert_eq!(eager.update(&jumped), Update::Rebuilt);
        check(&eager, &lazy);
        // the next frame, after the rebuild, is lazy again; a non-finite atom is passed over by
        // the boxes
        let mut bad = jumped.clone();
        bad[11] = DVec3::NAN;
        assert_eq!(lazy.update(&bad), Update::Offsets);
        assert!(!lazy.offsets_made());
        assert!(lazy.chunks().iter().all(|c| c.radius.is_finite()));
        assert_bounds_hold(&lazy);
        assert!(lazy.offset(lazy.order().iter().position(|&i| i == 11).unwrap()).unwrap()[0].is_nan());
    }

    #[test]
    fn an_f32_frame_is_bounded_in_its_copy_as_the_stored_frame_is_bounded_after() {
        // the first two frames after a build have no reference to measure a drift from: an f32
        // frame is then copied and bounded in one pass, an f64 one copied, then bounded
        let narrow =
            |v: &[DVec3]| -> Vec<[f32; 3]> { v.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect() };
        let first = narrow(&cloud(20_000, DVec3::new(3e3, -40.0, 900.0)));
        let mut a = ChunkedPositions::new_lazy(first.as_slice(), 64);
        let mut b = ChunkedPositions::new_lazy(&widen(&first), 64);
        assert_eq!(a.chunks(), b.chunks());
        for step in 1..3 {
            let mut moved: Vec<[f32; 3]> =
                first.iter().enumerate().map(|(i, p)| p.map(|x| x + ((i * step) % 11) as f32 * 0.07)).collect();
            // not numbers here and there, among the atoms of a chunk and at its start
            for p in moved.iter_mut().skip(5).step_by(97) {
                *p = [f32::NAN, p[1], f32::NAN];
            }
            moved[17 * step] = [f32::NAN, 0.0, f32::INFINITY];
            assert_eq!(a.update(moved.as_slice()), Update::Offsets);
            assert_eq!(b.update(&widen(&moved)), Update::Offsets);
            let differs = a.chunks().iter().zip(b.chunks()).position(|(x, y)| x != y);
            assert_eq!(differs, None, "frame {step}: the first chunk bounded otherwise");
            // the NaN coordinates are passed over; the infinite one makes its chunk infinite
            assert_eq!(a.chunks().iter().filter(|c| !c.radius.is_finite()).count(), 1, "frame {step}");
            assert_bounds_hold(&a);
            // eager chunks, bounded as they gather, pass them over too
            let mut eager = ChunkedPositions::new(first.as_slice(), 64);
            assert_eq!(eager.update(moved.as_slice()), Update::Offsets);
            assert_bounds_hold(&eager);
        }
    }

    #[test]
    fn a_shared_frame_is_kept_without_a_copy_and_bounded_as_a_copy_is() {
        let narrow =
            |v: &[DVec3]| -> Vec<[f32; 3]> { v.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect() };
        let first = narrow(&cloud(20_000, DVec3::new(-700.0, 40.0, 2e3)));
        let mut copied = ChunkedPositions::new_lazy(first.as_slice(), 64);
        let mut kept = ChunkedPositions::new_lazy(first.as_slice(), 64);
        let mut last: Option<SharedFrame> = None;
        // the first frames have no reference (bounded in the pass that copies them), the later ones
        // are bounded by the drift from one
        for step in 1..6 {
            let moved: Vec<[f32; 3]> =
                first.iter().enumerate().map(|(i, p)| p.map(|x| x + ((i * step) % 7) as f32 * 0.05)).collect();
            let shared = SharedFrame::new(moved.clone());
            assert_eq!(copied.update(moved.as_slice()), Update::Offsets);
            assert_eq!(kept.update(&shared), Update::Offsets);
            assert_eq!(Arc::strong_count(&shared), 2, "frame {step}: the chunks keep the frame itself");
            if let Some(before) = last.replace(shared) {
                assert_eq!(Arc::strong_count(&before), 1, "frame {step}: the frame before is let go");
            }
            let differs = copied.chunks().iter().zip(kept.chunks()).position(|(x, y)| x != y);
            assert_eq!(differs, None, "frame {step}: the first chunk bounded otherwise");
            assert_bounds_hold(&kept);
            let slots: Vec<u32> = (0..first.len() as u32).step_by(13).collect();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            copied.gather_slot_offsets(&slots, &mut a);
            kept.gather_slot_offsets(&slots, &mut b);
            assert_eq!(a, b, "frame {step}: the offsets made of the kept frame");
        }
        assert!(kept.lazy.as_ref().is_some_and(|l| l.drift > 0.0), "the last frames were bounded by their drift");
    }

    #[test]
    fn a_group_is_a_heavy_atom_and_the_hydrogens_listed_after_it() {
        let nan = DVec3::new(f64::NAN, 0.0, 0.0);
        let mut pos = vec![
            // a TIP4P water: O, H, H, M
            DVec3::ZERO,
            DVec3::new(0.9572, 0.0, 0.0),
            DVec3::new(-0.24, 0.927, 0.0),
            DVec3::new(0.1, 0.1, 0.0),
            // the next water's oxygen, 2.8 Å away, and its hydrogens
            DVec3::new(2.8, 0.0, 0.0),
            DVec3::new(3.7, 0.3, 0.0),
            DVec3::new(2.6, 0.9, 0.0),
            // a C–C bond (1.53 Å) is two groups; then an atom without a position, and an atom after it
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(11.53, 0.0, 0.0),
            nan,
            DVec3::new(11.6, 0.0, 0.0),
        ];
        // six atoms at one point: a full group, then the rest
        pos.extend([DVec3::splat(20.0); 6]);
        let (starts, (lo, hi)) = groups(&pos);
        assert_eq!(starts, [0, 4, 7, 8, 9, 10, 11, 15, 17]);
        assert_eq!((lo, hi), (DVec3::new(-0.24, 0.0, 0.0), DVec3::splat(20.0)), "the box of the finite positions");
        // many parts on several cores: every group is at most GROUP_ATOMS atoms, each within
        // GROUP_REACH of the first, and the groups tile the file
        let waters: Vec<DVec3> = cloud(100_000, DVec3::ZERO)
            .into_iter()
            .flat_map(|o| [o, o + DVec3::new(0.96, 0.0, 0.0), o + DVec3::new(-0.24, 0.93, 0.0)])
            .collect();
        let (starts, _) = groups(&waters);
        assert_eq!(starts.first(), Some(&0));
        assert_eq!(starts.last(), Some(&(waters.len() as u32)));
        for g in starts.windows(2) {
            let (a, b) = (g[0] as usize, g[1] as usize);
            assert!(a < b && b - a <= GROUP_ATOMS, "group {a}..{b}");
            assert!(waters[a..b].iter().all(|p| p.distance(waters[a]) <= GROUP_REACH));
        }
        assert!(starts.len() <= waters.len() / 3 + waters.len().div_ceil(GROUP_PART) + 1, "{} groups", starts.len());
    }

    #[test]
    fn a_water_stays_together_in_the_chunk_order_and_in_one_chunk() {
        // random oxygens (`cloud` repeats itself every 500 points: equal codes, cut by medians)
        let mut random = uniform(0x2545_f491_4f6c_dd1d);
        let waters: Vec<DVec3> = (0..30_000)
            .map(|_| DVec3::new(random(), random(), random()) * 67.0 - DVec3::splat(7.0))
            .flat_map(|o| [o, o + DVec3::new(0.96, 0.0, 0.0), o + DVec3::new(-0.24, 0.93, 0.0)])
            .collect();
        for c in [ChunkedPositions::new(&waters, 64), ChunkedPositions::new_lazy(&waters, 64)] {
            let mut slot = vec![0usize; waters.len()];
            for (k, &i) in c.order().iter().enumerate() {
                slot[i as usize] = k;
            }
            // each core's part of the file starts a group: a water across a part's start is two
            for w in (0..30_000).filter(|w| (3 * w + 1..3 * w + 3).all(|b| b % GROUP_PART != 0)) {
                let k = slot[3 * w];
                assert_eq!((slot[3 * w + 1], slot[3 * w + 2]), (k + 1, k + 2), "water {w}");
                assert_eq!(c.chunk_of()[k], c.chunk_of()[k + 2], "water {w} in one chunk");
            }
            assert!(c.chunks().iter().all(|ch| ch.len <= 64));
            assert_bounds_hold(&c);
        }
    }

    #[test]
    fn the_radix_sort_sorts_as_a_comparison_sort_does() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut keys: Vec<u64> = (0..200_000u64)
            .map(|i| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                // clumps of equal codes, codes in every digit, and the largest code
                let code = match i % 5 {
                    0 => 7,
                    1 => (1 << 30) - 1,
                    _ => state & ((1 << 30) - 1),
                };
                code << CODE_SHIFT | i
            })
            .collect();
        keys.push(0);
        let sorted = sort_keys(keys.clone());
        keys.sort_unstable();
        assert_eq!(sorted, keys);
        assert!(sort_keys(Vec::new()).is_empty());
    }

    #[test]
    fn permute_follows_the_order() {
        let pos = cloud(3000, DVec3::ZERO);
        let c = ChunkedPositions::new(&pos, 256);
        let ids: Vec<u32> = (0..3000).collect();
        assert_eq!(c.permute(&ids), c.order());
    }
}
