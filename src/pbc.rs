//! Molecules made whole across the periodic cell, as `gmx trjconv -pbc whole` and VMD's `pbc
//! unwrap` show them: a simulation writes each atom wrapped into the cell, so a molecule that crosses a face
//! shows in pieces on opposite sides. No GL and no file reading here.
//!
//! A molecule is a run of consecutive atoms ([`Molecules::of`]): one residue, or a chain of protein
//! residues that follow each other (their peptide bonds; a GRO file names no bonds), up to the
//! residue that holds a C-terminal oxygen (a GRO file names no chains either). Each atom of a
//! molecule after its first is moved by whole cell vectors to the image nearest the atom before it,
//! so the first atom stays where the file put it and no bond of a run spans more than half the cell.

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::io::Topology;

/// Runs of consecutive atoms that are one molecule each (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Molecules {
    /// First atom of each molecule, ascending; the last runs to the end.
    starts: Vec<u32>,
    atoms: usize,
}

impl Molecules {
    /// The molecules of `topology`: a new one starts where the residue (chain, number, insertion
    /// code, name) changes, unless both residues are protein's (as the `protein` keyword decides:
    /// `select::protein_atoms`) of the same chain and the first holds no C-terminal oxygen
    /// ([`C_TERMINAL_OXYGENS`]: two chains one after the other in a GRO file, which names no
    /// chains, are two molecules). An atom the file gives no residue (no name and number 0: XYZ,
    /// LAMMPS dumps) is a molecule of its own: nothing says what it is bonded to, and a gas or a
    /// crystal of such atoms was chained, atom after atom, into one molecule across the cell.
    pub fn of(topology: &Topology) -> Molecules {
        let atoms = &topology.atoms;
        let residue = crate::select::residue_of;
        let protein = crate::select::protein_atoms(atoms);
        let in_protein = |i: usize| protein.get(i).copied().unwrap_or(false);
        let mut starts = Vec::new();
        // the residue of the atom before holds a C-terminal oxygen: its chain ends there
        let mut chain_ends = false;
        for (i, a) in atoms.iter().enumerate() {
            let before = i.checked_sub(1).and_then(|p| atoms.get(p));
            let new_residue = crate::select::has_no_residue(a) || before.is_none_or(|b| residue(a) != residue(b));
            let starts_here = match before {
                None => true,
                Some(b) => new_residue && !(a.chain == b.chain && !chain_ends && in_protein(i) && in_protein(i - 1)),
            };
            if starts_here {
                starts.push(i as u32);
            }
            chain_ends = (chain_ends && !new_residue) || C_TERMINAL_OXYGENS.contains(&a.name.as_str());
        }
        Molecules { starts, atoms: atoms.len() }
    }

    /// These molecules restricted to `atoms` (indices in ascending order), numbered as their place
    /// in it: a selection's atoms of each molecule, made whole as a chain of their own.
    pub fn restricted_to(&self, atoms: &[u32]) -> Molecules {
        let (mut starts, mut molecule) = (Vec::new(), usize::MAX);
        for (k, &a) in atoms.iter().enumerate() {
            let m = self.starts.partition_point(|&s| s <= a);
            if m != molecule {
                starts.push(k as u32);
                molecule = m;
            }
        }
        Molecules { starts, atoms: atoms.len() }
    }

    /// How many molecules.
    pub fn len(&self) -> usize {
        self.starts.len()
    }

    /// Whether there are none (no atoms).
    pub fn is_empty(&self) -> bool {
        self.starts.is_empty()
    }

    /// Where the first `atoms` atoms end once every molecule they reach is whole: the end of the
    /// molecule of atom `atoms − 1` (0 for none, the atom count for `atoms` beyond it). A prefix of
    /// the frame that long can be made whole as far as those atoms.
    pub fn cover(&self, atoms: usize) -> usize {
        if atoms == 0 {
            return 0;
        }
        // the molecules starting at or before atom `atoms − 1`; the next one's start ends it
        let starting = self.starts.partition_point(|&s| (s as usize) < atoms);
        self.starts.get(starting).map_or(self.atoms, |&s| s as usize)
    }

    /// The atoms of each molecule, as index ranges.
    pub fn ranges(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let ends = self.starts.iter().skip(1).map(|&s| s as usize).chain(std::iter::once(self.atoms));
        self.starts.iter().map(|&s| s as usize).zip(ends).map(|(s, e)| s..e.max(s))
    }
}

/// The names a protein's C-terminal carboxyl oxygens go by: the PDB's OXT, and GROMACS's (OC1 and
/// OC2 in GROMOS, AMBER and CHARMM ports, O1 and O2 in OPLS-AA), CHARMM's OT1 and OT2. No amino
/// acid's other atoms are named so.
pub const C_TERMINAL_OXYGENS: [&str; 7] = ["OXT", "OC1", "OC2", "O1", "O2", "OT1", "OT2"];

/// [`make_whole`] on `frame`'s positions, in its own cell (nothing without one).
pub fn make_frame_whole(frame: &mut crate::io::Frame, molecules: &Molecules) {
    if let Some(cell) = frame.cell {
        make_whole(&mut frame.positions, cell, molecules);
    }
}

/// Make every molecule of `molecules` whole in `positions` (Å, file order), in the periodic cell
/// whose vectors are the rows of `cell` (Å). Nothing moves where the cell is degenerate, or for an
/// atom or neighbour whose position is not a number.
pub fn make_whole(positions: &mut [[f32; 3]], cell: [[f32; 3]; 3], molecules: &Molecules) {
    let Some((m, inverse)) = cell_matrix(cell) else { return };
    // the molecules are consecutive runs: each its own slice, made whole on every core
    runs(positions, molecules).into_par_iter().with_min_len(256).for_each(|run| {
        let mut previous: Option<DVec3> = None;
        for p in run.iter_mut() {
            let here = at(*p);
            if let Some(before) = previous.filter(|_| here.is_finite()) {
                let f = inverse * (here - before);
                let shift = m * f.round();
                let moved = here - shift;
                *p = moved.as_vec3().to_array();
                previous = Some(moved);
            } else if here.is_finite() {
                previous = Some(here);
            }
        }
    });
}

/// Move every molecule of `molecules` by whole cell vectors to its periodic image whose centre
/// (the mean of its atoms) lies nearest `centre` (Å), then move every atom so that `centre` comes
/// to the middle of the cell (its corner at `origin`, as LAMMPS's `xlo ylo zlo` and XYZ's `Origin=`
/// put it; 0 for GROMACS's): much as `gmx trjconv -pbc mol -center -ur compact`, once the
/// molecules are whole ([`make_whole`] first), which centres the group's bounding box instead and
/// takes each molecule's centre of mass (a TIP4P water's massless site moves its mean, not its
/// centre of mass, so a few waters near the boundary take the other image). So the system fills the cell's compact shape (a rhombic
/// dodecahedron's, for adk) around what was at `centre`, and the cell drawn holds it. Nothing
/// moves where the cell is degenerate; a molecule with an atom whose position is not a number
/// keeps its image.
pub fn center_molecules(
    positions: &mut [[f32; 3]],
    cell: [[f32; 3]; 3],
    origin: [f32; 3],
    molecules: &Molecules,
    centre: DVec3,
) {
    let Some((m, inverse)) = cell_matrix(cell) else { return };
    if !centre.is_finite() {
        return;
    }
    let middle = at(origin) + m * DVec3::splat(0.5) - centre;
    runs(positions, molecules).into_par_iter().with_min_len(256).for_each(|run| {
        let sum = run.iter().fold(DVec3::ZERO, |s, &p| s + at(p));
        let c = sum / run.len().max(1) as f64 - centre;
        if !c.is_finite() {
            for p in run.iter_mut() {
                *p = (at(*p) + middle).as_vec3().to_array();
            }
            return;
        }
        // the image the fractional rounding gives, or one of its neighbours in a skewed cell
        let near = (inverse * c).round();
        let mut best = (f64::INFINITY, DVec3::ZERO);
        for k in (-1..=1)
            .flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| DVec3::new(x as f64, y as f64, z as f64))))
        {
            let shift = m * (near + k);
            let d = (c - shift).length_squared();
            if d < best.0 {
                best = (d, shift);
            }
        }
        // and the centre to the middle of the cell
        let shift = best.1 - middle;
        for p in run.iter_mut() {
            *p = (at(*p) - shift).as_vec3().to_array();
        }
    });
}

/// [`make_whole`], then, with `around` (atom indices), [`center_molecules`] on the centre of those
/// atoms: what `--whole` and `--center` ask of each frame.
pub fn arrange(
    positions: &mut [[f32; 3]],
    cell: [[f32; 3]; 3],
    origin: [f32; 3],
    molecules: &Molecules,
    around: Option<&[u32]>,
) {
    make_whole(positions, cell, molecules);
    if let Some(centre) = around.and_then(|atoms| centre_of(positions, atoms)) {
        center_molecules(positions, cell, origin, molecules, centre);
    }
}

/// The mean position of `atoms` (indices into `positions`; those past its end or not numbers
/// left out), `None` for none.
pub fn centre_of(positions: &[[f32; 3]], atoms: &[u32]) -> Option<DVec3> {
    let points = atoms.iter().filter_map(|&i| positions.get(i as usize)).map(|&p| at(p)).filter(|p| p.is_finite());
    let (sum, n) = points.fold((DVec3::ZERO, 0usize), |(s, n), p| (s + p, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The cell's vectors (rows of `cell`, Å) as the columns of `m`, so that `m · f` is the point at
/// fractional coordinates `f`, and its inverse; `None` where the cell is flat or not numbers.
pub(crate) fn cell_matrix(cell: [[f32; 3]; 3]) -> Option<(DMat3, DMat3)> {
    let rows = cell.map(|r| DVec3::from_array(r.map(f64::from)));
    let m = DMat3::from_cols(rows[0], rows[1], rows[2]);
    let det = m.determinant();
    (det.is_finite() && det.abs() >= 1e-9).then(|| (m, m.inverse()))
}

fn at(p: [f32; 3]) -> DVec3 {
    DVec3::from_array(p.map(f64::from))
}

/// The molecules' runs of `positions` (consecutive, in order), each its own slice; those that do
/// not lie wholly inside `positions` (a prefix of the frame) are left out.
fn runs<'a>(positions: &'a mut [[f32; 3]], molecules: &Molecules) -> Vec<&'a mut [[f32; 3]]> {
    let mut runs = Vec::with_capacity(molecules.len());
    let mut rest = positions;
    let mut taken = 0;
    for range in molecules.ranges() {
        let (Some(skip), Some(len)) = (range.start.checked_sub(taken), Some(range.len())) else { break };
        let Some((_, tail)) = rest.split_at_mut_checked(skip) else { break };
        let Some((run, tail)) = tail.split_at_mut_checked(len) else { break };
        runs.push(run);
        rest = tail;
        taken = range.end;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{Atom, Element};

    fn atom(name: &str, residue: &str, number: i64) -> Atom {
        Atom {
            name: name.into(),
            element: Element::UNKNOWN,
            residue_name: residue.into(),
            residue_number: number,
            ..Atom::default()
        }
    }

    #[test]
    fn residues_are_molecules_but_a_protein_chain_is_one() {
        let t = Topology {
            atoms: vec![
                atom("N", "MET", 1),
                atom("CA", "MET", 1),
                atom("N", "ALA", 2),
                atom("CA", "ALA", 2),
                atom("OW", "SOL", 3),
                atom("HW1", "SOL", 3),
                atom("OW", "SOL", 4),
                atom("NA", "NA", 5),
            ],
            bonds: vec![],
        };
        let m = Molecules::of(&t);
        let ranges: Vec<_> = m.ranges().collect();
        assert_eq!(ranges, [0..4, 4..6, 6..7, 7..8]);
        assert_eq!(m.len(), 4);
        // the first k atoms reach to the end of the molecule of atom k − 1
        let covers: Vec<usize> = (0..=9).map(|k| m.cover(k)).collect();
        assert_eq!(covers, [0, 4, 4, 4, 4, 6, 6, 7, 8, 8]);
        assert_eq!(m.cover(usize::MAX), 8);
        assert!(Molecules::of(&Topology::default()).is_empty());
        // a chain whose residues GROMACS names for their protonation (HISA) or their disulfide
        // (CYS2) is one molecule too: they are protein by their backbone atoms
        let mut atoms = Vec::new();
        for (k, residue) in ["ALA", "HISA", "CYS2"].iter().enumerate() {
            for name in ["N", "CA", "C", "O"] {
                atoms.push(atom(name, residue, k as i64 + 1));
            }
        }
        let chain = Molecules::of(&Topology { atoms, bonds: vec![] });
        assert_eq!((chain.len(), chain.cover(1)), (1, 12), "one molecule of the 12 atoms");
    }

    #[test]
    fn a_protein_chain_ends_at_its_c_terminal_oxygens_though_no_chain_is_named() {
        // two chains one after the other, as a GRO file gives them: the first ends with OPLS-AA's
        // O1 and O2 (adk_oplsaa's GLY 214), the second with the PDB's OXT, then a third
        for (first_end, second_end) in [(["O1", "O2"], "OXT"), (["OC1", "OC2"], "OT1")] {
            let t = Topology {
                atoms: vec![
                    atom("N", "MET", 1),
                    atom("C", "MET", 1),
                    atom(first_end[0], "MET", 1),
                    atom(first_end[1], "MET", 1),
                    atom("N", "ALA", 2),
                    atom("CA", "ALA", 2),
                    atom("N", "GLY", 3),
                    atom(second_end, "GLY", 3),
                    atom("N", "LYS", 4),
                    atom("OW", "SOL", 5),
                ],
                bonds: vec![],
            };
            let ranges: Vec<_> = Molecules::of(&t).ranges().collect();
            assert_eq!(ranges, [0..4, 4..8, 8..9, 9..10], "{first_end:?} {second_end}");
        }
        // a residue's own oxygens (ASP's OD1 and OD2, the backbone O) end nothing
        let t = Topology {
            atoms: vec![atom("O", "ASP", 1), atom("OD1", "ASP", 1), atom("OD2", "ASP", 1), atom("N", "ALA", 2)],
            bonds: vec![],
        };
        assert_eq!(Molecules::of(&t).len(), 1);
    }

    #[test]
    fn a_molecule_split_across_a_triclinic_cell_is_made_whole() {
        // a cell sheared in x by y, and a chain of four atoms 1.5 Å apart that crosses the +x face
        // and then the +y face, each piece wrapped back into the cell
        let cell = [[20.0f32, 0.0, 0.0], [5.0, 20.0, 0.0], [0.0, 0.0, 20.0]];
        let whole = [[18.5f32, 18.0, 3.0], [20.0, 18.0, 3.0], [21.5, 18.8, 3.0], [22.5, 20.0, 3.0]];
        let a = DVec3::new(20.0, 0.0, 0.0);
        let b = DVec3::new(5.0, 20.0, 0.0);
        let wrap = |p: [f32; 3], k: DVec3| (DVec3::from_array(p.map(f64::from)) - k).as_vec3().to_array();
        let mut positions = vec![whole[0], wrap(whole[1], a), wrap(whole[2], a), wrap(whole[3], a + b)];
        // and a second molecule, left alone where it is whole already
        positions.push([3.0, 3.0, 3.0]);
        positions.push([4.0, 3.0, 3.0]);
        let m = Molecules { starts: vec![0, 4], atoms: 6 };
        make_whole(&mut positions, cell, &m);
        for (got, want) in positions.iter().zip(whole) {
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 1e-4, "{got:?} against {want:?}");
            }
        }
        assert_eq!(positions[4..], [[3.0, 3.0, 3.0], [4.0, 3.0, 3.0]]);
        // a flat cell moves nothing; a position that is not a number is passed over
        let mut flat = vec![[0.0f32; 3], [19.0, 0.0, 0.0]];
        make_whole(&mut flat, [[20.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0; 3]], &Molecules { starts: vec![0], atoms: 2 });
        assert_eq!(flat[1], [19.0, 0.0, 0.0]);
        let mut holed = vec![[1.0f32, 1.0, 1.0], [f32::NAN, 0.0, 0.0], [19.5, 1.0, 1.0]];
        make_whole(&mut holed, cell, &Molecules { starts: vec![0], atoms: 3 });
        assert!(holed[1][0].is_nan());
        assert!((holed[2][0] - -0.5).abs() < 1e-5, "{:?}", holed[2]);
    }

    #[test]
    fn molecules_are_put_in_the_image_nearest_the_centre_and_the_centre_in_the_middle() {
        // a cubic cell of 10 Å; two-atom molecules (1 Å long along x) scattered over three cells
        let cell = [[10.0f32, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]];
        let starts = [[1.0f32, 1.0, 1.0], [9.0, 9.5, 0.5], [-7.5, 3.0, 14.0], [25.0, -12.0, 4.0]];
        let mut positions: Vec<[f32; 3]> = starts.iter().flat_map(|&[x, y, z]| [[x, y, z], [x + 1.0, y, z]]).collect();
        let before = positions.clone();
        let m = Molecules { starts: vec![0, 2, 4, 6], atoms: 8 };
        // around the first molecule's centre: it comes to the middle of the cell, (5, 5, 5)
        let centre = centre_of(&positions, &[0, 1]).unwrap();
        assert_eq!(centre, DVec3::new(1.5, 1.0, 1.0));
        center_molecules(&mut positions, cell, [0.0; 3], &m, centre);
        let middle = DVec3::splat(5.0);
        for (k, pair) in positions.chunks(2).enumerate() {
            let c = (at(pair[0]) + at(pair[1])) / 2.0;
            // within half a cell of the middle along each axis: the nearest image of a cube
            assert!((c - middle).abs().max_element() <= 5.0, "molecule {k} at {c}");
            // moved by whole cell vectors, and by the one shift that brought the centre to the middle
            let moved = c - (at(before[2 * k]) + at(before[2 * k + 1])) / 2.0 - (middle - centre);
            assert!((moved / 10.0 - (moved / 10.0).round()).abs().max_element() < 1e-5, "molecule {k}: {moved}");
            // still in one piece
            assert!((at(pair[1]) - at(pair[0]) - DVec3::X).length() < 1e-5);
        }
        assert!((centre_of(&positions, &[0, 1]).unwrap() - middle).length() < 1e-5);
        // a triclinic cell: each molecule at its nearest image, as no neighbour image is nearer
        let sheared = [[10.0f32, 0.0, 0.0], [6.0, 8.0, 0.0], [3.0, 3.0, 7.0]];
        let (mat, _) = cell_matrix(sheared).unwrap();
        let mut skewed = before.clone();
        center_molecules(&mut skewed, sheared, [0.0; 3], &m, centre);
        let middle = mat * DVec3::splat(0.5);
        for pair in skewed.chunks(2) {
            let c = (at(pair[0]) + at(pair[1])) / 2.0 - middle;
            for k in (-2..=2).flat_map(|x| {
                (-2..=2).flat_map(move |y| (-2..=2).map(move |z| DVec3::new(x as f64, y as f64, z as f64)))
            }) {
                assert!(c.length() <= (c - mat * k).length() + 1e-6, "{c} has a nearer image {k}");
            }
        }
        // no cell (flat) moves nothing; a centre that is not a number neither
        let mut flat = before.clone();
        center_molecules(&mut flat, [[10.0, 0.0, 0.0], [20.0, 0.0, 0.0], [0.0, 0.0, 10.0]], [0.0; 3], &m, centre);
        assert_eq!(flat, before);
        center_molecules(&mut flat, cell, [0.0; 3], &m, DVec3::NAN);
        assert_eq!(flat, before);
        assert_eq!(centre_of(&before, &[]), None);
        // a cell whose corner is not at 0 (LAMMPS's xlo ylo zlo): the centre comes to its middle
        let mut shifted = before.clone();
        center_molecules(&mut shifted, cell, [-10.0, -10.0, 2.0], &m, centre);
        let middle = DVec3::new(-5.0, -5.0, 7.0);
        assert!((centre_of(&shifted, &[0, 1]).unwrap() - middle).length() < 1e-5);
        for (k, pair) in shifted.chunks(2).enumerate() {
            let c = (at(pair[0]) + at(pair[1])) / 2.0;
            assert!((c - middle).abs().max_element() <= 5.0, "molecule {k} at {c}");
        }
    }

    #[test]
    fn atoms_with_no_residue_are_each_a_molecule() {
        // argon in a 10 Å cube, as an XYZ file gives it (no residues): each atom stays in its image
        let t = Topology { atoms: vec![atom("Ar", "", 0); 4], bonds: vec![] };
        let m = Molecules::of(&t);
        assert_eq!(m.ranges().collect::<Vec<_>>(), [0..1, 1..2, 2..3, 3..4]);
        let cell = [[10.0f32, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]];
        let before = vec![[1.0f32, 1.0, 1.0], [9.0, 9.0, 9.0], [1.0, 5.0, 5.0], [9.0, 5.0, 5.0]];
        let mut whole = before.clone();
        make_whole(&mut whole, cell, &m);
        assert_eq!(whole, before);
        // and around atom 0: each atom in its image nearest it, atom 0 in the middle
        center_molecules(&mut whole, cell, [0.0; 3], &m, at(before[0]));
        assert_eq!(whole, [[5.0, 5.0, 5.0], [3.0, 3.0, 3.0], [5.0, 9.0, 9.0], [3.0, 9.0, 9.0]]);
        // a residue number alone (a PDB of unnamed residues) still groups its atoms
        let numbered = Topology { atoms: vec![atom("C", "", 1), atom("O", "", 1), atom("C", "", 2)], bonds: vec![] };
        assert_eq!(Molecules::of(&numbered).ranges().collect::<Vec<_>>(), [0..2, 2..3]);
    }
}
