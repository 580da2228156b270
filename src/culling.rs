//! Which chunks of atoms can be left out of a frame without changing a single pixel: frustum tests
//! of bounding spheres and an occlusion test against a coarse farthest-depth grid. No GL in here and
//! no file reading: it takes a camera, spheres and a depth image and returns yes or no. Every test is
//! conservative — "culled" means no fragment of the sphere could pass the depth test or land on the
//! screen — so a renderer that uses it draws the same image as one that draws everything.
//!
//! Depth is the `best` pipeline's reversed-Z: window depth = near / −z_eye, 0 at infinity, larger is
//! nearer, test GREATER.
//!
//! A view is perspective (rays from the eye) or orthographic (parallel rays along −z). Both name a
//! pixel's ray by two numbers `(a, b)`, `(i + 0.5) · tan_per_pixel − tan` per axis: its slope in a
//! perspective view (the ray's points are `s · (a, b, −1)`), its offset in Å in an orthographic one
//! (`(a, b, −s)`), where `s` is the point's depth in front of the eye. An orthographic volume keeps
//! the same depth, `near / s`: its eye is put behind every atom ([`ViewVolume::orthographic`]), so
//! that every test here reads the same depth image the same way.

use std::sync::atomic::AtomicU32;
use std::sync::atomic::Ordering::Relaxed;

use glam::{DMat3, DVec3};

use crate::camera::{Camera, Projection};

/// A view as the culling tests need it: eye-space rotation, eye, field tangents (or half extents),
/// near.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewVolume {
    /// World directions → eye directions.
    pub rotation: DMat3,
    /// The eye, world Å (f64).
    pub eye: DVec3,
    /// tan of half the horizontal field of view; orthographic: half the view's width, Å.
    pub tan_x: f64,
    /// tan of half the vertical field of view; orthographic: half the view's height, Å.
    pub tan_y: f64,
    /// Parallel rays (an orthographic view) instead of rays from the eye.
    pub orthographic: bool,
    /// Near plane distance, Å.
    pub near: f64,
    /// Viewport width, pixels.
    pub width: u32,
    /// Viewport height, pixels.
    pub height: u32,
    /// `√(1 + tan_x²)` and `√(1 + tan_y²)`: the side planes' normalisers (1 for parallel rays).
    pub plane_norms: (f64, f64),
    /// Pixels per unit of tangent (orthographic: per Å) along x and y: `width / (2 tan_x)`,
    /// `height / (2 tan_y)`.
    pub pixels_per_tan: (f64, f64),
    /// Their inverses, tangent per pixel: `2 tan_x / width`, `2 tan_y / height`.
    pub tan_per_pixel: (f64, f64),
}

impl ViewVolume {
    /// The volume of a perspective `camera` at `width`×`height` with near plane `near`; `None` for
    /// an orthographic camera.
    pub fn new(camera: &Camera, width: u32, height: u32, near: f64) -> Option<ViewVolume> {
        let Projection::Perspective { fov_y_deg } = camera.projection else {
            return None;
        };
        let tan_y = (fov_y_deg.to_radians() * 0.5).tan();
        let aspect = f64::from(width.max(1)) / f64::from(height.max(1));
        Some(ViewVolume {
            rotation: DMat3::from_mat4(camera.view_rotation()),
            eye: camera.eye,
            tan_x: tan_y * aspect,
            tan_y,
            orthographic: false,
            near,
            width: width.max(1),
            height: height.max(1),
            plane_norms: ((1.0 + tan_y * aspect * tan_y * aspect).sqrt(), (1.0 + tan_y * tan_y).sqrt()),
            pixels_per_tan: (f64::from(width.max(1)) * 0.5 / (tan_y * aspect), f64::from(height.max(1)) * 0.5 / tan_y),
            tan_per_pixel: (2.0 * tan_y * aspect / f64::from(width.max(1)), 2.0 * tan_y / f64::from(height.max(1))),
        })
    }

    /// The volume of an orthographic `camera` at `width`×`height` whose atoms lie, along the view
    /// axis, no nearer to the camera's eye than `nearest` Å (behind it where negative): parallel rays
    /// see the same wherever on the axis they start, so the volume's eye is moved along it to
    /// [`ORTHOGRAPHIC_STANDOFF`] before the nearest atom (back, or forward from a distant camera,
    /// which keeps the depth's f32 precision that of a near view), and depth stays `near / s` as in
    /// a perspective view. `None` for a perspective camera.
    pub fn orthographic(camera: &Camera, width: u32, height: u32, near: f64, nearest: f64) -> Option<ViewVolume> {
        let Projection::Orthographic { height: view_height } = camera.projection else {
            return None;
        };
        let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
        let half_y = view_height * 0.5;
        let half_x = half_y * w / h;
        let back = nearest - ORTHOGRAPHIC_STANDOFF;
        Some(ViewVolume {
            rotation: DMat3::from_mat4(camera.view_rotation()),
            eye: camera.eye + camera.forward() * back,
            tan_x: half_x,
            tan_y: half_y,
            orthographic: true,
            near,
            width: width.max(1),
            height: height.max(1),
            plane_norms: (1.0, 1.0),
            pixels_per_tan: (w * 0.5 / half_x, h * 0.5 / half_y),
            tan_per_pixel: (2.0 * half_x / w, 2.0 * half_y / h),
        })
    }

    /// Whether a sphere of `radius` at depth `depth` in front of the eye spans more than `pixels`
    /// vertically (at any depth in an orthographic view; always at or behind the eye's plane in a
    /// perspective one).
    pub fn spans_more_than(&self, radius: f64, depth: f64, pixels: f64) -> bool {
        let across = 2.0 * radius * self.pixels_per_tan.1;
        if self.orthographic { across > pixels } else { across > pixels * depth }
    }

    /// A world point in eye space (the eye at the origin, looking along −z), in f64.
    pub fn to_eye(&self, world: DVec3) -> DVec3 {
        self.rotation * (world - self.eye)
    }

    /// Whether any part of the eye-space sphere (`center`, `radius`) lies inside the view volume
    /// (beyond the near plane and within the four side planes). `false` is exact: nothing of it can
    /// be drawn.
    pub fn sphere_visible(&self, center: DVec3, radius: f64) -> bool {
        if center.z - radius > -self.near {
            return false;
        }
        let (nx, ny) = self.plane_norms;
        // the distance past a side plane: x = ±tan·s (perspective), x = ±tan (orthographic)
        let reach = if self.orthographic { -1.0 } else { center.z };
        let side = |t: f64, n: f64, a: f64| (a + t * reach) / n <= radius;
        side(self.tan_x, nx, center.x)
            && side(self.tan_x, nx, -center.x)
            && side(self.tan_y, ny, center.y)
            && side(self.tan_y, ny, -center.y)
    }

    /// Whether all of the eye-space sphere lies inside the view volume (so everything in it does).
    pub fn sphere_inside(&self, center: DVec3, radius: f64) -> bool {
        if center.z + radius >= -self.near {
            return false;
        }
        let (nx, ny) = self.plane_norms;
        let reach = if self.orthographic { -1.0 } else { center.z };
        let side = |t: f64, n: f64, a: f64| (a + t * reach) / n <= -radius;
        side(self.tan_x, nx, center.x)
            && side(self.tan_x, nx, -center.x)
            && side(self.tan_y, ny, center.y)
            && side(self.tan_y, ny, -center.y)
    }

    /// The pixel (continuous window coordinates, y up) an eye-space point projects to; `None` behind
    /// the eye.
    pub fn project(&self, p: DVec3) -> Option<(f64, f64)> {
        if p.z >= 0.0 {
            return None;
        }
        // one division for both axes (this runs for every atom of the surface seed)
        let inv = if self.orthographic { 1.0 } else { -1.0 / p.z };
        let x = p.x * inv * self.pixels_per_tan.0 + f64::from(self.width) * 0.5;
        let y = p.y * inv * self.pixels_per_tan.1 + f64::from(self.height) * 0.5;
        Some((x, y))
    }

    /// The exact screen rectangle of the eye-space sphere, in pixels (GL window coordinates, y up,
    /// not clamped to the viewport): `[x0, x1, y0, y1]`. Per axis, the planes through the eye tangent
    /// to the sphere have slopes `(c·z ± r·√(c² + z² − r²)) / (z² − r²)`, z the centre's distance in
    /// front of the eye. `None` when the sphere reaches within `2 × near` of the eye (no rectangle
    /// worth having).
    pub fn screen_extent(&self, center: DVec3, radius: f64) -> Option<[f64; 4]> {
        let z = -center.z;
        if z - radius <= 2.0 * self.near {
            return None;
        }
        if self.orthographic {
            // parallel rays: the disc's own square
            let axis = |c: f64, per: f64, size: u32| {
                let centre = f64::from(size) * 0.5;
                ((c - radius) * per + centre, (c + radius) * per + centre)
            };
            let (x0, x1) = axis(center.x, self.pixels_per_tan.0, self.width);
            let (y0, y1) = axis(center.y, self.pixels_per_tan.1, self.height);
            return Some([x0, x1, y0, y1]);
        }
        let denom = z * z - radius * radius;
        // one division per sphere (this runs for every atom tested)
        let inv = 1.0 / denom;
        let axis = |c: f64, per_tan: f64, size: u32| {
            let half = radius * (c * c + denom).sqrt() * inv;
            let mid = c * z * inv;
            let centre = f64::from(size) * 0.5;
            ((mid - half) * per_tan + centre, (mid + half) * per_tan + centre)
        };
        let (x0, x1) = axis(center.x, self.pixels_per_tan.0, self.width);
        let (y0, y1) = axis(center.y, self.pixels_per_tan.1, self.height);
        Some([x0, x1, y0, y1])
    }

    /// The pixels `[x0, x1) × [y0, y1)` whose centres lie within `margin` pixels of a
    /// [`screen_extent`](ViewVolume::screen_extent), clamped to the viewport; empty (`x0 == x1` or
    /// `y0 == y1`) when no pixel centre does. Rasterization samples pixel centres, so nothing of the
    /// sphere is drawn outside it.
    pub fn pixel_centres(&self, extent: [f64; 4], margin: f64) -> [u32; 4] {
        let [x0, x1, y0, y1] = extent;
        if !(x0 <= x1 && y0 <= y1) {
            return [0; 4]; // NaN
        }
        // pixel i has its centre at i + 0.5: the first centre at or after lo − margin and the
        // last at or before hi + margin, clamped first (then a conversion rounds, no libm call)
        let first = |lo: f64, size: u32| {
            let v = (lo - 0.5 - margin).clamp(0.0, f64::from(size));
            let t = v as u32;
            if f64::from(t) < v { t + 1 } else { t }
        };
        let end = |hi: f64, size: u32| {
            let v = hi - 0.5 + margin;
            if v < 0.0 { 0 } else { (v.min(f64::from(size)) as u32 + 1).min(size) }
        };
        let (a, b) = (first(x0, self.width), end(x1, self.width));
        let (c, d) = (first(y0, self.height), end(y1, self.height));
        if !(a < b && c < d) {
            return [0; 4];
        }
        [a, b, c, d]
    }

    /// The pixel rectangle `[x0, x1) × [y0, y1)` that holds every pixel centre of a
    /// [`screen_extent`](ViewVolume::screen_extent), with one pixel of margin, clamped to the
    /// viewport; `None` when it falls outside.
    pub fn clamp_extent(&self, extent: [f64; 4]) -> Option<[u32; 4]> {
        let [x0, x1, y0, y1] = extent;
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let x0 = (floor(x0) - 1.0).max(0.0);
        let x1 = (ceil(x1) + 1.0).min(w);
        let y0 = (floor(y0) - 1.0).max(0.0);
        let y1 = (ceil(y1) + 1.0).min(h);
        if !(x0 < x1 && y0 < y1) {
            return None;
        }
        Some([x0 as u32, x1 as u32, y0 as u32, y1 as u32])
    }

    /// The pixel rectangle `[x0, x1) × [y0, y1)` (GL window coordinates, y up) that holds every pixel
    /// centre the eye-space sphere can cover, clamped to the viewport, with one pixel of margin; `None`
    /// when the sphere reaches within `2 × near` of the eye (no bound worth having) or falls outside.
    pub fn pixel_bounds(&self, center: DVec3, radius: f64) -> Option<[u32; 4]> {
        self.clamp_extent(self.screen_extent(center, radius)?)
    }

    /// For the world-axis box `half_extent` (Å) around the eye-space point `center`, grown by `pad`
    /// on every side: the pixel rectangle that holds every pixel centre it can cover (as
    /// [`clamp_extent`](ViewVolume::clamp_extent)) and the largest reversed-Z depth any point of it
    /// can have. `None` when the box reaches within `2 × near` of the eye or falls outside the
    /// viewport. The box is bounded by its eye-space bounding box, so this is conservative.
    pub fn box_bounds(&self, center: DVec3, half_extent: DVec3, pad: f64) -> Option<([u32; 4], f64)> {
        let r = self.rotation;
        let abs = |v: DVec3| v.abs().dot(half_extent) + pad;
        // rows of the rotation: how far the box reaches along each eye axis
        let e = DVec3::new(abs(r.row(0)), abs(r.row(1)), abs(r.row(2)));
        let d_near = -(center.z + e.z);
        let d_far = -(center.z - e.z);
        if d_near <= 2.0 * self.near {
            return None;
        }
        // x / d over the box: smallest and largest tangent per axis (x itself for parallel rays)
        let orthographic = self.orthographic;
        let range = |lo: f64, hi: f64| {
            if orthographic {
                return (lo, hi);
            }
            let a = if lo >= 0.0 { lo / d_far } else { lo / d_near };
            let b = if hi >= 0.0 { hi / d_near } else { hi / d_far };
            (a, b)
        };
        let (tx0, tx1) = range(center.x - e.x, center.x + e.x);
        let (ty0, ty1) = range(center.y - e.y, center.y + e.y);
        let px = |t: f64, tan: f64, size: u32| (t / tan * 0.5 + 0.5) * f64::from(size);
        let rect = self.clamp_extent([
            px(tx0, self.tan_x, self.width),
            px(tx1, self.tan_x, self.width),
            px(ty0, self.tan_y, self.height),
            px(ty1, self.tan_y, self.height),
        ])?;
        Some((rect, self.near / d_near * (1.0 + 1e-4)))
    }

    /// The largest reversed-Z depth any point of the eye-space sphere can have (its nearest point),
    /// with a relative margin for the f32 maths of the shaders.
    pub fn nearest_depth(&self, center: DVec3, radius: f64) -> f64 {
        let z_near = -(center.z + radius);
        if z_near <= 0.0 { f64::INFINITY } else { self.near / z_near * (1.0 + 1e-4) }
    }
}

/// The bounding box of the pixels a scan found.
#[derive(Debug, Clone, Copy)]
struct PixelBox {
    lo_x: u32,
    hi_x: u32,
    lo_y: u32,
    hi_y: u32,
}

impl Default for PixelBox {
    fn default() -> Self {
        PixelBox { lo_x: u32::MAX, hi_x: 0, lo_y: u32::MAX, hi_y: 0 }
    }
}

impl PixelBox {
    #[inline]
    fn add(&mut self, x: u32, y: u32) {
        self.lo_x = self.lo_x.min(x);
        self.hi_x = self.hi_x.max(x);
        self.lo_y = self.lo_y.min(y);
        self.hi_y = self.hi_y.max(y);
    }

    /// `[x0, x1, y0, y1]`, `None` for no pixel.
    fn rect(self) -> Option<[u32; 4]> {
        (self.lo_x <= self.hi_x).then_some([self.lo_x, self.hi_x + 1, self.lo_y, self.hi_y + 1])
    }
}

/// A depth stored as f32 bits, in f64.
fn depth_of(cell: &AtomicU32) -> f64 {
    f64::from(f32::from_bits(cell.load(Relaxed)))
}

/// Into `cell` (holding `bits`), reversed-Z `depth` rounded down to f32, where that is nearer: never
/// nearer than what the GPU writes for the same hit.
#[inline]
fn record_nearer(cell: &AtomicU32, bits: u32, depth: f64) {
    let mut f = depth as f32;
    if f64::from(f) > depth {
        f = f.next_down();
    }
    // depths are ≥ 0: their bits order as they do
    if f.to_bits() > bits {
        cell.store(f.to_bits(), Relaxed);
    }
}

/// The farthest depth of tile (`c`, `r`) and of its neighbours right, above and above right that
/// exist, in a grid of `cols`×`rows` tiles of f32 bits: the 2×2 grid's entry there.
fn around(farthest: &[AtomicU32], cols: usize, rows: usize, c: usize, r: usize) -> f32 {
    let at = |c: usize, r: usize| {
        if c < cols && r < rows { farthest.get(r * cols + c).map(|f| f32::from_bits(f.load(Relaxed))) } else { None }
    };
    [at(c, r), at(c + 1, r), at(c, r + 1), at(c + 1, r + 1)].into_iter().flatten().fold(f32::INFINITY, f32::min)
}

/// How far in front of an orthographic volume's eye the nearest atom is put, Å
/// ([`ViewVolume::orthographic`]).
pub const ORTHOGRAPHIC_STANDOFF: f64 = 16.0;

/// `x.floor()` without a call into libm (x86-64 has no rounding instruction before SSE4.1): this
/// runs a few times per atom per frame. NaN and values beyond ±2⁵² come back unchanged.
fn floor(x: f64) -> f64 {
    if x.abs() < 4.5e15 {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x
    }
}

/// `x.ceil()`, as [`floor`].
fn ceil(x: f64) -> f64 {
    -floor(-x)
}

/// A reversed-Z depth image read back from the GPU and its farthest depth per square tile: for each
/// tile of `tile`×`tile` pixels the smallest depth value in it (0 where any pixel is still
/// background). A sphere whose nearest depth is below the value of every tile it can touch is hidden
/// behind what is already drawn ([`DepthTiles::hides`]); where it is not, the pixels themselves say
/// exactly where it could still show ([`DepthTiles::front_pixels`]).
///
/// The image can be drawn into on the CPU as well ([`DepthTiles::draw_front`], from several threads
/// at once): an atom accepted for drawing records the depth the GPU will write at least, so that
/// atoms tested after it in the same round are tested against it too, and the tiles under it are
/// made again from those pixels at once. Every depth written is one the GPU will write at least
/// there, and tiles are only raised, to the farthest of pixels read: so each pixel and tile stays
/// a bound of what the GPU draws. (Two threads writing one pixel can leave the farther of their
/// depths, and a tile raised from the nearer one is then nearer than the pixel left: still a
/// bound, since both spheres are drawn.)
#[derive(Debug)]
pub struct DepthTiles {
    tile: u32,
    columns: u32,
    rows: u32,
    /// Per tile, its farthest depth as f32 bits (atomic, as the pixels are).
    farthest: Vec<AtomicU32>,
    /// Per tile, the farthest depth of it and its neighbours right, above and above right (the
    /// tiles that exist): one look-up answers for any rectangle within those 2×2 tiles.
    farthest2: Vec<AtomicU32>,
    width: u32,
    height: u32,
    /// The depth per pixel as f32 bits (depths are ≥ 0, so their bits order as they do); atomic so
    /// that the threads of a round can write it while others read it.
    depth: Vec<AtomicU32>,
}

impl PartialEq for DepthTiles {
    fn eq(&self, other: &DepthTiles) -> bool {
        let bits = |v: &[AtomicU32]| v.iter().map(|p| p.load(Relaxed)).collect::<Vec<_>>();
        (self.tile, self.columns, self.rows, self.width, self.height)
            == (other.tile, other.columns, other.rows, other.width, other.height)
            && bits(&self.farthest) == bits(&other.farthest)
            && bits(&self.farthest2) == bits(&other.farthest2)
            && bits(&self.depth) == bits(&other.depth)
    }
}

/// How much larger than its radius a sphere is taken in [`DepthTiles::front_pixels`] (and how much
/// smaller where [`DepthTiles::draw_front`] writes its depth): relative to its distance from the
/// eye, plus an absolute Å. It covers the f32 maths of the GPU (a centre rounded once, a ray rebuilt
/// from `gl_FragCoord`, a root near the silhouette), so that a pixel the GPU would draw in front is
/// never called hidden, and the depth recorded for an atom is never nearer than the GPU's.
pub const FRONT_MARGIN: (f64, f64) = (1e-5, 1e-3);

/// A `len`-pixel background image for [`DepthTiles::within`].
pub fn blank_image(len: usize) -> Vec<AtomicU32> {
    (0..len).map(|_| AtomicU32::new(0)).collect()
}

impl DepthTiles {
    /// Tiles of a `width`×`height` depth image given bottom row first (as `glReadPixels` returns it);
    /// the image is copied for [`DepthTiles::front_pixels`]. Pixels past the end of `depth` count as
    /// background.
    pub fn new(depth: &[f32], width: u32, height: u32, tile: u32) -> DepthTiles {
        let image = blank_image(width as usize * height as usize);
        DepthTiles::within(depth, image, width, height, tile, [0, width, 0, height])
    }

    /// As [`DepthTiles::new`], for an image that is background outside the pixel rectangle `[x0,
    /// x1) × [y0, y1)` (a read-back of that rectangle only): the tiles outside it are not read. The
    /// tile side is rounded up to a power of two. `image` is the storage for the pixels: it must hold
    /// background (0) outside the tiles that meet the rectangle; those are copied from `depth`. An
    /// empty rectangle gives blank tiles over `image` as it is.
    pub fn within(
        depth: &[f32],
        mut image: Vec<AtomicU32>,
        width: u32,
        height: u32,
        tile: u32,
        rect: [u32; 4],
    ) -> DepthTiles {
        use rayon::prelude::*;
        let tile = tile.max(1).next_power_of_two();
        let columns = width.div_ceil(tile);
        let rows = height.div_ceil(tile);
        let (w, t) = (width as usize, tile as usize);
        image.resize_with(w * height as usize, || AtomicU32::new(0));
        let [x0, x1, y0, y1] = rect.map(|v| v as usize);
        // the pixels under the tiles that meet the rectangle into the image, a band of lines per
        // task (background past `depth`); the image holds background outside them already
        let (from, to) = (x0 / t * t, (x1.min(w).div_ceil(t) * t).min(w));
        let (top, bottom) = (y0 / t * t, (y1.min(height as usize).div_ceil(t) * t).min(height as usize));
        let lines = image.par_chunks(w.max(1)).enumerate().skip(top).take(bottom.saturating_sub(top));
        lines.for_each(|(y, line)| {
            let source = depth.get(y * w + from..y * w + to).unwrap_or_default();
            for (i, p) in line.get(from..to).unwrap_or_default().iter().enumerate() {
                p.store(source.get(i).map_or(0, |d| d.to_bits()), Relaxed);
            }
        });
        let n = columns as usize * rows as usize;
        let mut tiles = DepthTiles {
            tile,
            columns,
            rows,
            farthest: blank_image(n),
            farthest2: blank_image(n),
            width,
            height,
            depth: image,
        };
        tiles.refresh(rect);
        tiles
    }

    /// Make the tiles that meet the pixel rectangle `[x0, x1) × [y0, y1)` again from the image (after
    /// a read-back into it); the others keep their values. What [`DepthTiles::draw_front`] and
    /// [`DepthTiles::draw_behind`] draw makes its tiles again as it goes.
    pub fn refresh(&mut self, rect: [u32; 4]) {
        use rayon::prelude::*;
        let (w, t) = (self.width as usize, self.tile as usize);
        let [x0, x1, y0, y1] = rect.map(|v| v as usize);
        let (c0, c1) = (x0 / t, x1.min(w).div_ceil(t));
        let (r0, r1) = (y0 / t, y1.min(self.height as usize).div_ceil(t));
        let (cols, rows) = (self.columns as usize, self.rows as usize);
        let (pixels, height) = (self.depth.as_slice(), self.height as usize);
        // one row of tiles per task: the minimum over its `tile` lines of pixels, `tile` at a time
        let tile_rows = self.farthest.par_chunks_mut(cols.max(1)).enumerate();
        tile_rows.skip(r0).take(r1.saturating_sub(r0)).for_each(|(r, out)| {
            let out = out.get_mut(c0..c1.min(out.len())).unwrap_or_default();
            for slot in out.iter_mut() {
                *slot.get_mut() = f32::INFINITY.to_bits();
            }
            for y in r * t..((r + 1) * t).min(height) {
                for (c, slot) in (c0..).zip(out.iter_mut()) {
                    let (x0, x1) = (c * t, (c * t + t).min(w));
                    let px = pixels.get(y * w + x0..y * w + x1).unwrap_or_default();
                    let slot = slot.get_mut();
                    *slot = px
                        .iter()
                        .map(|p| f32::from_bits(p.load(Relaxed)))
                        .fold(f32::from_bits(*slot), f32::min)
                        .to_bits();
                }
            }
        });
        // a background tile's neighbourhood is background too: only the tiles made need the grid
        let grid_rows = self.farthest2.par_chunks_mut(cols.max(1)).enumerate();
        let farthest = &self.farthest;
        grid_rows.skip(r0).take(r1.saturating_sub(r0)).for_each(|(r, out)| {
            for (c, slot) in (c0..).zip(out.get_mut(c0..c1.min(out.len())).unwrap_or_default()) {
                *slot.get_mut() = around(farthest, cols, rows, c, r).to_bits();
            }
        });
    }

    /// After depth was drawn into the pixels of `rect` ([`DepthTiles::draw_front`],
    /// [`DepthTiles::draw_behind`]): the tiles that meet it, and the 2×2 grid over them, made again
    /// from the pixels. A value is only ever raised (made nearer): one made by a thread that did not
    /// yet see another's pixels is lower than the truth, and the other's raise wins.
    fn tiles_drawn(&self, rect: [u32; 4]) {
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return };
        let (w, h, t) = (self.width as usize, self.height as usize, self.tile as usize);
        let (cols, rows) = (self.columns as usize, self.rows as usize);
        let [c0, c1, r0, r1] = [c0, c1, r0, r1].map(|v| v as usize);
        // most writes leave a tile's farthest pixel as it was: then neither it nor the grid changes
        let raise = |cell: &AtomicU32, depth: f32| {
            let bits = depth.to_bits();
            bits > cell.load(Relaxed) && cell.fetch_max(bits, Relaxed) < bits
        };
        for r in r0..=r1 {
            for c in c0..=c1 {
                let (x0, x1) = (c * t, (c * t + t).min(w));
                let mut m = f32::INFINITY;
                for y in r * t..((r + 1) * t).min(h) {
                    let px = self.depth.get(y * w + x0..y * w + x1).unwrap_or_default();
                    m = px.iter().map(|p| f32::from_bits(p.load(Relaxed))).fold(m, f32::min);
                }
                if !self.farthest.get(r * cols + c).is_some_and(|f| raise(f, m)) {
                    continue;
                }
                // the grid's entries whose 2×2 tiles hold this one
                for gr in r.saturating_sub(1)..=r {
                    for gc in c.saturating_sub(1)..=c {
                        if let Some(f) = self.farthest2.get(gr * cols + gc) {
                            raise(f, around(&self.farthest, cols, rows, gc, gr));
                        }
                    }
                }
            }
        }
    }

    /// The image as f32 depths into `out` (resized to the image, background outside `rect`, which
    /// must hold everything drawn into it).
    pub fn copy_into(&self, out: &mut Vec<f32>, rect: [u32; 4]) {
        let w = self.width as usize;
        out.clear();
        out.resize(w * self.height as usize, 0.0);
        let [x0, x1, y0, y1] = rect.map(|v| v as usize);
        let (x1, y1) = (x1.min(w), y1.min(self.height as usize));
        for y in y0..y1 {
            let (Some(from), Some(to)) = (self.depth.get(y * w + x0..y * w + x1), out.get_mut(y * w + x0..y * w + x1))
            else {
                continue;
            };
            for (o, p) in to.iter_mut().zip(from) {
                *o = f32::from_bits(p.load(Relaxed));
            }
        }
    }

    /// The pixel storage as it is (with what was drawn into it), for the next read-back.
    pub fn into_image(self) -> Vec<AtomicU32> {
        self.depth
    }

    /// The pixel storage, for reuse: background again within `drawn` (the pixels the image may
    /// hold anything in: the rectangles read back and drawn into), grown to whole tiles; the rest
    /// is as it was.
    pub fn into_blank_image(self, drawn: [u32; 4]) -> Vec<AtomicU32> {
        let t = self.tile;
        let [x0, x1, y0, y1] = drawn;
        let (x0, x1) = ((x0 / t * t) as usize, (x1.min(self.width).div_ceil(t) * t).min(self.width) as usize);
        let (y0, y1) = ((y0 / t * t) as usize, (y1.min(self.height).div_ceil(t) * t).min(self.height) as usize);
        let w = self.width as usize;
        for y in y0..y1 {
            for p in self.depth.get(y * w + x0..y * w + x1).unwrap_or_default() {
                p.store(0, Relaxed);
            }
        }
        self.depth
    }

    /// The exact test, pixel by pixel: the bounding box of the pixels of `rect` whose centre's ray
    /// meets the eye-space sphere (`centre`, `radius`) at a depth not behind the image's; `None` when
    /// there is none, so nothing of the sphere inside `rect` can pass the depth test. The sphere is
    /// taken [`FRONT_MARGIN`] larger, so that the answer is conservative. Pixels outside the image
    /// count as background. For a sphere not wholly in front of the eye the answer is `rect`.
    pub fn front_pixels(&self, volume: &ViewVolume, centre: DVec3, radius: f64, rect: [u32; 4]) -> Option<[u32; 4]> {
        self.scan::<false>(volume, centre, radius, rect)
    }

    /// [`DepthTiles::front_pixels`] for a sphere that will be drawn over (at least) the rectangle it
    /// returns: at each pixel found in front it also records the depth of the sphere taken
    /// [`FRONT_MARGIN`] *smaller*, rounded down to f32, where that is nearer than the pixel's, and
    /// makes the tiles under those pixels again. The GPU writes at least that depth there, so a
    /// sphere behind it is hidden. Safe to call from several threads at once: a write that loses a
    /// race leaves a farther depth, which is still conservative.
    pub fn draw_front(&self, volume: &ViewVolume, centre: DVec3, radius: f64, rect: [u32; 4]) -> Option<[u32; 4]> {
        self.scan::<true>(volume, centre, radius, rect)
    }

    /// For a sphere too large to test pixel by pixel that will be drawn over (at least) `rect`:
    /// at each pixel of `rect` whose centre's ray meets the sphere taken [`FRONT_MARGIN`] smaller,
    /// record the farthest depth any point of that sphere has, `near / (d + r)` (`d` the centre's
    /// depth in front of the eye), rounded down to f32, where that is nearer than the pixel's. The
    /// GPU's hit there lies in front of the sphere's far side, so it writes at least that depth, and
    /// what lies behind it is hidden. One comparison per pixel, no root: the cheap bound for an atom
    /// filling much of the screen, whose exact test would cost more than the atoms behind it.
    /// Nothing for a sphere not wholly in front of the eye. Safe from several threads at once, as
    /// [`DepthTiles::draw_front`] is.
    pub fn draw_behind(&self, volume: &ViewVolume, centre: DVec3, radius: f64, rect: [u32; 4]) {
        let margin = FRONT_MARGIN.0 * centre.length() + FRONT_MARGIN.1;
        let shrunk = radius - margin;
        let cs = centre.length_squared() - shrunk * shrunk;
        if shrunk <= 0.0 || cs <= 0.0 || centre.z >= 0.0 {
            return;
        }
        let far = volume.near / (-centre.z + shrunk);
        let mut f = far as f32;
        if f64::from(f) > far {
            f = f.next_down();
        }
        let bits = f.to_bits();
        let ((sx, sy), (tx, ty)) = (volume.tan_per_pixel, (volume.tan_x, volume.tan_y));
        let [x0, x1, y0, y1] = rect;
        let (x1, y1) = (x1.min(self.width), y1.min(self.height));
        let w = self.width as usize;
        if volume.orthographic {
            // the ray (a, b, −s) meets the shrunk sphere where it passes within its radius
            let r2 = shrunk * shrunk;
            for y in y0..y1 {
                let dy = (f64::from(y) + 0.5) * sy - ty - centre.y;
                let row =
                    self.depth.get(y as usize * w + x0 as usize..y as usize * w + x1 as usize).unwrap_or_default();
                for (x, cell) in (x0..).zip(row) {
                    let dx = (f64::from(x) + 0.5) * sx - tx - centre.x;
                    if dx * dx + dy * dy < r2 && bits > cell.load(Relaxed) {
                        cell.store(bits, Relaxed);
                    }
                }
            }
            self.tiles_drawn([x0, x1, y0, y1]);
            return;
        }
        for y in y0..y1 {
            let b = (f64::from(y) + 0.5) * sy - ty;
            let (qb, vb) = (b * centre.y - centre.z, b * b + 1.0);
            let row = self.depth.get(y as usize * w + x0 as usize..y as usize * w + x1 as usize).unwrap_or_default();
            for (x, cell) in (x0..).zip(row) {
                let a = (f64::from(x) + 0.5) * sx - tx;
                let q = a * centre.x + qb;
                // the ray (a, b, −1) meets the shrunk sphere, in front of the eye
                if q > 0.0 && q * q > (a * a + vb) * cs && bits > cell.load(Relaxed) {
                    cell.store(bits, Relaxed);
                }
            }
        }
        self.tiles_drawn([x0, x1, y0, y1]);
    }

    fn scan<const WRITE: bool>(
        &self,
        volume: &ViewVolume,
        centre: DVec3,
        radius: f64,
        rect: [u32; 4],
    ) -> Option<[u32; 4]> {
        let [x0, x1, y0, y1] = rect;
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        if volume.orthographic {
            return self.scan_parallel::<WRITE>(volume, centre, radius, rect);
        }
        let margin = FRONT_MARGIN.0 * centre.length() + FRONT_MARGIN.1;
        let r = radius + margin;
        // with the ray v = (a, b, −1) through a pixel centre (not normalised), a point s·v lies at
        // eye depth s, so the near root s of |s·v − C| = r is the hit's depth: reversed-Z near / s
        let cc = centre.length_squared() - r * r;
        if cc <= 0.0 || centre.z >= 0.0 {
            return Some(rect);
        }
        // the shrunk sphere whose depth is recorded: its near root is s = cs / (q + √disc), so its
        // depth near / s = (q + √disc) · near / cs (no cancellation, one root per pixel)
        let shrunk = radius - margin;
        let cs = centre.length_squared() - shrunk * shrunk;
        let write = WRITE && shrunk > 0.0;
        let near_per_cs = volume.near / cs;
        // pixel centre → tangent: ((i + 0.5) / size · 2 − 1) · tan = (i + 0.5) · (2 tan / size) − tan
        let ((sx, sy), (tx, ty)) = (volume.tan_per_pixel, (volume.tan_x, volume.tan_y));
        // no point of the sphere is nearer than this: a pixel already nearer needs no root (when
        // the whole sphere lies in front of the eye)
        let front = if -centre.z > r { volume.near / (-centre.z - r) } else { f64::INFINITY };
        let near = volume.near;
        let mut found = PixelBox::default();
        for y in y0..y1 {
            let b = (f64::from(y) + 0.5) * sy - ty;
            let (qb, vb) = (b * centre.y - centre.z, b * b + 1.0);
            let row = if y < self.height { self.depth.get((y * self.width) as usize..) } else { None };
            for x in x0..x1 {
                let cell = if x < self.width { row.and_then(|r| r.get(x as usize)) } else { None };
                let bits = cell.map_or(0, |c| c.load(Relaxed));
                let stored = f64::from(f32::from_bits(bits));
                if stored > front {
                    continue;
                }
                let a = (f64::from(x) + 0.5) * sx - tx;
                let q = a * centre.x + qb;
                let vv = a * a + vb;
                let disc = q * q - vv * cc;
                if disc < 0.0 || q <= 0.0 {
                    continue;
                }
                // the near root s = (q − √disc) / vv is in front where near / s ≥ stored, that is
                // stored·√disc ≥ stored·q − near·vv =: l (no root, no division: s > 0 as cc > 0)
                let l = stored * q - near * vv;
                if l <= 0.0 || l * l <= stored * stored * disc {
                    found.add(x, y);
                    if write && let Some(cell) = cell {
                        let disc = q * q - vv * cs;
                        if disc > 0.0 {
                            record_nearer(cell, bits, (q + disc.sqrt()) * near_per_cs);
                        }
                    }
                }
            }
        }
        let found = found.rect();
        if write && let Some(drawn) = found {
            self.tiles_drawn(drawn);
        }
        found
    }

    /// [`DepthTiles::scan`] for parallel rays: the ray (a, b, −s) through a pixel centre meets the
    /// sphere at depth `s = d − √(r² − ρ²)` (d the centre's depth, ρ the ray's distance from the
    /// centre's line of sight), reversed-Z `near / s`.
    fn scan_parallel<const WRITE: bool>(
        &self,
        volume: &ViewVolume,
        centre: DVec3,
        radius: f64,
        rect: [u32; 4],
    ) -> Option<[u32; 4]> {
        let [x0, x1, y0, y1] = rect;
        let margin = FRONT_MARGIN.0 * centre.length() + FRONT_MARGIN.1;
        let (r, shrunk) = (radius + margin, radius - margin);
        let d = -centre.z;
        if d <= r {
            return Some(rect);
        }
        let write = WRITE && shrunk > 0.0;
        let ((sx, sy), (tx, ty)) = (volume.tan_per_pixel, (volume.tan_x, volume.tan_y));
        let near = volume.near;
        // no point of the sphere is nearer than this: a pixel already nearer needs no root
        let front = near / (d - r);
        let mut found = PixelBox::default();
        for y in y0..y1 {
            let dy = (f64::from(y) + 0.5) * sy - ty - centre.y;
            let row = if y < self.height { self.depth.get((y * self.width) as usize..) } else { None };
            for x in x0..x1 {
                let cell = if x < self.width { row.and_then(|r| r.get(x as usize)) } else { None };
                let bits = cell.map_or(0, |c| c.load(Relaxed));
                let stored = f64::from(f32::from_bits(bits));
                if stored > front {
                    continue;
                }
                let dx = (f64::from(x) + 0.5) * sx - tx - centre.x;
                let rho2 = dx * dx + dy * dy;
                let disc = r * r - rho2;
                if disc < 0.0 {
                    continue;
                }
                // the near hit s = d − √disc is in front where near / s ≥ stored, that is
                // stored·(d − √disc) ≤ near: l := stored·d − near ≤ stored·√disc
                let l = stored * d - near;
                if l <= 0.0 || l * l <= stored * stored * disc {
                    found.add(x, y);
                    if write && let Some(cell) = cell {
                        let disc = shrunk * shrunk - rho2;
                        if disc > 0.0 {
                            record_nearer(cell, bits, near / (d - disc.sqrt()));
                        }
                    }
                }
            }
        }
        let found = found.rect();
        if write && let Some(drawn) = found {
            self.tiles_drawn(drawn);
        }
        found
    }

    /// Whether every tile that meets the pixel rectangle `[x0, x1) × [y0, y1)` already holds depth
    /// strictly nearer than `depth` at all of its pixels.
    pub fn hides(&self, rect: [u32; 4], depth: f64) -> bool {
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return false };
        for r in r0..=r1 {
            for c in c0..=c1 {
                match self.farthest.get((r * self.columns + c) as usize) {
                    Some(f) if depth_of(f) > depth => {}
                    _ => return false,
                }
            }
        }
        true
    }

    /// Whether every pixel of the rectangle `[x0, x1) × [y0, y1)` already holds depth strictly
    /// nearer than `depth` ([`DepthTiles::hides`] pixel by pixel: tighter, and slower for a large
    /// rectangle). Pixels outside the image count as background.
    pub fn hides_pixels(&self, rect: [u32; 4], depth: f64) -> bool {
        let [x0, x1, y0, y1] = rect;
        if x0 >= x1 || y0 >= y1 {
            return true;
        }
        if x1 > self.width || y1 > self.height {
            return false;
        }
        // the largest f32 not above `depth`: a stored f32 lies above it exactly when it lies above
        // `depth` (so the loop compares f32s)
        let mut limit = depth as f32;
        if f64::from(limit) > depth {
            limit = limit.next_down();
        }
        let w = self.width as usize;
        if limit < 0.0 {
            return true;
        }
        // depths are ≥ 0: compare their bits
        let limit = limit.to_bits();
        (y0 as usize..y1 as usize).all(|y| {
            self.depth
                .get(y * w + x0 as usize..y * w + x1 as usize)
                .is_some_and(|row| row.iter().all(|d| d.load(Relaxed) > limit))
        })
    }

    /// The part of the pixel rectangle `[x0, x1) × [y0, y1)` where something at `depth` could still
    /// show: the rectangle clipped to the bounding box of its tiles that do not hide `depth`. `None`
    /// when every tile hides it ([`DepthTiles::hides`]). Outside the returned rectangle the GPU's
    /// depth is nearer at every pixel (the tiles there say so).
    pub fn unhidden(&self, rect: [u32; 4], depth: f64) -> Option<[u32; 4]> {
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return Some(rect) };
        // within 2×2 tiles (most atoms of a few pixels): one look-up when they all hide it
        if c1 <= c0 + 1
            && r1 <= r0 + 1
            && self.farthest2.get((r0 * self.columns + c0) as usize).is_some_and(|f| depth_of(f) > depth)
        {
            return None;
        }
        let (mut lo_c, mut hi_c, mut lo_r, mut hi_r) = (u32::MAX, 0, u32::MAX, 0);
        for r in r0..=r1 {
            for c in c0..=c1 {
                match self.farthest.get((r * self.columns + c) as usize) {
                    Some(f) if depth_of(f) > depth => {}
                    _ => {
                        lo_c = lo_c.min(c);
                        hi_c = hi_c.max(c);
                        lo_r = lo_r.min(r);
                        hi_r = hi_r.max(r);
                    }
                }
            }
        }
        if lo_c > hi_c {
            return None;
        }
        let [x0, x1, y0, y1] = rect;
        let t = self.tile;
        Some([x0.max(lo_c * t), x1.min((hi_c + 1) * t), y0.max(lo_r * t), y1.min((hi_r + 1) * t)])
    }

    /// The farthest depth over every tile that meets the pixel rectangle `[x0, x1) × [y0, y1)`: a
    /// sphere whose nearest depth lies below it, and whose pixels lie in the rectangle, is hidden
    /// ([`DepthTiles::hides`] of any rectangle within it). 0 (nothing is below it) for an empty
    /// rectangle, one that meets background, and one that reaches past the image.
    pub fn farthest_within(&self, rect: [u32; 4]) -> f64 {
        if rect[1] > self.width || rect[3] > self.height {
            return 0.0;
        }
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return 0.0 };
        let mut farthest = f32::INFINITY;
        for r in r0..=r1 {
            let row = (r * self.columns) as usize;
            match self.farthest.get(row + c0 as usize..=row + c1 as usize) {
                Some(tiles) => {
                    farthest = tiles.iter().map(|f| f32::from_bits(f.load(Relaxed))).fold(farthest, f32::min)
                }
                None => return 0.0,
            }
        }
        f64::from(farthest)
    }

    /// Columns and rows of the tiles that meet a pixel rectangle; `None` when it is empty.
    fn tile_range(&self, rect: [u32; 4]) -> Option<(u32, u32, u32, u32)> {
        let [x0, x1, y0, y1] = rect;
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        // the tile side is a power of two: a shift, not a division, on every atom's test
        let s = self.tile.trailing_zeros();
        let (c0, c1) = (x0 >> s, ((x1 - 1) >> s).min(self.columns.saturating_sub(1)));
        let (r0, r1) = (y0 >> s, ((y1 - 1) >> s).min(self.rows.saturating_sub(1)));
        Some((c0, c1, r0, r1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume() -> ViewVolume {
        let cam = Camera::fit(DVec3::splat(-10.0), DVec3::splat(10.0), 1.0, 16.0 / 9.0);
        ViewVolume::new(&cam, 160, 90, 0.5).unwrap()
    }

    /// [`volume`] and its orthographic counterpart (the same eye: every atom of the tests lies far
    /// enough in front of it), for the tests that hold for both.
    fn volumes() -> [ViewVolume; 2] {
        let cam = Camera::fit(DVec3::splat(-10.0), DVec3::splat(10.0), 1.0, 16.0 / 9.0).toggled_projection();
        [volume(), ViewVolume::orthographic(&cam, 160, 90, 0.5, ORTHOGRAPHIC_STANDOFF).unwrap()]
    }

    /// The point `dz` Å deeper than `c` along its line of sight.
    fn deeper(v: &ViewVolume, c: DVec3, dz: f64) -> DVec3 {
        if v.orthographic { c - DVec3::Z * dz } else { c * ((-c.z + dz) / -c.z) }
    }

    #[test]
    fn an_orthographic_volume_has_parallel_sides_and_its_eye_behind_every_atom() {
        let cam = Camera::fit(DVec3::splat(-10.0), DVec3::splat(10.0), 1.0, 16.0 / 9.0).toggled_projection();
        let v = ViewVolume::orthographic(&cam, 160, 90, 0.5, ORTHOGRAPHIC_STANDOFF).unwrap();
        assert_eq!(v.eye, cam.eye, "the nearest atom at the standoff: the eye stays");
        let Projection::Orthographic { height } = cam.projection else { panic!("orthographic") };
        assert!((v.tan_y - height * 0.5).abs() < 1e-12 && (v.tan_x - height * 0.5 * 16.0 / 9.0).abs() < 1e-9);
        // the sides do not widen with depth: a sphere just past a side is out at any depth
        for z in [-5.0, -50.0, -5000.0] {
            assert!(v.sphere_visible(DVec3::new(v.tan_x + 0.99, 0.0, z), 1.0), "{z}");
            assert!(!v.sphere_visible(DVec3::new(v.tan_x + 1.01, 0.0, z), 1.0), "{z}");
            assert!(v.sphere_inside(DVec3::new(v.tan_x - 1.01, 0.0, z), 1.0), "{z}");
            assert!(!v.sphere_inside(DVec3::new(v.tan_x - 0.99, 0.0, z), 1.0), "{z}");
            // a point maps to the same pixel at any depth
            let (x, y) = v.project(DVec3::new(1.0, -2.0, z)).unwrap();
            assert!(
                (x - (80.0 + v.pixels_per_tan.0)).abs() < 1e-9 && (y - (45.0 - 2.0 * v.pixels_per_tan.1)).abs() < 1e-9
            );
        }
        assert!(!v.sphere_visible(DVec3::new(0.0, 0.0, 5.0), 1.0), "behind the eye");
        // atoms behind the camera's eye move the volume's eye back along the view axis, atoms far in
        // front move it forward: the nearest atom at the standoff either way
        for nearest in [-30.0, 1e4] {
            let moved = ViewVolume::orthographic(&cam, 160, 90, 0.5, nearest).unwrap();
            let shift = (moved.eye - cam.eye).dot(cam.forward());
            assert!((shift - (nearest - ORTHOGRAPHIC_STANDOFF)).abs() < 1e-9, "{nearest}: {shift}");
            let z = moved.to_eye(cam.eye + cam.forward() * nearest).z;
            assert!((z + ORTHOGRAPHIC_STANDOFF).abs() < 1e-6, "{nearest}: {z}");
        }
        // an atom's span on the screen does not depend on its depth
        assert!(v.spans_more_than(1.0, 1e6, 2.0 * v.pixels_per_tan.1 * 0.99));
        assert!(!v.spans_more_than(1.0, 1e-6, 2.0 * v.pixels_per_tan.1 * 1.01));
        assert!(ViewVolume::orthographic(&volume_camera(), 160, 90, 0.5, 0.0).is_none(), "perspective");
    }

    fn volume_camera() -> Camera {
        Camera::fit(DVec3::splat(-10.0), DVec3::splat(10.0), 1.0, 16.0 / 9.0)
    }

    #[test]
    fn frustum_keeps_what_is_in_view_and_drops_what_is_behind_or_beside() {
        let v = volume();
        let centre = v.to_eye(DVec3::ZERO);
        assert!(v.sphere_visible(centre, 1.0));
        assert!(!v.sphere_visible(DVec3::new(0.0, 0.0, 5.0), 1.0), "behind the eye");
        assert!(!v.sphere_visible(DVec3::new(1000.0, 0.0, -10.0), 1.0), "far to the right");
        // a sphere just touching the right plane from outside is kept only while it touches
        let z = -50.0;
        let edge = v.tan_x * -z;
        let d = (1.0 + v.tan_x * v.tan_x).sqrt();
        assert!(v.sphere_visible(DVec3::new(edge + 0.99 * d, 0.0, z), 1.0));
        assert!(!v.sphere_visible(DVec3::new(edge + 1.01 * d, 0.0, z), 1.0));
    }

    #[test]
    fn inside_means_wholly_inside_and_floor_matches_std() {
        let v = volume();
        let centre = v.to_eye(DVec3::ZERO);
        assert!(v.sphere_inside(centre, 1.0) && v.sphere_visible(centre, 1.0));
        // straddling the right plane: visible, not inside
        let z = -50.0;
        let edge = DVec3::new(v.tan_x * -z, 0.0, z);
        assert!(v.sphere_visible(edge, 1.0) && !v.sphere_inside(edge, 1.0));
        assert!(!v.sphere_inside(DVec3::new(0.0, 0.0, -0.6), 0.5), "reaches the near plane");
        for i in -2000..2000 {
            let x = f64::from(i) * 0.37;
            assert_eq!(floor(x), x.floor(), "{x}");
            assert_eq!(ceil(x), x.ceil(), "{x}");
        }
        assert!(floor(f64::NAN).is_nan() && floor(1e300) == 1e300);
    }

    #[test]
    fn tiles_hide_only_what_lies_behind_every_pixel() {
        let (w, h) = (32, 16);
        let mut depth = vec![0.125f32; (w * h) as usize];
        depth[(3 * w + 20) as usize] = 0.0; // one background pixel in tile (2, 0)
        let t = DepthTiles::new(&depth, w, h, 8);
        assert!(t.hides([0, 16, 0, 16], 0.05));
        assert!(!t.hides([0, 16, 0, 16], 0.125), "equal depth is not hidden");
        assert!(!t.hides([16, 24, 0, 8], 0.05), "the tile with background");
        assert!(t.hides([24, 32, 0, 16], 0.05));
        // what can still show: only the tile with the background pixel
        assert_eq!(t.unhidden([0, 32, 0, 16], 0.05), Some([16, 24, 0, 8]));
        assert_eq!(t.unhidden([18, 30, 2, 12], 0.05), Some([18, 24, 2, 8]));
        assert_eq!(t.unhidden([24, 32, 0, 16], 0.05), None);
        assert_eq!(t.unhidden([0, 32, 0, 16], 0.125), Some([0, 32, 0, 16]), "equal depth shows");
        // pixel by pixel: the tile with the background pixel hides all but that pixel
        assert!(t.hides_pixels([16, 20, 0, 8], 0.05) && t.hides_pixels([21, 24, 0, 8], 0.05));
        assert!(!t.hides_pixels([16, 24, 0, 8], 0.05) && !t.hides_pixels([20, 21, 3, 4], 0.05));
        assert!(!t.hides_pixels([0, 8, 0, 8], 0.125), "equal depth is not hidden");
        // a depth just either side of the stored f32: compared exactly
        assert!(!t.hides_pixels([0, 8, 0, 8], 0.125 + 1e-12));
        assert!(t.hides_pixels([0, 8, 0, 8], 0.125 - 1e-12));
        assert!(!t.hides_pixels([24, 40, 0, 8], 0.05), "past the image is background");
        // tiles of an image read back over a rectangle only equal those of the whole image
        let mut part = vec![0.0f32; (w * h) as usize];
        for y in 5..13 {
            for x in 3..29 {
                part[(y * w + x) as usize] = 0.1 + 0.001 * (x + y) as f32;
            }
        }
        let whole = DepthTiles::new(&part, w, h, 4);
        for rect in [[3, 29, 5, 13], [2, 30, 5, 16], [3, u32::MAX, 0, u32::MAX]] {
            let image = blank_image((w * h) as usize);
            assert_eq!(DepthTiles::within(&part, image, w, h, 4, rect), whole, "{rect:?}");
        }
    }

    /// A depth image of bumps and holes (background) on a 37×23 grid of 4-px tiles, odd edges.
    fn bumpy_tiles() -> (DepthTiles, u32, u32) {
        let (w, h) = (147u32, 90u32);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = (f64::from(i % w), f64::from(i / w));
                let v = 0.5 + 0.3 * (x * 0.37).sin() * (y * 0.23).cos();
                if (i * 7919) % 211 == 0 { 0.0 } else { v as f32 }
            })
            .collect();
        (DepthTiles::new(&depth, w, h, 4), w, h)
    }

    #[test]
    fn unhidden_is_none_exactly_where_every_tile_hides() {
        let (t, w, h) = bumpy_tiles();
        let (mut hidden, mut shown) = (0, 0);
        for k in 0..4000u32 {
            let (x0, y0) = ((k * 37) % (w + 6), (k * 53) % (h + 6));
            let (dx, dy) = (1 + k % 9, 1 + (k / 9) % 9);
            let rect = [x0, x0 + dx, y0, y0 + dy];
            let d = 0.2 + f64::from(k % 50) * 0.01;
            // the reference: every tile the rectangle meets, one by one
            let want = t.hides(rect, d);
            assert_eq!(t.unhidden(rect, d).is_none(), want, "{rect:?} at {d}");
            if want { hidden += 1 } else { shown += 1 }
        }
        assert!(hidden > 200 && shown > 200, "both answers: {hidden} hidden, {shown} shown");
    }

    #[test]
    fn below_the_farthest_depth_within_a_rectangle_every_rectangle_inside_is_hidden() {
        // and at that depth some tile of the rectangle is not
        let (t, w, h) = bumpy_tiles();
        let mut below = 0;
        for k in 0..2000u32 {
            let (x0, y0) = ((k * 41) % (w + 6), (k * 29) % (h + 6));
            let rect = [x0, x0 + 1 + k % 23, y0, y0 + 1 + (k / 23) % 17];
            let f = t.farthest_within(rect);
            if f == 0.0 {
                continue;
            }
            below += 1;
            assert!(t.hides(rect, f * (1.0 - 1e-7)), "{rect:?} below {f}");
            assert!(!t.hides(rect, f), "{rect:?} at {f}");
            let inner = [rect[0] + (rect[1] - rect[0]) / 3, rect[1], rect[2], rect[2] + 1];
            assert!(t.hides(inner, f * (1.0 - 1e-7)), "{inner:?} within {rect:?}");
        }
        assert!(below > 500, "only {below} rectangles without background");
        assert_eq!(t.farthest_within([5, 5, 0, 9]), 0.0, "an empty rectangle");
        assert_eq!(t.farthest_within([140, 148, 0, 9]), 0.0, "past the image");
    }

    #[test]
    fn pixel_bounds_hold_the_projected_sphere() {
        for v in volumes() {
            let c = DVec3::new(3.0, -2.0, -40.0);
            let r = 1.5;
            let [x0, x1, y0, y1] = v.pixel_bounds(c, r).unwrap();
            // sample points on the sphere and check their pixels fall inside
            for i in 0..200 {
                let a = i as f64 * 0.731;
                let b = i as f64 * 0.377;
                let p = c + r * DVec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
                let (t, u) = if v.orthographic { (v.tan_x, v.tan_y) } else { (-p.z * v.tan_x, -p.z * v.tan_y) };
                let px = (p.x / t * 0.5 + 0.5) * 160.0;
                let py = (p.y / u * 0.5 + 0.5) * 90.0;
                assert!(px >= f64::from(x0) && px <= f64::from(x1) && py >= f64::from(y0) && py <= f64::from(y1));
            }
            assert!(v.pixel_bounds(DVec3::new(0.0, 0.0, -0.8), 0.5).is_none(), "too near to bound");
        }
    }
    /// Reversed-Z depth where the ray through the centre of pixel (x, y) first meets the sphere, by
    /// the textbook quadratic on a unit direction (independent of `front_pixels`' form).
    fn ray_depth(v: &ViewVolume, x: u32, y: u32, c: DVec3, r: f64) -> Option<f64> {
        let a = ((f64::from(x) + 0.5) / f64::from(v.width) * 2.0 - 1.0) * v.tan_x;
        let b = ((f64::from(y) + 0.5) / f64::from(v.height) * 2.0 - 1.0) * v.tan_y;
        if v.orthographic {
            // the ray from (a, b, 0) along −z: |(a, b, −s) − c|² = r²
            let rho2 = (a - c.x).powi(2) + (b - c.y).powi(2);
            return (rho2 <= r * r).then(|| v.near / (-c.z - (r * r - rho2).sqrt()));
        }
        let d = DVec3::new(a, b, -1.0).normalize();
        let half_b = d.dot(c);
        let disc = half_b * half_b - (c.length_squared() - r * r);
        if disc < 0.0 {
            return None;
        }
        let t = half_b - disc.sqrt();
        Some(v.near / (t * -d.z))
    }

    #[test]
    fn pixel_centres_are_the_pixels_a_sphere_can_cover() {
        for v in volumes() {
            let c = DVec3::new(2.0, 1.0, -30.0);
            let r = 0.9;
            let rect = v.pixel_centres(v.screen_extent(c, r).unwrap(), 0.0);
            // every pixel whose ray meets the sphere lies inside, and each edge row or column holds one
            let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (u32::MAX, 0, u32::MAX, 0);
            for y in 0..v.height {
                for x in 0..v.width {
                    if ray_depth(&v, x, y, c, r).is_some() {
                        (lo_x, hi_x, lo_y, hi_y) = (lo_x.min(x), hi_x.max(x + 1), lo_y.min(y), hi_y.max(y + 1));
                    }
                }
            }
            if v.orthographic {
                // the disc's square: its corners' pixels may hold no hit (no row passes near enough)
                let [a, b, c, d] = rect;
                assert!(a <= lo_x && hi_x <= b && c <= lo_y && hi_y <= d, "{rect:?} ⊉ {:?}", [lo_x, hi_x, lo_y, hi_y]);
                assert!(a + 1 >= lo_x && hi_x + 1 >= b && c + 1 >= lo_y && hi_y + 1 >= d, "{rect:?}");
            } else {
                assert_eq!(rect, [lo_x, hi_x, lo_y, hi_y]);
            }
            // a sphere between pixel centres covers none
            let tiny = DVec3::new(0.0, 0.0, -30.0);
            let e = v.screen_extent(tiny, 0.01).unwrap();
            assert_eq!(v.pixel_centres(e, 0.0), [0; 4], "{e:?}");
            // against the definition, on extents across and beyond the edges, and NaN
            let ends =
                [-1e9, -3.2, -0.5, -0.485, 0.0, 0.515, 7.5, 7.485, 12.0, 89.5, 90.0, 90.6, 159.5, 159.515, 170.0, 1e9];
            let inside = |lo: f64, hi: f64, size: u32| {
                let mut i = (0..size).filter(|&i| lo - 0.01 <= f64::from(i) + 0.5 && f64::from(i) + 0.5 <= hi + 0.01);
                i.next().map(|first| (first, i.next_back().unwrap_or(first) + 1))
            };
            for &x0 in &ends {
                for &x1 in ends.iter().filter(|&&x1| x1 >= x0) {
                    let (y0, y1) = (x0 * 0.5, x1 * 0.5);
                    let want = match (inside(x0, x1, v.width), inside(y0, y1, v.height)) {
                        (Some((a, b)), Some((c, d))) => [a, b, c, d],
                        _ => [0; 4],
                    };
                    assert_eq!(v.pixel_centres([x0, x1, y0, y1], 0.01), want, "{x0} {x1}");
                }
            }
            assert_eq!(v.pixel_centres([f64::NAN, 5.0, 1.0, 5.0], 0.01), [0; 4]);
        }
    }

    #[test]
    fn box_bounds_hold_every_point_of_the_grown_box() {
        for v in volumes() {
            let centre = v.to_eye(DVec3::new(3.0, -1.0, 2.0));
            let half = DVec3::new(2.0, 0.5, 1.0);
            let pad = 0.7;
            let (rect, depth) = v.box_bounds(centre, half, pad).unwrap();
            let [x0, x1, y0, y1] = rect;
            for i in 0..2000 {
                // points of the world box grown by pad (a sphere of radius pad around each box point)
                let f = |k: u32| ((i * 7919 + k * 104_729) % 1000) as f64 / 999.0 * 2.0 - 1.0;
                let world = DVec3::new(f(1) * half.x, f(2) * half.y, f(3) * half.z);
                let p = centre + v.rotation * world + DVec3::new(f(4), f(5), f(6)).normalize_or_zero() * pad;
                let (px, py) = v.project(p).unwrap();
                assert!(px >= f64::from(x0) && px <= f64::from(x1) && py >= f64::from(y0) && py <= f64::from(y1));
                assert!(v.near / -p.z <= depth, "a point nearer than the bound");
            }
            // tighter than the bounding sphere of the same box for a flat box seen face on
            let flat = DVec3::new(5.0, 5.0, 0.2);
            let (_, d_box) = v.box_bounds(DVec3::new(0.0, 0.0, -40.0), flat, 0.0).unwrap();
            assert!(d_box <= v.nearest_depth(DVec3::new(0.0, 0.0, -40.0), flat.length()));
        }
    }

    #[test]
    fn front_pixels_find_every_pixel_where_a_sphere_is_in_front() {
        for v in volumes() {
            let (w, h) = (v.width, v.height);
            // the depth of a wall of spheres, cast pixel by pixel
            let mut wall = Vec::new();
            for i in 0..30 {
                for j in 0..12 {
                    let x = f64::from(i) * 1.6 - 24.0 + f64::from(j % 2) * 0.8;
                    let y = f64::from(j) * 1.5 - 9.0;
                    wall.push(DVec3::new(x, y, -40.0 - f64::from((i * 7 + j * 3) % 5) * 0.3));
                }
            }
            let mut depth = vec![0.0f32; (w * h) as usize];
            for y in 0..h {
                for x in 0..w {
                    let best = wall.iter().filter_map(|&c| ray_depth(&v, x, y, c, 1.0)).fold(0.0, f64::max);
                    depth[(y * w + x) as usize] = best as f32;
                }
            }
            let tiles = DepthTiles::new(&depth, w, h, 4);
            let mut shown = 0;
            let mut hidden = 0;
            for k in 0..400 {
                let c = DVec3::new(
                    f64::from(k % 20) * 2.1 - 20.0,
                    f64::from(k / 20) * 0.9 - 9.0,
                    -41.5 + f64::from(k % 7) * 0.4,
                );
                let r = 0.6 + f64::from(k % 3) * 0.3;
                let rect = v.pixel_centres(v.screen_extent(c, r).unwrap(), 0.01);
                let found = tiles.front_pixels(&v, c, r, rect);
                // the pixels where the sphere really is in front of the wall
                let mut truth: Option<[u32; 4]> = None;
                for y in 0..h {
                    for x in 0..w {
                        if let Some(d) = ray_depth(&v, x, y, c, r)
                            && d > f64::from(depth[(y * w + x) as usize])
                        {
                            let t = truth.get_or_insert([x, x + 1, y, y + 1]);
                            *t = [t[0].min(x), t[1].max(x + 1), t[2].min(y), t[3].max(y + 1)];
                        }
                    }
                }
                match (truth, found) {
                    (None, None) => hidden += 1,
                    (Some(t), Some(f)) => {
                        shown += 1;
                        assert!(
                            f[0] <= t[0] && t[1] <= f[1] && f[2] <= t[2] && t[3] <= f[3],
                            "{k}: {f:?} misses {t:?}"
                        );
                        // and not much more: the margin is a hundredth of an Å
                        assert!(
                            f[0] + 1 >= t[0] && t[1] + 1 >= f[1] && f[2] + 1 >= t[2] && t[3] + 1 >= f[3],
                            "{k}: {f:?} ≫ {t:?}"
                        );
                    }
                    (Some(t), None) => panic!("{k}: in front at {t:?} but called hidden"),
                    (None, Some(_)) => shown += 1, // within the margin: allowed, and rare
                }
            }
            assert!(shown > 50 && hidden > 50, "the cases test both answers: {shown} shown, {hidden} hidden");
        }
    }

    #[test]
    fn drawn_depth_is_never_nearer_than_the_sphere_and_hides_what_lies_behind() {
        for v in volumes() {
            let (w, h) = (v.width, v.height);
            let mut tiles = DepthTiles::new(&vec![0.0; (w * h) as usize], w, h, 4);
            // a wall of spheres drawn into the blank image, in an order that is not front to back
            let mut wall = Vec::new();
            for i in 0..24 {
                for j in 0..10 {
                    let x = f64::from(i) * 1.5 - 18.0 + f64::from(j % 2) * 0.7;
                    let z = -40.0 - f64::from((i * 5 + j * 3) % 4) * 0.4;
                    wall.push(DVec3::new(x, f64::from(j) * 1.4 - 7.0, z));
                }
            }
            let rect_of = |c: DVec3, r: f64| v.pixel_centres(v.screen_extent(c, r).unwrap(), 0.01);
            for &c in &wall {
                assert!(tiles.draw_front(&v, c, 1.0, rect_of(c, 1.0)).is_some(), "nothing hides the wall yet");
            }
            let mut image = Vec::new();
            tiles.copy_into(&mut image, [0, w, 0, h]);
            let (mut recorded, mut tight) = (0, 0);
            for y in 0..h {
                for x in 0..w {
                    let truth = wall.iter().filter_map(|&c| ray_depth(&v, x, y, c, 1.0)).fold(0.0, f64::max);
                    let d = f64::from(image[(y * w + x) as usize]);
                    // never nearer than what the GPU draws there (conservative), background off the wall
                    assert!(d <= truth, "({x}, {y}): recorded {d} nearer than {truth}");
                    recorded += usize::from(d > 0.0);
                    tight += usize::from(d > 0.0 && d >= truth * (1.0 - 1e-3));
                }
            }
            assert!(recorded > 1000 && tight * 100 >= recorded * 99, "{tight} of {recorded} pixels within 0.1 %");
            // a sphere a little behind the wall, within its silhouette, is hidden pixel by pixel; one
            // in front is not
            let behind = DVec3::new(0.3, 0.2, -43.0);
            assert_eq!(tiles.front_pixels(&v, behind, 0.8, rect_of(behind, 0.8)), None);
            let front = DVec3::new(0.3, 0.2, -37.0);
            assert!(tiles.front_pixels(&v, front, 0.8, rect_of(front, 0.8)).is_some());
            // the tiles under what was drawn were made again with it: as tiles made from the image
            // are, and the sphere behind is hidden by them alone
            assert!(tiles == DepthTiles::new(&image, w, h, 4), "the tiles drawn differ from the image's");
            assert_eq!(tiles.unhidden(rect_of(behind, 0.8), v.nearest_depth(behind, 0.8)), None);
            tiles.refresh([0, w, 0, h]);
            assert!(tiles == DepthTiles::new(&image, w, h, 4), "made again from the image, the tiles change");
            // and the storage comes back blank for the next frame
            let blank = tiles.into_blank_image([0, w, 0, h]);
            assert!(blank.iter().all(|p| p.load(Relaxed) == 0));
        }
    }

    /// Threads race on the pixels they share: a write that loses keeps the farther depth, and a
    /// tile made from the winner's pixel may then be nearer than the pixel left. Both are still
    /// bounds of what the GPU draws (every depth written is one), so the invariant is against the
    /// image the same spheres draw one after the other: no pixel and no tile nearer than there.
    #[test]
    fn tiles_drawn_from_several_threads_at_once_never_claim_more_than_the_spheres_drawn() {
        use rayon::prelude::*;
        let v = volume();
        let (w, h) = (v.width, v.height);
        // 4,000 spheres over a part of the view, drawn from several threads in no order: threads race
        // on the tiles they share
        let mut state = 12345u64;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let spheres: Vec<DVec3> = (0..4000)
            .map(|_| DVec3::new(uniform() * 18.0 - 9.0, uniform() * 10.0 - 5.0, -30.0 - uniform() * 4.0))
            .collect();
        for round in 0..4 {
            let tiles = DepthTiles::new(&vec![0.0; (w * h) as usize], w, h, 4);
            spheres.par_iter().skip(round).step_by(2).for_each(|&c| {
                let rect = v.pixel_centres(v.screen_extent(c, 0.8).unwrap(), 0.01);
                tiles.draw_front(&v, c, 0.8, rect);
            });
            // the same spheres drawn one after the other: no race, each pixel the nearest written
            let alone = DepthTiles::new(&vec![0.0; (w * h) as usize], w, h, 4);
            spheres.iter().skip(round).step_by(2).for_each(|&c| {
                let rect = v.pixel_centres(v.screen_extent(c, 0.8).unwrap(), 0.01);
                alone.draw_front(&v, c, 0.8, rect);
            });
            let mut image = Vec::new();
            alone.copy_into(&mut image, [0, w, 0, h]);
            let mut raced = Vec::new();
            tiles.copy_into(&mut raced, [0, w, 0, h]);
            assert!(raced.iter().zip(&image).all(|(r, a)| r <= a), "a pixel nearer than the spheres drawn");
            let made = DepthTiles::new(&image, w, h, 4);
            let bits = |v: &[AtomicU32]| v.iter().map(|f| f32::from_bits(f.load(Relaxed))).collect::<Vec<_>>();
            let (live, truth) = (bits(&tiles.farthest), bits(&made.farthest));
            let (live2, truth2) = (bits(&tiles.farthest2), bits(&made.farthest2));
            assert!(live.iter().zip(&truth).all(|(l, t)| l <= t), "a tile nearer than the spheres drawn");
            assert!(live2.iter().zip(&truth2).all(|(l, t)| l <= t), "a 2×2 entry nearer than the spheres drawn");
            let covered = truth.iter().filter(|&&t| t > 0.0).count();
            let sharp = live.iter().zip(&truth).filter(|&(l, t)| *t > 0.0 && l == t).count();
            assert!(
                covered > 100 && sharp * 10 >= covered * 9,
                "{sharp} of {covered} covered tiles as sharp as the image's"
            );
        }
    }

    #[test]
    fn a_large_spheres_far_side_is_never_nearer_than_it_and_hides_what_lies_behind() {
        for v in volumes() {
            let (w, h) = (v.width, v.height);
            let tiles = DepthTiles::new(&vec![0.0; (w * h) as usize], w, h, 4);
            // off the axis (its hits lie deeper than its centre at the far edge), filling much of the view
            let (c, r) = (DVec3::new(-6.0, 3.0, -14.0), 5.0);
            let rect = v.pixel_centres(v.screen_extent(c, r).unwrap(), 0.01);
            tiles.draw_behind(&v, c, r, rect);
            let mut image = Vec::new();
            tiles.copy_into(&mut image, [0, w, 0, h]);
            let (mut recorded, mut hit) = (0, 0);
            for y in 0..h {
                for x in 0..w {
                    let d = f64::from(image[(y * w + x) as usize]);
                    match ray_depth(&v, x, y, c, r) {
                        Some(truth) => {
                            hit += 1;
                            assert!(d <= truth, "({x}, {y}): recorded {d} nearer than the hit {truth}");
                            assert!(d == 0.0 || d >= v.near / (-c.z + r) * (1.0 - 1e-6), "({x}, {y}): {d}");
                        }
                        None => assert_eq!(d, 0.0, "({x}, {y}): recorded off the sphere"),
                    }
                    recorded += usize::from(d > 0.0);
                }
            }
            // (much of the view in perspective; the parallel rays' view is wider)
            let least = if v.orthographic { 300 } else { 3_000 };
            assert!(recorded * 100 >= hit * 99 && hit > least, "{recorded} of {hit} pixels the sphere covers");
            // the tiles under it were made again with it, as tiles made from the image are
            assert!(tiles == DepthTiles::new(&image, w, h, 4), "the tiles drawn differ from the image's");
            // a sphere behind the far side, within the silhouette, is hidden pixel by pixel; one
            // between the near and the far side is not
            let behind = deeper(&v, c, r + 1.0);
            assert_eq!(
                tiles.front_pixels(&v, behind, 0.5, v.pixel_centres(v.screen_extent(behind, 0.5).unwrap(), 0.01)),
                None
            );
            let inside = deeper(&v, c, 2.0);
            assert!(
                tiles
                    .front_pixels(&v, inside, 0.5, v.pixel_centres(v.screen_extent(inside, 0.5).unwrap(), 0.01))
                    .is_some()
            );
            // a sphere around the eye or behind it records nothing
            tiles.draw_behind(&v, DVec3::new(0.0, 0.0, 3.0), 1.0, [0, w, 0, h]);
            tiles.draw_behind(&v, DVec3::new(0.0, 0.0, -0.5), 1.0, [0, w, 0, h]);
            let mut again = Vec::new();
            tiles.copy_into(&mut again, [0, w, 0, h]);
            assert_eq!(again, image);
        }
    }
}
