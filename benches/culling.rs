//! CPU side of the fast path, per frame of a million-atom system: building the chunks (a re-chunk),
//! updating them for a new frame, and the per-atom occlusion test. `cargo bench --bench culling`;
//! the GPU side is `atomcast bench render`.

use atomcast::camera::Camera;
use atomcast::culling::{DepthTiles, ViewVolume};
use atomcast::generate::random_box;
use atomcast::scene::ChunkedPositions;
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
    let (a, b) = frames(n);
    let mut chunks = ChunkedPositions::new(a.as_slice(), 64);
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
    let tiles = DepthTiles::new(vec![wall; (w * h) as usize], w, h, 4);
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
