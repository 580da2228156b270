//! How atoms look: colour by element, uniformly, by residue, by chain, by atom type, along a
//! spectrum or by temperature factor, and radius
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
    /// A ramp from blue to red along the residues of the atoms drawn (along the atoms where they
    /// make one residue), as PyMOL's `spectrum` colours a chain from its N to its C terminus and
    /// OVITO's colour coding does by a property.
    Spectrum,
    /// The same ramp over the temperature factors (PDB B-factors) of the atoms drawn, lowest blue
    /// and highest red, as VMD's `Beta` colouring and PyMOL's `spectrum b` do.
    Beta,
}

impl ColorMode {
    /// All modes, in panel order.
    pub fn all() -> [ColorMode; 7] {
        [
            ColorMode::Element,
            ColorMode::Uniform,
            ColorMode::Residue,
            ColorMode::Chain,
            ColorMode::Type,
            ColorMode::Spectrum,
            ColorMode::Beta,
        ]
    }

    /// The mode a word names (`--color`).
    pub fn parse(s: &str) -> Result<ColorMode, String> {
        ColorMode::all()
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("`{s}` is not element, uniform, residue, chain, type, spectrum or beta"))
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
            ColorMode::Spectrum => "spectrum",
            ColorMode::Beta => "beta",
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

/// Per-atom colours of the atoms drawn for `mode`. `gather` takes an array of the whole system
/// (`all`) to the atoms drawn. A palette colour is the whole system's, so that a residue, chain or
/// type keeps its colour in any selection; the spectrum and the temperature factors' ramp span the
/// atoms drawn, whose topology `shown` makes only then (half a million atoms' took 75 ms).
pub fn colours_drawn<'t>(
    all: &Topology,
    mode: ColorMode,
    shown: impl FnOnce() -> std::borrow::Cow<'t, Topology>,
    gather: impl FnOnce(&[[f32; 3]]) -> Vec<[f32; 3]>,
) -> Vec<[f32; 3]> {
    if matches!(mode, ColorMode::Spectrum | ColorMode::Beta) {
        colours(&shown(), mode)
    } else {
        gather(&colours(all, mode))
    }
}

/// A rainbow from blue (`t` = 0) through cyan, green and yellow to red (`t` = 1): the hue from
/// 240° down to 0° at full saturation and value, as PyMOL's `rainbow`.
pub fn rainbow(t: f32) -> [f32; 3] {
    let h = (1.0 - t.clamp(0.0, 1.0)) * 4.0; // sextants of the hue circle, 0 (red) to 4 (blue)
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    match h as u32 {
        0 => [1.0, x, 0.0],
        1 => [x, 1.0, 0.0],
        2 => [0.0, 1.0, x],
        3 => [0.0, x, 1.0],
        _ => [0.0, 0.0, 1.0],
    }
}

/// The index of each atom's residue among the residues of `topology` in order (consecutive
/// atoms with the same chain, number, insertion code and name are one residue), and how many
/// there are.
fn residue_ordinals(topology: &Topology) -> (Vec<usize>, usize) {
    let mut k = 0usize;
    let mut prev = None;
    let ordinals = topology
        .atoms
        .iter()
        .map(|a| {
            let key = crate::select::residue_of(a);
            if prev.is_some_and(|p| p != key) {
                k += 1;
            }
            prev = Some(key);
            k
        })
        .collect();
    (ordinals, if topology.atoms.is_empty() { 0 } else { k + 1 })
}

/// Per-atom RGB colours for `mode`.
pub fn colours(topology: &Topology, mode: ColorMode) -> Vec<[f32; 3]> {
    let pick = |k: usize| PALETTE[k % PALETTE.len()];
    match mode {
        ColorMode::Element => topology.atoms.iter().map(|a| a.element.colour()).collect(),
        ColorMode::Uniform => vec![UNIFORM_COLOUR; topology.len()],
        // consecutive atoms of one residue share a colour; the next residue takes the next one
        ColorMode::Residue => residue_ordinals(topology).0.into_iter().map(pick).collect(),
        ColorMode::Spectrum => {
            let (residues, count) = residue_ordinals(topology);
            let ramp = |k: usize, n: usize| rainbow(if n > 1 { k as f32 / (n - 1) as f32 } else { 0.0 });
            if count > 1 {
                residues.into_iter().map(|k| ramp(k, count)).collect()
            } else {
                (0..topology.len()).map(|k| ramp(k, topology.len())).collect()
            }
        }
        ColorMode::Beta => {
            // over the range of the atoms given; one value (or none) is the ramp's start
            let (lo, hi) = topology
                .atoms
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), a| (lo.min(a.beta), hi.max(a.beta)));
            let span = hi - lo;
            topology.atoms.iter().map(|a| rainbow(if span > 0.0 { (a.beta - lo) / span } else { 0.0 })).collect()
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

    /// The rainbow's stops, as PyMOL's: blue, cyan, green, yellow, red, the hue falling all along.
    #[test]
    fn the_rainbow_runs_from_blue_to_red() {
        let stops = [0.0, 0.25, 0.5, 0.75, 1.0].map(rainbow);
        assert_eq!(stops, [[0.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]]);
        // the HSV hue in degrees, as any colour picker computes it
        let hue = |[r, g, b]: [f32; 3]| {
            let (max, min) = (r.max(g).max(b), r.min(g).min(b));
            let d = max - min;
            if max == r {
                60.0 * ((g - b) / d).rem_euclid(6.0)
            } else if max == g {
                60.0 * ((b - r) / d + 2.0)
            } else {
                60.0 * ((r - g) / d + 4.0)
            }
        };
        let hues: Vec<f32> = (0..=40).map(|k| hue(rainbow(k as f32 / 40.0))).collect();
        assert!(hues.windows(2).all(|w| w[1] <= w[0]), "{hues:?}");
        assert_eq!((rainbow(-1.0), rainbow(2.0)), (rainbow(0.0), rainbow(1.0)));
    }

    /// The spectrum follows the residues in order (one colour per residue, blue first, red last),
    /// and the atoms where they make one residue.
    #[test]
    fn the_spectrum_follows_the_residues_or_else_the_atoms() {
        let t = Topology {
            atoms: vec![
                atom(Element::N, 1, "A"),
                atom(Element::C, 1, "A"),
                atom(Element::C, 2, "A"),
                atom(Element::O, 3, "A"),
            ],
            bonds: vec![],
        };
        assert_eq!(colours(&t, ColorMode::Spectrum), vec![rainbow(0.0), rainbow(0.0), rainbow(0.5), rainbow(1.0)]);
        let one = Topology { atoms: vec![atom(Element::O, 7, ""); 3], bonds: vec![] };
        assert_eq!(colours(&one, ColorMode::Spectrum), vec![rainbow(0.0), rainbow(0.5), rainbow(1.0)]);
        assert_eq!(ColorMode::parse("spectrum"), Ok(ColorMode::Spectrum));
    }

    /// The temperature factors' ramp runs from the lowest (blue) to the highest (red) of the atoms
    /// given, linear between; one value for all is the ramp's start.
    #[test]
    fn beta_colours_span_the_temperature_factors_given() {
        let with = |b: &[f32]| Topology {
            atoms: b.iter().map(|&beta| Atom { beta, ..atom(Element::C, 1, "A") }).collect(),
            bonds: vec![],
        };
        let c = colours(&with(&[20.0, 10.0, 50.0, 30.0]), ColorMode::Beta);
        assert_eq!(c, vec![rainbow(0.25), rainbow(0.0), rainbow(1.0), rainbow(0.5)]);
        assert_eq!(colours(&with(&[7.0, 7.0]), ColorMode::Beta), vec![rainbow(0.0); 2]);
        assert_eq!(ColorMode::parse("beta"), Ok(ColorMode::Beta));
        // the drawn atoms' own range: a selection of the two lowest spans the whole ramp again
        let all = with(&[20.0, 10.0, 50.0]);
        let drawn = colours_drawn(&all, ColorMode::Beta, || std::borrow::Cow::Owned(with(&[20.0, 10.0])), |_| vec![]);
        assert_eq!(drawn, vec![rainbow(1.0), rainbow(0.0)]);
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
