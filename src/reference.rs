//! The f64 CPU reference ray caster: ground truth that tests compare rendered images against. No GL
//! in here, ever, and no shortcut the GPU code takes: every pixel's ray comes from
//! [`Camera::pixel_ray`] (pixel centres, row 0 at the top) and is intersected in f64 with the
//! numerically stable forms.
//!
//! Primitives are binned by the screen rectangle their bound projects to (bands of rows), then each
//! band is cast in parallel with rayon, so cost is proportional to the pixels the primitives cover:
//! 47,681 atoms at 512×384 take well under a second.

use glam::DVec3;
use rayon::prelude::*;

use crate::camera::{Camera, Projection};

/// Rows per band of the binning.
const BAND_ROWS: u32 = 8;

/// What was hit first along one pixel's ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the primitive (atom).
    pub atom: u32,
    /// Distance from the ray origin to the hit along the unit ray, Å (orthographic: from the eye's
    /// plane, negative for a hit on the near side of it).
    pub t: f64,
}

/// One image's worth of nearest hits, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Per pixel, row-major from the top: the nearest hit, if any.
    pub hits: Vec<Option<Hit>>,
}

impl ReferenceImage {
    /// The hit at pixel (x, y), if any (`None` outside the image too).
    pub fn at(&self, x: u32, y: u32) -> Option<Hit> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.hits.get(y as usize * self.width as usize + x as usize).copied().flatten()
    }

    /// Per pixel: whether any primitive covers it.
    pub fn coverage(&self) -> Vec<bool> {
        self.hits.iter().map(Option::is_some).collect()
    }

    /// Per pixel: the nearest atom's index + 1, 0 for background (the renderer's picking encoding).
    pub fn ids(&self) -> Vec<u32> {
        self.hits.iter().map(|h| h.map_or(0, |h| h.atom + 1)).collect()
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.hits.iter().filter(|h| h.is_some()).count()
    }
}

/// The shape every atom is drawn as.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape<'a> {
    /// A sphere of the given radius (Å) around each centre; one radius per atom.
    Spheres(&'a [f64]),
    /// An axis-aligned (world) cube of the given side (Å) centred on each centre.
    Cubes(f64),
}

/// Centres in f64 from a frame's f32 positions (exactly: every f32 is an f64).
pub fn centres_of(positions: &[[f32; 3]]) -> Vec<DVec3> {
    positions.iter().map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).collect()
}

/// Cast one ray per pixel centre of a `width`×`height` image through `camera` against `shape` at
/// every centre; the nearest hit in front of the ray origin wins (equal distances: the lower index,
/// as a GL depth test `LESS` keeps the first drawn). A sphere or cube that contains the eye is not
/// seen (the renderer culls back faces of proxies, so it shows nothing there either). An
/// orthographic view sees along its axis what lies on either side of the eye's plane, as the
/// renderer's orthographic near plane lies in front of every atom: its rays start in front of them
/// all.
///
/// `Shape::Spheres` should hold one radius per centre; centres beyond the radii are skipped, as are
/// non-finite centres and non-positive sizes. Never panics.
pub fn cast(camera: &Camera, width: u32, height: u32, centres: &[DVec3], shape: Shape<'_>) -> ReferenceImage {
    let width = width.max(1);
    let height = height.max(1);
    let n = match shape {
        Shape::Spheres(radii) => centres.len().min(radii.len()),
        Shape::Cubes(_) => centres.len(),
    };
    let bands = height.div_ceil(BAND_ROWS) as usize;
    // orthographic: how far the rays start behind the eye's plane, in front of every atom
    let pull = match camera.projection {
        Projection::Orthographic { .. } => {
            let ahead = -camera.basis().2;
            (0..n)
                .filter_map(|i| {
                    let c = centres.get(i)?;
                    let half = match shape {
                        Shape::Spheres(radii) => *radii.get(i)?,
                        Shape::Cubes(side) => side * 0.5 * 3f64.sqrt(),
                    };
                    (c.is_finite() && half > 0.0).then(|| half - (*c - camera.eye).dot(ahead))
                })
                .fold(0.0f64, f64::max)
                * 2.0
        }
        Projection::Perspective { .. } => 0.0,
    };
    let mut bins: Vec<Vec<(u32, [u32; 4])>> = vec![Vec::new(); bands];
    let projector = Projector::new(camera, width, height);
    for i in 0..n {
        let Some(&c) = centres.get(i) else { break };
        let half = match shape {
            Shape::Spheres(radii) => radii.get(i).copied().unwrap_or(0.0),
            Shape::Cubes(side) => side * 0.5,
        };
        if half.is_nan() || half <= 0.0 || !c.is_finite() {
            continue;
        }
        let bound = match shape {
            // a cube of half-side r around the centre, axis-aligned in eye space, holds the sphere
            Shape::Spheres(_) => projector.eye_box_rect(projector.to_eye(c), half),
            Shape::Cubes(_) => projector.world_box_rect(c, half),
        };
        let Some(rect) = bound else { continue };
        let first_band = (rect[2] / BAND_ROWS) as usize;
        let last_band = (rect[3] / BAND_ROWS) as usize;
        for band in bins.iter_mut().take(last_band + 1).skip(first_band) {
            band.push((i as u32, rect));
        }
    }
    let band_hits: Vec<Vec<Option<Hit>>> = bins
        .par_iter()
        .enumerate()
        .map(|(band, prims)| {
            let y0 = band as u32 * BAND_ROWS;
            let y1 = (y0 + BAND_ROWS).min(height);
            let mut out: Vec<Option<Hit>> = vec![None; ((y1 - y0) * width) as usize];
            for &(i, [x_lo, x_hi, y_lo, y_hi]) in prims {
                let Some(&c) = centres.get(i as usize) else { continue };
                for y in y_lo.max(y0)..=y_hi.min(y1 - 1) {
                    for x in x_lo..=x_hi {
                        let (o, d) = camera.pixel_ray(x, y, width, height);
                        let o = o - d * pull;
                        let t = match shape {
                            Shape::Spheres(radii) => ray_sphere(o, d, c, radii.get(i as usize).copied().unwrap_or(0.0)),
                            Shape::Cubes(side) => ray_cube(o, d, c, side * 0.5),
                        };
                        let t = t.map(|t| t - pull);
                        let Some(t) = t else { continue };
                        let Some(slot) = out.get_mut(((y - y0) * width + x) as usize) else { continue };
                        let better = match slot {
                            None => true,
                            Some(h) => t < h.t || (t == h.t && i < h.atom),
                        };
                        if better {
                            *slot = Some(Hit { atom: i, t });
                        }
                    }
                }
            }
            out
        })
        .collect();
    ReferenceImage { width, height, hits: band_hits.into_iter().flatten().collect() }
}

/// Nearest positive distance along the unit ray `o + t d` to the sphere (`c`, `r`), with the
/// cancellation-free form (Ray Tracing Gems ch. 7): b = o′·d, Δ = r² − |o′ − b d|², q = −(b + sign(b)√Δ).
pub fn ray_sphere(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let perp = oc - d * b;
    let delta = r * r - perp.length_squared();
    if delta < 0.0 {
        return None;
    }
    let s = if b >= 0.0 { 1.0 } else { -1.0 };
    let q = -(b + s * delta.sqrt());
    let c2 = oc.length_squared() - r * r;
    if c2 <= 0.0 {
        return None; // the ray starts inside the sphere
    }
    let (t0, t1) = if q != 0.0 { (c2 / q, q) } else { (0.0, 0.0) };
    let t = t0.min(t1);
    (t > 0.0).then_some(t)
}

/// Distance along the ray `o + t d` to where it enters the axis-aligned cube of half-side `h` around
/// `c` (slab method); `None` when it misses or starts inside.
pub fn ray_cube(o: DVec3, d: DVec3, c: DVec3, h: f64) -> Option<f64> {
    let lo = c - DVec3::splat(h);
    let hi = c + DVec3::splat(h);
    let mut t_enter = f64::NEG_INFINITY;
    let mut t_exit = f64::INFINITY;
    for k in 0..3 {
        let (ok, dk, lk, hk) = (o[k], d[k], lo[k], hi[k]);
        if dk == 0.0 {
            if ok < lk || ok > hk {
                return None;
            }
            continue;
        }
        let (a, b) = ((lk - ok) / dk, (hk - ok) / dk);
        t_enter = t_enter.max(a.min(b));
        t_exit = t_exit.min(a.max(b));
    }
    (t_enter <= t_exit && t_enter > 0.0).then_some(t_enter)
}

/// Projects eye-space boxes to conservative pixel rectangles.
struct Projector {
    camera: Camera,
    right: DVec3,
    up: DVec3,
    back: DVec3,
    width: u32,
    height: u32,
}

impl Projector {
    fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let (right, up, back) = camera.basis();
        Projector { camera: *camera, right, up, back, width, height }
    }

    fn to_eye(&self, p: DVec3) -> DVec3 {
        let q = p - self.camera.eye;
        DVec3::new(q.dot(self.right), q.dot(self.up), q.dot(self.back))
    }

    /// Pixel rectangle [x_lo, x_hi, y_lo, y_hi] (inclusive, row 0 top) holding the eye-space box of
    /// half-side `h` around `c`; `None` when it is wholly off screen.
    fn eye_box_rect(&self, c: DVec3, h: f64) -> Option<[u32; 4]> {
        let corners = (0..8).map(|k| {
            c + DVec3::new(
                if k & 1 == 0 { -h } else { h },
                if k & 2 == 0 { -h } else { h },
                if k & 4 == 0 { -h } else { h },
            )
        });
        self.rect_of(corners)
    }

    fn world_box_rect(&self, c: DVec3, h: f64) -> Option<[u32; 4]> {
        let corners: Vec<DVec3> = (0..8)
            .map(|k| {
                self.to_eye(
                    c + DVec3::new(
                        if k & 1 == 0 { -h } else { h },
                        if k & 2 == 0 { -h } else { h },
                        if k & 4 == 0 { -h } else { h },
                    ),
                )
            })
            .collect();
        self.rect_of(corners.into_iter())
    }

    fn rect_of(&self, corners: impl Iterator<Item = DVec3>) -> Option<[u32; 4]> {
        let aspect = f64::from(self.width) / f64::from(self.height);
        let (sx, sy) = match self.camera.projection {
            Projection::Perspective { .. } => {
                let t = self.camera.tan_half_fov_y();
                (t * aspect, t)
            }
            Projection::Orthographic { height } => (height * 0.5 * aspect, height * 0.5),
        };
        let perspective = matches!(self.camera.projection, Projection::Perspective { .. });
        let (mut x_min, mut x_max, mut y_min, mut y_max) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in corners {
            let (nx, ny) = if perspective {
                if p.z >= -1e-9 {
                    // the box reaches behind the eye: take the whole screen
                    return Some([0, self.width - 1, 0, self.height - 1]);
                }
                (p.x / (-p.z * sx), p.y / (-p.z * sy))
            } else {
                (p.x / sx, p.y / sy)
            };
            x_min = x_min.min(nx);
            x_max = x_max.max(nx);
            y_min = y_min.min(ny);
            y_max = y_max.max(ny);
        }
        // NDC → pixel-centre indices, one pixel of margin each side
        let w = f64::from(self.width);
        let h = f64::from(self.height);
        let px_lo = ((x_min + 1.0) * 0.5 * w - 0.5).floor() - 1.0;
        let px_hi = ((x_max + 1.0) * 0.5 * w - 0.5).ceil() + 1.0;
        let py_lo = ((1.0 - y_max) * 0.5 * h - 0.5).floor() - 1.0;
        let py_hi = ((1.0 - y_min) * 0.5 * h - 0.5).ceil() + 1.0;
        if px_hi < 0.0 || py_hi < 0.0 || px_lo > w - 1.0 || py_lo > h - 1.0 {
            return None;
        }
        let clamp = |v: f64, hi: f64| v.clamp(0.0, hi) as u32;
        Some([clamp(px_lo, w - 1.0), clamp(px_hi, w - 1.0), clamp(py_lo, h - 1.0), clamp(py_hi, h - 1.0)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stable_sphere_hit_matches_geometry() {
        let t = ray_sphere(DVec3::ZERO, DVec3::NEG_Z, DVec3::new(0.0, 0.0, -10.0), 2.0).unwrap();
        assert!((t - 8.0).abs() < 1e-12);
        // far away, tiny sphere: still exact
        let t = ray_sphere(DVec3::ZERO, DVec3::NEG_Z, DVec3::new(0.0, 0.0, -1e6), 1.0).unwrap();
        assert!((t - (1e6 - 1.0)).abs() < 1e-6);
        assert!(ray_sphere(DVec3::ZERO, DVec3::X, DVec3::new(0.0, 0.0, -10.0), 2.0).is_none());
        assert!(ray_sphere(DVec3::ZERO, DVec3::NEG_Z, DVec3::new(0.0, 0.0, 10.0), 2.0).is_none(), "behind");
    }

    #[test]
    fn cube_entry_distance() {
        let t = ray_cube(DVec3::ZERO, DVec3::NEG_Z, DVec3::new(0.0, 0.0, -10.0), 0.5).unwrap();
        assert!((t - 9.5).abs() < 1e-12);
        assert!(ray_cube(DVec3::new(0.0, 2.0, 0.0), DVec3::NEG_Z, DVec3::new(0.0, 0.0, -10.0), 0.5).is_none());
    }

    #[test]
    fn binned_cast_agrees_with_brute_force() {
        let centres: Vec<DVec3> = (0..60)
            .map(|i| {
                let f = f64::from(i);
                DVec3::new((f * 0.37).sin() * 8.0, (f * 0.91).cos() * 6.0, (f * 0.13).sin() * 5.0)
            })
            .collect();
        let radii: Vec<f64> = (0..60).map(|i| 0.8 + f64::from(i % 5) * 0.3).collect();
        let cam = Camera::fit(DVec3::splat(-8.0), DVec3::splat(8.0), 2.0, 4.0 / 3.0);
        let (w, h) = (64, 48);
        let img = cast(&cam, w, h, &centres, Shape::Spheres(&radii));
        let mut covered = 0;
        for y in 0..h {
            for x in 0..w {
                let (o, d) = cam.pixel_ray(x, y, w, h);
                let mut best: Option<Hit> = None;
                for (i, (&c, &r)) in centres.iter().zip(&radii).enumerate() {
                    if let Some(t) = ray_sphere(o, d, c, r)
                        && best.is_none_or(|b| t < b.t)
                    {
                        best = Some(Hit { atom: i as u32, t });
                    }
                }
                assert_eq!(img.at(x, y), best, "pixel {x},{y}");
                covered += usize::from(best.is_some());
            }
        }
        assert!(covered > 200 && covered < (w * h) as usize, "a scene with both hits and misses: {covered}");
    }

    /// An orthographic view shows, along its axis, the atoms on the near side of its eye's plane
    /// too (the renderer's near plane lies in front of every atom): with the eye's plane through
    /// the middle of a row of atoms along the axis, the nearest of them is seen, at a distance
    /// told from that plane (negative in front of it), and an atom wholly in front is seen where
    /// the perspective view from the same eye sees nothing.
    #[test]
    fn an_orthographic_view_sees_the_atoms_on_either_side_of_its_eye() {
        let centres: Vec<DVec3> = (0..5).map(|k| DVec3::new(0.0, 0.0, 10.0 - 5.0 * f64::from(k))).collect();
        let radii = [1.0; 5];
        let eye = DVec3::new(0.0, 0.0, 1.0);
        let perspective =
            Camera { eye, target: DVec3::ZERO, up: DVec3::Y, projection: Projection::Perspective { fov_y_deg: 45.0 } };
        let ortho = Camera { projection: Projection::Orthographic { height: 8.0 }, ..perspective };
        let hit = cast(&ortho, 33, 33, &centres, Shape::Spheres(&radii)).at(16, 16).unwrap();
        // the atom at z = 10, 9 Å in front of the eye's plane: its near side at z = 11
        assert_eq!(hit.atom, 0);
        assert!((hit.t + 10.0).abs() < 1e-9, "{hit:?}");
        // the perspective view from there sees what lies ahead, past the atom at z = 0 whose surface
        // the eye is on: the one at z = −5, its near side 5 Å ahead
        let seen = cast(&perspective, 33, 33, &centres, Shape::Spheres(&radii)).at(16, 16).unwrap();
        assert_eq!(seen.atom, 3);
        assert!((seen.t - 5.0).abs() < 1e-9, "{seen:?}");
        // the atoms wholly on the eye's near side alone
        let near = &centres[..2];
        assert_eq!(cast(&ortho, 33, 33, near, Shape::Spheres(&radii)).at(16, 16).map(|h| h.atom), Some(0));
        assert_eq!(cast(&perspective, 33, 33, near, Shape::Spheres(&radii)).covered_count(), 0);
    }
}
