//! Atom positions grouped into spatial chunks, for the `best` renderer's eye-relative coordinates and
//! for culling. No GL in here, and nothing here reads files: it takes a frame's positions and returns
//! numbers.
//!
//! # What a chunk is
//! The atoms are split by a k-d tree (median cuts across the longest side of the box) into chunks of
//! `max_atoms / 2 ..= max_atoms` atoms each (the last cut may leave fewer when there are few atoms). A
//! median cut, unlike a fixed grid, keeps chunk sizes bounded in both a packed water box and a protein
//! in vacuum. Each [`Chunk`] holds
//! - `origin`, in f64 Å: the centre of its atoms' bounding box when the chunks were built. It stays
//!   fixed while the chunks are [updated](ChunkedPositions::update), so the offsets keep their meaning;
//! - its atoms as one contiguous range `start .. start + len` of the *chunk order* (every per-atom
//!   array of [`ChunkedPositions`] is in chunk order; [`ChunkedPositions::order`] maps back to the
//!   file's order);
//! - a bounding sphere (`center`, `radius`) of the atom centres, in f64 Å. Add the largest atom radius
//!   before testing it against a frustum or an occluder.
//!
//! Per atom, [`ChunkedPositions::offsets`] holds `position − origin` of its chunk in f32. Offsets are
//! a few Å, so f32 keeps them to ~1e-6 Å wherever the molecule sits; the renderer adds the origin
//! *relative to the eye* (computed in f64 each frame), so an atom 10⁵ Å from the world origin is drawn
//! as precisely as one at the origin.
//!
//! # Culling (for whoever adds it)
//! A chunk is a unit of drawing: its atoms are one range of the per-atom GPU buffers, so drawing the
//! visible chunks is drawing a list of ranges. Test `center` ± (`radius` + largest atom radius)
//! against the frustum; for occlusion, draw the bounding spheres of the chunks first.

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

/// Positions the chunks can be built from: a frame's f32 Å or f64 Å, in the file's order, read in
/// place (no widened copy).
pub trait Positions: Sync {
    /// Number of atoms.
    fn count(&self) -> usize;
    /// Position of atom `i` in f64 Å; `None` past the end.
    fn at(&self, i: usize) -> Option<DVec3>;
}

impl Positions for [DVec3] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.get(i).copied()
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
}

impl Positions for [[f32; 3]] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> Option<DVec3> {
        self.get(i).map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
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
    /// The radius when the chunks were built (drives the rebuild rule).
    pub built_radius: f64,
}

/// What [`ChunkedPositions::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Same chunks and order; only offsets and bounding spheres changed.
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
}

impl ChunkedPositions {
    /// Chunks of at most `max_atoms` atoms (at least 1) over `positions` (file order).
    pub fn new<P: Positions + ?Sized>(positions: &P, max_atoms: usize) -> ChunkedPositions {
        let max_atoms = max_atoms.max(1);
        let mut order: Vec<u32> = (0..positions.count() as u32).collect();
        let mut ranges = Vec::new();
        split(positions, &mut order, 0, max_atoms, &mut ranges);
        ranges.sort_unstable();
        let mut chunks = Vec::with_capacity(ranges.len());
        let mut chunk_of = vec![0u32; positions.count()];
        for (k, &(start, len)) in ranges.iter().enumerate() {
            let members = order.get(start..start + len).unwrap_or_default();
            let (lo, hi) =
                bounds(members.iter().filter_map(|&i| positions.at(i as usize))).unwrap_or((DVec3::ZERO, DVec3::ZERO));
            let origin = (lo + hi) * 0.5;
            for slot in chunk_of.iter_mut().skip(start).take(len) {
                *slot = k as u32;
            }
            chunks.push(Chunk { origin, start, len, center: origin, radius: 0.0, built_radius: 0.0 });
        }
        let mut chunked = ChunkedPositions { chunks, order, chunk_of, offsets: Vec::new(), max_atoms };
        chunked.refresh(positions);
        for c in &mut chunked.chunks {
            c.built_radius = c.radius;
        }
        chunked
    }

    /// Take a new frame's positions (file order). With the same atom count, the chunks and order
    /// are kept and only the offsets and bounding spheres change (one pass over the atoms, on every
    /// core, no allocation per atom), unless the chunks grown past [`REBUILD_GROWTH`] × their built
    /// radius + [`REBUILD_SLACK`] hold more than [`REBUILD_FRACTION`] of the atoms: then the chunks
    /// are rebuilt.
    pub fn update<P: Positions + ?Sized>(&mut self, positions: &P) -> Update {
        if positions.count() == self.order.len() {
            self.refresh(positions);
            let grown: usize = self
                .chunks
                .iter()
                .filter(|c| c.radius.is_nan() || c.radius > c.built_radius * REBUILD_GROWTH + REBUILD_SLACK)
                .map(|c| c.len)
                .sum();
            if grown as f64 <= REBUILD_FRACTION * self.order.len() as f64 {
                return Update::Offsets;
            }
        }
        *self = ChunkedPositions::new(positions, self.max_atoms.max(1));
        Update::Rebuilt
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

    /// Per atom in chunk order: its position minus its chunk's origin, f32 Å.
    pub fn offsets(&self) -> &[[f32; 3]] {
        &self.offsets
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
        let o = self.offsets.get(k)?;
        Some(chunk.origin + DVec3::new(f64::from(o[0]), f64::from(o[1]), f64::from(o[2])))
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
            let points = || members.iter().filter_map(|&i| positions.at(i as usize));
            let (lo, hi) = bounds(points()).unwrap_or((chunk.origin, chunk.origin));
            let center = (lo + hi) * 0.5;
            let mut radius2: f64 = 0.0;
            for (slot, &i) in offsets.iter_mut().zip(members) {
                let p = positions.at(i as usize).unwrap_or(chunk.origin);
                radius2 = radius2.max(p.distance_squared(center));
                let o = p - chunk.origin;
                *slot = [o.x as f32, o.y as f32, o.z as f32];
            }
            chunk.center = center;
            chunk.radius = radius2.sqrt();
        });
    }
}

/// f32 positions widened to f64 (exactly).
pub fn widen(positions: &[[f32; 3]]) -> Vec<DVec3> {
    positions.iter().map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect()
}

fn bounds(points: impl Iterator<Item = DVec3>) -> Option<(DVec3, DVec3)> {
    points.fold(None, |acc, p| match acc {
        None => Some((p, p)),
        Some((lo, hi)) => Some((lo.min(p), hi.max(p))),
    })
}

/// Median-split `order` (whose first element sits at `offset` of the whole order) into ranges of at
/// most `max_atoms`, pushing (start, len) of each leaf.
fn split<P: Positions + ?Sized>(
    positions: &P,
    order: &mut [u32],
    offset: usize,
    max_atoms: usize,
    out: &mut Vec<(usize, usize)>,
) {
    if order.len() <= max_atoms {
        if !order.is_empty() {
            out.push((offset, order.len()));
        }
        return;
    }
    let at = |i: u32| positions.at(i as usize).unwrap_or(DVec3::ZERO);
    let (lo, hi) = bounds(order.iter().map(|&i| at(i)).filter(|p| p.is_finite())).unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let extent = hi - lo;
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

    fn cloud(n: usize, shift: DVec3) -> Vec<DVec3> {
        (0..n)
            .map(|i| {
                let f = i as f64;
                shift + DVec3::new((f * 0.618).fract() * 60.0, (f * 0.414).fract() * 40.0, (f * 0.732).fract() * 20.0)
            })
            .collect()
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
        assert!(c.chunks().iter().all(|ch| ch.len <= 1000 && ch.len >= 500), "{:?}", c.chunks().len());
        let total: usize = c.chunks().iter().map(|ch| ch.len).sum();
        assert_eq!(total, pos.len());
        for k in 0..c.len() {
            let p = c.position(k).unwrap();
            let want = pos[c.order()[k] as usize];
            assert!((p - want).length() < 1e-5, "atom {k}: {p} vs {want}");
            let ch = c.chunks()[c.chunk_of()[k] as usize];
            assert!(want.distance(ch.center) <= ch.radius + 1e-9);
        }
    }

    #[test]
    fn small_moves_keep_the_chunks_and_a_jump_rebuilds() {
        let pos = cloud(5000, DVec3::ZERO);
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
        assert!(jumped[0].distance(grown.center) <= grown.radius + 1e-9, "the bounds still hold the atom");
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
    fn permute_follows_the_order() {
        let pos = cloud(3000, DVec3::ZERO);
        let c = ChunkedPositions::new(&pos, 256);
        let ids: Vec<u32> = (0..3000).collect();
        assert_eq!(c.permute(&ids), c.order());
    }
}
