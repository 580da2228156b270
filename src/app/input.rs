//! Mouse navigation and picking, as pure functions of the camera and the current frame: orbit, pan and
//! zoom amounts from pointer motion, the point of a picked atom under a pixel (the atom itself is
//! the one the image's picking ids name there), and double-click detection. No GL and no window in
//! here, so all of it is unit-testable.

use std::time::{Duration, Instant};

use glam::DVec3;

use crate::camera::Camera;

/// Radians of orbit per pixel dragged.
pub const ORBIT_PER_PIXEL: f64 = 0.008;

/// Zoom factor per wheel line (distance × this per notch toward the scene).
pub const ZOOM_PER_LINE: f64 = 0.85;

/// Longest gap between the clicks of a double-click.
pub const DOUBLE_CLICK_TIME: Duration = Duration::from_millis(400);

/// Farthest, in pixels, the second click of a double-click may land from the first.
pub const DOUBLE_CLICK_SLOP: f64 = 5.0;

/// Turn the scene about the target for a drag of (dx, dy) pixels, as if held under the pointer (as
/// VMD and PyMOL turn it): a drag to the right brings the near side of the scene to the right, a
/// drag down brings it down. The eye orbits the other way.
pub fn orbit_drag(camera: &mut Camera, dx: f64, dy: f64) {
    camera.orbit(dx * ORBIT_PER_PIXEL, dy * ORBIT_PER_PIXEL);
}

/// Slide the camera for a drag of (dx, dy) pixels in a viewport `height` pixels tall, so that the
/// point at the target's depth stays under the cursor.
pub fn pan_drag(camera: &mut Camera, dx: f64, dy: f64, height: u32) {
    let angstrom_per_pixel = match camera.projection {
        crate::camera::Projection::Perspective { .. } => {
            2.0 * camera.distance() * camera.tan_half_fov_y() / f64::from(height.max(1))
        }
        crate::camera::Projection::Orthographic { height: h } => h / f64::from(height.max(1)),
    };
    camera.pan(-dx * angstrom_per_pixel, dy * angstrom_per_pixel);
}

/// Distance (Å) from the point under the cursor below which a perspective wheel notch stops
/// shrinking its step with the distance: within about an atom of a surface the view is that atom.
pub const ZOOM_NEAREST: f64 = 4.0;

/// Zoom by `lines` wheel notches (positive: closer) toward `toward` (a picked point, or the target):
/// the eye's distance to it is scaled by [`ZOOM_PER_LINE`] a notch. In perspective, within
/// [`ZOOM_NEAREST`] of it a notch moves eye and target together along the line of sight by the
/// step a notch takes at that distance (0.6 Å), so that the wheel flies through the surface into
/// what lies behind it, as VMD's scale and OVITO's dolly pass the near plane into a system: each
/// notch had taken 15 % of a distance that only shrank, and never reached the atom under the
/// cursor.
pub fn wheel_zoom(camera: &mut Camera, lines: f64, toward: DVec3) {
    let lines = lines.clamp(-10.0, 10.0);
    let perspective = matches!(camera.projection, crate::camera::Projection::Perspective { .. });
    let distance = (camera.eye - toward).length();
    if !perspective || distance >= ZOOM_NEAREST {
        camera.zoom_toward(toward, ZOOM_PER_LINE.powf(lines));
        return;
    }
    let step = ZOOM_NEAREST * (1.0 - ZOOM_PER_LINE) * lines.abs();
    if lines > 0.0 {
        let sight = camera.forward();
        camera.eye += sight * step;
        camera.target += sight * step;
    } else if distance > 0.0 {
        // back away from the point by at least the step, so that a distance the forward steps
        // left grows again: the eye moves, and the target with it (scaled about the point, a
        // target 4 Å off went 10⁸ Å away from an eye 10⁻⁸ Å from it), but for the target itself
        // (nothing under the cursor), which stays, so that the eye leaves it
        let farther = (distance * ZOOM_PER_LINE.powf(lines)).max(distance + step);
        let moved = (camera.eye - toward) / distance * (farther - distance);
        camera.eye += moved;
        if camera.target != toward {
            camera.target += moved;
        }
    } else {
        camera.eye -= camera.forward() * step;
    }
}

/// Where the ray through pixel (x, y) of a `width`×`height` viewport meets the sphere of `radius`
/// about `centre` (the point the eye sees), or `centre` where it misses it: an atom picked where its
/// version draws it, which need not be its sphere (v1's cube reaches past a small one).
pub fn point_on_atom(camera: &Camera, centre: [f32; 3], radius: f32, pixel: (u32, u32), viewport: (u32, u32)) -> DVec3 {
    let (w, h) = viewport;
    let c = DVec3::from_array(centre.map(f64::from));
    if w == 0 || h == 0 {
        return c;
    }
    let (origin, dir) = camera.pixel_ray(pixel.0.min(w - 1), pixel.1.min(h - 1), w, h);
    // orthographic: the view shows the atom on either side of the eye's plane (its near plane lies
    // in front of every atom), so the ray starts in front of it
    let origin = match camera.projection {
        crate::camera::Projection::Orthographic { .. } => {
            origin + dir * ((c - origin).dot(dir) - 2.0 * f64::from(radius) - 1.0).min(0.0)
        }
        crate::camera::Projection::Perspective { .. } => origin,
    };
    ray_hit(origin, dir, c, f64::from(radius)).map_or(c, |t| origin + dir * t)
}

/// The distance along the ray (`origin`, unit `dir`) to the sphere it enters first in front of the
/// eye (its far side from inside it), if it meets it.
fn ray_hit(origin: DVec3, dir: DVec3, centre: DVec3, radius: f64) -> Option<f64> {
    let oc = origin - centre;
    let b = oc.dot(dir);
    let q = oc - dir * b;
    let disc = radius * radius - q.length_squared();
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    // nearest root in front of the eye: −b − s, or −b + s from inside the sphere
    let t = if -b - s > 0.0 { -b - s } else { -b + s };
    (t > 0.0).then_some(t)
}

/// Recognises a double-click from a stream of clicks.
#[derive(Debug, Clone, Default)]
pub struct DoubleClick {
    last: Option<(Instant, (f64, f64))>,
}

impl DoubleClick {
    /// Record a click at `at` (pixels) and time `now`; true when it completes a double-click.
    pub fn click(&mut self, now: Instant, at: (f64, f64)) -> bool {
        let hit = self.last.is_some_and(|(t, p)| {
            now.duration_since(t) <= DOUBLE_CLICK_TIME
                && ((p.0 - at.0).powi(2) + (p.1 - at.1).powi(2)).sqrt() <= DOUBLE_CLICK_SLOP
        });
        self.last = if hit { None } else { Some((now, at)) };
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection::Orthographic;

    fn scene() -> (Camera, Vec<[f32; 3]>) {
        let positions = vec![[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.0, -5.0]];
        let cam = Camera::fit(DVec3::new(-1.0, -1.0, -6.0), DVec3::new(6.0, 1.0, 1.0), 1.2, 1.0);
        (cam, positions)
    }

    #[test]
    fn a_picked_atom_is_seen_at_its_sphere_or_at_its_centre() {
        let (mut cam, pos) = scene();
        cam.target = DVec3::ZERO;
        cam.eye = DVec3::new(0.0, 0.0, 30.0);
        // the centre ray meets atom 0's sphere at its front, and atom 2's (z = −5) at its own
        let p = point_on_atom(&cam, pos[0], 1.2, (50, 50), (101, 101));
        assert!((p - DVec3::new(0.0, 0.0, 1.2)).length() < 1e-2, "front of atom 0, got {p}");
        let p = point_on_atom(&cam, pos[2], 1.2, (50, 50), (101, 101));
        assert!((p - DVec3::new(0.0, 0.0, -3.8)).length() < 1e-2, "front of atom 2, got {p}");
        // a corner ray misses the sphere (a cube of v1 can reach past a small one): its centre
        assert_eq!(point_on_atom(&cam, pos[0], 1.2, (0, 0), (101, 101)), DVec3::ZERO);
        // from behind, the side of atom 2 that faces the eye
        cam.eye = DVec3::new(0.0, 0.0, -30.0);
        let p = point_on_atom(&cam, pos[2], 1.2, (50, 50), (101, 101));
        assert!((p - DVec3::new(0.0, 0.0, -6.2)).length() < 1e-2, "back of atom 2, got {p}");
        // from inside the sphere, its far side
        cam.eye = DVec3::new(0.0, 0.0, 0.5);
        cam.target = DVec3::new(0.0, 0.0, -1.0);
        let p = point_on_atom(&cam, pos[0], 1.2, (50, 50), (101, 101));
        assert!((p - DVec3::new(0.0, 0.0, -1.2)).length() < 1e-2, "far side from inside, got {p}");
        // orthographic, the eye's plane inside or past the atom (a zoom moves it there): the side
        // of the atom the view shows, which the renderer draws, not its centre
        for z in [0.5, -0.5, -20.0] {
            cam.eye = DVec3::new(0.0, 0.0, z);
            cam.target = DVec3::new(0.0, 0.0, z - 1.0);
            cam.projection = Orthographic { height: 10.0 };
            let p = point_on_atom(&cam, pos[0], 1.2, (50, 50), (101, 101));
            assert!((p - DVec3::new(0.0, 0.0, 1.2)).length() < 1e-2, "ortho from z = {z}: got {p}");
        }
    }

    /// The scene's camera, in perspective or orthographic.
    fn camera(ortho: bool) -> Camera {
        let (cam, _) = scene();
        if ortho { cam.toggled_projection() } else { cam }
    }

    #[test]
    fn pan_keeps_the_view_and_the_point_at_the_targets_depth_under_the_cursor() {
        let (w, h) = (800, 600);
        for ortho in [false, true] {
            let mut cam = camera(ortho);
            let (f0, d0, target) = (cam.forward(), cam.distance(), cam.target);
            let [x0, y0] = cam.project(target, w, h).unwrap();
            assert!((x0 - 400.0).abs() < 1e-9 && (y0 - 300.0).abs() < 1e-9, "the target is at the centre");
            // the pointer moved 30 px right and 12 px up
            pan_drag(&mut cam, 30.0, -12.0, h);
            assert!((cam.forward() - f0).length() < 1e-12);
            assert!((cam.distance() - d0).abs() < 1e-9);
            let [x, y] = cam.project(target, w, h).unwrap();
            assert!(
                (x - 430.0).abs() < 1e-6 && (y - 288.0).abs() < 1e-6,
                "ortho {ortho}: the old target at ({x}, {y})"
            );
        }
    }

    #[test]
    fn wheel_zoom_keeps_the_point_under_the_cursor_and_scales_its_distance() {
        let (w, h) = (800, 600);
        for ortho in [false, true] {
            let mut cam = camera(ortho);
            // a point off the axis of view, as a picked atom is
            let toward = cam.target + DVec3::new(2.5, -1.5, 0.5);
            let before = cam.project(toward, w, h).unwrap();
            let (d0, target0) = ((cam.eye - toward).length(), cam.target);
            wheel_zoom(&mut cam, 1.0, toward);
            let after = cam.project(toward, w, h).unwrap();
            assert!(
                (after[0] - before[0]).abs() < 1e-6 && (after[1] - before[1]).abs() < 1e-6,
                "{before:?} → {after:?}"
            );
            assert!(((cam.eye - toward).length() - d0 * ZOOM_PER_LINE).abs() < 1e-9);
            assert!((cam.target - target0).length() > 0.1, "the target moves toward the point too");
            if let (Orthographic { height }, Orthographic { height: h0 }) = (cam.projection, camera(true).projection) {
                assert!((height - h0 * ZOOM_PER_LINE).abs() < 1e-9, "the orthographic view narrows");
            }
            wheel_zoom(&mut cam, -1.0, toward);
            assert!(((cam.eye - toward).length() - d0).abs() < 1e-9);
            assert!((cam.target - target0).length() < 1e-9);
        }
    }

    /// Within [`ZOOM_NEAREST`] of the point under the cursor, a notch moves the eye by the step it
    /// takes there along the line of sight, on through the point: the wheel flies into a dense
    /// box, where each notch used to take 15 % of a distance that only shrank. Notches back take
    /// the eye out again.
    #[test]
    fn wheel_zoom_passes_through_a_surface_close_under_the_cursor() {
        let mut cam = camera(false);
        // the surface the cursor is on: straight ahead, at the target
        let surface = cam.target;
        let (start, d0) = (cam.eye, cam.distance());
        let ahead = |cam: &Camera| (surface - cam.eye).dot(cam.forward());
        let mut notches = 0;
        while ahead(&cam) > 0.0 {
            wheel_zoom(&mut cam, 1.0, surface);
            notches += 1;
            assert!(notches < 60, "{notches} notches and the eye has not passed the surface: {} Å", ahead(&cam));
        }
        let step = ZOOM_NEAREST * (1.0 - ZOOM_PER_LINE);
        assert!(ahead(&cam) > -step - 1e-9, "one step past it: {} Å", ahead(&cam));
        assert!((cam.forward() - (surface - start).normalize()).length() < 1e-12, "the view stays");
        // back out: past ZOOM_NEAREST the scaled zoom takes the eye back out, in about as many
        // notches (a notch at either side of ZOOM_NEAREST is one kind or the other)
        let mut back = 0;
        while (cam.eye - surface).length() < d0 - 1e-6 {
            wheel_zoom(&mut cam, -1.0, surface);
            back += 1;
            assert!(back <= notches + 2, "{back} notches back, {notches} in");
        }
        // nothing under the cursor: the point is the target, which the forward steps carry along,
        // so that the eye stays as close to it; backing out takes it away again
        let mut cam = camera(false);
        for _ in 0..40 {
            let target = cam.target;
            wheel_zoom(&mut cam, 1.0, target);
        }
        let close = cam.distance();
        assert!(close < ZOOM_NEAREST, "{close}");
        for _ in 0..3 {
            let target = cam.target;
            wheel_zoom(&mut cam, -1.0, target);
        }
        assert!(cam.distance() > close + 1.5, "backing out from the target: {} Å, from {close}", cam.distance());
        // backing out from a point the eye all but touches (an atom it dollied onto) moves the
        // eye and target by a step, not the target 10⁸ Å away
        let mut cam = camera(false);
        let (eye, target) = (cam.eye, cam.target);
        let touched = eye + (target - eye).normalize() * 1e-8;
        wheel_zoom(&mut cam, -1.0, touched);
        assert!((cam.eye - eye).length() < 1.0 && (cam.target - target).length() < 1.0, "{cam:?}");
    }

    #[test]
    fn orbit_drag_turns_the_scene_with_the_pointer_about_the_target() {
        let (w, h) = (800, 600);
        for (dx, dy) in [(50.0, 0.0), (0.0, 40.0), (-25.0, -30.0)] {
            let (mut cam, _) = scene();
            let (target, offset0) = (cam.target, cam.eye - cam.target);
            // a point between the target and the eye: it moves on screen as the near side of the
            // scene does
            let near = target + offset0 * 0.5;
            orbit_drag(&mut cam, dx, dy);
            assert!((cam.target - target).length() < 1e-12, "the target stays");
            let offset = cam.eye - cam.target;
            assert!((offset.length() - offset0.length()).abs() < 1e-9, "the distance stays");
            // a turn about the up axis and one about the right axis, each of ORBIT_PER_PIXEL a pixel:
            // the line of sight ends cos(yaw)·cos(pitch) of the way along the old one
            let cos = offset.normalize().dot(offset0.normalize());
            let expected = (dx * ORBIT_PER_PIXEL).cos() * (dy * ORBIT_PER_PIXEL).cos();
            assert!((cos - expected).abs() < 1e-12, "({dx}, {dy}) px: cos {cos}, expected {expected}");
            let [x, y] = cam.project(near, w, h).unwrap();
            assert!((x - 400.0) * dx >= 0.0 && (x - 400.0).abs() > 1.0 || dx == 0.0, "({dx}, {dy}): x {x}");
            assert!((y - 300.0) * dy >= 0.0 && (y - 300.0).abs() > 1.0 || dy == 0.0, "({dx}, {dy}): y {y}");
            assert!(dx != 0.0 || (x - 400.0).abs() < 1e-6, "a vertical drag does not move it sideways: x {x}");
            assert!(dy != 0.0 || (y - 300.0).abs() < 1e-6, "a sideways drag does not tilt: y {y}");
        }
    }

    #[test]
    fn double_click_needs_two_close_quick_clicks() {
        let t0 = Instant::now();
        let mut dc = DoubleClick::default();
        assert!(!dc.click(t0, (10.0, 10.0)));
        assert!(dc.click(t0 + Duration::from_millis(200), (11.0, 10.0)));
        assert!(!dc.click(t0 + Duration::from_millis(300), (11.0, 10.0)), "a third click starts over");
        assert!(!dc.click(t0 + Duration::from_millis(1000), (11.0, 10.0)), "too slow");
        assert!(!dc.click(t0 + Duration::from_millis(1100), (40.0, 10.0)), "too far");
    }
}
