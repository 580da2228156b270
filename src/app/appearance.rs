//! How atoms look: colour by element, uniformly, by residue, by chain or by atom type, and radius
//! fixed or van der Waals. Pure functions from the topology to per-atom arrays; no GL in here (the
//! renderer uploads what these return, and only when the choice changes).

use crate::io::Topology;
use crate::render::RadiusChoice;

/// How atoms are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorMode {
    /// CPK / Jmol element colours.
    #[default]
    Element,
    /// One colour for every atom.
    Uniform,
    /// A palette colour per residue.
    Residue,
    /// A palette colour per chain.
    Chain,
    /// A palette colour per atom type: the atom's name (a LAMMPS `type` number, a GRO or PDB atom
    /// name), as OVITO colours particle types and VMD colours by `Name`.
    Type,
}

impl ColorMode {
    /// All modes, in panel order.
    pub fn all() -> [ColorMode; 5] {
        [ColorMode::Element, ColorMode::Uniform, ColorMode::Residue, ColorMode::Chain, ColorMode::Type]
    }

    /// The mode a word names (`--color`).
    pub fn parse(s: &str) -> Result<ColorMode, String> {
        ColorMode::all()
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("`{s}` is not element, uniform, residue, chain or type"))
    }

    /// The mode to start in when none is asked for: by element, unless the file names no element
    /// and gives its atoms names (a LAMMPS dump with a `type` column only), then by type. Every atom
    /// would otherwise be the unknown element's grey.
    pub fn for_topology(topology: &Topology) -> ColorMode {
        let named = topology.atoms.iter().any(|a| !a.name.is_empty());
        if named && !topology.atoms.iter().any(|a| a.element.is_known()) { ColorMode::Type } else { ColorMode::Element }
    }

    /// The word the panel shows.
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Element => "element",
            ColorMode::Uniform => "uniform",
            ColorMode::Residue => "residue",
            ColorMode::Chain => "chain",
            ColorMode::Type => "type",
        }
    }
}

/// How atom radii are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RadiusMode {
    /// The radius slider's value for every atom (1.2 Å by default).
    #[default]
    Fixed,
    /// Element van der Waals radii (scaled by the slider's value / 1.2).
    VanDerWaals,
}

impl RadiusMode {
    /// The words the panel shows.
    pub fn name(self) -> &'static str {
        match self {
            RadiusMode::Fixed => "fixed",
            RadiusMode::VanDerWaals => "van der Waals",
        }
    }
}

/// The default radius of DESIGN.md §3, Å.
pub const DEFAULT_RADIUS: f32 = 1.2;

/// The colour of [`ColorMode::Uniform`].
pub const UNIFORM_COLOUR: [f32; 3] = [0.55, 0.7, 0.9];

/// A palette of well separated colours for residues and chains.
const PALETTE: [[f32; 3]; 12] = [
    [0.12, 0.47, 0.71],
    [1.0, 0.5, 0.05],
    [0.17, 0.63, 0.17],
    [0.84, 0.15, 0.16],
    [0.58, 0.4, 0.74],
    [0.55, 0.34, 0.29],
    [0.89, 0.47, 0.76],
    [0.5, 0.5, 0.5],
    [0.74, 0.74, 0.13],
    [0.09, 0.75, 0.81],
    [0.68, 0.78, 0.91],
    [1.0, 0.73, 0.47],
];

/// Per-atom RGB colours for `mode`.
pub fn colours(topology: &Topology, mode: ColorMode) -> Vec<[f32; 3]> {
    let pick = |k: usize| PALETTE[k % PALETTE.len()];
    match mode {
        ColorMode::Element => topology.atoms.iter().map(|a| a.element.colour()).collect(),
        ColorMode::Uniform => vec![UNIFORM_COLOUR; topology.len()],
        ColorMode::Residue => {
            // consecutive atoms of one residue share a colour; the next residue takes the next one
            let mut k = 0usize;
            let mut prev: Option<(i64, &str, &str)> = None;
            topology
                .atoms
                .iter()
                .map(|a| {
                    let key = (a.residue_number, a.residue_name.as_str(), a.chain.as_str());
                    if prev.is_some_and(|p| p != key) {
                        k += 1;
                    }
                    prev = Some(key);
                    pick(k)
                })
                .collect()
        }
        ColorMode::Chain => {
            let mut chains: Vec<&str> = Vec::new();
            topology
                .atoms
                .iter()
                .map(|a| {
                    let k = chains.iter().position(|c| *c == a.chain).unwrap_or_else(|| {
                        chains.push(&a.chain);
                        chains.len() - 1
                    });
                    pick(k)
                })
                .collect()
        }
        ColorMode::Type => {
            // the distinct names in order (numbers by value, so that LAMMPS type 1 takes the first
            // colour, type 2 the second, in every file), then one lookup per atom
            let distinct: std::collections::HashSet<&str> = topology.atoms.iter().map(|a| a.name.as_str()).collect();
            let mut names: Vec<&str> = distinct.into_iter().collect();
            names.sort_unstable_by(|a, b| type_order(a, b));
            let rank: std::collections::HashMap<&str, usize> = names.iter().enumerate().map(|(k, &n)| (n, k)).collect();
            topology.atoms.iter().map(|a| pick(rank.get(a.name.as_str()).copied().unwrap_or(0))).collect()
        }
    }
}

/// The order of type names: integers first, by value, then the rest as text.
fn type_order(a: &str, b: &str) -> std::cmp::Ordering {
    match (a.parse::<u64>(), b.parse::<u64>()) {
        (Ok(x), Ok(y)) => x.cmp(&y).then_with(|| a.cmp(b)),
        (Ok(_), Err(_)) => std::cmp::Ordering::Less,
        (Err(_), Ok(_)) => std::cmp::Ordering::Greater,
        (Err(_), Err(_)) => a.cmp(b),
    }
}

/// What the window's radius and mode stand for: `radius` for all, or the van der Waals radii scaled
/// by `radius / 1.2` (the slider at 1.2 Å gives them as they are).
pub fn radius_choice(mode: RadiusMode, radius: f32) -> RadiusChoice {
    match mode {
        RadiusMode::Fixed => RadiusChoice::Fixed(radius),
        RadiusMode::VanDerWaals => RadiusChoice::Vdw(radius / DEFAULT_RADIUS),
    }
}

/// Per-atom radii in Å (see [`radius_choice`]): the same numbers `atomcast render --radius` gives for
/// the choice written out.
pub fn radii(topology: &Topology, mode: RadiusMode, radius: f32) -> Vec<f32> {
    radius_choice(mode, radius).radii(topology)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{Atom, Element};

    fn atom(element: Element, resnum: i64, chain: &str) -> Atom {
        Atom { element, residue_number: resnum, residue_name: "ALA".into(), chain: chain.into(), ..Atom::default() }
    }

    #[test]
    fn residue_and_chain_colours_change_where_the_residue_or_chain_does() {
        let t = Topology {
            atoms: vec![
                atom(Element::C, 1, "A"),
                atom(Element::O, 1, "A"),
                atom(Element::N, 2, "A"),
                atom(Element::C, 2, "B"),
            ],
            bonds: vec![],
        };
        let r = colours(&t, ColorMode::Residue);
        assert_eq!(r[0], r[1]);
        assert_ne!(r[1], r[2]);
        assert_ne!(r[2], r[3], "same number, other chain: another residue");
        let c = colours(&t, ColorMode::Chain);
        assert_eq!(c[0], c[2]);
        assert_ne!(c[2], c[3]);
        let e = colours(&t, ColorMode::Element);
        assert_eq!(e[0], Element::C.colour());
        assert_eq!(e[1], Element::O.colour());
        assert_eq!(colours(&t, ColorMode::Uniform), vec![UNIFORM_COLOUR; 4]);
    }

    fn typed(name: &str) -> Atom {
        Atom { name: name.into(), ..Atom::default() }
    }

    #[test]
    fn type_colours_follow_the_name_and_number_types_by_value() {
        // LAMMPS types as names, out of order, with type 10 after type 2 (not after "1" as text)
        let t = Topology { atoms: ["2", "10", "1", "2", "OW"].map(typed).to_vec(), bonds: vec![] };
        let c = colours(&t, ColorMode::Type);
        assert_eq!(c[2], PALETTE[0], "type 1 takes the first colour");
        assert_eq!(c[0], PALETTE[1]);
        assert_eq!(c[0], c[3], "one type, one colour");
        assert_eq!(c[1], PALETTE[2], "type 10 after type 2");
        assert_eq!(c[4], PALETTE[3], "names after numbers");
    }

    #[test]
    fn a_file_without_elements_starts_coloured_by_type() {
        let lammps = Topology { atoms: ["1", "2"].map(typed).to_vec(), bonds: vec![] };
        assert_eq!(ColorMode::for_topology(&lammps), ColorMode::Type);
        let protein = Topology { atoms: vec![atom(Element::C, 1, "A"), typed("X1")], bonds: vec![] };
        assert_eq!(ColorMode::for_topology(&protein), ColorMode::Element);
        // a bare trajectory: no names either, nothing to tell the atoms apart by
        assert_eq!(ColorMode::for_topology(&Topology::unknown(3)), ColorMode::Element);
    }

    #[test]
    fn van_der_waals_radii_follow_the_element_and_the_slider() {
        let t = Topology { atoms: vec![atom(Element::H, 1, ""), atom(Element::C, 1, "")], bonds: vec![] };
        assert_eq!(radii(&t, RadiusMode::Fixed, 1.5), vec![1.5, 1.5]);
        let v = radii(&t, RadiusMode::VanDerWaals, DEFAULT_RADIUS);
        assert_eq!(v, vec![Element::H.vdw_radius(), Element::C.vdw_radius()]);
        let v2 = radii(&t, RadiusMode::VanDerWaals, 2.4);
        assert!((v2[1] - 2.0 * Element::C.vdw_radius()).abs() < 1e-6);
    }
}
