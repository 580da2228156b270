//! Chemical elements: symbols, CPK/Jmol colours, van der Waals and covalent radii, and guessing an
//! element from an atom name the way established readers (MDAnalysis, VMD) do.
//!
//! Pure tables and string logic: no I/O, no GL, and nothing here may panic on any name a file gives.

/// A chemical element by atomic number; 0 is unknown.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Element(pub u8);

/// Symbols of elements 1–118, index = atomic number − 1.
const SYMBOLS: [&str; 118] = [
    "H", "He", "Li", "Be", "B", "C", "N", "O", "F", "Ne", "Na", "Mg", "Al", "Si", "P", "S", "Cl", "Ar", "K", "Ca",
    "Sc", "Ti", "V", "Cr", "Mn", "Fe", "Co", "Ni", "Cu", "Zn", "Ga", "Ge", "As", "Se", "Br", "Kr", "Rb", "Sr", "Y",
    "Zr", "Nb", "Mo", "Tc", "Ru", "Rh", "Pd", "Ag", "Cd", "In", "Sn", "Sb", "Te", "I", "Xe", "Cs", "Ba", "La", "Ce",
    "Pr", "Nd", "Pm", "Sm", "Eu", "Gd", "Tb", "Dy", "Ho", "Er", "Tm", "Yb", "Lu", "Hf", "Ta", "W", "Re", "Os", "Ir",
    "Pt", "Au", "Hg", "Tl", "Pb", "Bi", "Po", "At", "Rn", "Fr", "Ra", "Ac", "Th", "Pa", "U", "Np", "Pu", "Am", "Cm",
    "Bk", "Cf", "Es", "Fm", "Md", "No", "Lr", "Rf", "Db", "Sg", "Bh", "Hs", "Mt", "Ds", "Rg", "Cn", "Nh", "Fl", "Mc",
    "Lv", "Ts", "Og",
];

/// Jmol colours (24-bit RGB) of elements 1–109; heavier elements use the colour of Mt.
const JMOL_COLOURS: [u32; 109] = [
    0xFFFFFF, 0xD9FFFF, 0xCC80FF, 0xC2FF00, 0xFFB5B5, 0x909090, 0x3050F8, 0xFF0D0D, 0x90E050, 0xB3E3F5, 0xAB5CF2,
    0x8AFF00, 0xBFA6A6, 0xF0C8A0, 0xFF8000, 0xFFFF30, 0x1FF01F, 0x80D1E3, 0x8F40D4, 0x3DFF00, 0xE6E6E6, 0xBFC2C7,
    0xA6A6AB, 0x8A99C7, 0x9C7AC7, 0xE06633, 0xF090A0, 0x50D050, 0xC88033, 0x7D80B0, 0xC28F8F, 0x668F8F, 0xBD80E3,
    0xFFA100, 0xA62929, 0x5CB8D1, 0x702EB0, 0x00FF00, 0x94FFFF, 0x94E0E0, 0x73C2C9, 0x54B5B5, 0x3B9E9E, 0x248F8F,
    0x0A7D8C, 0x006985, 0xC0C0C0, 0xFFD98F, 0xA67573, 0x668080, 0x9E63B5, 0xD47A00, 0x940094, 0x429EB0, 0x57178F,
    0x00C900, 0x70D4FF, 0xFFFFC7, 0xD9FFC7, 0xC7FFC7, 0xA3FFC7, 0x8FFFC7, 0x61FFC7, 0x45FFC7, 0x30FFC7, 0x1FFFC7,
    0x00FF9C, 0x00E675, 0x00D452, 0x00BF38, 0x00AB24, 0x4DC2FF, 0x4DA6FF, 0x2194D6, 0x267DAB, 0x266696, 0x175487,
    0xD0D0E0, 0xFFD123, 0xB8B8D0, 0xA6544D, 0x575961, 0x9E4FB5, 0xAB5C00, 0x754F45, 0x428296, 0x420066, 0x007D00,
    0x70ABFA, 0x00BAFF, 0x00A1FF, 0x008FFF, 0x0080FF, 0x006BFF, 0x545CF2, 0x785CE3, 0x8A4FE3, 0xA136D4, 0xB31FD4,
    0xB31FBA, 0xB30DA6, 0xBD0D87, 0xC70066, 0xCC0059, 0xD1004F, 0xD90045, 0xE00038, 0xE6002E, 0xEB0026,
];

/// Van der Waals radii in Å (0 = not tabulated): Bondi (1964) where he gives one, Mantina et al. (2009)
/// for the other main-group elements, Alvarez (2013) for transition metals, lanthanides and actinides.
const VDW_RADII: [f32; 99] = [
    1.20, 1.40, 1.82, 1.53, 1.92, 1.70, 1.55, 1.52, 1.47, 1.54, // H–Ne
    2.27, 1.73, 1.84, 2.10, 1.80, 1.80, 1.75, 1.88, // Na–Ar
    2.75, 2.31, 2.58, 2.46, 2.42, 2.45, 2.45, 2.44, 2.40, 1.63, 1.40, 1.39, // K–Zn
    1.87, 2.11, 1.85, 1.90, 1.85, 2.02, // Ga–Kr
    3.03, 2.49, 2.75, 2.52, 2.56, 2.45, 2.44, 2.46, 2.44, 1.63, 1.72, 1.58, // Rb–Cd
    1.93, 2.17, 2.06, 2.06, 1.98, 2.16, // In–Xe
    3.43, 2.68, 2.98, 2.88, 2.92, 2.95, 2.90, 2.90, 2.87, 2.83, 2.79, 2.87, 2.81, 2.83, 2.79, 2.80,
    2.74, // Cs–Lu
    2.63, 2.53, 2.57, 2.49, 2.48, 2.41, 1.75, 1.66, 1.55, // Hf–Hg
    1.96, 2.02, 2.07, 1.97, 2.02, 2.20, // Tl–Rn
    3.48, 2.83, 2.80, 2.93, 2.88, 1.86, 2.82, 2.81, 2.83, 3.05, 3.40, 3.05, 2.70, // Fr–Es
];

/// Covalent radii in Å (single bonds, Cordero et al. 2008; low-spin values for Mn, Fe, Co).
const COVALENT_RADII: [f32; 96] = [
    0.31, 0.28, 1.28, 0.96, 0.84, 0.76, 0.71, 0.66, 0.57, 0.58, // H–Ne
    1.66, 1.41, 1.21, 1.11, 1.07, 1.05, 1.02, 1.06, // Na–Ar
    2.03, 1.76, 1.70, 1.60, 1.53, 1.39, 1.39, 1.32, 1.26, 1.24, 1.32, 1.22, // K–Zn
    1.22, 1.20, 1.19, 1.20, 1.20, 1.16, // Ga–Kr
    2.20, 1.95, 1.90, 1.75, 1.64, 1.54, 1.47, 1.46, 1.42, 1.39, 1.45, 1.44, // Rb–Cd
    1.42, 1.39, 1.39, 1.38, 1.39, 1.40, // In–Xe
    2.44, 2.15, 2.07, 2.04, 2.03, 2.01, 1.99, 1.98, 1.98, 1.96, 1.94, 1.92, 1.92, 1.89, 1.90, 1.87,
    1.87, // Cs–Lu
    1.75, 1.70, 1.62, 1.51, 1.44, 1.41, 1.36, 1.36, 1.32, // Hf–Hg
    1.45, 1.46, 1.48, 1.40, 1.50, 1.50, // Tl–Rn
    2.60, 2.21, 2.15, 2.06, 2.00, 1.96, 1.90, 1.87, 1.80, 1.69, // Fr–Cm
];

/// Ion and residue names that name an element on their own (CHARMM, AMBER, GROMACS conventions),
/// checked against the residue name and the atom name.
const ION_NAMES: [(&str, u8); 23] = [
    ("NA", 11),
    ("SOD", 11),
    ("CL", 17),
    ("CLA", 17),
    ("K", 19),
    ("POT", 19),
    ("MG", 12),
    ("CA", 20),
    ("CAL", 20),
    ("ZN", 30),
    ("ZN2", 30),
    ("FE", 26),
    ("FE2", 26),
    ("MN", 25),
    ("CU", 29),
    ("CO", 27),
    ("NI", 28),
    ("CD", 48),
    ("LI", 3),
    ("RB", 37),
    ("CS", 55),
    ("BR", 35),
    ("HG", 80),
];

impl Element {
    /// An element that could not be determined.
    pub const UNKNOWN: Element = Element(0);
    /// Hydrogen.
    pub const H: Element = Element(1);
    /// Carbon.
    pub const C: Element = Element(6);
    /// Nitrogen.
    pub const N: Element = Element(7);
    /// Oxygen.
    pub const O: Element = Element(8);

    /// Colour of elements without an entry: grey-pink.
    pub const UNKNOWN_COLOUR: [f32; 3] = [0.75, 0.6, 0.68];
    /// Van der Waals radius used where none is tabulated, in Å.
    pub const DEFAULT_VDW_RADIUS: f32 = 2.0;
    /// Covalent radius used where none is tabulated, in Å.
    pub const DEFAULT_COVALENT_RADIUS: f32 = 1.5;

    /// Whether the element is known.
    pub fn is_known(self) -> bool {
        self.0 >= 1 && usize::from(self.0) <= SYMBOLS.len()
    }

    /// The element of an atomic number, unknown outside 1–118.
    pub fn from_atomic_number(z: i64) -> Element {
        match u8::try_from(z) {
            Ok(z) if z >= 1 && usize::from(z) <= SYMBOLS.len() => Element(z),
            _ => Element::UNKNOWN,
        }
    }

    /// The chemical symbol (`"C"`, `"Cl"`); `"X"` for unknown.
    pub fn symbol(self) -> &'static str {
        self.index().and_then(|i| SYMBOLS.get(i)).copied().unwrap_or("X")
    }

    /// The element a symbol names, ignoring case and surrounding whitespace (`"cl"`, `" CL"` → Cl).
    pub fn from_symbol(symbol: &str) -> Option<Element> {
        let s = symbol.trim();
        if s.is_empty() || s.len() > 2 {
            return None;
        }
        SYMBOLS.iter().position(|e| e.eq_ignore_ascii_case(s)).and_then(|i| u8::try_from(i + 1).ok()).map(Element)
    }

    /// The CPK colour as Jmol draws it, RGB in 0–1; grey-pink for unknown.
    pub fn colour(self) -> [f32; 3] {
        let Some(i) = self.index() else { return Self::UNKNOWN_COLOUR };
        let rgb = JMOL_COLOURS.get(i).or(JMOL_COLOURS.last()).copied().unwrap_or(0x909090);
        let c = |shift: u32| ((rgb >> shift) & 0xFF) as f32 / 255.0;
        [c(16), c(8), c(0)]
    }

    /// Van der Waals radius in Å; [`Element::DEFAULT_VDW_RADIUS`] where none is tabulated.
    pub fn vdw_radius(self) -> f32 {
        self.index().and_then(|i| VDW_RADII.get(i)).copied().filter(|&r| r > 0.0).unwrap_or(Self::DEFAULT_VDW_RADIUS)
    }

    /// Covalent (single-bond) radius in Å; [`Element::DEFAULT_COVALENT_RADIUS`] where none is tabulated.
    pub fn covalent_radius(self) -> f32 {
        self.index().and_then(|i| COVALENT_RADII.get(i)).copied().unwrap_or(Self::DEFAULT_COVALENT_RADIUS)
    }

    /// Whether the element has a stable isotope (up to bismuth, but technetium and promethium): what
    /// a two-letter guess from an atom's name may give. The others come only from an element column
    /// or a symbol written as such (`Pu`, `Cm`).
    pub fn occurs_in_molecules(self) -> bool {
        self.is_known() && self.0 <= 83 && self.0 != 43 && self.0 != 61
    }

    fn index(self) -> Option<usize> {
        self.is_known().then(|| usize::from(self.0) - 1)
    }

    /// Guess the element of an atom from its name, as MDAnalysis and VMD do.
    ///
    /// `atom_name` may be the raw PDB name field (columns 13–16, untrimmed): in a 4-character field a
    /// leading space or digit marks a one-letter element (`" CA "` is carbon), while a name starting in
    /// column 13 of a HETATM record holds a two-letter element (`"CA  "` of residue CA is calcium).
    /// Otherwise: water names (`OW`, `HW1`, `OH2`…) give O/H; an ion residue or HETATM whose atom is
    /// named like an ion (`NA`, `CL`, `K`, `MG`, `ZN`, `CA`, `SOD`, `CLA`…) gives the ion; digits and
    /// charges are stripped; a two-letter element is taken only where it cannot be a one-letter
    /// element followed by a Greek position letter (`CD`, `NE`, `HG`, `CA` are C, N, H, C), and never
    /// from a name starting with H (`HO`, `HS`, `HF` are hydrogens of a hydroxyl, a thiol…, as VMD
    /// and PyMOL take them); else the first letter. Unknown where nothing fits.
    pub fn guess_from_name(atom_name: &str, residue_name: &str, is_hetatm: bool) -> Element {
        let raw = atom_name.as_bytes();
        let mut name_buf = [0u8; 8];
        let name = upper_filtered(atom_name.trim(), &mut name_buf, |b| !b.is_ascii_whitespace());
        if name.is_empty() {
            return Element::UNKNOWN;
        }
        let mut residue_buf = [0u8; 8];
        let residue = upper_filtered(residue_name.trim(), &mut residue_buf, |b| b.is_ascii_alphanumeric());
        let mut letters_buf = [0u8; 8];
        let letters = upper_filtered(atom_name.trim(), &mut letters_buf, |b| b.is_ascii_alphabetic());
        let mut core_buf = [0u8; 8];
        let name_core = upper_filtered(atom_name.trim(), &mut core_buf, |b| b.is_ascii_alphanumeric());
        let from = |s: &[u8]| std::str::from_utf8(s).ok().and_then(Element::from_symbol);

        // Water.
        if matches!(name, b"OW" | b"OH2" | b"OW1" | b"O_W") {
            return Element::O;
        }
        if name.starts_with(b"HW") {
            return Element::H;
        }
        // Ions: a residue named like its only atom.
        let ion = |s: &[u8]| ION_NAMES.iter().find(|(n, _)| n.as_bytes() == s).map(|&(_, z)| Element(z));
        if let Some(e) = ion(name_core)
            && (residue == name_core || ion(residue) == Some(e))
        {
            return e;
        }
        // a name that is a two-letter element's symbol as written (`Na`, `Cl`, `Zn`: an XYZ's species
        // written into a GRO): that element. Organic atoms' names are capitals (`NA` is nitrogen A)
        if let [a, b] = atom_name.trim().as_bytes()
            && a.is_ascii_uppercase()
            && b.is_ascii_lowercase()
            && let Some(e) = from(&[*a, b.to_ascii_uppercase()])
        {
            return e;
        }
        // PDB column alignment of the raw four-character field.
        if raw.len() == 4 {
            let first = raw.first().copied().unwrap_or(b' ');
            let second = raw.get(1).copied().unwrap_or(b' ');
            if first == b' ' || first.is_ascii_digit() {
                return from(&[second]).unwrap_or(Element::UNKNOWN);
            }
            // (a four-character name starts in column 13 too: `HO12` and `HG11` are hydrogens of
            // a ligand, not holmium and mercury; `FE  ` and `CL1 ` are iron and chlorine)
            let four_letters = raw.get(2..4).is_some_and(|rest| rest.iter().all(u8::is_ascii_alphanumeric));
            if is_hetatm
                && second.is_ascii_alphabetic()
                && !(first == b'H' && four_letters)
                && let Some(e) = from(&[first, second]).filter(|e| e.occurs_in_molecules())
            {
                return e;
            }
        }
        let (Some(&first), second) = (letters.first(), letters.get(1).copied()) else {
            return Element::UNKNOWN;
        };
        if let Some(second) = second {
            // (phosphorus too: ATP's PA, PB and PG are its α, β and γ phosphates)
            let greek_position = matches!(first, b'C' | b'N' | b'O' | b'H' | b'S' | b'P')
                && matches!(second, b'A' | b'B' | b'G' | b'D' | b'E' | b'Z' | b'H');
            // a name starting with H is a hydrogen (HO and HS on a hydroxyl or a thiol, HF, HN):
            // holmium, hassium or hafnium come only from a column or an ion's residue, as above
            // and an element with no stable isotope is no atom's name: heme's CMA is a carbon, not
            // curium, a lipid's CN1 not copernicium
            if !greek_position
                && first != b'H'
                && let Some(e) = from(&[first, second]).filter(|e| e.occurs_in_molecules())
            {
                return e;
            }
        }
        from(&[first]).unwrap_or(Element::UNKNOWN)
    }
}

/// The first bytes of `s` that pass `keep`, upper-cased, into `buf` (at most its length): no allocation.
fn upper_filtered<'b>(s: &str, buf: &'b mut [u8; 8], keep: impl Fn(u8) -> bool) -> &'b [u8] {
    let mut n = 0;
    for b in s.bytes().filter(|&b| keep(b)) {
        let Some(slot) = buf.get_mut(n) else { break };
        *slot = b.to_ascii_uppercase();
        n += 1;
    }
    buf.get(..n).unwrap_or(&[])
}

impl std::fmt::Display for Element {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.symbol())
    }
}

#[cfg(test)]
mod tests {
    use super::Element;

    #[test]
    fn symbols_round_trip_for_every_element() {
        for z in 1..=118u8 {
            let e = Element(z);
            assert_eq!(Element::from_symbol(e.symbol()), Some(e));
            assert_eq!(Element::from_symbol(&e.symbol().to_ascii_uppercase()), Some(e));
        }
        assert_eq!(Element::from_symbol("Og"), Some(Element(118)));
        assert_eq!(Element::from_symbol("Xx"), None);
        assert_eq!(Element::UNKNOWN.symbol(), "X");
    }

    #[test]
    fn colours_and_radii() {
        assert_eq!(Element::O.colour(), [1.0, 13.0 / 255.0, 13.0 / 255.0]);
        assert_eq!(Element::UNKNOWN.colour(), Element::UNKNOWN_COLOUR);
        assert_eq!(Element::C.vdw_radius(), 1.70);
        assert_eq!(Element::H.vdw_radius(), 1.20);
        assert_eq!(Element(118).vdw_radius(), Element::DEFAULT_VDW_RADIUS);
        assert_eq!(Element::C.covalent_radius(), 0.76);
    }

    #[test]
    fn guessing_follows_pdb_conventions() {
        let g = Element::guess_from_name;
        let from_first = |name: &str| Element::from_symbol(&name[..1]).unwrap();
        assert_eq!(g(" CA ", "ALA", false), Element::C);
        assert_eq!(g("CA  ", "CA", true), Element(20));
        assert_eq!(g("CA", "ALA", false), Element::C);
        assert_eq!(g("CA", "CA", false), Element(20));
        assert_eq!(g("NA", "NA+", false), Element(11));
        assert_eq!(g("SOD", "SOD", false), Element(11));
        assert_eq!(g("CLA", "CLA", false), Element(17));
        assert_eq!(g("OW", "SOL", false), Element::O);
        assert_eq!(g("HW1", "SOL", false), Element::H);
        assert_eq!(g("HW2", "SOL", false), Element::H);
        assert_eq!(g("1HG2", "VAL", false), Element::H);
        assert_eq!(g("HG21", "VAL", false), Element::H);
        assert_eq!(g("CD1", "LEU", false), Element::C);
        assert_eq!(g("NE2", "HIS", false), Element::N);
        assert_eq!(g("OXT", "ALA", false), Element::O);
        assert_eq!(g("SG", "CYS", false), Element(16));
        assert_eq!(g("CL1", "LIG", true), Element(17));
        assert_eq!(g("FE", "HEM", true), Element(26));
        assert_eq!(g("ZN", "ZN", true), Element(30));
        // hydrogens whose second letter would make an element: a hydroxyl's, a thiol's, a lipid's
        for (name, residue) in
            [("HO", "SER"), ("HO1", "POPC"), ("HO4", "GLC"), ("HS", "CYS"), ("HF", "LIG"), ("HN", "ALA")]
        {
            assert_eq!(g(name, residue, false), Element::H, "{name} of {residue}");
        }
        // mercury as an ion, or in its PDB column; the H of a side chain's γ position stays H
        assert_eq!(g("HG", "HG", false), Element(80));
        assert_eq!(g("HG  ", "HG", true), Element(80));
        assert_eq!(g("HG", "SER", false), Element::H);
        // a symbol as written, an XYZ's species in a GRO written from it: sodium was nitrogen
        assert_eq!(g("Na", "UNK", false), Element(11));
        assert_eq!(g("Cl", "UNK", false), Element(17));
        assert_eq!(g("NA", "UNK", false), Element::N);
        // ATP's α, β and γ phosphorus; heme's methyl and a lipid's choline carbons: no
        // protactinium, lead, curium or copernicium from a name
        for (name, residue) in
            [("PA", "ATP"), ("PB", "ATP"), ("PG", "ATP"), ("CMA", "HEM"), ("CMB", "HEM"), ("CN1", "DPPC")]
        {
            assert_eq!(g(name, residue, false), from_first(name), "{name} of {residue}");
        }
        assert_eq!(g("CO", "B12", true), Element(27));
        assert_eq!(g("SE  ", "MSE", true), Element(34));
        assert_eq!(g("BR1", "LIG", false), Element(35));
        // a ligand's four-character hydrogen names start in column 13 as a two-letter element does
        for name in ["HO12", "HG11", "HS21", "HE2A"] {
            assert_eq!(g(name, "LIG", true), Element::H, "{name}");
        }
        assert_eq!(g("FE1 ", "FES", true), Element(26));
        assert_eq!(Element::from_symbol("Cm").map(Element::occurs_in_molecules), Some(false));
        assert_eq!(Element::from_symbol("Bi").map(Element::occurs_in_molecules), Some(true));
        assert_eq!(Element::from_symbol("Tc").map(Element::occurs_in_molecules), Some(false));
        assert_eq!(g("Xx", "UNK", false), Element::UNKNOWN);
        assert_eq!(g("", "", false), Element::UNKNOWN);
        assert_eq!(g("12", "", false), Element::UNKNOWN);
        assert_eq!(g("é€", "", false), Element::UNKNOWN);
    }
}
