//! The camera, in f64: the fitted default view of DESIGN.md §3, view and projection maths, and the ray
//! through a pixel centre. No GL in here: the renderer, the viewer and the f64 reference ray caster all
//! use this one definition, so an image is reproducible from its camera alone.

use glam::{DMat4, DVec3};

/// How the scene is projected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Perspective with a vertical field of view in degrees.
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_deg: f64,
    },
    /// Orthographic with a visible height in Å.
    Orthographic {
        /// Height of the visible area at any depth, Å.
        height: f64,
    },
}

/// A look-at camera with positions in f64 Å.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Position of the eye.
    pub eye: DVec3,
    /// Point looked at (and orbited around).
    pub target: DVec3,
    /// Approximate up direction; made orthogonal to the view direction.
    pub up: DVec3,
    /// Perspective or orthographic.
    pub projection: Projection,
}

/// Default vertical field of view, degrees.
pub const DEFAULT_FOV_Y_DEG: f64 = 45.0;

/// `v` scaled so that its largest component is ±1 (its direction, at a length from 1 to √3, so that
/// neither a tiny nor a huge vector underflows or overflows in the products of the basis); `v` itself
/// where it has no direction (zero, or not finite).
fn scaled_direction(v: DVec3) -> DVec3 {
    let largest = v.abs().max_element();
    if largest > 0.0 && largest.is_finite() { v / largest } else { v }
}

/// The least gap, Å, between a fitted eye and the sphere it frames: ten times the near plane of
/// `best` (10⁻³ Å ahead of the eye). Framed from R / sin(φ/2), a sphere of 10⁻⁴ Å (or one at a
/// field of 179°, 4·10⁻⁵ of its radius away) lay within the near plane and was cut away, the
/// image blank.
pub const FIT_CLEARANCE: f64 = 0.01;

impl Camera {
    /// The fitted view of DESIGN.md §3: target at the centre of the bounding box `lo..hi`, eye on +Z,
    /// up +Y, vertical field 45°, distance R / sin(φ/2) with R half the box diagonal plus the largest
    /// atom radius (1 Å where that is 0) and φ the smaller of the vertical and horizontal fields, but
    /// never nearer the sphere than [`FIT_CLEARANCE`].
    pub fn fit(lo: DVec3, hi: DVec3, max_radius: f64, aspect: f64) -> Camera {
        Self::fit_with_fov(lo, hi, max_radius, aspect, DEFAULT_FOV_Y_DEG)
    }

    /// [`Camera::fit`] with another vertical field of view.
    pub fn fit_with_fov(lo: DVec3, hi: DVec3, max_radius: f64, aspect: f64, fov_y_deg: f64) -> Camera {
        let target = (lo + hi) * 0.5;
        let radius = (hi - lo).length() * 0.5 + max_radius;
        // what has no size (no atom, or one of radius 0: a virtual site's van der Waals one) is
        // framed as a sphere of 1 Å, not from the point itself
        let radius = if radius > 0.0 { radius } else { 1.0 };
        let fov_y = fov_y_deg.to_radians();
        let fov_x = 2.0 * ((fov_y * 0.5).tan() * aspect).atan();
        let phi = fov_y.min(fov_x);
        let distance = (radius / (phi * 0.5).sin()).max(radius + FIT_CLEARANCE);
        Camera {
            eye: target + DVec3::new(0.0, 0.0, distance),
            target,
            up: DVec3::Y,
            projection: Projection::Perspective { fov_y_deg },
        }
    }

    /// Unit vector from the eye toward the target.
    pub fn forward(&self) -> DVec3 {
        (self.target - self.eye).normalize()
    }

    /// Orthonormal (right, up, back) basis of the eye; `back` points from the target to the eye.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let back = -self.forward();
        // only the up vector's direction counts: at any length (1e-13 was taken as none here)
        let mut right = scaled_direction(self.up).cross(back);
        if right.length_squared() < 1e-24 {
            // up parallel to the view direction: pick any perpendicular
            right = back.any_orthonormal_vector();
        }
        let right = right.normalize();
        let up = back.cross(right);
        (right, up, back)
    }

    /// World → eye transform (right-handed, looking along −Z).
    pub fn view_matrix(&self) -> DMat4 {
        let (r, u, b) = self.basis();
        DMat4::from_cols(
            glam::DVec4::new(r.x, u.x, b.x, 0.0),
            glam::DVec4::new(r.y, u.y, b.y, 0.0),
            glam::DVec4::new(r.z, u.z, b.z, 0.0),
            glam::DVec4::new(-r.dot(self.eye), -u.dot(self.eye), -b.dot(self.eye), 1.0),
        )
    }

    /// The rotation part of [`Camera::view_matrix`] only: world directions → eye directions. Positions
    /// relative to the eye (p − eye, computed in f64) go through this to reach eye space exactly.
    pub fn view_rotation(&self) -> DMat4 {
        let mut m = self.view_matrix();
        m.w_axis = glam::DVec4::W;
        m
    }

    /// Half the visible height at unit distance (perspective: tan(fov_y/2)).
    pub fn tan_half_fov_y(&self) -> f64 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => (fov_y_deg.to_radians() * 0.5).tan(),
            Projection::Orthographic { .. } => 0.0,
        }
    }

    /// OpenGL projection matrix (eye → clip, depth −1..1) with the given near and far planes.
    pub fn projection_matrix(&self, aspect: f64, near: f64, far: f64) -> DMat4 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                DMat4::perspective_rh_gl(fov_y_deg.to_radians(), aspect, near, far)
            }
            Projection::Orthographic { height } => {
                let h = height * 0.5;
                let w = h * aspect;
                DMat4::orthographic_rh_gl(-w, w, -h, h, near, far)
            }
        }
    }

    /// The ray through the centre of pixel (x, y) of a `width`×`height` image, row 0 at the top:
    /// (origin, unit direction) in world space.
    pub fn pixel_ray(&self, x: u32, y: u32, width: u32, height: u32) -> (DVec3, DVec3) {
        let (r, u, b) = self.basis();
        let aspect = f64::from(width) / f64::from(height);
        // normalised device coordinates of the pixel centre, y up
        let ndc_x = (f64::from(x) + 0.5) / f64::from(width) * 2.0 - 1.0;
        let ndc_y = 1.0 - (f64::from(y) + 0.5) / f64::from(height) * 2.0;
        match self.projection {
            Projection::Perspective { .. } => {
                let t = self.tan_half_fov_y();
                let dir = (r * (ndc_x * t * aspect) + u * (ndc_y * t) - b).normalize();
                (self.eye, dir)
            }
            Projection::Orthographic { height } => {
                let h = height * 0.5;
                let origin = self.eye + r * (ndc_x * h * aspect) + u * (ndc_y * h);
                (origin, -b)
            }
        }
    }

    /// Where world point `p` lands in a `width`×`height` image, in pixels from the top-left corner
    /// (the centre of pixel (x, y) is (x + 0.5, y + 0.5)): the inverse of [`Camera::pixel_ray`].
    /// `None` for a point at or behind the eye in a perspective view.
    pub fn project(&self, p: DVec3, width: u32, height: u32) -> Option<[f64; 2]> {
        let (r, u, b) = self.basis();
        let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
        let aspect = w / h;
        let d = p - self.eye;
        let (half_w, half_h) = match self.projection {
            Projection::Perspective { .. } => {
                let z = -d.dot(b);
                if z <= 0.0 {
                    return None;
                }
                let t = self.tan_half_fov_y();
                (z * t * aspect, z * t)
            }
            Projection::Orthographic { height } => (height * 0.5 * aspect, height * 0.5),
        };
        let (ndc_x, ndc_y) = (d.dot(r) / half_w, d.dot(u) / half_h);
        Some([(ndc_x + 1.0) * 0.5 * w, (1.0 - ndc_y) * 0.5 * h])
    }

    /// The same view in the other projection, showing at the target's depth what this one shows
    /// there: perspective → orthographic of height 2·distance·tan(fov/2); orthographic → perspective
    /// of [`DEFAULT_FOV_Y_DEG`], the eye moved along the view axis to the distance that shows the
    /// height at the target.
    pub fn toggled_projection(&self) -> Camera {
        self.toggled_projection_with(DEFAULT_FOV_Y_DEG)
    }

    /// [`Camera::toggled_projection`], back to a perspective of `fov_y_deg` degrees (the viewer's
    /// `--fov`) from an orthographic view.
    pub fn toggled_projection_with(&self, fov_y_deg: f64) -> Camera {
        match self.projection {
            Projection::Perspective { .. } => Camera {
                projection: Projection::Orthographic { height: 2.0 * self.distance() * self.tan_half_fov_y() },
                ..*self
            },
            Projection::Orthographic { height } => {
                let distance = height * 0.5 / (fov_y_deg.to_radians() * 0.5).tan();
                let back = (self.eye - self.target).normalize_or(DVec3::Z);
                Camera {
                    eye: self.target + back * distance,
                    projection: Projection::Perspective { fov_y_deg },
                    ..*self
                }
            }
        }
    }

    /// Whether the projection is orthographic.
    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }

    /// Distance from the eye to the target.
    pub fn distance(&self) -> f64 {
        (self.target - self.eye).length()
    }

    /// Turn the eye around the target: `yaw` about the camera's up axis, `pitch` about its right axis
    /// (radians). The up vector turns with the eye, so the camera never flips at the poles.
    pub fn orbit(&mut self, yaw: f64, pitch: f64) {
        let (r, u, _) = self.basis();
        let rot = glam::DQuat::from_axis_angle(u, -yaw) * glam::DQuat::from_axis_angle(r, -pitch);
        let offset = self.eye - self.target;
        self.eye = self.target + rot * offset;
        self.up = rot * u;
    }

    /// Move the eye toward (`factor` < 1) or away from (`factor` > 1) the point `toward`, keeping the
    /// view direction; with `toward` the target this is a plain dolly zoom.
    pub fn zoom_toward(&mut self, toward: DVec3, factor: f64) {
        let factor = factor.max(1e-6);
        self.eye = toward + (self.eye - toward) * factor;
        self.target = toward + (self.target - toward) * factor;
        if let Projection::Orthographic { height } = &mut self.projection {
            *height *= factor;
        }
    }

    /// Slide eye and target together by `dx` right and `dy` up (Å).
    pub fn pan(&mut self, dx: f64, dy: f64) {
        let (r, u, _) = self.basis();
        let d = r * dx + u * dy;
        self.eye += d;
        self.target += d;
    }
}

/// A view given on the command line (`--eye`, `--target`, `--up`, `--fov`), each part in place
/// of the fitted view's: the options of `atomcast render` and `atomcast view`, and what the
/// viewer's image (I) prints.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ViewChoice {
    /// Eye position, Å.
    pub eye: Option<DVec3>,
    /// Point looked at, Å: the fitted eye keeps its offset from it unless `eye` is given too.
    pub target: Option<DVec3>,
    /// Up direction.
    pub up: Option<DVec3>,
    /// Vertical field of view, degrees (perspective).
    pub fov: Option<f64>,
}

impl ViewChoice {
    /// `fitted` with the parts given here in place of its own: an error where the eye then sits on
    /// the point it looks at (no direction to look in), or looks along its up direction (no way is
    /// up).
    pub fn applied_to(&self, fitted: Camera) -> Result<Camera, String> {
        let mut camera = fitted;
        if let Some(t) = self.target {
            let offset = camera.eye - camera.target;
            camera.target = t;
            camera.eye = t + offset;
        }
        if let Some(e) = self.eye {
            camera.eye = e;
        }
        if let Some(u) = self.up {
            camera.up = u;
        }
        if let Some(f) = self.fov {
            camera.projection = Projection::Perspective { fov_y_deg: f };
        }
        if camera.eye.distance(camera.target) <= f64::EPSILON * camera.target.abs().max_element().max(1.0) {
            let t = camera.target;
            if self.eye.is_none() && self.target.is_none() {
                // the fitted eye, lost in the rounding of coordinates that far out
                return Err(format!(
                    "the atoms lie about {:.1e} Å from the origin, too far for 64-bit coordinates to put an eye apart \
                     from them: move them nearer",
                    t.abs().max_element()
                ));
            }
            if self.eye.is_none() {
                // the fitted eye's offset lost in the rounding of a target given that far out
                return Err(format!(
                    "--target lies about {:.1e} Å from the origin, too far for 64-bit coordinates to put the fitted \
                     eye apart from it: give --eye as well, or a target nearer",
                    t.abs().max_element()
                ));
            }
            return Err(format!(
                "the eye is the point it looks at ({:.3},{:.3},{:.3}): give --eye and --target apart",
                t.x, t.y, t.z
            ));
        }
        let sight = camera.target - camera.eye;
        if !sight.length().is_finite() {
            let (e, t) = (camera.eye, camera.target);
            return Err(format!(
                "the eye ({},{},{}) and the point it looks at ({},{},{}) lie too far apart to draw: give them nearer",
                e.x, e.y, e.z, t.x, t.y, t.z
            ));
        }
        let up = scaled_direction(camera.up);
        if up.length() == 0.0 {
            return Err("the up direction is 0,0,0: give --up a direction".to_string());
        }
        let along = up.cross(sight);
        if along.length() <= 1e-9 * up.length() * sight.length() || !along.is_finite() {
            let u = camera.up;
            return Err(format!(
                "the view looks along its up direction ({},{},{}): give --up across the line of sight",
                u.x, u.y, u.z
            ));
        }
        Ok(camera)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A system of no size (one atom of radius 0, or none) is framed as a sphere of 1 Å: the eye
    /// was put on the point it looks at, and the view refused as "too far for 64-bit coordinates".
    #[test]
    fn a_point_of_no_size_is_framed_as_one_of_an_angstrom() {
        let p = DVec3::new(3.0, -2.0, 5.0);
        let point = Camera::fit(p, p, 0.0, 1.5);
        let sized = Camera::fit(p, p, 1.0, 1.5);
        assert_eq!(point, sized);
        assert!(point.eye.distance(p) > 2.0, "{point:?}");
        assert!(ViewChoice::default().applied_to(point).is_ok());
    }

    #[test]
    fn atoms_too_far_out_to_fit_a_view_to_are_named_as_such() {
        // at 1e17 Å a double's step is 16 Å: the fitted eye, a few Å away, rounds onto its target
        let far = DVec3::new(1e17, 0.0, 0.0);
        let fitted = Camera::fit(far, far, 1.2, 1.5);
        let e = ViewChoice::default().applied_to(fitted).unwrap_err();
        assert!(e.contains("1.0e17 Å from the origin") && e.contains("move them nearer"), "{e}");
        // an eye given on its target is the user's to mend
        let on = ViewChoice { eye: Some(far), ..ViewChoice::default() };
        let e = on.applied_to(fitted).unwrap_err();
        assert!(e.contains("give --eye and --target apart"), "{e}");
        // a target given that far, the eye left to the fit: the target is named, not an eye never
        // given (it said "give --eye and --target apart")
        let near = Camera::fit(DVec3::ZERO, DVec3::ONE, 1.2, 1.5);
        let target = ViewChoice { target: Some(DVec3::new(1e20, 0.0, 0.0)), ..ViewChoice::default() };
        let e = target.applied_to(near).unwrap_err();
        assert!(e.contains("--target lies about 1.0e20 Å from the origin") && e.contains("give --eye as well"), "{e}");
        let near = Camera::fit(DVec3::ZERO, DVec3::ONE, 1.2, 1.5);
        assert!(ViewChoice::default().applied_to(near).is_ok());
    }

    #[test]
    fn fitted_camera_follows_design_formula() {
        let lo = DVec3::new(-1.0, -2.0, -3.0);
        let hi = DVec3::new(3.0, 2.0, 1.0);
        let cam = Camera::fit(lo, hi, 1.2, 4.0 / 3.0);
        assert_eq!(cam.target, DVec3::new(1.0, 0.0, -1.0));
        let r = (hi - lo).length() / 2.0 + 1.2;
        // wider than tall: φ is the vertical field
        let d = r / (22.5f64.to_radians()).sin();
        assert!((cam.eye - (cam.target + DVec3::new(0.0, 0.0, d))).length() < 1e-12);
        // taller than wide: φ is the horizontal field
        let tall = Camera::fit(lo, hi, 1.2, 0.5);
        let fov_x = 2.0 * ((22.5f64.to_radians()).tan() * 0.5).atan();
        assert!((tall.distance() - r / (fov_x / 2.0).sin()).abs() < 1e-9);
    }

    #[test]
    fn centre_pixel_ray_looks_at_target_and_rows_go_down() {
        let cam = Camera::fit(DVec3::ZERO, DVec3::ONE, 1.0, 1.0);
        let (o, d) = cam.pixel_ray(50, 50, 101, 101);
        assert_eq!(o, cam.eye);
        assert!((d - DVec3::NEG_Z).length() < 1e-12);
        let (_, top) = cam.pixel_ray(50, 0, 101, 101);
        assert!(top.y > 0.0, "row 0 is the top of the image");
    }

    /// A point along the ray through a pixel's centre projects back onto that centre, in both
    /// projections, turned and off-centre; a point behind the eye has no place.
    #[test]
    fn project_is_the_inverse_of_the_pixel_ray() {
        let mut cam = Camera::fit(DVec3::new(-3.0, 1.0, 7.0), DVec3::new(40.0, 30.0, 20.0), 1.5, 1.6);
        cam.orbit(0.9, -0.3);
        for c in [cam, cam.toggled_projection()] {
            for (x, y) in [(0, 0), (159, 0), (80, 50), (3, 99)] {
                let (o, d) = c.pixel_ray(x, y, 160, 100);
                let [px, py] = c.project(o + d * 37.5, 160, 100).unwrap();
                assert!((px - (f64::from(x) + 0.5)).abs() < 1e-9 && (py - (f64::from(y) + 0.5)).abs() < 1e-9);
            }
        }
        assert_eq!(cam.project(cam.eye - cam.forward(), 160, 100), None);
    }

    #[test]
    fn view_matrix_maps_eye_to_origin_and_target_to_minus_z() {
        let mut cam = Camera::fit(DVec3::ZERO, DVec3::splat(10.0), 1.0, 1.0);
        cam.orbit(0.7, -0.4);
        let v = cam.view_matrix();
        assert!(v.transform_point3(cam.eye).length() < 1e-9);
        let t = v.transform_point3(cam.target);
        assert!(t.x.abs() < 1e-9 && t.y.abs() < 1e-9 && (t.z + cam.distance()).abs() < 1e-9);
    }

    #[test]
    fn toggling_the_projection_keeps_the_view_at_the_target_and_comes_back() {
        let mut cam = Camera::fit(DVec3::ZERO, DVec3::splat(10.0), 1.0, 1.5);
        cam.orbit(0.4, 0.2);
        let ortho = cam.toggled_projection();
        let Projection::Orthographic { height } = ortho.projection else { panic!("orthographic") };
        // the visible height at the target's depth is the same in both
        assert!((height - 2.0 * cam.distance() * (22.5f64.to_radians()).tan()).abs() < 1e-9);
        assert_eq!((ortho.eye, ortho.target, ortho.up), (cam.eye, cam.target, cam.up));
        assert_eq!(cam.toggled_projection_with(12.5), ortho, "the angle is only for the way back");
        let back = ortho.toggled_projection();
        assert_eq!(back.projection, Projection::Perspective { fov_y_deg: DEFAULT_FOV_Y_DEG });
        // back to a narrower perspective (a `--fov 20` view): farther, the same height at the target
        let narrow = ortho.toggled_projection_with(20.0);
        assert_eq!(narrow.projection, Projection::Perspective { fov_y_deg: 20.0 });
        assert!((2.0 * narrow.distance() * narrow.tan_half_fov_y() - height).abs() < 1e-9);
        assert!((narrow.target - cam.target).length() < 1e-12 && narrow.forward().dot(cam.forward()) > 1.0 - 1e-12);
        assert!((back.eye - cam.eye).length() < 1e-9, "{} against {}", back.eye, cam.eye);
        // pixel rays through the corners meet the target plane at the same points
        for (x, y) in [(0, 0), (99, 0), (0, 66), (99, 66)] {
            let at_target = |c: &Camera| {
                let (o, d) = c.pixel_ray(x, y, 100, 67);
                let t = (c.target - o).dot(c.forward()) / d.dot(c.forward());
                o + d * t
            };
            assert!((at_target(&cam) - at_target(&ortho)).length() < 1e-9);
        }
    }

    #[test]
    fn orbit_over_the_pole_does_not_flip() {
        let mut cam = Camera::fit(DVec3::ZERO, DVec3::ONE, 1.0, 1.0);
        let d0 = cam.distance();
        for _ in 0..100 {
            cam.orbit(0.0, 0.05); // 5 rad in total: well past the pole
            let (_, u, b) = cam.basis();
            assert!(u.dot(b).abs() < 1e-9);
            assert!((cam.up.normalize() - u).length() < 1e-9, "up follows the orbit");
        }
        assert!((cam.distance() - d0).abs() < 1e-9);
    }
}
