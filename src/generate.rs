//! Synthetic systems: the bundled sample (a Lennard-Jones argon droplet that melts), random boxes of
//! atoms, and real systems tiled up to a million atoms for the benchmarks. No GL in here, ever.
//!
//! Every generator is deterministic: randomness comes from [`SplitMix64`], seeded by the caller, so the
//! same arguments always give the same atoms and frames. Large systems are served frame by frame
//! ([`RandomBox::frame`], [`tile_frame`]) so that a million atoms × many frames never sit in memory at
//! once; [`write_trajectory`] streams them to any writable format.

use rayon::prelude::*;

use crate::io::write::FrameWriter;
use crate::io::{Atom, Cell, Element, Frame, Result, Topology};

/// A small, fast, seedable pseudo-random generator (Steele, Lea & Flood's SplitMix64).
///
/// Statistically good enough for initial velocities and jitter, and trivially reproducible: the
/// whole state is one `u64`.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator starting from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal number (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// One step of SplitMix64 as a hash: mixes a seed with an index into an independent stream seed.
fn mix(seed: u64, index: u64) -> u64 {
    SplitMix64::new(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03)).next_u64()
}

// ---------------------------------------------------------------------------------------------------
// The Lennard-Jones droplet
// ---------------------------------------------------------------------------------------------------

/// Argon's Lennard-Jones diameter σ in Å (Rahman 1964).
pub const ARGON_SIGMA: f64 = 3.405;
/// Argon's Lennard-Jones well depth ε divided by Boltzmann's constant, in K.
pub const ARGON_EPSILON_K: f64 = 119.8;
/// Argon's atomic mass in u.
pub const ARGON_MASS: f64 = 39.948;
/// The Lennard-Jones time unit τ = σ √(m/ε) for argon, in ps.
pub const ARGON_TAU_PS: f64 = 2.156;

/// Lennard-Jones cut-off radius, in σ.
const CUTOFF: f64 = 2.5;
/// Verlet-list skin, in σ.
const SKIN: f64 = 0.3;
/// Nearest-neighbour distance of the starting fcc lattice, in σ (close to the LJ crystal's 1.09 σ).
const FCC_NEIGHBOUR: f64 = 1.09;
/// Stiffness of the spherical container wall, in ε/σ².
const WALL_STIFFNESS: f64 = 20.0;
/// Relaxation time of the Berendsen thermostat, in τ.
const THERMOSTAT_TAU: f64 = 0.5;

/// What [`lj_droplet`] simulates. Lengths and temperatures in reduced Lennard-Jones units (σ, ε/k_B).
#[derive(Debug, Clone, PartialEq)]
pub struct DropletParams {
    /// Number of argon atoms, cut as a sphere out of an fcc crystal.
    pub atoms: usize,
    /// Number of frames recorded, the starting configuration included.
    pub frames: usize,
    /// Velocity-Verlet steps between recorded frames.
    pub steps_per_frame: usize,
    /// Time step, in τ.
    pub time_step: f64,
    /// Frames (after the first) run at constant energy, without a thermostat, before heating starts.
    pub constant_energy_frames: usize,
    /// Starting temperature, in ε/k_B (0.1 ≈ 12 K: a cold crystal).
    pub start_temperature: f64,
    /// Thermostat target at the last frame, in ε/k_B; it ramps linearly from `start_temperature`.
    pub end_temperature: f64,
    /// Seed of the starting velocities.
    pub seed: u64,
}

impl Default for DropletParams {
    /// The bundled sample: 2,000 atoms, 100 frames 0.43 ps apart, 20 frames at constant energy, then
    /// heated from 12 K to 120 K (argon's triple point is 84 K), which melts it.
    fn default() -> Self {
        DropletParams {
            atoms: 2000,
            frames: 100,
            steps_per_frame: 40,
            time_step: 0.005,
            constant_energy_frames: 20,
            start_temperature: 0.1,
            end_temperature: 1.0,
            seed: 2024,
        }
    }
}

/// Energies of one recorded frame, in ε per atom, and its temperature in ε/k_B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropletEnergy {
    /// Kinetic energy per atom.
    pub kinetic: f64,
    /// Potential energy per atom: truncated-and-shifted Lennard-Jones plus the container wall.
    pub potential: f64,
    /// Instantaneous temperature, 2 K / (3 k_B) per atom.
    pub temperature: f64,
}

impl DropletEnergy {
    /// Total energy per atom.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// The result of [`lj_droplet`]: the atoms, the frames (Å, ps) and each frame's energies.
#[derive(Debug, Clone, PartialEq)]
pub struct Droplet {
    /// Argon atoms (element Ar, name `AR`, one residue `AR` each).
    pub topology: Topology,
    /// Recorded frames; positions in Å inside a cubic box that encloses the container wall.
    pub frames: Vec<Frame>,
    /// Energies of each recorded frame.
    pub energies: Vec<DropletEnergy>,
    /// Radius of the spherical container wall, in Å, centred on the box centre.
    pub wall_radius: f64,
}

/// Energy of the container wall for an atom `r` σ from its centre, wall at `radius` σ, in ε.
pub fn wall_energy(r: f64, radius: f64) -> f64 {
    if r > radius { 0.5 * WALL_STIFFNESS * (r - radius).powi(2) } else { 0.0 }
}

/// The droplet's simulation state, in reduced units, centred on the origin.
struct LjState {
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    forces: Vec<[f64; 3]>,
    /// Pairs within cut-off + skin at the last rebuild.
    pairs: Vec<[u32; 2]>,
    /// Positions at the last rebuild of `pairs`.
    at_rebuild: Vec<[f64; 3]>,
    wall_radius: f64,
    potential: f64,
}

impl LjState {
    fn rebuild_pairs(&mut self) {
        self.pairs.clear();
        self.at_rebuild.clone_from(&self.positions);
        let reach = CUTOFF + SKIN;
        let Some((lo, hi)) = bounds(&self.positions) else { return };
        // A cell grid of side ≥ reach over the atoms' bounding box, at most 64 cells a side.
        let mut dims = [1usize; 3];
        let mut side = [reach; 3];
        for k in 0..3 {
            let extent = (hi[k] - lo[k]).max(reach);
            dims[k] = ((extent / reach).floor() as usize).clamp(1, 64);
            side[k] = extent / dims[k] as f64;
        }
        let cell_of = |p: &[f64; 3]| -> [usize; 3] {
            let mut c = [0usize; 3];
            for k in 0..3 {
                c[k] = (((p[k] - lo[k]) / side[k]).floor().max(0.0) as usize).min(dims[k] - 1);
            }
            c
        };
        let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        let ncells = dims[0] * dims[1] * dims[2];
        // Counting sort of atoms by cell.
        let mut start = vec![0u32; ncells + 1];
        let cells: Vec<usize> = self.positions.iter().map(|p| flat(cell_of(p))).collect();
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = vec![0u32; self.positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            sorted[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        let reach2 = reach * reach;
        for (i, p) in self.positions.iter().enumerate() {
            let c = cell_of(p);
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let n = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                        if (0..3).any(|k| n[k] < 0 || n[k] >= dims[k] as i64) {
                            continue;
                        }
                        let f = flat([n[0] as usize, n[1] as usize, n[2] as usize]);
                        for &j in &sorted[start[f] as usize..start[f + 1] as usize] {
                            if (j as usize) <= i {
                                continue;
                            }
                            let q = &self.positions[j as usize];
                            let r2 = dist2(p, q);
                            if r2 < reach2 {
                                self.pairs.push([i as u32, j]);
                            }
                        }
                    }
                }
            }
        }
        // Sorted pairs make the force sum's order (and so its rounding) independent of the grid.
        self.pairs.sort_unstable();
    }

    fn compute_forces(&mut self) {
        let max_move2 = self.positions.iter().zip(&self.at_rebuild).map(|(p, q)| dist2(p, q)).fold(0.0f64, f64::max);
        if self.at_rebuild.len() != self.positions.len() || max_move2 > (0.5 * SKIN) * (0.5 * SKIN) {
            self.rebuild_pairs();
        }
        for f in &mut self.forces {
            *f = [0.0; 3];
        }
        let rc2 = CUTOFF * CUTOFF;
        let shift = {
            let s6 = (1.0 / rc2).powi(3);
            4.0 * s6 * (s6 - 1.0)
        };
        let mut potential = 0.0;
        for &[i, j] in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let d = sub(&self.positions[i], &self.positions[j]);
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if r2 >= rc2 {
                continue;
            }
            let inv2 = 1.0 / r2;
            let s6 = inv2 * inv2 * inv2;
            potential += 4.0 * s6 * (s6 - 1.0) - shift;
            let f_over_r = 24.0 * s6 * (2.0 * s6 - 1.0) * inv2;
            for (k, dk) in d.iter().enumerate() {
                self.forces[i][k] += f_over_r * dk;
                self.forces[j][k] -= f_over_r * dk;
            }
        }
        for (p, f) in self.positions.iter().zip(&mut self.forces) {
            let r = norm(p);
            if r > self.wall_radius {
                potential += wall_energy(r, self.wall_radius);
                let push = -WALL_STIFFNESS * (r - self.wall_radius) / r;
                for k in 0..3 {
                    f[k] += push * p[k];
                }
            }
        }
        self.potential = potential;
    }

    /// One velocity-Verlet step of `dt` τ (unit mass).
    fn step(&mut self, dt: f64) {
        for ((p, v), f) in self.positions.iter_mut().zip(&mut self.velocities).zip(&self.forces) {
            for k in 0..3 {
                v[k] += 0.5 * dt * f[k];
                p[k] += dt * v[k];
            }
        }
        self.compute_forces();
        for (v, f) in self.velocities.iter_mut().zip(&self.forces) {
            for k in 0..3 {
                v[k] += 0.5 * dt * f[k];
            }
        }
    }

    fn kinetic(&self) -> f64 {
        0.5 * self.velocities.iter().map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sum::<f64>()
    }

    fn temperature(&self) -> f64 {
        2.0 * self.kinetic() / (3.0 * self.positions.len().max(1) as f64)
    }

    fn energy(&self) -> DropletEnergy {
        let n = self.positions.len().max(1) as f64;
        DropletEnergy { kinetic: self.kinetic() / n, potential: self.potential / n, temperature: self.temperature() }
    }
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = sub(a, b);
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn bounds(points: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *points.first()?;
    let (mut lo, mut hi) = (first, first);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    Some((lo, hi))
}

/// The `n` sites of an fcc lattice (nearest-neighbour distance `neighbour`) closest to a lattice site
/// at the origin: a nearly spherical crystallite.
pub fn fcc_sphere(n: usize, neighbour: f64) -> Vec<[f64; 3]> {
    let a = neighbour * std::f64::consts::SQRT_2;
    // Cells from -l to l on each axis hold 4 (2l+1)³ sites; make that comfortably more than n.
    let l = (((n as f64).cbrt() * 0.5).ceil() as i64).max(1) + 1;
    let basis = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]];
    let mut sites = Vec::new();
    for i in -l..=l {
        for j in -l..=l {
            for k in -l..=l {
                for b in &basis {
                    sites.push([(i as f64 + b[0]) * a, (j as f64 + b[1]) * a, (k as f64 + b[2]) * a]);
                }
            }
        }
    }
    // Stable sort: equal distances keep their generation order, so the cut is deterministic.
    sites.sort_by(|p, q| norm(p).total_cmp(&norm(q)));
    sites.truncate(n);
    sites
}

/// Simulate a Lennard-Jones argon droplet that melts.
///
/// An fcc crystallite of `params.atoms` atoms, in a soft spherical container (radius 1.6 × the
/// droplet's, so evaporating atoms stay in view), starts at `start_temperature` with Maxwell
/// velocities of zero total momentum. Velocity Verlet with a Verlet pair list (cut-off 2.5 σ, built
/// from a cell list) integrates it; the first `constant_energy_frames` run at constant energy, then a
/// Berendsen thermostat heats it linearly to `end_temperature`. Reduced units are converted to Å and ps
/// with argon's σ and τ ([`ARGON_SIGMA`], [`ARGON_TAU_PS`]).
pub fn lj_droplet(params: &DropletParams) -> Droplet {
    let n = params.atoms;
    let positions = fcc_sphere(n, FCC_NEIGHBOUR);
    let crystal_radius = positions.iter().map(norm).fold(0.0f64, f64::max) + 0.5 * FCC_NEIGHBOUR;
    let wall_radius = 1.6 * crystal_radius + 2.0;

    let mut rng = SplitMix64::new(params.seed);
    let mut velocities: Vec<[f64; 3]> = (0..n).map(|_| [rng.normal(), rng.normal(), rng.normal()]).collect();
    if n > 0 {
        let mut mean = [0.0; 3];
        for v in &velocities {
            for k in 0..3 {
                mean[k] += v[k] / n as f64;
            }
        }
        for v in &mut velocities {
            for k in 0..3 {
                v[k] -= mean[k];
            }
        }
    }
    let mut state = LjState {
        positions,
        velocities,
        forces: vec![[0.0; 3]; n],
        pairs: Vec::new(),
        at_rebuild: Vec::new(),
        wall_radius,
        potential: 0.0,
    };
    let t = state.temperature();
    if t > 0.0 {
        let scale = (params.start_temperature / t).sqrt();
        for v in &mut state.velocities {
            for x in v.iter_mut() {
                *x *= scale;
            }
        }
    }
    state.compute_forces();

    let half_box = wall_radius + 1.0;
    let box_side = (2.0 * half_box * ARGON_SIGMA) as f32;
    let cell: Cell = [[box_side, 0.0, 0.0], [0.0, box_side, 0.0], [0.0, 0.0, box_side]];
    let record = |state: &LjState, index: usize| Frame {
        positions: state
            .positions
            .iter()
            .map(|p| {
                [
                    ((p[0] + half_box) * ARGON_SIGMA) as f32,
                    ((p[1] + half_box) * ARGON_SIGMA) as f32,
                    ((p[2] + half_box) * ARGON_SIGMA) as f32,
                ]
            })
            .collect(),
        cell: Some(cell),
        time: Some((index * params.steps_per_frame) as f64 * params.time_step * ARGON_TAU_PS),
        step: Some((index * params.steps_per_frame) as i64),
        ..Frame::default()
    };

    let mut frames = Vec::with_capacity(params.frames);
    let mut energies = Vec::with_capacity(params.frames);
    let heating_frames = params.frames.saturating_sub(1 + params.constant_energy_frames).max(1);
    for index in 0..params.frames {
        if index > 0 {
            let heating = index > params.constant_energy_frames;
            let progress = (index - params.constant_energy_frames.min(index)) as f64 / heating_frames as f64;
            let target =
                params.start_temperature + (params.end_temperature - params.start_temperature) * progress.min(1.0);
            for _ in 0..params.steps_per_frame {
                state.step(params.time_step);
                if heating {
                    let t = state.temperature();
                    if t > 0.0 {
                        let lambda = (1.0 + params.time_step / THERMOSTAT_TAU * (target / t - 1.0)).max(0.0).sqrt();
                        for v in &mut state.velocities {
                            for x in v.iter_mut() {
                                *x *= lambda;
                            }
                        }
                    }
                }
            }
        }
        frames.push(record(&state, index));
        energies.push(state.energy());
    }

    let atom = Atom {
        name: "AR".into(),
        element: Element(18),
        residue_name: "AR".into(),
        residue_number: 0,
        ..Atom::default()
    };
    let atoms = (0..n).map(|i| Atom { residue_number: i as i64 + 1, ..atom.clone() }).collect();
    Droplet {
        topology: Topology { atoms, bonds: Vec::new() },
        frames,
        energies,
        wall_radius: wall_radius * ARGON_SIGMA,
    }
}

// ---------------------------------------------------------------------------------------------------
// Random boxes
// ---------------------------------------------------------------------------------------------------

/// The elements of a random box and their shares, roughly those of a solvated protein's heavy atoms
/// and hydrogens: H, C, N, O, S.
const RANDOM_ELEMENTS: [(u8, &str, f64); 5] =
    [(1, "H", 0.45), (6, "C", 0.30), (7, "N", 0.08), (8, "O", 0.15), (16, "S", 0.02)];

/// Gaussian thermal jitter of a random box's frames around their base positions, in Å (per axis).
pub const RANDOM_JITTER: f32 = 0.1;

/// `n` atoms placed uniformly at random in a cube, served frame by frame.
///
/// Frame `k` is the base positions plus an independent Gaussian jitter of [`RANDOM_JITTER`] Å, a
/// function of (seed, k, atom) only: any frame can be made alone, in any order, in parallel.
#[derive(Debug, Clone)]
pub struct RandomBox {
    /// Atoms of mixed elements (C, N, O, H, S).
    pub topology: Topology,
    /// Positions before jitter, in Å, inside `[0, side)³`.
    pub base: Vec<[f32; 3]>,
    /// Side of the cube, in Å.
    pub side: f32,
    /// Seed of the jitter.
    pub seed: u64,
}

/// The side of the cube, Å, in which `n` atoms have `density` atoms per Å³.
pub fn random_box_side(n: usize, density: f64) -> f64 {
    (n as f64 / density).cbrt()
}

/// `n` atoms uniformly at random in a cube holding `density` atoms per Å³ (liquid water is ≈ 0.1).
pub fn random_box(n: usize, density: f64, seed: u64) -> RandomBox {
    let side = random_box_side(n, density);
    let mut rng = SplitMix64::new(seed);
    let mut atoms = Vec::with_capacity(n);
    let mut base = Vec::with_capacity(n);
    for i in 0..n {
        let mut pick = rng.uniform();
        let mut chosen = RANDOM_ELEMENTS[0];
        for e in RANDOM_ELEMENTS {
            chosen = e;
            if pick < e.2 {
                break;
            }
            pick -= e.2;
        }
        atoms.push(Atom {
            name: chosen.1.into(),
            element: Element(chosen.0),
            residue_name: "RND".into(),
            residue_number: i as i64 + 1,
            ..Atom::default()
        });
        base.push([(rng.uniform() * side) as f32, (rng.uniform() * side) as f32, (rng.uniform() * side) as f32]);
    }
    RandomBox { topology: Topology { atoms, bonds: Vec::new() }, base, side: side as f32, seed }
}

impl RandomBox {
    /// Frame `index` into `frame` (time = index ps, step = index), reusing its allocation.
    pub fn frame_into(&self, index: usize, frame: &mut Frame) {
        let seed = mix(self.seed, index as u64 + 1);
        frame.positions.resize(self.base.len(), [0.0; 3]);
        frame.positions.par_chunks_mut(4096).zip(self.base.par_chunks(4096)).enumerate().for_each(
            |(chunk, (out, base))| {
                let mut rng = SplitMix64::new(mix(seed, chunk as u64));
                for (o, b) in out.iter_mut().zip(base) {
                    for k in 0..3 {
                        o[k] = b[k] + RANDOM_JITTER * rng.normal() as f32;
                    }
                }
            },
        );
        let s = self.side;
        frame.cell = Some([[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]]);
        frame.time = Some(index as f64);
        frame.step = Some(index as i64);
    }

    /// Frame `index`.
    pub fn frame(&self, index: usize) -> Frame {
        let mut frame = Frame::default();
        self.frame_into(index, &mut frame);
        frame
    }
}

// ---------------------------------------------------------------------------------------------------
// Tiling
// ---------------------------------------------------------------------------------------------------

/// Split `copies` into `[nx, ny, nz]` with nx·ny·nz = copies, as close to a cube as the factors allow
/// (smallest nx + ny + nz; ties keep the larger counts first). 21 → [7, 3, 1]; 27 → [3, 3, 3].
pub fn tile_counts(copies: usize) -> [usize; 3] {
    let copies = copies.max(1);
    let mut best = [copies, 1, 1];
    for a in 1..=copies {
        if !copies.is_multiple_of(a) {
            continue;
        }
        for b in 1..=copies / a {
            if !(copies / a).is_multiple_of(b) {
                continue;
            }
            let c = copies / a / b;
            if a >= b && b >= c && a + b + c < best.iter().sum() {
                best = [a, b, c];
            }
        }
    }
    best
}

/// The spacing between copies tiled along a bounding box, Å.
const BOX_SPACING: f64 = 3.0;

/// Whether `frame` has a cell to tile along (three vectors, none of them zero).
pub fn has_cell(frame: &Frame) -> bool {
    frame.cell.is_some_and(|cell| cell.iter().all(|row| row.iter().any(|x| *x != 0.0)))
}

/// What a tiling repeats a frame along: lattice vectors (Å), and the corner the tiled cell starts
/// at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// The vectors, as rows.
    pub vectors: [[f64; 3]; 3],
    /// The tiled cell's corner (Å).
    pub origin: [f32; 3],
}

/// The lattice a tiling repeats `frame` along: its cell rows from its cell's corner, or, without a
/// cell, the edges of its bounding box plus 3 Å of spacing, from half the spacing below the box's
/// lowest corner (so that the tiled cell holds every copy). Taken from one frame for a whole
/// trajectory where its frames have no cell: the copies then move as the atoms do, no more.
pub fn tile_lattice(frame: &Frame) -> Lattice {
    if let Some(cell) = frame.cell.filter(|_| has_cell(frame)) {
        return Lattice { vectors: cell.map(|row| row.map(f64::from)), origin: frame.cell_origin };
    }
    let (lo, hi) = frame.bounding_box().unwrap_or(([0.0; 3], [0.0; 3]));
    let e = |k: usize| f64::from(hi[k] - lo[k]) + BOX_SPACING;
    Lattice {
        vectors: [[e(0), 0.0, 0.0], [0.0, e(1), 0.0], [0.0, 0.0, e(2)]],
        origin: lo.map(|v| v - BOX_SPACING as f32 / 2.0),
    }
}

/// The translation of each tile, in tile order (x fastest, then y, then z), in Å.
pub fn tile_shifts(vectors: &[[f64; 3]; 3], counts: [usize; 3]) -> Vec<[f64; 3]> {
    let mut shifts = Vec::with_capacity(counts.iter().product());
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let (i, j, k) = (i as f64, j as f64, k as f64);
                shifts.push(std::array::from_fn(|d| i * vectors[0][d] + j * vectors[1][d] + k * vectors[2][d]));
            }
        }
    }
    shifts
}

/// The topology of `counts` tiles of `topology`: tile t's atom i is atom t·n + i. Residue numbers
/// continue from tile to tile; chains are kept.
pub fn tile_topology(topology: &Topology, counts: [usize; 3]) -> Topology {
    let copies: usize = counts.iter().product();
    let n = topology.atoms.len();
    let residue_span = topology.atoms.iter().map(|a| a.residue_number).max().unwrap_or(0)
        - topology.atoms.iter().map(|a| a.residue_number).min().unwrap_or(0)
        + 1;
    let mut atoms = Vec::with_capacity(n * copies);
    let mut bonds = Vec::with_capacity(topology.bonds.len() * copies);
    for t in 0..copies {
        atoms.extend(
            topology
                .atoms
                .iter()
                .map(|a| Atom { residue_number: a.residue_number + t as i64 * residue_span, ..a.clone() }),
        );
        let offset = (t * n) as u32;
        bonds.extend(topology.bonds.iter().map(|b| [b[0] + offset, b[1] + offset]));
    }
    Topology { atoms, bonds }
}

/// Tile `frame` `counts` times along `vectors` into `out` (reusing its allocation). The cell becomes
/// the tiled cell (each vector times its count), from the same corner; time and step are kept. A
/// frame without a cell, tiled along its bounding box, gets that box's tiles as its cell, from half
/// the spacing below the box's lowest corner: the cell holds every copy.
pub fn tile_frame(frame: &Frame, lattice: &Lattice, counts: [usize; 3], out: &mut Frame) {
    let vectors = &lattice.vectors;
    let shifts = tile_shifts(vectors, counts);
    let n = frame.positions.len();
    out.positions.resize(n * shifts.len(), [0.0; 3]);
    if n > 0 {
        out.positions.par_chunks_mut(n).zip(shifts.par_iter()).for_each(|(tile, s)| {
            for (o, p) in tile.iter_mut().zip(&frame.positions) {
                *o = std::array::from_fn(|d| (f64::from(p[d]) + s[d]) as f32);
            }
        });
    }
    out.cell = Some(std::array::from_fn(|r| std::array::from_fn(|d| (vectors[r][d] * counts[r] as f64) as f32)));
    out.cell_origin = lattice.origin;
    out.time = frame.time;
    out.step = frame.step;
}

/// `topology` and `frame` tiled `nx × ny × nz` times along the frame's cell (or bounding box).
pub fn tiled(topology: &Topology, frame: &Frame, nx: usize, ny: usize, nz: usize) -> (Topology, Frame) {
    let counts = [nx, ny, nz];
    let mut out = Frame::default();
    tile_frame(frame, &tile_lattice(frame), counts, &mut out);
    (tile_topology(topology, counts), out)
}

/// Which source frame the `index`-th of a longer trajectory shows: source frames played forwards then
/// backwards (0 1 2 … n−1 n−2 … 1 0 1 …), so a cycled trajectory never jumps.
pub fn ping_pong(index: usize, source_frames: usize) -> usize {
    if source_frames <= 1 {
        return 0;
    }
    let period = 2 * (source_frames - 1);
    let k = index % period;
    if k < source_frames { k } else { period - k }
}

// ---------------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------------

/// Write `count` frames to `w` (made by [`FrameWriter::create`] for a path whose extension names
/// the format: xyz, gro — multi-frame —, xtc, trr, dcd). `frame_at(i, frame)` fills frame `i`, or
/// fails (a source frame that cannot be read), which ends the writing; one [`Frame`] is reused, so
/// memory stays that of one frame. `progress(i)` is called after each frame is written. Output is
/// buffered.
pub fn write_trajectory(
    mut w: FrameWriter,
    topology: &Topology,
    count: usize,
    mut frame_at: impl FnMut(usize, &mut Frame) -> Result<()>,
    mut progress: impl FnMut(usize),
) -> Result<()> {
    let mut frame = Frame::default();
    for i in 0..count {
        frame_at(i, &mut frame)?;
        let title = format!("generated by atomcast, frame {i} t= {:.3}", frame.time.unwrap_or(0.0));
        w.write_frame(topology, &frame, &title)?;
        progress(i);
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // First outputs of SplitMix64 seeded with 1234567 (from the reference C implementation).
        let mut r = SplitMix64::new(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut r = SplitMix64::new(7);
        let xs: Vec<f64> = (0..100_000).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn fcc_sphere_has_twelve_neighbours_at_the_centre() {
        let sites = fcc_sphere(500, 1.0);
        assert_eq!(sites.len(), 500);
        let centre = sites[0];
        assert_eq!(centre, [0.0, 0.0, 0.0]);
        let near = sites.iter().filter(|p| (dist2(p, &centre) - 1.0).abs() < 1e-9).count();
        assert_eq!(near, 12);
        let closest_pair = sites
            .iter()
            .enumerate()
            .flat_map(|(i, p)| sites[i + 1..].iter().map(move |q| dist2(p, q)))
            .fold(f64::INFINITY, f64::min);
        assert!((closest_pair - 1.0).abs() < 1e-9);
    }

    #[test]
    fn pair_list_finds_every_close_pair() {
        let sites = fcc_sphere(300, 1.09);
        let mut state = LjState {
            positions: sites.clone(),
            velocities: vec![[0.0; 3]; sites.len()],
            forces: vec![[0.0; 3]; sites.len()],
            pairs: Vec::new(),
            at_rebuild: Vec::new(),
            wall_radius: 100.0,
            potential: 0.0,
        };
        state.rebuild_pairs();
        let reach2 = (CUTOFF + SKIN).powi(2);
        let mut brute = Vec::new();
        for i in 0..sites.len() {
            for j in i + 1..sites.len() {
                if dist2(&sites[i], &sites[j]) < reach2 {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(state.pairs, brute);
    }

    #[test]
    fn tile_counts_are_near_cubes() {
        assert_eq!(tile_counts(21), [7, 3, 1]);
        assert_eq!(tile_counts(27), [3, 3, 3]);
        assert_eq!(tile_counts(2), [2, 1, 1]);
        assert_eq!(tile_counts(1), [1, 1, 1]);
        assert_eq!(tile_counts(12), [3, 2, 2]);
    }

    #[test]
    fn ping_pong_never_jumps() {
        let seq: Vec<usize> = (0..10).map(|i| ping_pong(i, 4)).collect();
        assert_eq!(seq, vec![0, 1, 2, 3, 2, 1, 0, 1, 2, 3]);
        assert_eq!(ping_pong(5, 1), 0);
    }
}
