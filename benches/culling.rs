//! CPU side of the fast path, per frame of a million-atom system: building the chunks (a re-chunk),
//! updating them for a new frame, and the per-atom occlusion test (on a wall of spheres, and on the
//! tiled adk system against its own depth image). `cargo bench --bench culling`;
//! the GPU side is `atomcast bench render`.

use atomcast::camera::Camera;
use atomcast::culling::{DepthTiles, ViewVolume};
use atomcast::generate::random_box;
use atomcast::scene::{ChunkedPositions, SharedFrame};
use glam::DVec3;

fn main() {
    divan::main();
}

const SIZES: [usize; 2] = [100_000, 1_000_000];

/// Frames 0 and 1 of a random box of `n` atoms (0.1 Å⁻³, 0.1 Å jitter between frames).
fn frames(n: usize) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let b = random_box(n, 0.1, 7);
    (b.frame(0).positions, b.frame(1).positions)
}

/// Split a frame into chunks of 64 atoms from scratch (what a re-chunk costs).
#[divan::bench(args = SIZES, sample_count = 10)]
fn build_chunks(bencher: divan::Bencher, n: usize) {
    let (a, _) = frames(n);
    bencher.bench(|| ChunkedPositions::new(a.as_slice(), 64));
}

/// Take the next frame into the same chunks (offsets and bounds; what a playing frame costs).
#[divan::bench(args = SIZES, sample_count = 10)]
fn update_chunks(bencher: divan::Bencher, n: usize) {
    bench_updates(bencher, n, ChunkedPositions::new::<[[f32; 3]]>);
}

/// The same, into lazy chunks (`ChunkedPositions::new_lazy`: the frame copied and bounded in the
/// file's order, no offset made), as the fast path takes a playing frame.
#[divan::bench(args = SIZES, sample_count = 10)]
fn update_chunks_lazy(bencher: divan::Bencher, n: usize) {
    bench_updates(bencher, n, ChunkedPositions::new_lazy::<[[f32; 3]]>);
}

/// The same, each frame handed over as a `SharedFrame` (as the viewer's stream hands them over):
/// kept, not copied.
#[divan::bench(args = SIZES, sample_count = 10)]
fn update_chunks_lazy_shared(bencher: divan::Bencher, n: usize) {
    let (a, b) = frames(n);
    let (a, b) = (SharedFrame::new(a), SharedFrame::new(b));
    let mut chunks = ChunkedPositions::new_lazy(a.as_slice(), 64);
    let mut flip = false;
    bencher.bench_local(|| {
        flip = !flip;
        chunks.update(if flip { &b } else { &a })
    });
}

/// Frames 0 and 1 taken in turn into chunks that `build` made of frame 0.
fn bench_updates(bencher: divan::Bencher, n: usize, build: fn(&[[f32; 3]], usize) -> ChunkedPositions) {
    let (a, b) = frames(n);
    let mut chunks = build(a.as_slice(), 64);
    let mut flip = false;
    bencher.bench_local(|| {
        flip = !flip;
        chunks.update(if flip { b.as_slice() } else { a.as_slice() })
    });
}

/// The exact per-pixel test of 10,000 small spheres behind a wall at 1280×720.
#[divan::bench(sample_count = 20)]
fn front_pixels(bencher: divan::Bencher) {
    let (w, h) = (1280, 720);
    let camera = Camera::fit(DVec3::splat(-50.0), DVec3::splat(50.0), 1.2, f64::from(w) / f64::from(h));
    let volume = ViewVolume::new(&camera, w, h, 0.1).expect("perspective");
    // a wall at the target's depth, and spheres 2 Å behind it
    let wall = volume.nearest_depth(volume.to_eye(DVec3::ZERO), 0.0) as f32;
    let tiles = DepthTiles::new(&vec![wall; (w * h) as usize], w, h, 4);
    let spheres: Vec<DVec3> = (0..10_000)
        .map(|i| {
            let f = f64::from(i);
            volume.to_eye(DVec3::new((f * 0.618).fract() * 80.0 - 40.0, (f * 0.414).fract() * 60.0 - 30.0, -2.0))
        })
        .collect();
    bencher.bench(|| {
        let mut shown = 0;
        for &c in &spheres {
            if let Some(extent) = volume.screen_extent(c, 1.2)
                && tiles.front_pixels(&volume, c, 1.2, volume.pixel_centres(extent, 0.01)).is_some()
            {
                shown += 1;
            }
        }
        shown
    });
}

/// The tiled adk system (1,001,301 atoms, 1.2 Å spheres) fitted at 1280×720, with the depth image of
/// all its atoms cast on the CPU: what the per-atom occlusion tests of a frame see, where most atoms
/// lie just behind a porous surface of water.
struct TiledScene {
    volume: ViewVolume,
    tiles: DepthTiles,
    centres: Vec<DVec3>,
}

const RADIUS: f64 = 1.2;

/// Frame `index` of adk_oplsaa.xtc (47,681 atoms), tiled 7×3×1: 1,001,301 atoms in the order the
/// file lists them (each water's O, H, H, M one after the other).
fn tiled_frame(index: usize) -> Vec<[f32; 3]> {
    use atomcast::io::{self, Frame};
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/");
    let gro = std::path::PathBuf::from(format!("{data}adk_oplsaa.gro"));
    let topology = io::read_topology(&gro).expect("adk topology");
    let reader = io::open_trajectory(std::path::Path::new(&format!("{data}adk_oplsaa.xtc"))).expect("adk_oplsaa.xtc");
    let mut frame = Frame::default();
    reader.read_frame(index, &mut frame).expect("a frame of adk_oplsaa.xtc");
    atomcast::generate::tiled(&topology, &frame, 7, 3, 1).1.positions
}

/// A re-chunk of the tiled adk system (frames 100 ps apart re-chunk every frame), lazy chunks of
/// 64 atoms, as the fast path makes them.
#[divan::bench(sample_count = 10)]
fn build_chunks_tiled(bencher: divan::Bencher) {
    let frame = tiled_frame(1);
    bencher.bench(|| ChunkedPositions::new_lazy(frame.as_slice(), 64));
}

fn tiled_scene() -> TiledScene {
    let points: Vec<DVec3> = tiled_frame(0).iter().map(|p| DVec3::new(p[0].into(), p[1].into(), p[2].into())).collect();
    let lo = points.iter().copied().fold(DVec3::INFINITY, DVec3::min);
    let hi = points.iter().copied().fold(DVec3::NEG_INFINITY, DVec3::max);
    let (w, h) = (1280, 720);
    let camera = Camera::fit(lo, hi, RADIUS, f64::from(w) / f64::from(h));
    let volume = ViewVolume::new(&camera, w, h, 0.1).expect("perspective");
    let centres: Vec<DVec3> = points.iter().map(|&p| volume.to_eye(p)).collect();
    // the nearest hit per pixel, reversed-Z (the ray through a pixel centre, as front_pixels casts it)
    let mut depth = vec![0.0f32; (w * h) as usize];
    for &c in &centres {
        let Some(extent) = volume.screen_extent(c, RADIUS) else { continue };
        let [x0, x1, y0, y1] = volume.pixel_centres(extent, 0.01);
        for y in y0..y1 {
            for x in x0..x1 {
                let a = ((f64::from(x) + 0.5) / f64::from(w) * 2.0 - 1.0) * volume.tan_x;
                let b = ((f64::from(y) + 0.5) / f64::from(h) * 2.0 - 1.0) * volume.tan_y;
                let v = DVec3::new(a, b, -1.0);
                let (q, vv, cc) = (v.dot(c), v.length_squared(), c.length_squared() - RADIUS * RADIUS);
                let disc = q * q - vv * cc;
                if disc >= 0.0 && q > 0.0 {
                    let d = (volume.near * vv / (q - disc.sqrt())) as f32;
                    let px = &mut depth[(y * w + x) as usize];
                    *px = px.max(d);
                }
            }
        }
    }
    TiledScene { volume, tiles: DepthTiles::new(&depth, w, h, 4), centres }
}

/// The per-atom occlusion chain of the fast path (screen rectangle, 4×4 tiles, then the pixels one
/// by one) for every atom of the tiled adk system against its own depth image; returns how many
/// could show.
#[divan::bench(sample_count = 10)]
fn occlusion_tests_tiled(bencher: divan::Bencher) {
    let scene = tiled_scene();
    let (v, tiles) = (&scene.volume, &scene.tiles);
    bencher.bench(|| {
        let mut shown = 0usize;
        for &c in &scene.centres {
            let Some(extent) = v.screen_extent(c, RADIUS) else { continue };
            let rect = v.pixel_centres(extent, 0.01);
            if rect[0] >= rect[1] || rect[2] >= rect[3] {
                continue;
            }
            let unhidden = tiles.unhidden(rect, v.nearest_depth(c, RADIUS));
            if unhidden.is_some_and(|u| tiles.front_pixels(v, c, RADIUS, u).is_some()) {
                shown += 1;
            }
        }
        shown
    });
}
