//! A trajectory fitted onto a reference frame, as VMD's RMSD trajectory tool's *Align* and PyMOL's
//! `intra_fit` fit it (`gmx trjconv -fit rot+trans` the same, but weighing the atoms by mass): at
//! every frame the rotation and translation that bring the chosen atoms closest to where they were
//! at the reference frame (least squares, equal weights) move every atom, so that a protein stays put while its water flows past.
//! No GL in here.
//!
//! The rotation is Kabsch's, found in Horn's quaternion form (J. Opt. Soc. Am. A 4, 629, 1987):
//! from the covariance `M = Σ mᵢ rᵢᵀ` of the two centred point sets, the unit quaternion that
//! maximises `Σ rᵢ · R mᵢ` is the eigenvector of the largest eigenvalue of a symmetric 4 × 4 matrix
//! made of M's entries. That eigenvector comes from cyclic Jacobi rotations in f64, which converge
//! to the last bit on so small a matrix; there is no reflection to rule out, as an SVD must.

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

/// The chosen atoms at the reference frame, centred, and their centroid there.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    atoms: Vec<u32>,
    reference: Vec<DVec3>,
    centroid: DVec3,
}

/// What `--fit` asks for: the atoms fitted on, as a selection (its words, for the command that
/// draws an image again), the frame fitted onto, and the fit.
#[derive(Debug, Clone)]
pub struct FitTo {
    /// The atoms fitted on.
    pub atoms: crate::select::Selection,
    /// The frame they are fitted onto (0-based).
    pub frame: usize,
    /// Their positions at that frame, as shown.
    pub fit: Fit,
}

/// A rigid motion: `p ↦ rotation · (p − from) + to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The rotation (a proper one: determinant 1).
    pub rotation: DMat3,
    /// The moving atoms' centroid, which goes to `to`.
    pub from: DVec3,
    /// The reference atoms' centroid.
    pub to: DVec3,
}

impl Motion {
    /// `p` moved.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * (p - self.from) + self.to
    }

    /// The periodic cell of atoms this motion moved: its edge vectors turned by the rotation (a
    /// translation moves no vector). A selection that measures through the cell's images
    /// (`pbwithin`) takes this one, not the file's, which no longer lines up with the atoms.
    pub fn turned(&self, cell: crate::io::Cell) -> crate::io::Cell {
        cell.map(|v| {
            let t = self.rotation * DVec3::from(v.map(f64::from));
            [t.x as f32, t.y as f32, t.z as f32]
        })
    }
}

impl Fit {
    /// The fit onto `atoms` of `positions` (the reference frame as shown); `None` where fewer than
    /// three of those atoms have finite positions (no rotation is defined by fewer).
    pub fn new(positions: &[[f32; 3]], atoms: &[u32]) -> Option<Fit> {
        let atoms: Vec<u32> = atoms.iter().copied().filter(|&i| finite_at(positions, i).is_some()).collect();
        let points: Vec<DVec3> = atoms.iter().filter_map(|&i| finite_at(positions, i)).collect();
        if points.len() < 3 {
            return None;
        }
        let centroid = points.iter().sum::<DVec3>() / points.len() as f64;
        Some(Fit { atoms, reference: points.iter().map(|p| *p - centroid).collect(), centroid })
    }

    /// How many atoms of a frame must be read to fit it: up to the last atom fitted.
    pub fn atoms_read(&self) -> usize {
        self.atoms.last().map_or(0, |&a| a as usize + 1)
    }

    /// The motion that fits `positions` onto the reference; `None` where one of the atoms fitted
    /// has no finite position there (the frame is then left as it is).
    pub fn motion(&self, positions: &[[f32; 3]]) -> Option<Motion> {
        let moving: Vec<DVec3> = self.atoms.iter().map(|&i| finite_at(positions, i)).collect::<Option<_>>()?;
        let from = moving.iter().sum::<DVec3>() / moving.len() as f64;
        let centred: Vec<DVec3> = moving.iter().map(|p| *p - from).collect();
        Some(Motion { rotation: kabsch(&centred, &self.reference), from, to: self.centroid })
    }

    /// Fit `positions` (every atom of a frame, as shown) onto the reference, on every core: the
    /// motion that moved them, `None` where the frame could not be fitted and was left as it is.
    pub fn apply(&self, positions: &mut [[f32; 3]]) -> Option<Motion> {
        let m = self.motion(positions)?;
        positions.par_chunks_mut(1 << 14).for_each(|part| {
            for p in part {
                let q = m.apply(DVec3::from(p.map(f64::from)));
                *p = [q.x as f32, q.y as f32, q.z as f32];
            }
        });
        Some(m)
    }

    /// The root-mean-square distance (Å) of the atoms fitted from the reference, in `positions`
    /// as they are.
    pub fn rmsd(&self, positions: &[[f32; 3]]) -> Option<f64> {
        let sum: f64 = self
            .atoms
            .iter()
            .zip(&self.reference)
            .map(|(&i, r)| finite_at(positions, i).map(|p| (p - self.centroid).distance_squared(*r)))
            .sum::<Option<f64>>()?;
        Some((sum / self.atoms.len() as f64).sqrt())
    }
}

fn finite_at(positions: &[[f32; 3]], i: u32) -> Option<DVec3> {
    positions.get(i as usize).map(|p| DVec3::from(p.map(f64::from))).filter(|p| p.is_finite())
}

/// The rotation R that minimises Σ |R mᵢ − rᵢ|² over centred point sets `moving` and `reference`
/// (pairs in order), in Horn's quaternion form (see the module documentation). Degenerate sets
/// (all points on a line, or at one point) give one of the rotations that fit them equally well.
pub fn kabsch(moving: &[DVec3], reference: &[DVec3]) -> DMat3 {
    // S[a][b] = Σ m_a r_b
    let mut s = [[0.0f64; 3]; 3];
    for (m, r) in moving.iter().zip(reference) {
        let (m, r) = (m.to_array(), r.to_array());
        for (row, &ma) in s.iter_mut().zip(&m) {
            for (v, &rb) in row.iter_mut().zip(&r) {
                *v += ma * rb;
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let [w, x, y, z] = largest_eigenvector(n);
    DMat3::from_quat(DQuat::from_xyzw(x, y, z, w).normalize())
}

/// The unit eigenvector of the largest eigenvalue of the symmetric matrix `a`, by cyclic Jacobi
/// rotations (each zeroes one off-diagonal pair; a few sweeps take a 4 × 4 matrix to diagonal in
/// f64).
fn largest_eigenvector(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    let scale: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..64 {
        let off: f64 = (0..4).flat_map(|p| (p + 1..4).map(move |q| (p, q))).map(|(p, q)| a[p][q] * a[p][q]).sum();
        if off <= (f64::EPSILON * scale).powi(2) || scale == 0.0 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                // the rotation by θ in the (p, q) plane with tan 2θ = 2 a_pq / (a_qq − a_pp)
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A ← Jᵀ A J: the columns p and q, then the rows
                for row in &mut a {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (rp, rq) = (a[p], a[q]);
                a[p] = std::array::from_fn(|k| c * rp[k] - s * rq[k]);
                a[q] = std::array::from_fn(|k| s * rp[k] + c * rq[k]);
                for row in &mut v {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    // the first of equal eigenvalues: where every rotation fits as well (all the points at one
    // place), the identity
    let best = (1..4).fold(0, |best, i| if a[i][i] > a[best][best] { i } else { best });
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of a small irregular cloud (no symmetry to make the fit ambiguous).
    fn cloud(n: usize) -> Vec<DVec3> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| DVec3::new(uniform() * 20.0 - 10.0, uniform() * 8.0 - 4.0, uniform() * 30.0)).collect()
    }

    fn to_f32(points: &[DVec3]) -> Vec<[f32; 3]> {
        points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()
    }

    /// A cloud moved by a known rotation and translation is moved back: the fit's rotation is the
    /// inverse of the known one to 1e-12, in f64, for rotations up to and past a half turn.
    #[test]
    fn a_known_rigid_motion_is_undone() {
        let reference = cloud(50);
        let centroid = reference.iter().sum::<DVec3>() / 50.0;
        let centred: Vec<DVec3> = reference.iter().map(|p| *p - centroid).collect();
        for (axis, angle) in
            [(DVec3::Z, 0.3), (DVec3::new(1.0, -2.0, 0.5), 2.0), (DVec3::X, std::f64::consts::PI - 1e-3)]
        {
            let known = DMat3::from_axis_angle(axis.normalize(), angle);
            let moved: Vec<DVec3> = centred.iter().map(|p| known * *p).collect();
            let r = kabsch(&moved, &centred);
            let back = r * known;
            let error = (back - DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(error < 1e-12, "axis {axis}, angle {angle}: R · known is off the identity by {error}");
            assert!((r.determinant() - 1.0).abs() < 1e-12, "a proper rotation");
        }
    }

    /// Through f32 frames: the fit takes a rotated, shifted copy of a frame back onto it, every
    /// atom (the fitted ones and the others) to f32's rounding, and its RMSD to ~0; the frame
    /// itself has RMSD 0.
    #[test]
    fn a_frame_moved_rigidly_is_fitted_back_atom_for_atom() {
        let points = cloud(200);
        let frame = to_f32(&points);
        let fitted_atoms: Vec<u32> = (0..200).step_by(3).collect();
        let fit = Fit::new(&frame, &fitted_atoms).expect("enough atoms");
        assert_eq!(fit.rmsd(&frame), Some(0.0));
        let turn = DMat3::from_axis_angle(DVec3::new(0.3, 1.0, -0.2).normalize(), 1.1);
        let mut moved = to_f32(&points.iter().map(|p| turn * *p + DVec3::new(40.0, -7.0, 3.0)).collect::<Vec<_>>());
        assert!(fit.rmsd(&moved).is_some_and(|r| r > 5.0));
        assert!(fit.apply(&mut moved).is_some());
        let worst = moved.iter().zip(&frame).map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max));
        let worst = worst.fold(0.0, f32::max);
        assert!(worst < 1e-4, "an atom {worst} Å from where it was");
        assert!(fit.rmsd(&moved).is_some_and(|r| r < 1e-4));
    }

    /// Where the atoms also moved apart (not rigidly), the fit is the least-squares one: no small
    /// turn or shift of its result brings the fitted atoms closer to the reference.
    #[test]
    fn the_fit_is_a_least_squares_minimum() {
        let points = cloud(80);
        let frame = to_f32(&points);
        let atoms: Vec<u32> = (0..80).collect();
        let fit = Fit::new(&frame, &atoms).expect("enough atoms");
        let noisy = cloud(80).into_iter().zip(&points).map(|(n, p)| *p + (n - DVec3::new(0.0, 0.0, 15.0)) * 0.1);
        let turn = DMat3::from_axis_angle(DVec3::Y, 0.7);
        let mut moved = to_f32(&noisy.map(|p| turn * p).collect::<Vec<_>>());
        fit.apply(&mut moved);
        let best = fit.rmsd(&moved).expect("finite");
        let centre = fit.centroid;
        for axis in [DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(1.0, 1.0, 1.0).normalize()] {
            for delta in [-2e-3, 2e-3] {
                let nudge = DMat3::from_axis_angle(axis, delta);
                let turned: Vec<[f32; 3]> = moved
                    .iter()
                    .map(|p| {
                        let q = nudge * (DVec3::from(p.map(f64::from)) - centre) + centre + axis * delta;
                        [q.x as f32, q.y as f32, q.z as f32]
                    })
                    .collect();
                let other = fit.rmsd(&turned).expect("finite");
                assert!(other >= best - 1e-6, "a nudge about {axis} by {delta} fits better: {other} < {best}");
            }
        }
    }

    /// Where every rotation fits as well (the atoms fitted all at one point), the fit only moves
    /// the frame, without turning it.
    #[test]
    fn atoms_at_one_point_move_the_frame_without_turning_it() {
        let mut frame = to_f32(&cloud(6));
        for p in &mut frame[..3] {
            *p = [1.0, 2.0, 3.0];
        }
        let fit = Fit::new(&frame, &[0, 1, 2]).expect("three atoms");
        let mut moved: Vec<[f32; 3]> = frame.iter().map(|p| [p[0] + 5.0, p[1], p[2]]).collect();
        assert!(fit.apply(&mut moved).is_some());
        let worst = moved.iter().zip(&frame).map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max));
        assert!(worst.fold(0.0, f32::max) < 1e-5, "{moved:?}");
    }

    /// Too few atoms, or an atom without a position at a frame, leave the frame as it is.
    #[test]
    fn a_frame_that_cannot_be_fitted_is_left_alone() {
        let frame = to_f32(&cloud(10));
        assert_eq!(Fit::new(&frame, &[0, 1]), None, "two atoms define no rotation");
        let fit = Fit::new(&frame, &[0, 1, 2, 3]).expect("four atoms");
        let mut broken = frame.clone();
        broken[2] = [f32::NAN, 0.0, 0.0];
        let before = broken.clone();
        assert!(fit.apply(&mut broken).is_none());
        assert_eq!(format!("{broken:?}"), format!("{before:?}"));
        let mut short = frame[..2].to_vec();
        assert!(fit.apply(&mut short).is_none(), "a frame read short of the atoms fitted");
        assert_eq!(fit.atoms_read(), 4);
    }
}
