//! Which chunks of atoms can be left out of a frame without changing a single pixel: frustum tests
//! of bounding spheres and an occlusion test against a coarse farthest-depth grid. No GL in here and
//! no file reading: it takes a camera, spheres and a depth image and returns yes or no. Every test is
//! conservative — "culled" means no fragment of the sphere could pass the depth test or land on the
//! screen — so a renderer that uses it draws the same image as one that draws everything.
//!
//! Depth is the `best` pipeline's reversed-Z: window depth = near / −z_eye, 0 at infinity, larger is
//! nearer, test GREATER.

use glam::{DMat3, DVec3};

use crate::camera::{Camera, Projection};

/// A perspective view as the culling tests need it: eye-space rotation, eye, field tangents, near.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewVolume {
    /// World directions → eye directions.
    pub rotation: DMat3,
    /// The eye, world Å (f64).
    pub eye: DVec3,
    /// tan of half the horizontal field of view.
    pub tan_x: f64,
    /// tan of half the vertical field of view.
    pub tan_y: f64,
    /// Near plane distance, Å.
    pub near: f64,
    /// Viewport width, pixels.
    pub width: u32,
    /// Viewport height, pixels.
    pub height: u32,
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
            near,
            width: width.max(1),
            height: height.max(1),
        })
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
        let side = |t: f64, a: f64| (a + t * center.z) / (1.0 + t * t).sqrt() <= radius;
        side(self.tan_x, center.x)
            && side(self.tan_x, -center.x)
            && side(self.tan_y, center.y)
            && side(self.tan_y, -center.y)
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
        let denom = z * z - radius * radius;
        let axis = |c: f64, tan: f64, size: f64| {
            let half = radius * (c * c + denom).sqrt() / denom;
            let mid = c * z / denom;
            let px = |t: f64| (t / tan * 0.5 + 0.5) * size;
            (px(mid - half), px(mid + half))
        };
        let (x0, x1) = axis(center.x, self.tan_x, f64::from(self.width));
        let (y0, y1) = axis(center.y, self.tan_y, f64::from(self.height));
        Some([x0, x1, y0, y1])
    }

    /// The pixel rectangle `[x0, x1) × [y0, y1)` that holds every pixel centre of a
    /// [`screen_extent`](ViewVolume::screen_extent), with one pixel of margin, clamped to the
    /// viewport; `None` when it falls outside.
    pub fn clamp_extent(&self, extent: [f64; 4]) -> Option<[u32; 4]> {
        let [x0, x1, y0, y1] = extent;
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let x0 = (x0.floor() - 1.0).max(0.0);
        let x1 = (x1.ceil() + 1.0).min(w);
        let y0 = (y0.floor() - 1.0).max(0.0);
        let y1 = (y1.ceil() + 1.0).min(h);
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

    /// The largest reversed-Z depth any point of the eye-space sphere can have (its nearest point),
    /// with a relative margin for the f32 maths of the shaders.
    pub fn nearest_depth(&self, center: DVec3, radius: f64) -> f64 {
        let z_near = -(center.z + radius);
        if z_near <= 0.0 { f64::INFINITY } else { self.near / z_near * (1.0 + 1e-4) }
    }
}

/// Farthest depth per square tile of a reversed-Z depth image: for each tile of `tile`×`tile` pixels
/// the smallest depth value in it (0 where any pixel is still background). A sphere whose nearest
/// depth is below the value of every tile it can touch is hidden behind what is already drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthTiles {
    tile: u32,
    columns: u32,
    rows: u32,
    farthest: Vec<f32>,
}

impl DepthTiles {
    /// Tiles of a `width`×`height` depth image given bottom row first (as `glReadPixels` returns it).
    /// Pixels past the end of `depth` count as background.
    pub fn new(depth: &[f32], width: u32, height: u32, tile: u32) -> DepthTiles {
        use rayon::prelude::*;
        let tile = tile.max(1);
        let columns = width.div_ceil(tile);
        let rows = height.div_ceil(tile);
        let mut farthest = vec![f32::INFINITY; columns as usize * rows as usize];
        let (w, t) = (width as usize, tile as usize);
        // one row of tiles per task: the minimum over its `tile` lines of pixels, `tile` pixels at a time
        farthest.par_chunks_mut(columns.max(1) as usize).enumerate().for_each(|(r, out)| {
            for y in r * t..((r + 1) * t).min(height as usize) {
                let line = depth.get(y * w..(y + 1) * w);
                for (c, slot) in out.iter_mut().enumerate() {
                    let x0 = c * t;
                    let x1 = (x0 + t).min(w);
                    let m = match line.and_then(|l| l.get(x0..x1)) {
                        Some(px) => px.iter().copied().fold(f32::INFINITY, f32::min),
                        None => 0.0,
                    };
                    *slot = slot.min(m);
                }
            }
        });
        DepthTiles { tile, columns, rows, farthest }
    }

    /// Whether every tile that meets the pixel rectangle `[x0, x1) × [y0, y1)` already holds depth
    /// strictly nearer than `depth` at all of its pixels.
    pub fn hides(&self, rect: [u32; 4], depth: f64) -> bool {
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return false };
        for r in r0..=r1 {
            for c in c0..=c1 {
                match self.farthest.get((r * self.columns + c) as usize) {
                    Some(&f) if f64::from(f) > depth => {}
                    _ => return false,
                }
            }
        }
        true
    }

    /// The part of the pixel rectangle `[x0, x1) × [y0, y1)` where something at `depth` could still
    /// show: the rectangle clipped to the bounding box of its tiles that do not hide `depth`. `None`
    /// when every tile hides it ([`DepthTiles::hides`]). Outside the returned rectangle every pixel
    /// already holds nearer depth.
    pub fn unhidden(&self, rect: [u32; 4], depth: f64) -> Option<[u32; 4]> {
        let Some((c0, c1, r0, r1)) = self.tile_range(rect) else { return Some(rect) };
        let (mut lo_c, mut hi_c, mut lo_r, mut hi_r) = (u32::MAX, 0, u32::MAX, 0);
        for r in r0..=r1 {
            for c in c0..=c1 {
                match self.farthest.get((r * self.columns + c) as usize) {
                    Some(&f) if f64::from(f) > depth => {}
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

    /// Columns and rows of the tiles that meet a pixel rectangle; `None` when it is empty.
    fn tile_range(&self, rect: [u32; 4]) -> Option<(u32, u32, u32, u32)> {
        let [x0, x1, y0, y1] = rect;
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        let (c0, c1) = (x0 / self.tile, ((x1 - 1) / self.tile).min(self.columns.saturating_sub(1)));
        let (r0, r1) = (y0 / self.tile, ((y1 - 1) / self.tile).min(self.rows.saturating_sub(1)));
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
    }

    #[test]
    fn pixel_bounds_hold_the_projected_sphere() {
        let v = volume();
        let c = DVec3::new(3.0, -2.0, -40.0);
        let r = 1.5;
        let [x0, x1, y0, y1] = v.pixel_bounds(c, r).unwrap();
        // sample points on the sphere and check their pixels fall inside
        for i in 0..200 {
            let a = i as f64 * 0.731;
            let b = i as f64 * 0.377;
            let p = c + r * DVec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
            let px = (p.x / (-p.z * v.tan_x) * 0.5 + 0.5) * 160.0;
            let py = (p.y / (-p.z * v.tan_y) * 0.5 + 0.5) * 90.0;
            assert!(px >= f64::from(x0) && px <= f64::from(x1) && py >= f64::from(y0) && py <= f64::from(y1));
        }
        assert!(v.pixel_bounds(DVec3::new(0.0, 0.0, -0.8), 0.5).is_none(), "too near to bound");
    }
}
