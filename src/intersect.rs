//! Ray–sphere intersection in the forms the shader versions use, emulated on the CPU in f32 (what the
//! GPU computes) against f64 (the reference). No GL in here: this is how the stress tests and
//! `atomcast bench accuracy` show which form survives a far or telephoto view.
//!
//! The forms differ only in where the ray starts and how the roots are taken:
//! - [`RootForm::EyeOrigin`]: the textbook quadratic with the ray starting at the eye. The constant term
//!   |E − C|² − r² cancels catastrophically when the sphere is far: relative error ≈ ε (D/r)².
//! - [`RootForm::ProxyStart`]: the same quadratic with the ray starting at the fragment F on the proxy
//!   (v2–v4). F − C is small, but F and C are each rounded at magnitude D: error ≈ ε D/r.
//! - [`RootForm::Stable`]: the `best` form (Ray Tracing Gems ch. 7): the offset o = F − C arrives as
//!   its own varying (computed from small quantities), d is unit, Δ = r² − |o − (o·d) d|², and the
//!   near root is q = −(b + s√Δ), t = min(c′/q, q). Error ≈ ε, independent of D.

use glam::{DVec3, Vec3};

/// Which formula solves the ray–sphere system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RootForm {
    /// Textbook quadratic, ray from the eye.
    EyeOrigin,
    /// Textbook quadratic, ray from the proxy fragment (the tutorial's v2–v4).
    ProxyStart,
    /// Cancellation-free roots from an exact centre offset (`best`).
    Stable,
}

impl RootForm {
    /// Every form, worst first.
    pub const ALL: [RootForm; 3] = [RootForm::EyeOrigin, RootForm::ProxyStart, RootForm::Stable];

    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            RootForm::EyeOrigin => "eye-origin quadratic",
            RootForm::ProxyStart => "proxy-start quadratic",
            RootForm::Stable => "stable (RTG ch. 7)",
        }
    }
}

/// One ray of a test: eye at the origin of eye space, through the point `through` on the proxy, at a
/// sphere of centre `center` and radius `radius`, all in f64.
#[derive(Debug, Clone, Copy)]
pub struct RayCase {
    /// Point on the proxy that the ray passes through (the fragment's eye-space position F).
    pub through: DVec3,
    /// Sphere centre C in eye space.
    pub center: DVec3,
    /// Sphere radius r.
    pub radius: f64,
}

impl RayCase {
    /// Exact answer: squared distance l² from the centre to the ray's line, and whether it hits.
    pub fn reference(&self) -> (f64, Option<f64>) {
        let d = self.through.normalize();
        let b = self.center.dot(d);
        let l2 = (self.center - d * b).length_squared();
        let r2 = self.radius * self.radius;
        if l2 > r2 {
            return (l2, None);
        }
        // distance along the ray from the eye to the near hit
        let t = b - (r2 - l2).sqrt();
        (l2, Some(t))
    }

    /// Whether f64 itself cannot tell hit from miss: |r² − l²| < 1e-6 r².
    pub fn ambiguous(&self) -> bool {
        let (l2, _) = self.reference();
        let r2 = self.radius * self.radius;
        (r2 - l2).abs() < 1e-6 * r2
    }

    /// The near hit computed in f32 with `form`: distance from the eye along the unit ray, or `None`
    /// for a miss. Inputs are rounded to f32 the way the GPU receives them.
    pub fn hit_f32(&self, form: RootForm) -> Option<f32> {
        let f = self.through.as_vec3();
        let c = self.center.as_vec3();
        let r = self.radius as f32;
        match form {
            RootForm::EyeOrigin => {
                // v·v t² + 2 v·(E − C) t + (E − C)·(E − C) − r² = 0, E = 0, v = F
                let v = f;
                let ec = -c;
                let a = v.dot(v);
                let b = v.dot(ec);
                let k = ec.dot(ec) - r * r;
                let disc = b * b - a * k;
                if disc < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                Some(t * v.length())
            }
            RootForm::ProxyStart => {
                // the same with A = F: v·v t² + 2 v·(F − C) t + |F − C|² − r² = 0
                let v = f;
                let fc = f - c;
                let a = v.dot(v);
                let b = v.dot(fc);
                let k = fc.dot(fc) - r * r;
                let disc = b * b - a * k;
                if disc < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                Some((1.0 + t) * v.length())
            }
            RootForm::Stable => {
                // o = F − C arrives exact to f32 (the vertex shader forms it from small terms)
                let o: Vec3 = (self.through - self.center).as_vec3();
                let d = f.normalize();
                let b = o.dot(d);
                let q_perp = o - d * b;
                let delta = r * r - q_perp.dot(q_perp);
                if delta < 0.0 {
                    return None;
                }
                let c2 = o.dot(o) - r * r;
                let s = if b >= 0.0 { 1.0 } else { -1.0 };
                let q = -(b + s * delta.sqrt());
                let t = (c2 / q).min(q);
                Some(f.length() + t)
            }
        }
    }
}

/// The point where the ray from the eye through the pixel-plane direction `dir` meets the
/// tangent-plane proxy of the sphere (centre `c`, radius `r`): the plane ⟂ n = c/|c| through c − r n.
pub fn tangent_plane_point(dir: DVec3, c: DVec3, r: f64) -> DVec3 {
    let d = c.length();
    let n = c / d;
    let plane = d - r; // distance of the plane from the eye along n
    dir * (plane / dir.dot(n))
}

/// Tally of a ray grid: how many rays the f64 reference says hit, and how many `form` got wrong
/// outside the ambiguous band.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GridTally {
    /// Rays the reference says hit.
    pub hits: usize,
    /// Rays outside the ambiguous band that the f32 form classified differently.
    pub misclassified: usize,
    /// Largest |t_f32 − t_f64| over rays both call a hit, Å.
    pub max_depth_error: f64,
    /// Rays that gave NaN or infinity.
    pub non_finite: usize,
}

/// Cast an `n`×`n` grid of rays over the square that bounds the sphere's silhouette, with the sphere
/// `distance` away at `field_angle_deg` off the view axis, radius `radius`; compare `form` in f32 to f64.
pub fn grid_tally(form: RootForm, distance: f64, radius: f64, field_angle_deg: f64, n: usize) -> GridTally {
    let angle = field_angle_deg.to_radians();
    let center = DVec3::new(distance * angle.sin(), 0.0, -distance * angle.cos());
    let axis = center.normalize();
    let u = DVec3::Y.cross(axis).normalize();
    let v = axis.cross(u);
    // half-angle of the silhouette cone; sample a little past it
    let half = (radius / distance).asin() * 1.1;
    let mut tally = GridTally::default();
    for i in 0..n {
        for j in 0..n {
            let a = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            let b = (j as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            let dir = (axis + u * (a * half.tan()) + v * (b * half.tan())).normalize();
            let through = tangent_plane_point(dir, center, radius);
            let case = RayCase { through, center, radius };
            let (_, reference) = case.reference();
            let got = case.hit_f32(form);
            if reference.is_some() {
                tally.hits += 1;
            }
            if got.is_some_and(|t| !t.is_finite()) {
                tally.non_finite += 1;
            }
            if case.ambiguous() {
                continue;
            }
            match (reference, got) {
                (Some(t64), Some(t32)) => {
                    tally.max_depth_error = tally.max_depth_error.max((f64::from(t32) - t64).abs());
                }
                (None, None) => {}
                _ => tally.misclassified += 1,
            }
        }
    }
    tally
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_forms_agree_with_f64_on_a_near_sphere() {
        for form in RootForm::ALL {
            let t = grid_tally(form, 10.0, 1.0, 0.0, 64);
            assert!(t.hits > 2000, "{form:?}: {t:?}");
            assert_eq!(t.misclassified, 0, "{form:?}: {t:?}");
            assert!(t.max_depth_error < 1e-4, "{form:?}: {t:?}");
        }
    }

    #[test]
    fn tangent_plane_point_lies_on_the_plane() {
        let c = DVec3::new(3.0, -4.0, -50.0);
        let p = tangent_plane_point(DVec3::new(0.1, -0.05, -1.0).normalize(), c, 2.0);
        let n = c.normalize();
        assert!((p.dot(n) - (c.length() - 2.0)).abs() < 1e-9);
    }
}
