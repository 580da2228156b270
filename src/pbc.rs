//! Molecules made whole across the periodic cell, as `gmx trjconv -pbc mol` and VMD's `pbc unwrap`
//! show them: a simulation writes each atom wrapped into the cell, so a molecule that crosses a face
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
    /// The molecules of `topology`: a new one starts where the residue (chain, number, name)
    /// changes, unless both residues are amino acids of the same chain and the first holds no
    /// C-terminal oxygen ([`C_TERMINAL_OXYGENS`]: two chains one after the other in a GRO file,
    /// which names no chains, are two molecules).
    pub fn of(topology: &Topology) -> Molecules {
        let atoms = &topology.atoms;
        let residue = crate::select::residue_of;
        let mut starts = Vec::new();
        // the residue of the atom before holds a C-terminal oxygen: its chain ends there
        let mut chain_ends = false;
        for (i, a) in atoms.iter().enumerate() {
            let before = i.checked_sub(1).and_then(|p| atoms.get(p));
            let new_residue = before.is_none_or(|b| residue(a) != residue(b));
            let starts_here = match before {
                None => true,
                Some(b) => {
                    new_residue
                        && !(a.chain == b.chain
                            && !chain_ends
                            && crate::select::is_protein(&a.residue_name)
                            && crate::select::is_protein(&b.residue_name))
                }
            };
            if starts_here {
                starts.push(i as u32);
            }
            chain_ends = (chain_ends && !new_residue) || C_TERMINAL_OXYGENS.contains(&a.name.as_str());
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
    let rows = cell.map(|r| DVec3::from_array(r.map(f64::from)));
    // columns: the cell vectors, so that m · f is the point at fractional coordinates f
    let m = DMat3::from_cols(rows[0], rows[1], rows[2]);
    let det = m.determinant();
    if !det.is_finite() || det.abs() < 1e-9 {
        return;
    }
    let inverse = m.inverse();
    let at = |p: &[f32; 3]| DVec3::from_array(p.map(f64::from));
    // the molecules are consecutive runs: each its own slice, made whole on every core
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
    runs.into_par_iter().with_min_len(256).for_each(|run| {
        let mut previous: Option<DVec3> = None;
        for p in run.iter_mut() {
            let here = at(p);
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
            chain: String::new(),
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
}
