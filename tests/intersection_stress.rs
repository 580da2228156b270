//! Numerical stress test of the ray–sphere forms: f32 emulation against f64 over ray grids, sphere
//! distance D/r from 10 to 10⁵, several field angles. The `best` form must misclassify no ray outside
//! the f64-ambiguous band; the textbook quadratic from the eye is the control that must fail from
//! D/r = 10³ (DESIGN.md §2 measured 7.7 % there).

use atomcast::intersect::{RootForm, grid_tally};

const RADIUS: f64 = 1.5;
const RATIOS: [f64; 5] = [10.0, 1e2, 1e3, 1e4, 1e5];
const ANGLES: [f64; 4] = [0.0, 10.0, 25.0, 50.0];
const GRID: usize = 192;

#[test]
fn stable_form_misclassifies_nothing_at_any_distance_or_angle() {
    for ratio in RATIOS {
        for angle in ANGLES {
            let t = grid_tally(RootForm::Stable, ratio * RADIUS, RADIUS, angle, GRID);
            assert!(t.hits > GRID * GRID / 2, "grid should mostly hit: {t:?}");
            assert_eq!(t.misclassified, 0, "D/r = {ratio}, angle {angle}°: {t:?}");
            assert_eq!(t.non_finite, 0, "D/r = {ratio}, angle {angle}°: {t:?}");
            // depth is exact to a few f32 steps of the distance itself
            let step = (ratio * RADIUS) as f32;
            let ulp = f64::from(f32::from_bits(step.to_bits() + 1) - step);
            assert!(
                t.max_depth_error <= 8.0 * ulp + 1e-5,
                "D/r = {ratio}: depth error {} > {}",
                t.max_depth_error,
                8.0 * ulp
            );
        }
    }
}

#[test]
fn eye_origin_quadratic_fails_from_a_thousand_radii() {
    // The control: the same grids, the textbook form. Near spheres are fine …
    let near = grid_tally(RootForm::EyeOrigin, 10.0 * RADIUS, RADIUS, 0.0, GRID);
    assert_eq!(near.misclassified, 0, "{near:?}");
    // … and from D/r = 10³ a sizeable share of the hit rays is wrong, growing with distance.
    let mut last = 0.0;
    for ratio in [1e3, 1e4, 1e5] {
        let t = grid_tally(RootForm::EyeOrigin, ratio * RADIUS, RADIUS, 0.0, GRID);
        let rate = t.misclassified as f64 / t.hits as f64;
        assert!(rate > 0.01, "D/r = {ratio}: only {:.3} % misclassified: {t:?}", rate * 100.0);
        assert!(rate >= last, "error grows with distance");
        last = rate;
    }
}

#[test]
fn proxy_start_quadratic_degrades_only_linearly() {
    // The tutorial's A = F trick: exact up to D/r = 10², wrong at the edges by 10⁵.
    let t = grid_tally(RootForm::ProxyStart, 1e2 * RADIUS, RADIUS, 25.0, GRID);
    assert_eq!(t.misclassified, 0, "{t:?}");
    let far = grid_tally(RootForm::ProxyStart, 1e5 * RADIUS, RADIUS, 25.0, GRID);
    let eye = grid_tally(RootForm::EyeOrigin, 1e5 * RADIUS, RADIUS, 25.0, GRID);
    assert!(far.misclassified > 0, "{far:?}");
    assert!(far.misclassified < eye.misclassified, "{far:?} vs {eye:?}");
}
