//! Atom selections in the words VMD uses: `protein`, `not water`, `name CA CB`, `resid 10 to 20`,
//! `element C N and not hydrogen`, `(chain A or chain B) and backbone`, `same residue as within 5 of
//! protein`. A [`Selection`] is the atoms (file indices, ascending) that an expression matches in a
//! [`Topology`] at one frame's positions; the viewer and `atomcast render` draw only those. No GL
//! and no file reading here.
//!
//! The grammar, loosest first:
//!
//! ```text
//! expression := term ("or" term)*
//! term       := factor ("and" factor)*
//! factor     := "not" factor | "(" expression ")" | KEYWORD [expression] | FIELD value+
//!             | ("within" | "exwithin" | "pbwithin") DISTANCE "of" expression
//!             | "same" SAME_FIELD "as" expression
//! SAME_FIELD := residue | resid | resname | name | type | chain | element | index | serial
//! KEYWORD    := all | none | protein | backbone | sidechain | nucleic | ion | water | hydrogen
//! FIELD      := name | type | resname | chain                 (words; `*` matches any run,
//!                                                               `?` any one character;
//!                                                               'as written'; "a regex";
//!                                                               `A to B`, in byte order)
//!             | element                                       (symbols)
//!             | index | serial | resid                        (whole numbers, or `A to B`)
//!             | (index | serial | resid | x | y | z | beta) OP NUMBER
//!             | (name | type | resname | chain) (WORD_OP | OP) VALUE
//!             | element (eq | ne | == | !=) SYMBOL
//! OP         := < | <= | > | >= | == | !=
//! WORD_OP    := eq | ne | lt | le | gt | ge                (VMD's string comparisons)
//! ```
//!
//! A text field compared takes one value: `resname ne SOL` (every residue but SOL), `name eq CA`,
//! `resname lt LYS` (in the order of the words' bytes); `==`, `=` and `!=` compare it as written
//! too, and `<`, `<=`, `>`, `>=` as a number (`type < 3`). A comparison among a field's values is
//! refused (`name O=C` would read as O, = and C: `'O=C'` is the name).
//!
//! `protein` is, as in VMD, every residue with atoms named N, CA, C and a carbonyl O (OT1, OXT…),
//! whatever its name (GROMACS's HISA and CYS2, AMBER's NALA, modified residues such as SEP and CSO),
//! and the residues named as amino acids and their caps; `backbone` is its N, CA, C and O, and
//! the C-terminal oxygens (OT1, OT2, OXT, O1, O2; GROMOS's OC1, OC2), as VMD's.
//!
//! `index` counts atoms from 0 in the file's order, `serial` from 1 (the number the viewer shows for
//! a picked atom). `x`, `y` and `z` are the atom's coordinates (Å) at the frame given: `z > 40`
//! cuts a slab, and moves with the frame as `within` does. `beta` is the temperature factor (a
//! PDB's B-factor, 0 where the file gives none): `beta > 40`. Either takes values and ranges of
//! them too, as VMD's numeric fields do (`beta 0`, `z 10 to 20`). Both are f32s as read, compared
//! as the decimals the file wrote (`z == 10.88` is the atom whose file says 10.880, as in VMD,
//! which reads them as doubles). `type` is `name` under LAMMPS's word.
//! Names, residue names and chains compare as written (`*` any run, `?` any one character), or in single quotes exactly
//! as written, or in double quotes by a regular expression of the whole value, as VMD's do
//! (`name "C[AB]"` is `^(?:C[AB])$`), and `A to B` takes the values from A to B in the order of
//! their bytes, as VMD compares strings (`resname ALA to CYS`: ALA, ARG, ASN, ASP, CYS and any
//! other name between), or as numbers where A and B are whole numbers (a LAMMPS dump's `type 1 to
//! 3`, which VMD would take 10 into); `'to'` is a value named to. Elements by symbol, in any case
//! (`X`: of no known element, as `info` counts them). A field takes values up to the next word of
//! the grammar.
//! `within D of X`: the atoms whose centre lies at most D Å from the centre of an atom of X (those
//! included; no periodic images), at the positions given; `exwithin D of X`, as VMD's: the same
//! without the atoms of X; `pbwithin D of X`, as VMD's: the same as `within`
//! with the periodic images of X in the frame's cell (triclinic too, and any D: as many layers of
//! images as D reaches, up to 1000 images of an atom, and every atom once D passes half the cell's
//! edges summed; `within` where the frame has no cell); `same residue as X`: every atom of a
//! residue (chain, number, insertion code and name; an atom of no residue is one of its own) that
//! holds an atom of X; `same F as X` for another field F, as VMD's: every atom whose F is one an
//! atom of X has (`same resname as within 3 of ligand`: every residue of those names, wherever it
//! is; `same resid as`: of those numbers, in any chain).
//!
//! They bind as VMD's grammar binds them (its `AtomParser.y`): `not` tightest, then `and`, then
//! `or`; X after `of` or `as` is all that follows up to a closing parenthesis (`within 3 of resname
//! HEM and name FE` is within 3 Å of the haem's iron; `water and within 5 of protein`); and a
//! keyword with a selection right after it is both, that selection reaching as far (`protein
//! (backbone or name H)`, `protein within 5 of nucleic`, `protein name CA or name CB` the
//! protein's CA and CB).

use std::collections::HashSet;

use glam::{DMat3, DVec3};

use crate::io::{Cell, Element, Frame, Topology};

/// Residue names of the water models in common use (GROMACS, AMBER, CHARMM, PDB).
const WATER: [&str; 14] =
    ["SOL", "WAT", "HOH", "H2O", "TIP3", "TIP3P", "TIP4", "TIP4P", "TIP5", "TIP5P", "SPC", "SPCE", "T3P", "T4P"];

/// Residue names of amino acids: the twenty, their protonation and disulfide variants (AMBER,
/// CHARMM, GROMACS), and the usual caps.
const PROTEIN: [&str; 39] = [
    "ALA", "ARG", "ASN", "ASP", "CYS", "GLN", "GLU", "GLY", "HIS", "ILE", "LEU", "LYS", "MET", "PHE", "PRO", "SER",
    "THR", "TRP", "TYR", "VAL", "HID", "HIE", "HIP", "HSD", "HSE", "HSP", "CYX", "CYM", "ASH", "GLH", "LYN", "ARN",
    "MSE", "SEC", "PYL", "ACE", "NME", "NMA", "NH2",
];

/// Atom names of the protein backbone (with the C-terminal oxygens,
/// [`crate::pbc::C_TERMINAL_OXYGENS`], as VMD's terminal OT1, OT2, OXT, O1 and O2).
const BACKBONE: [&str; 4] = ["N", "CA", "C", "O"];

/// Atom names of a protein's main chain that are not its backbone: the amide and α hydrogens (H,
/// HN, the N-terminal H1–H3, CHARMM's HT1–HT3 and, on an N-terminal proline, HN1 and HN2; HA, and
/// glycine's two: HA1 and HA2 in GROMACS's force fields, HA2 and HA3 in the PDB's; the PDB's HXT on
/// the C-terminal OXT). `sidechain` is what is left of a residue without these and the backbone, as
/// GROMACS's SideChain group is.
const MAIN_CHAIN_HYDROGENS: [&str; 15] =
    ["H", "HN", "H1", "H2", "H3", "HT1", "HT2", "HT3", "HN1", "HN2", "HA", "HA1", "HA2", "HA3", "HXT"];

/// Residue names of nucleic acids: PDB's RNA and DNA, CHARMM's, and AMBER's (with their 5′ and 3′
/// ends).
const NUCLEIC: [&str; 43] = [
    "A", "C", "G", "T", "U", "DA", "DC", "DG", "DT", "DU", "RA", "RC", "RG", "RU", "ADE", "CYT", "GUA", "THY", "URA",
    "DA5", "DA3", "DC5", "DC3", "DG5", "DG3", "DT5", "DT3", "RA5", "RA3", "RC5", "RC3", "RG5", "RG3", "RU5", "RU3",
    "A5", "A3", "C5", "C3", "G5", "G3", "U5", "U3",
];

/// Atom names of the nucleic-acid backbone: the phosphate (both spellings of its oxygens) and the
/// sugar's C3′, C4′, C5′, O3′ and O5′ (with the prime, or the old `*`), as VMD's `backbone` takes
/// them.
const NUCLEIC_BACKBONE: [&str; 15] =
    ["P", "OP1", "OP2", "O1P", "O2P", "O3'", "O5'", "C3'", "C4'", "C5'", "O3*", "O5*", "C3*", "C4*", "C5*"];

/// Residue names of monatomic ions (PDB, CHARMM, AMBER, GROMACS).
const IONS: [&str; 36] = [
    "NA", "CL", "K", "MG", "CA", "ZN", "LI", "RB", "CS", "F", "BR", "IOD", "SOD", "CLA", "POT", "CAL", "CES", "LIT",
    "RUB", "MN", "CU", "CO", "NI", "CD", "HG", "BA", "SR", "FE2", "ZN2", "MG2", "CA2", "NA+", "CL-", "K+", "Na+",
    "Cl-",
];

/// The words of the grammar (keywords, fields and operators): they end a field's values.
pub const GRAMMAR_WORDS: [&str; 29] = [
    "and",
    "or",
    "not",
    "all",
    "none",
    "protein",
    "backbone",
    "sidechain",
    "nucleic",
    "ion",
    "ions",
    "water",
    "hydrogen",
    "name",
    "type",
    "resname",
    "element",
    "chain",
    "index",
    "serial",
    "resid",
    "x",
    "y",
    "z",
    "beta",
    "within",
    "exwithin",
    "pbwithin",
    "same",
];

/// The words that name atoms by themselves, VMD's `SINGLE` words; one with a selection right
/// after it is both (`protein (backbone or name H)`).
const KEYWORDS: [&str; 10] =
    ["all", "none", "protein", "backbone", "sidechain", "nucleic", "ion", "ions", "water", "hydrogen"];

/// Whether a factor begins with the word `text`: `(` or a word of the grammar but `and` and `or`
/// (after a keyword, such a word begins the selection joined to it).
fn starts_factor(text: &str) -> bool {
    text == "(" || (GRAMMAR_WORDS.contains(&text) && !matches!(text, "and" | "or"))
}

/// The comparisons a number field takes (`resid < 50`, `z >= 12.5`); `=` is `==`.
const COMPARISONS: [&str; 7] = ["<", "<=", ">", ">=", "==", "=", "!="];

/// VMD's comparisons of words: `resname ne SOL`, `name eq CA`; `lt`, `le`, `gt` and `ge` in the
/// order of the words' bytes, as VMD compares strings.
const WORD_COMPARISONS: [&str; 6] = ["eq", "ne", "lt", "le", "gt", "ge"];

/// Whether `word` compares (a number or a word), or is a run of the characters comparisons are
/// made of (`=~`, `!~`, `~`, which are none): it comes right after its field, not among values.
fn is_comparison(word: &str) -> bool {
    COMPARISONS.contains(&word)
        || WORD_COMPARISONS.contains(&word)
        || (!word.is_empty() && word.chars().all(|c| matches!(c, '<' | '>' | '=' | '!' | '~')))
}

/// Why a run of comparison characters ([`is_comparison`]) compares nothing (`=~`, `~`, `<>`).
fn no_comparison(word: &str) -> Option<&'static str> {
    if COMPARISONS.contains(&word) || WORD_COMPARISONS.contains(&word) || !is_comparison(word) {
        return None;
    }
    Some(match word.contains('~') {
        true => "not taken: a regular expression goes in double quotes (`name \"C.*\"`)",
        false => "not a comparison (<, <=, >, >=, ==, !=, or VMD's eq, ne, lt, le, gt, ge)",
    })
}

/// Whether `text OP value` holds for a comparison of words `op` ([`WORD_COMPARISONS`], or `==`,
/// `=` and `!=`, which compare words as written too).
fn compare_words(op: &str, text: &str, value: &str) -> bool {
    match op {
        "ne" | "!=" => text != value,
        "lt" => text < value,
        "le" => text <= value,
        "gt" => text > value,
        "ge" => text >= value,
        _ => text == value,
    }
}

/// A number typed against values held as f32s (coordinates, temperature factors), which stand for
/// the decimals a file wrote: a value compares as the shortest decimal that reads back as it. So
/// `z == 10.88` matches the atom whose file says 10.880 (its f32 is not the double 10.88), and
/// `x > 2.9999999` the atom at 3.000 (the typed number, rounded to the f32 nearest it, was 3 and
/// matched none), as VMD, which compares the file's numbers as doubles, has them.
struct F32Bound {
    typed: f64,
    nearest: f32,
    /// The shortest decimal of `nearest`, as a double.
    decimal: f64,
}

impl F32Bound {
    fn new(typed: f64) -> F32Bound {
        let nearest = typed as f32;
        let decimal = nearest.to_string().parse().unwrap_or(f64::from(nearest));
        F32Bound { typed, nearest, decimal }
    }

    /// Whether `value OP` the number typed holds: where `value` is not the f32 the number rounds
    /// to, the two order as the f32s do (rounding keeps order); where it is, as their decimals.
    fn compare(&self, op: &str, value: f32) -> bool {
        match value == self.nearest {
            true => compare(op, self.decimal, self.typed),
            false => compare(op, f64::from(value), f64::from(self.nearest)),
        }
    }
}

/// Whether `value OP bound` holds for the comparison `op` (one of [`COMPARISONS`]).
fn compare(op: &str, value: f64, bound: f64) -> bool {
    match op {
        "<" => value < bound,
        "<=" => value <= bound,
        ">" => value > bound,
        ">=" => value >= bound,
        "!=" => value != bound,
        _ => value == bound,
    }
}

/// The atoms an expression matched (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Selection {
    text: String,
    atoms: Vec<u32>,
    total: usize,
    /// The expression measures the frame (`within`, `pbwithin`, `x`, `y`, `z`): its atoms depend
    /// on the frame.
    moves: bool,
}

impl Selection {
    /// The atoms of `topology` that `text` matches, at `positions` (Å, file order: `within` measures
    /// there) in the periodic `cell` (`pbwithin`'s images). An error names the word and its column
    /// (from 1) where the expression stops making sense.
    pub fn parse(
        text: &str,
        topology: &Topology,
        positions: &[[f32; 3]],
        cell: Option<Cell>,
    ) -> Result<Selection, String> {
        let tokens = tokens(text).map_err(|at| {
            let column = column_in_shown(text, at);
            let how = match text.get(at..).and_then(|q| q.chars().next()) {
                Some('\'') => " (a single quote closes where a word ends: a space or a parenthesis after it)",
                _ => "",
            };
            format!("selection `{}`: the quote at column {column} is not closed{how}", text.trim())
        })?;
        let mut parser = Parser { text, tokens: &tokens, next: 0, topology, positions, cell, depth: 0, moves: false };
        let mask = parser.expression()?;
        if let Some(t) = parser.peek() {
            return Err(parser.error_at(t, "expected `and`, `or` or the end"));
        }
        let atoms = mask.iter().enumerate().filter(|&(_, &m)| m).map(|(i, _)| i as u32).collect();
        Ok(Selection { text: text.trim().to_string(), atoms, total: topology.len(), moves: parser.moves })
    }

    /// The same expression at another frame's `positions` and `cell`: itself where its atoms cannot
    /// depend on the frame (no `within`, `pbwithin`, `x`, `y` or `z`), as VMD's "update selection
    /// every frame" does.
    pub fn at(&self, topology: &Topology, positions: &[[f32; 3]], cell: Option<Cell>) -> Result<Selection, String> {
        if self.moves { Selection::parse(&self.text, topology, positions, cell) } else { Ok(self.clone()) }
    }

    /// Whether the atoms matched depend on the frame (the expression measures it: `within`,
    /// `pbwithin`, `x`, `y`, `z`).
    pub fn moves(&self) -> bool {
        self.moves
    }

    /// The expression, as given (trimmed).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The atoms matched, file indices in increasing order.
    pub fn atoms(&self) -> &[u32] {
        &self.atoms
    }

    /// How many atoms of each frame must be read to show the atoms matched (see
    /// [`crate::io::TrajectoryReader::read_frame_atoms`]): up to the last of them, and on to the end
    /// of its molecule where `molecules` are to be made whole; every atom (`usize::MAX`) where
    /// the selection is made again at each frame (`update`), since any atom may come in then.
    pub fn atoms_read(&self, update: bool, molecules: Option<&crate::pbc::Molecules>) -> usize {
        if update && self.moves {
            return usize::MAX;
        }
        let end = self.atoms.last().map_or(0, |&a| a as usize + 1);
        molecules.map_or(end, |m| m.cover(end))
    }

    /// How many atoms matched.
    pub fn len(&self) -> usize {
        self.atoms.len()
    }

    /// Whether no atom matched.
    pub fn is_empty(&self) -> bool {
        self.atoms.is_empty()
    }

    /// Whether every atom of the topology matched (nothing to leave out).
    pub fn is_everything(&self) -> bool {
        self.atoms.len() == self.total
    }

    /// Into `into` (cleared first), the entries of a per-atom array (file order) for the atoms
    /// matched, in order; the default where `all` is shorter.
    pub fn gather<T: Copy + Default>(&self, all: &[T], into: &mut Vec<T>) {
        into.clear();
        into.extend(self.atoms.iter().map(|&i| all.get(i as usize).copied().unwrap_or_default()));
    }

    /// The atoms matched as a topology of their own (in order), with the bonds between them.
    pub fn topology(&self, all: &Topology) -> Topology {
        let atoms = self.atoms.iter().filter_map(|&i| all.atoms.get(i as usize).cloned()).collect();
        // the new index of each matched atom: its rank among them (binary search, no table per atom)
        let new_index = |i: u32| self.atoms.binary_search(&i).ok().map(|k| k as u32);
        let bonds = all.bonds.iter().filter_map(|&[a, b]| Some([new_index(a)?, new_index(b)?])).collect();
        Topology { atoms, bonds }
    }

    /// Into `into`, the frame `all` with only the atoms matched (the cell and times unchanged).
    pub fn frame(&self, all: &Frame, into: &mut Frame) {
        self.gather(&all.positions, &mut into.positions);
        into.cell = all.cell;
        into.cell_origin = all.cell_origin;
        into.time = all.time;
        into.step = all.step;
    }

    /// [`Selection::gather`] into a new vector.
    pub fn gathered<T: Copy + Default>(&self, all: &[T]) -> Vec<T> {
        let mut out = Vec::with_capacity(self.atoms.len());
        self.gather(all, &mut out);
        out
    }
}

/// A word or a parenthesis and the byte offset where it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Token<'a> {
    text: &'a str,
    at: usize,
}

/// The words of `text`. A value in quotes is one word whatever it holds (`name 'O=C'`, a name
/// with a space or a parenthesis), kept with its quotes so that it is never a word of the grammar;
/// [`Parser::word_tokens`] takes them off. A double quote closes at the next double quote; a
/// single quote opens only where a word starts (`C1'` is a name with a prime) and closes at the
/// next one that ends a word (`'C1''` is `C1'`). `Err`: the byte offset of a quote not closed.
fn tokens(text: &str) -> Result<Vec<Token<'_>>, usize> {
    let mut out = Vec::new();
    let mut start = None;
    let is_op = |c: char| matches!(c, '<' | '>' | '=' | '!' | '~');
    let ends_word = |c: Option<char>| c.is_none_or(|c| c.is_whitespace() || c == '(' || c == ')');
    // the end of the quoted value being passed over
    let mut quoted_until = 0;
    for (i, c) in text.char_indices() {
        if i < quoted_until {
            continue;
        }
        if c == '"' || (c == '\'' && start.is_none()) {
            if let Some(s) = start.take() {
                out.push(Token { text: &text[s..i], at: s });
            }
            let rest = text.get(i + 1..).unwrap_or_default();
            let close = if c == '"' {
                rest.find('"')
            } else {
                rest.match_indices('\'')
                    .map(|(k, _)| k)
                    .find(|&k| ends_word(rest.get(k + 1..).and_then(|r| r.chars().next())))
            };
            quoted_until = i + 1 + close.ok_or(i)? + 1;
            out.push(Token { text: &text[i..quoted_until], at: i });
            continue;
        }
        // a run of comparison characters is a word of its own (`resid<50`)
        if let Some(s) = start
            && text[s..i].chars().all(is_op) != is_op(c)
        {
            out.push(Token { text: &text[s..i], at: s });
            start = None;
        }
        let boundary = c.is_whitespace() || c == '(' || c == ')';
        if boundary {
            if let Some(s) = start.take() {
                out.push(Token { text: &text[s..i], at: s });
            }
            if c == '(' || c == ')' {
                out.push(Token { text: &text[i..i + 1], at: i });
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push(Token { text: &text[s..], at: s });
    }
    Ok(out)
}

struct Parser<'a> {
    text: &'a str,
    tokens: &'a [Token<'a>],
    next: usize,
    topology: &'a Topology,
    positions: &'a [[f32; 3]],
    cell: Option<Cell>,
    /// How deep the factor being read is nested (`not`, `(`, `within`, `same`).
    depth: usize,
    /// A word that measures the frame was read (`within`, `pbwithin`, `x`, `y`, `z`).
    moves: bool,
}

/// The column (from 1, in characters) of byte `at` of `text` in the expression as an error quotes
/// it: trimmed of the spaces before it.
fn column_in_shown(text: &str, at: usize) -> usize {
    let lead = text.len() - text.trim_start().len();
    text.get(lead.min(at)..at).map_or(0, |s| s.chars().count()) + 1
}

/// The deepest nesting an expression may have (so that a pasted one cannot exhaust the stack).
const MAX_DEPTH: usize = 200;

/// The characters of an expression an error quotes.
const SHOWN_CHARS: usize = 120;

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<Token<'a>> {
        self.tokens.get(self.next).copied()
    }

    fn take(&mut self) -> Option<Token<'a>> {
        let t = self.peek();
        self.next += usize::from(t.is_some());
        t
    }

    fn error_at(&self, t: Token, what: &str) -> String {
        let column = column_in_shown(self.text, t.at);
        format!("selection `{}`: `{}` at column {column}: {what}", self.shown(), t.text)
    }

    fn error_at_end(&self, what: &str) -> String {
        format!("selection `{}`: at the end: {what}", self.shown())
    }

    /// The expression as an error quotes it: its first [`SHOWN_CHARS`] characters (a pasted one can
    /// be long).
    fn shown(&self) -> String {
        let text = self.text.trim();
        match text.char_indices().nth(SHOWN_CHARS) {
            Some((cut, _)) => format!("{}…", text.get(..cut).unwrap_or(text)),
            None => text.to_string(),
        }
    }

    fn expression(&mut self) -> Result<Vec<bool>, String> {
        let mut mask = self.term()?;
        while self.peek().is_some_and(|t| t.text == "or") {
            self.take();
            let other = self.term()?;
            mask.iter_mut().zip(other).for_each(|(m, o)| *m |= o);
        }
        Ok(mask)
    }

    fn term(&mut self) -> Result<Vec<bool>, String> {
        let mut mask = self.factor()?;
        while self.peek().is_some_and(|t| t.text == "and") {
            self.take();
            let other = self.factor()?;
            mask.iter_mut().zip(other).for_each(|(m, o)| *m &= o);
        }
        Ok(mask)
    }

    fn factor(&mut self) -> Result<Vec<bool>, String> {
        let Some(t) = self.take() else {
            return Err(self.error_at_end("expected a keyword, a field or `(`"));
        };
        if self.depth >= MAX_DEPTH {
            return Err(self.error_at(t, &format!("nested more than {MAX_DEPTH} deep")));
        }
        self.depth += 1;
        let mask = self.factor_at(t);
        self.depth -= 1;
        mask
    }

    fn factor_at(&mut self, t: Token<'a>) -> Result<Vec<bool>, String> {
        let atoms = &self.topology.atoms;
        let each = |f: &dyn Fn(&crate::io::Atom) -> bool| atoms.iter().map(f).collect::<Vec<bool>>();
        let mask = match t.text {
            "not" => {
                let mut m = self.factor()?;
                m.iter_mut().for_each(|v| *v = !*v);
                m
            }
            "(" => {
                let m = self.expression()?;
                match self.take() {
                    Some(close) if close.text == ")" => m,
                    Some(other) => return Err(self.error_at(other, "expected `)`")),
                    None => return Err(self.error_at_end("expected `)`")),
                }
            }
            word @ ("within" | "exwithin" | "pbwithin") => {
                let distance = match self.take() {
                    Some(d) => match d.text.parse::<f64>() {
                        Ok(v) if v.is_finite() && v >= 0.0 => v,
                        _ => {
                            return Err(
                                self.error_at(d, &format!("`{word}` needs a distance in Å (a number, 0 or more)"))
                            );
                        }
                    },
                    None => return Err(self.error_at_end(&format!("`{word}` needs a distance in Å"))),
                };
                self.expect("of", &format!("`{word} D` needs `of`"))?;
                // all that follows, as far as it goes (VMD's grammar: `within 3 of resname HEM and
                // name FE` is within 3 Å of the haem's iron)
                let of = self.expression()?;
                self.moves = true;
                let periodic = self.cell.filter(|_| word == "pbwithin").and_then(|c| PeriodicCell::new(c, distance));
                match periodic {
                    Some(cell) => match cell.within(self.positions, &of) {
                        Some(mask) => mask,
                        None => {
                            return Err(self.error_at(
                                t,
                                &format!(
                                    "{} Å reaches too many periodic images of the cell",
                                    crate::io::text::number_text(distance)
                                ),
                            ));
                        }
                    },
                    None if word == "exwithin" => {
                        // VMD's: within, the atoms of X themselves left out
                        let mut near = within(self.positions, &of, distance);
                        near.iter_mut().zip(&of).for_each(|(n, &o)| *n &= !o);
                        near
                    }
                    None => within(self.positions, &of, distance),
                }
            }
            "same" => {
                let field = match self.take() {
                    Some(f) if SAME_FIELDS.contains(&f.text) => f.text,
                    Some(f) => return Err(self.error_at(f, SAME_NEEDS)),
                    None => return Err(self.error_at_end(SAME_NEEDS)),
                };
                self.expect("as", &format!("`same {field}` needs `as`"))?;
                let of = self.expression()?;
                same_as(atoms, field, &of)
            }
            // a keyword with a selection right after it: both, the selection reaching as far as
            // it goes (VMD's `SINGLE selection`, below `or`: `protein name CA or name CB` is the
            // protein's CA and CB)
            k if KEYWORDS.contains(&k) && self.peek().is_some_and(|n| starts_factor(n.text)) => {
                let mut m = self.keyword(k);
                let rest = self.expression()?;
                m.iter_mut().zip(rest).for_each(|(m, r)| *m &= r);
                m
            }
            k if KEYWORDS.contains(&k) => self.keyword(k),
            "name" | "type" | "resname" | "chain" => {
                let kind = t.text;
                match self.word_comparison(t)? {
                    // `<` and the like compare numbers (a LAMMPS dump's `type < 3`), as VMD's do
                    Some((op, value)) if COMPARISONS.contains(&op.text) && !matches!(op.text, "==" | "=" | "!=") => {
                        let bound = value.text.parse::<f64>().ok().filter(|b| b.is_finite()).ok_or_else(|| {
                            self.error_at(
                                value,
                                &format!("`{}` compares numbers: words compare with lt, le, gt or ge", op.text),
                            )
                        })?;
                        each(&|a| text_field(a, kind).parse::<f64>().is_ok_and(|v| compare(op.text, v, bound)))
                    }
                    Some((op, value)) => each(&|a| compare_words(op.text, text_field(a, kind), value.text)),
                    None => {
                        // words as written are looked up at once, the rest (wildcards, regular
                        // expressions, ranges) tried in turn: 8,000 names cost what one does
                        let (exact, others): (Vec<Pattern>, Vec<Pattern>) =
                            self.patterns(t)?.into_iter().partition(|p| p.exact().is_some());
                        let exact: HashSet<&str> = exact.iter().filter_map(Pattern::exact).collect();
                        each(&|a| {
                            let v = text_field(a, kind);
                            exact.contains(v) || others.iter().any(|p| p.matches(v))
                        })
                    }
                }
            }
            "element" if self.peek().is_some_and(|o| is_comparison(o.text)) => {
                let Some((op, value)) = self.word_comparison(t)? else {
                    return Err(self.error_at(t, "needs a symbol"));
                };
                if !matches!(op.text, "eq" | "==" | "=" | "ne" | "!=") {
                    return Err(self.error_at(op, "an element compares only as equal (==, eq) or not (!=, ne)"));
                }
                let e = match Element::from_symbol(value.text) {
                    Some(e) => e,
                    None if value.text.eq_ignore_ascii_case("X") => Element::UNKNOWN,
                    None => return Err(self.error_at(value, "not an element symbol (X: of no known element)")),
                };
                let equal = matches!(op.text, "eq" | "==" | "=");
                each(&|a| (a.element == e) == equal)
            }
            "element" => {
                let mut wanted = HashSet::new();
                for w in self.word_tokens(t)? {
                    // X: an atom of no known element, as `info` lists them (VMD's X too)
                    let e = match Element::from_symbol(w.text) {
                        Some(e) => e,
                        None if w.text.eq_ignore_ascii_case("X") => Element::UNKNOWN,
                        None => return Err(self.error_at(w, "not an element symbol (X: of no known element)")),
                    };
                    wanted.insert(e);
                }
                each(&|a| wanted.contains(&a.element))
            }
            "index" | "serial" | "resid" => {
                let value = |i: usize, a: &crate::io::Atom| match t.text {
                    "index" => i as i64,
                    "serial" => i as i64 + 1,
                    _ => a.residue_number,
                };
                if let Some((op, bound)) = self.comparison(t, false)? {
                    atoms.iter().enumerate().map(|(i, a)| compare(op, value(i, a) as f64, bound)).collect()
                } else {
                    let ranges = self.ranges(t)?;
                    atoms.iter().enumerate().map(|(i, a)| ranges.iter().any(|r| r.contains(&value(i, a)))).collect()
                }
            }
            // the values are f32s as read, compared as the decimals the file wrote ([`F32Bound`])
            // (or values and ranges of them, as VMD's `beta 0`, `x 10 to 20`)
            "beta" => {
                let matches = self.number_test(t)?;
                atoms.iter().map(|a| matches(a.beta)).collect()
            }
            "x" | "y" | "z" => {
                let matches = self.number_test(t)?;
                let axis = usize::from(t.text == "y") + 2 * usize::from(t.text == "z");
                self.moves = true;
                let at = |i: usize| self.positions.get(i).and_then(|p| p.get(axis)).copied().filter(|v| v.is_finite());
                (0..atoms.len()).map(|i| at(i).is_some_and(&matches)).collect()
            }
            _ => {
                let what = match t.text {
                    ")" => "unexpected `)`",
                    w if GRAMMAR_WORDS.contains(&w) || ["to", "of", "as"].contains(&w) => {
                        "out of place: a term begins here"
                    }
                    _ => "unknown word",
                };
                let starts = GRAMMAR_WORDS.iter().filter(|w| !["and", "or"].contains(w)).copied();
                return Err(
                    self.error_at(t, &format!("{what}; expected one of {}", starts.collect::<Vec<_>>().join(", ")))
                );
            }
        };
        Ok(mask)
    }

    /// The atoms keyword `k` (one of [`KEYWORDS`]) names.
    fn keyword(&self, k: &str) -> Vec<bool> {
        let atoms = &self.topology.atoms;
        let each = |f: &dyn Fn(&crate::io::Atom) -> bool| atoms.iter().map(f).collect::<Vec<bool>>();
        // each atom, and whether its residue is protein's (the keywords that need it)
        let each_in_protein = |f: &dyn Fn(&crate::io::Atom, bool) -> bool| {
            atoms.iter().zip(protein_atoms(atoms)).map(|(a, p)| f(a, p)).collect::<Vec<bool>>()
        };
        match k {
            "all" => vec![true; atoms.len()],
            "none" => vec![false; atoms.len()],
            "protein" => protein_atoms(atoms),
            "backbone" => each_in_protein(&|a, protein| {
                let name = a.name.as_str();
                (protein && (BACKBONE.contains(&name) || crate::pbc::C_TERMINAL_OXYGENS.contains(&name)))
                    || (NUCLEIC.contains(&a.residue_name.as_str()) && NUCLEIC_BACKBONE.contains(&name))
            }),
            "sidechain" => each_in_protein(&|a, protein| {
                let name = a.name.as_str();
                protein
                    && !BACKBONE.contains(&name)
                    && !crate::pbc::C_TERMINAL_OXYGENS.contains(&name)
                    && !MAIN_CHAIN_HYDROGENS.contains(&name)
            }),
            "nucleic" => each(&|a| NUCLEIC.contains(&a.residue_name.as_str())),
            "ion" | "ions" => each(&|a| IONS.contains(&a.residue_name.as_str())),
            "water" => each(&|a| WATER.contains(&a.residue_name.as_str())),
            "hydrogen" => each(&|a| a.element == Element::from_symbol("H").unwrap_or(Element::UNKNOWN)),
            _ => vec![false; atoms.len()],
        }
    }

    /// After `field`, a comparison and its number (`< 50`), where one follows; with `required`, an
    /// error where none does.
    fn comparison(&mut self, field: Token, required: bool) -> Result<Option<(&'a str, f64)>, String> {
        let op = match self.peek() {
            Some(o) if COMPARISONS.contains(&o.text) => o,
            other if required => {
                let what = format!("`{}` needs a comparison and a number (`{} > 10`)", field.text, field.text);
                return Err(match other {
                    Some(o) => self.error_at(o, &what),
                    None => self.error_at_end(&what),
                });
            }
            _ => return Ok(None),
        };
        self.take();
        let what = format!("`{}` needs a number after it", op.text);
        match self.take() {
            Some(n) => match n.text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some((op.text, v))),
                _ => Err(self.error_at(n, &what)),
            },
            None => Err(self.error_at_end(&what)),
        }
    }

    /// After a field of f32 values (`beta`, `x`, `y`, `z`): a comparison and its number (`x > 10`),
    /// or values and ranges of them (`beta 0`, `x 10 to 20 30`, each end included, as VMD has
    /// them); the test of a value, each number taken as [`F32Bound`] does.
    fn number_test(&mut self, field: Token) -> Result<impl Fn(f32) -> bool + use<>, String> {
        let tests: Vec<(&'static str, F32Bound, Option<F32Bound>)> = match self.comparison(field, false)? {
            Some((op, bound)) => {
                let op = COMPARISONS.iter().find(|&&c| c == op).copied().unwrap_or("==");
                vec![(op, F32Bound::new(bound), None)]
            }
            None => {
                if self.peek().is_none_or(|t| GRAMMAR_WORDS.contains(&t.text) || t.text == "(" || t.text == ")") {
                    let what =
                        format!("`{}` needs a comparison and a number (`{} > 10`), or values", field.text, field.text);
                    return Err(match self.peek() {
                        Some(t) => self.error_at(t, &what),
                        None => self.error_at_end(&what),
                    });
                }
                let parse = |t: Token| t.text.parse::<f64>().ok().filter(|v| v.is_finite()).map(F32Bound::new);
                let ranges = self.numbers_and_ranges(field, parse, "not a number")?;
                ranges.into_iter().map(|(lo, hi)| (if hi.is_some() { ">=" } else { "==" }, lo, hi)).collect()
            }
        };
        Ok(move |v: f32| {
            tests.iter().any(|(op, lo, hi)| match hi {
                Some(hi) => lo.compare(">=", v) && hi.compare("<=", v),
                None => lo.compare(op, v),
            })
        })
    }

    /// After a text field, a comparison and its one value (`resname ne SOL`, `name == CA`, `type <
    /// 3`), where one follows; the value without its quotes.
    fn word_comparison(&mut self, field: Token) -> Result<Option<(Token<'a>, Token<'a>)>, String> {
        let Some(op) = self.peek().filter(|o| is_comparison(o.text)) else { return Ok(None) };
        if let Some(what) = no_comparison(op.text) {
            return Err(self.error_at(op, what));
        }
        self.take();
        let what = format!("`{} {}` needs a value after it", field.text, op.text);
        match self.take() {
            // x, y and z are fields only before a comparison: here values (`chain == x`)
            Some(v)
                if v.text == "("
                    || v.text == ")"
                    || (GRAMMAR_WORDS.contains(&v.text) && !matches!(v.text, "x" | "y" | "z"))
                    || is_comparison(v.text) =>
            {
                Err(self.error_at(v, &what))
            }
            Some(v) => Ok(Some((op, Token { text: unquoted(v.text).0, ..v }))),
            None => Err(self.error_at_end(&what)),
        }
    }

    /// Take the word `word`, or fail with `what`.
    fn expect(&mut self, word: &str, what: &str) -> Result<(), String> {
        match self.take() {
            Some(t) if t.text == word => Ok(()),
            Some(t) => Err(self.error_at(t, what)),
            None => Err(self.error_at_end(what)),
        }
    }

    /// The values after `field`: the words up to the next word of the grammar or parenthesis (at
    /// least one).
    fn word_tokens(&mut self, field: Token) -> Result<Vec<Token<'a>>, String> {
        let mut out = Vec::new();
        while let Some(t) = self.peek() {
            // x, y and z end the values only as fields, before a comparison (`chain x` is a chain)
            let compared = self.tokens.get(self.next + 1).is_some_and(|n| COMPARISONS.contains(&n.text));
            let grammar = GRAMMAR_WORDS.contains(&t.text) && (!matches!(t.text, "x" | "y" | "z") || compared);
            if t.text == "(" || t.text == ")" || grammar {
                break;
            }
            // a comparison among values would be taken for one (`resname != SOL`, `name O=C`)
            if let Some(what) = no_comparison(t.text) {
                return Err(self.error_at(t, what));
            }
            if is_comparison(t.text) {
                let what = match out.is_empty() {
                    true => format!("`{}` compares numbers with <, <=, >, >=, == and !=", field.text),
                    false => {
                        format!("a comparison comes right after its field, with one value (`{} != X`)", field.text)
                    }
                };
                return Err(self.error_at(t, &what));
            }
            // a quoted value is the text between its quotes
            out.push(Token { text: unquoted(t.text).0, ..t });
            self.take();
        }
        if out.is_empty() {
            let what = format!("`{}` needs at least one value", field.text);
            return Err(match self.peek() {
                Some(t) => self.error_at(t, &what),
                None => self.error_at_end(&what),
            });
        }
        Ok(out)
    }

    /// The values after a text field: a word as a pattern where `*` is any run, a value in single
    /// quotes as written, one in double quotes as a regular expression of the whole value (VMD's:
    /// `name "C[AB]"`, `resname "GL."`), and `A to B` the values from A to B, both included
    /// ([`Pattern::Range`]: VMD's `resname ALA to CYS` holds ALA, ARG, ASN, ASP, CYS and any name
    /// between).
    fn patterns(&mut self, field: Token) -> Result<Vec<Pattern<'a>>, String> {
        // the raw words (their quotes kept) of the values word_tokens takes
        let first = self.next;
        let values = self.word_tokens(field)?;
        let raw = self.tokens.get(first..first + values.len()).unwrap_or_default();
        let is_to = |i: usize| raw.get(i).is_some_and(|r| r.text == "to");
        // a range's ends are values as written: a pattern or a regular expression has no place
        let plain = |i: usize| {
            let r = raw.get(i).copied().unwrap_or(field);
            match unquoted(r.text).1 {
                Some('"') => Err(self.error_at(r, "a range takes values as written, not a regular expression")),
                None if r.text.contains(['*', '?']) => {
                    Err(self.error_at(r, "a range takes values as written, not a pattern"))
                }
                _ => Ok(()),
            }
        };
        let mut out = Vec::new();
        let mut i = 0;
        while let (Some(v), Some(r)) = (values.get(i), raw.get(i)) {
            if is_to(i) {
                // first, or right after a range (`A to B to C`): `to` joins two values
                return Err(self.error_at(*r, "needs a value of its own before it (write 'to' for the value)"));
            }
            if is_to(i + 1) {
                let Some(hi) = values.get(i + 2).filter(|_| !is_to(i + 2)) else {
                    // where the value is missing: the end of the text, or what follows `to`
                    return Err(match raw.get(i + 1) {
                        Some(to) if i + 2 < values.len() || self.peek().is_some() => {
                            self.error_at(*to, "needs a value after it")
                        }
                        _ => self.error_at_end("`to` needs a value after it"),
                    });
                };
                plain(i)?;
                plain(i + 2)?;
                out.push(Pattern::Range(v.text, hi.text));
                i += 3;
                continue;
            }
            out.push(match unquoted(r.text).1 {
                None => Pattern::Glob(v.text),
                Some('"') => regex::Regex::new(&format!("^(?:{})$", v.text)).map(Pattern::Regex).map_err(|e| {
                    self.error_at(*r, &format!("not a regular expression ({})", first_line(&e.to_string())))
                })?,
                Some(_) => Pattern::Literal(v.text),
            });
            i += 1;
        }
        Ok(out)
    }

    /// Whole numbers and `A to B` ranges (inclusive) after `field`.
    fn ranges(&mut self, field: Token) -> Result<Vec<std::ops::RangeInclusive<i64>>, String> {
        let parse = |t: Token| t.text.parse::<i64>().ok();
        let ranges = self.numbers_and_ranges(field, parse, "not a whole number")?;
        Ok(ranges.into_iter().map(|(lo, hi)| lo..=hi.unwrap_or(lo)).collect())
    }

    /// The values after `field`, each a number (`parse`; `not_one` where it is none) or a range
    /// `A to B` of two: `(A, None)` or `(A, Some(B))`.
    fn numbers_and_ranges<T>(
        &mut self,
        field: Token,
        parse: impl Fn(Token) -> Option<T>,
        not_one: &str,
    ) -> Result<Vec<(T, Option<T>)>, String> {
        let words = self.word_tokens(field)?;
        let number = |t: Token| parse(t).ok_or_else(|| self.error_at(t, not_one));
        let mut out = Vec::new();
        let mut i = 0;
        while let Some(&w) = words.get(i) {
            let lo = number(w)?;
            if let Some(&to) = words.get(i + 1).filter(|t| t.text == "to") {
                let hi = match words.get(i + 2) {
                    Some(&h) => number(h)?,
                    // where the number is missing: the end of the text, or what follows `to`
                    None if self.text.get(to.at + to.text.len()..).is_none_or(|rest| rest.trim().is_empty()) => {
                        return Err(self.error_at_end("`to` needs a number after it"));
                    }
                    None => return Err(self.error_at(to, "needs a number after it")),
                };
                out.push((lo, Some(hi)));
                i += 3;
            } else {
                out.push((lo, None));
                i += 1;
            }
        }
        Ok(out)
    }
}

/// Per atom: whether its centre lies at most `distance` Å from the centre of an atom of `of` (atoms
/// past the end of `positions`, and any coordinate not a number, are never within). A grid of cells
/// `distance` wide holds `of`'s atoms, so each atom looks at the 27 cells around its own.
fn within(positions: &[[f32; 3]], of: &[bool], distance: f64) -> Vec<bool> {
    let at = |i: usize| atom_at(positions, i);
    let centres = of.iter().enumerate().filter(|&(_, &m)| m).filter_map(|(i, _)| at(i));
    near_any(centres, (0..of.len()).map(at), distance)
}

/// Atom `i`'s centre, where it is given and a number.
fn atom_at(positions: &[[f32; 3]], i: usize) -> Option<DVec3> {
    positions.get(i).map(|p| DVec3::from_array(p.map(f64::from))).filter(|p| p.is_finite())
}

/// For each of `points` (none: false), whether it lies at most `distance` from one of `centres`: a
/// grid of cells `distance` wide holds the centres, so each point looks at the 27 cells around its own.
fn near_any(
    centres: impl Iterator<Item = DVec3>,
    points: impl Iterator<Item = Option<DVec3>>,
    distance: f64,
) -> Vec<bool> {
    let cell_size = distance.max(1e-3);
    let cell = |p: DVec3| (p / cell_size).floor().as_i64vec3();
    let mut cells: std::collections::HashMap<glam::I64Vec3, Vec<DVec3>> = std::collections::HashMap::new();
    for p in centres {
        cells.entry(cell(p)).or_default().push(p);
    }
    let d2 = distance * distance;
    points
        .map(|p| {
            let Some(p) = p else { return false };
            let c = cell(p);
            (-1..=1).any(|x| {
                (-1..=1).any(|y| {
                    (-1..=1).any(|z| {
                        cells
                            // a cell index past i64's range saturates (3e38 Å over cells of
                            // 1e-3 Å): the cells beside it saturate too, and the distance decides
                            .get(&c.saturating_add(glam::I64Vec3::new(x, y, z)))
                            .is_some_and(|near| near.iter().any(|q| q.distance_squared(p) <= d2))
                    })
                })
            })
        })
        .collect()
}

/// A periodic cell for `pbwithin` at one distance: the atoms are wrapped into it, and the centres
/// measured from are repeated in every image that lies within the distance of the cell.
struct PeriodicCell {
    /// The cell vectors as columns (`m · f` is the point at fractional coordinates `f`).
    m: DMat3,
    inverse: DMat3,
    distance: f64,
    /// Per axis, the distance as a fraction of the cell's height across that axis's faces.
    margin: [f64; 3],
}

/// Images per centre beyond which `pbwithin` refuses (a distance many times the cell).
const MAX_IMAGES: f64 = 1000.0;
/// Images in all beyond which `pbwithin` refuses (≈ 500 MB of centres and their grid).
const MAX_IMAGES_IN_ALL: f64 = 2e7;

impl PeriodicCell {
    /// `None` where the cell is degenerate (flat, or not numbers).
    fn new(cell: Cell, distance: f64) -> Option<PeriodicCell> {
        let (m, inverse) = crate::pbc::cell_matrix(cell)?;
        let volume = m.determinant().abs();
        // the height across the faces spanned by the other two vectors
        let height = |a: DVec3, b: DVec3| volume / a.cross(b).length();
        let heights = [height(m.y_axis, m.z_axis), height(m.z_axis, m.x_axis), height(m.x_axis, m.y_axis)];
        Some(PeriodicCell { m, inverse, distance, margin: heights.map(|h| distance / h) })
    }

    /// The point `p` moved by whole cell vectors into the cell.
    fn wrapped(&self, p: DVec3) -> DVec3 {
        let f = self.inverse * p;
        self.m * (f - f.floor())
    }

    /// [`within`] with the periodic images of `of`'s atoms; `None` where the distance reaches more
    /// than [`MAX_IMAGES`] images of each, or those images would be more than
    /// [`MAX_IMAGES_IN_ALL`] (the cell comes from the file: it may be tiny, or nearly flat).
    fn within(&self, positions: &[[f32; 3]], of: &[bool]) -> Option<Vec<bool>> {
        // a distance past half the cell's edges summed reaches an image of every centre from any
        // point (the difference of two points, moved by whole vectors, is at most half each edge
        // along each): every atom with a position, whatever the images would number
        let reach = 0.5 * (self.m.x_axis.length() + self.m.y_axis.length() + self.m.z_axis.length());
        let any_centre = of.iter().enumerate().any(|(i, &m)| m && atom_at(positions, i).is_some());
        if any_centre && self.distance >= reach {
            return Some((0..of.len()).map(|i| atom_at(positions, i).is_some()).collect());
        }
        // in f64 first: a margin of 1e20 must be refused before it becomes an integer
        let layers = self.margin.map(|m| 2.0 * m.ceil() + 1.0);
        // the images a centre has inside the cell grown by the margins: its volume in cells
        let per_centre = self.margin.iter().map(|m| 1.0 + 2.0 * m).product::<f64>();
        let centres = of.iter().filter(|&&m| m).count() as f64;
        let too_many = layers.iter().product::<f64>() > MAX_IMAGES || centres * per_centre > MAX_IMAGES_IN_ALL;
        if too_many || !layers.iter().all(|l| l.is_finite()) {
            return None;
        }
        let [lx, ly, lz] = self.margin.map(|m| m.ceil() as i64);
        let inside = |g: DVec3| (0..3).all(|k| g[k] >= -self.margin[k] && g[k] <= 1.0 + self.margin[k]);
        let mut images = Vec::new();
        for p in of.iter().enumerate().filter(|&(_, &m)| m).filter_map(|(i, _)| atom_at(positions, i)) {
            let f = self.inverse * p;
            let f = f - f.floor();
            for x in -lx..=lx {
                for y in -ly..=ly {
                    for z in -lz..=lz {
                        let g = f + DVec3::new(x as f64, y as f64, z as f64);
                        if inside(g) {
                            images.push(self.m * g);
                        }
                    }
                }
            }
        }
        let points = (0..of.len()).map(|i| atom_at(positions, i).map(|p| self.wrapped(p)));
        Some(near_any(images.into_iter(), points, self.distance))
    }
}

/// Whether a residue name is an amino acid's (the `protein` keyword).
pub(crate) fn is_protein(residue_name: &str) -> bool {
    PROTEIN.contains(&residue_name)
}

/// Oxygen names of a protein residue's carbonyl: O, and the C-terminal ones.
const CARBONYL_O: [&str; 7] = ["O", "OT1", "OT2", "OXT", "O1", "OC1", "OC2"];

/// Per atom, whether it is in a protein residue: one whose name is an amino acid's
/// ([`is_protein`]), or, as VMD decides, one with atoms named N, CA, C and a carbonyl O (OT1, OXT…),
/// so that GROMACS's HISA, LYSH, CYS2, AMBER's NALA and CLYS and modified residues (SEP, CSO, HYP)
/// are protein too. A residue is a run of atoms ([`residue_runs`]).
pub(crate) fn protein_atoms(atoms: &[crate::io::Atom]) -> Vec<bool> {
    let mut out = vec![false; atoms.len()];
    for run in residue_runs(atoms) {
        let residue = atoms.get(run.clone()).unwrap_or_default();
        let has = |names: &[&str]| residue.iter().any(|a| names.contains(&a.name.as_str()));
        let protein = residue.first().is_some_and(|a| is_protein(&a.residue_name))
            || (has(&["N"]) && has(&["CA"]) && has(&["C"]) && has(&CARBONYL_O));
        if protein {
            out.get_mut(run).unwrap_or_default().fill(true);
        }
    }
    out
}

/// The fields `same FIELD as X` takes (VMD's `same` over its keywords).
const SAME_FIELDS: [&str; 9] = ["residue", "resid", "resname", "name", "type", "chain", "element", "index", "serial"];

/// What an error says where `same` is not followed by one of [`SAME_FIELDS`].
const SAME_NEEDS: &str =
    "`same` needs a field and `as`: residue, resid, resname, name, type, chain, element, index or serial";

/// `same FIELD as X`, VMD's: every atom whose `field` has a value that an atom of `of` has.
/// `residue` takes the runs of atoms that [`residue_runs`] makes (so that two residues whose
/// numbers a GRO file wrapped past 99,999 are two, as VMD's `residue` keeps them); `index` and
/// `serial` name one atom each, so they give `of` itself.
fn same_as(atoms: &[crate::io::Atom], field: &str, of: &[bool]) -> Vec<bool> {
    let chosen = || atoms.iter().zip(of).filter(|&(_, &o)| o).map(|(a, _)| a);
    match field {
        "residue" => {
            let mut taken = vec![false; atoms.len()];
            for run in residue_runs(atoms) {
                if of.get(run.clone()).is_some_and(|m| m.contains(&true)) {
                    taken.get_mut(run).unwrap_or_default().fill(true);
                }
            }
            taken
        }
        "resid" => {
            let numbers: HashSet<i64> = chosen().map(|a| a.residue_number).collect();
            atoms.iter().map(|a| numbers.contains(&a.residue_number)).collect()
        }
        "element" => {
            let elements: HashSet<Element> = chosen().map(|a| a.element).collect();
            atoms.iter().map(|a| elements.contains(&a.element)).collect()
        }
        "resname" | "name" | "type" | "chain" => {
            let words: HashSet<&str> = chosen().map(|a| text_field(a, field)).collect();
            atoms.iter().map(|a| words.contains(text_field(a, field))).collect()
        }
        _ => of.to_vec(),
    }
}

/// The residues of `atoms`, in the file's order, as ranges of atoms: a residue is a run of
/// consecutive atoms with the same chain, number, insertion code and name (VMD's `residue`). An
/// atom the file gives no residue (no name and number 0: XYZ, LAMMPS dumps) is one of its own, as
/// VMD makes each unbonded atom one.
pub(crate) fn residue_runs(atoms: &[crate::io::Atom]) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut start = 0;
    for (i, pair) in atoms.windows(2).enumerate() {
        if let [a, b] = pair
            && (residue_of(a) != residue_of(b) || has_no_residue(a))
        {
            runs.push(start..i + 1);
            start = i + 1;
        }
    }
    if start < atoms.len() {
        runs.push(start..atoms.len());
    }
    runs
}

/// What names an atom's residue: chain, number, insertion code and name.
pub(crate) fn residue_of(a: &crate::io::Atom) -> (&str, i64, Option<std::num::NonZeroU8>, &str) {
    (&a.chain, a.residue_number, a.insertion_code, &a.residue_name)
}

/// Whether the file gives the atom no residue: no name and number 0 (XYZ, LAMMPS dumps).
pub(crate) fn has_no_residue(a: &crate::io::Atom) -> bool {
    a.residue_name.is_empty() && a.residue_number == 0
}

/// The atom's word that a text field (`name`, `type`, `resname`, `chain`) compares.
fn text_field<'a>(a: &'a crate::io::Atom, field: &str) -> &'a str {
    match field {
        "resname" => &a.residue_name,
        "chain" => &a.chain,
        _ => &a.name,
    }
}

/// A value of a text field (see [`Parser::patterns`]).
#[derive(Debug)]
enum Pattern<'a> {
    /// A word: `*` is any run of characters.
    Glob(&'a str),
    /// In single quotes: as written.
    Literal(&'a str),
    /// In double quotes: a regular expression, anchored at both ends.
    Regex(regex::Regex),
    /// `A to B`: from A to B (both included) in the order of their bytes, as VMD compares strings;
    /// where A and B are whole numbers (a LAMMPS dump's types, `type 1 to 3`), the values that are
    /// whole numbers from A to B, not 10 between 1 and 3.
    Range(&'a str, &'a str),
}

impl<'a> Pattern<'a> {
    /// The one value this pattern matches, where it matches one alone: a word without `*` or `?`,
    /// or one in single quotes.
    fn exact(&self) -> Option<&'a str> {
        match *self {
            Pattern::Glob(p) if !p.contains(['*', '?']) => Some(p),
            Pattern::Literal(p) => Some(p),
            _ => None,
        }
    }

    fn matches(&self, text: &str) -> bool {
        match self {
            Pattern::Glob(p) => glob(p, text),
            Pattern::Literal(p) => *p == text,
            Pattern::Regex(r) => r.is_match(text),
            Pattern::Range(lo, hi) => match (lo.parse::<i64>(), hi.parse::<i64>()) {
                (Ok(lo), Ok(hi)) => text.parse::<i64>().is_ok_and(|v| (lo..=hi).contains(&v)),
                _ => *lo <= text && text <= *hi,
            },
        }
    }
}

/// The text between the quotes of a quoted word, and the quote; a word as it is, and `None`.
fn unquoted(word: &str) -> (&str, Option<char>) {
    for q in ['"', '\''] {
        if let Some(v) = word.strip_prefix(q).and_then(|v| v.strip_suffix(q)) {
            return (v, Some(q));
        }
    }
    (word, None)
}

/// What a regex error says, without the lines that draw the pattern (and `^(?:` … `)$` with it).
fn first_line(message: &str) -> &str {
    match message.lines().find_map(|l| l.strip_prefix("error: ")) {
        Some(said) => said,
        None => message.lines().next().unwrap_or(message),
    }
}

/// Whether `text` matches `pattern`, where `*` stands for any run of characters (none included)
/// and `?` for any one character, as VMD's and a shell's wildcards do.
fn glob(pattern: &str, text: &str) -> bool {
    let pattern: Vec<char> = pattern.chars().collect();
    let text: Vec<char> = text.chars().collect();
    // the greedy match with one point to return to: the last `*` seen and where its run ended
    let (mut p, mut t) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while t < text.len() {
        match pattern.get(p) {
            Some('*') => {
                star = Some((p, t));
                p += 1;
            }
            Some(&c) if c == '?' || text.get(t) == Some(&c) => {
                p += 1;
                t += 1;
            }
            _ => match star {
                // the last `*` takes one character more
                Some((sp, st)) => {
                    star = Some((sp, st + 1));
                    p = sp + 1;
                    t = st + 1;
                }
                None => return false,
            },
        }
    }
    pattern.get(p..).is_some_and(|rest| rest.iter().all(|&c| c == '*'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Atom;

    fn atom(name: &str, residue: &str, number: i64, chain: &str, element: &str) -> Atom {
        Atom {
            name: name.into(),
            element: Element::from_symbol(element).unwrap_or(Element::UNKNOWN),
            residue_name: residue.into(),
            residue_number: number,
            chain: chain.into(),
            ..Atom::default()
        }
    }

    fn small() -> Topology {
        Topology {
            atoms: vec![
                atom("N", "ALA", 1, "A", "N"),
                atom("CA", "ALA", 1, "A", "C"),
                atom("HA", "ALA", 1, "A", "H"),
                atom("CB", "ALA", 1, "A", "C"),
                atom("C", "GLY", 2, "B", "C"),
                atom("O", "GLY", 2, "B", "O"),
                atom("OW", "SOL", 3, "", "O"),
                atom("HW1", "SOL", 3, "", "H"),
                atom("HW2", "SOL", 3, "", "H"),
                atom("FE", "HEM", 4, "", "Fe"),
            ],
            bonds: Vec::new(),
        }
    }

    /// The atoms of [`small`] on the x axis, 1 Å apart but for the iron, 3.5 Å past the last water.
    fn small_positions() -> Vec<[f32; 3]> {
        (0..10).map(|i| [i as f32 + if i == 9 { 2.5 } else { 0.0 }, 0.0, 0.0]).collect()
    }

    fn atoms(text: &str) -> Vec<u32> {
        match Selection::parse(text, &small(), &small_positions(), None) {
            Ok(s) => s.atoms().to_vec(),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn a_selection_reads_each_frame_up_to_its_last_atom_or_molecule() {
        let t = small();
        let at = |text: &str| Selection::parse(text, &t, &small_positions(), None).unwrap();
        let molecules = crate::pbc::Molecules::of(&t);
        // atoms 0–3: ALA of chain A, its own molecule (GLY is chain B); then GLY, SOL, HEM
        assert_eq!(at("name CA").atoms_read(false, None), 2);
        assert_eq!(at("name CA").atoms_read(false, Some(&molecules)), 4);
        assert_eq!(at("name OW").atoms_read(true, Some(&molecules)), 9);
        assert_eq!(at("none").atoms_read(false, Some(&molecules)), 0);
        assert_eq!(at("element fe").atoms_read(false, None), 10);
        // made again at every frame, `within` measures every atom; not made again, its last atom
        let shell = at("water and within 3.5 of name CB");
        assert_eq!(shell.atoms(), [6]);
        assert_eq!(shell.atoms_read(true, None), usize::MAX);
        assert_eq!(shell.atoms_read(false, None), 7);
    }

    /// A value in quotes is one word whatever it holds: a name with `=`, a space or a parenthesis,
    /// or one spelt as a word of the grammar; a prime needs no quotes (`C1'`). In single quotes it
    /// is the name as written (`*` too); in double quotes a regular expression of the whole name, as
    /// VMD reads it. A quote not closed, and a pattern that is no regular expression, are refused
    /// with their column.
    #[test]
    fn quoted_values_are_one_word_and_never_the_grammars() {
        let names = ["O=C", "A B", "C1'", "and", "X(2)", "C*", "CA", "CB", "OCA"];
        let t = Topology {
            atoms: names.iter().enumerate().map(|(i, n)| atom(n, "LIG", i as i64 + 1, "", "C")).collect(),
            bonds: Vec::new(),
        };
        let at = |text: &str| Selection::parse(text, &t, &[[0.0; 3]; 9], None).map(|s| s.atoms().to_vec());
        for q in ["'", "\""] {
            assert_eq!(at(&format!("name {q}O=C{q}")), Ok(vec![0]), "{q}");
            assert_eq!(at(&format!("name {q}and{q} or resid 1")), Ok(vec![0, 3]), "{q}");
            assert_eq!(at(&format!("not name {q}O=C{q} {q}A B{q} and resid < 4")), Ok(vec![2]), "{q}");
            assert_eq!(at(&format!("resid {q}2{q}")), Ok(vec![1]), "{q}");
            let e = at(&format!("name {q}O=C")).unwrap_err();
            assert!(e.contains("quote at column 6 is not closed"), "{e}");
            // a quoted word where a keyword belongs is not the keyword
            let e = at(&format!("{q}name{q} CA")).unwrap_err();
            assert!(e.contains("unknown word"), "{e}");
        }
        assert_eq!(at(r#"name 'A B' 'X(2)'"#), Ok(vec![1, 4]));
        assert_eq!(at("name C1'"), Ok(vec![2]));
        assert_eq!(at("name 'C1''"), Ok(vec![2]), "a prime at the end of a quoted name");
        // a word: `*` is any run; in single quotes: the name `C*` alone
        assert_eq!(at("name C*"), Ok(vec![2, 5, 6, 7]));
        assert_eq!(at("name 'C*'"), Ok(vec![5]));
        // double quotes: VMD's regular expressions, of the whole name (`^(…)$`)
        assert_eq!(at(r#"name "C[AB]""#), Ok(vec![6, 7]));
        assert_eq!(at(r#"name "CA|CB""#), Ok(vec![6, 7]), "the alternatives of the whole name");
        assert_eq!(at(r#"name "C.*""#), Ok(vec![2, 5, 6, 7]));
        assert_eq!(at(r#"name "A""#), Ok(vec![]), "no name holding an A matches without .*");
        assert_eq!(at(r#"name ".*A.*""#), Ok(vec![1, 6, 8]));
        assert_eq!(at(r#"name "X\(2\)" "O=C""#), Ok(vec![0, 4]));
        let e = at(r#"resid 1 or name "C[AB""#).unwrap_err();
        assert!(e.contains("column 17") && e.contains("not a regular expression") && e.contains("unclosed"), "{e}");
    }

    /// `nucleic`, `ion` and `sidechain`, and `backbone` of a nucleic acid, as VMD and GROMACS
    /// name them: a DNA residue (its phosphate and sugar backbone in either spelling, a base atom),
    /// an RNA residue, a protein residue with its main-chain hydrogens, and the ions.
    #[test]
    fn nucleic_acids_ions_and_side_chains_are_keywords() {
        let t = Topology {
            atoms: vec![
                atom("P", "DA", 1, "A", "P"),
                atom("OP1", "DA", 1, "A", "O"),
                atom("O5'", "DA", 1, "A", "O"),
                atom("C1'", "DA", 1, "A", "C"),
                atom("N9", "DA", 1, "A", "N"),
                atom("O1P", "U", 2, "A", "O"),
                atom("C4*", "U", 2, "A", "C"),
                atom("N", "LYS", 3, "B", "N"),
                atom("H", "LYS", 3, "B", "H"),
                atom("CA", "LYS", 3, "B", "C"),
                atom("HA", "LYS", 3, "B", "H"),
                atom("CB", "LYS", 3, "B", "C"),
                atom("NZ", "LYS", 3, "B", "N"),
                atom("C", "LYS", 3, "B", "C"),
                atom("OC1", "LYS", 3, "B", "O"),
                atom("NA", "NA", 4, "", "Na"),
                atom("CLA", "CLA", 5, "", "Cl"),
                atom("OW", "SOL", 6, "", "O"),
            ],
            bonds: Vec::new(),
        };
        let at = |text: &str| Selection::parse(text, &t, &[[0.0; 3]; 18], None).unwrap().atoms().to_vec();
        assert_eq!(at("nucleic"), [0, 1, 2, 3, 4, 5, 6]);
        // GROMOS's C-terminal OC1 is backbone, as VMD's OT1 and OXT are
        assert_eq!(at("backbone"), [0, 1, 2, 5, 6, 7, 9, 13, 14]);
        assert_eq!(at("nucleic and not backbone"), [3, 4]);
        assert_eq!(at("sidechain"), [11, 12]);
        assert_eq!(at("protein and not backbone and not sidechain"), [8, 10]);
        assert_eq!(at("ion"), [15, 16]);
        assert_eq!(at("ions"), at("ion"));
        assert_eq!(at("not (protein or nucleic or ion or water)"), Vec::<u32>::new());
    }

    /// VMD's `protein`: a residue with N, CA, C and a carbonyl O, whatever its name (GROMACS's
    /// protonation names, AMBER's termini, modified residues), as well as the amino acids' names.
    #[test]
    fn a_residue_with_a_backbone_is_protein_whatever_its_name() {
        let mut atoms = Vec::new();
        for (k, residue) in ["HISA", "CYS2", "NALA", "SEP"].iter().enumerate() {
            let n = k as i64 + 1;
            for (name, element) in [("N", "N"), ("CA", "C"), ("CB", "C"), ("C", "C"), ("O", "O")] {
                atoms.push(atom(name, residue, n, "A", element));
            }
        }
        // a C-terminal residue whose carbonyl is OT1/OT2, and a ligand with a C, N, and CA but no O
        for (name, element) in [("N", "N"), ("CA", "C"), ("C", "C"), ("OT1", "O"), ("OT2", "O")] {
            atoms.push(atom(name, "CLYS", 5, "A", element));
        }
        for (name, element) in [("N", "N"), ("CA", "C"), ("C", "C"), ("C1", "C")] {
            atoms.push(atom(name, "LIG", 6, "A", element));
        }
        let t = Topology { atoms, bonds: Vec::new() };
        let n = t.len();
        let at = |text: &str| Selection::parse(text, &t, &vec![[0.0; 3]; n], None).unwrap().atoms().to_vec();
        assert_eq!(at("protein"), (0..25).collect::<Vec<u32>>());
        assert_eq!(at("backbone"), [0, 1, 3, 4, 5, 6, 8, 9, 10, 11, 13, 14, 15, 16, 18, 19, 20, 21, 22, 23, 24]);
        assert_eq!(at("sidechain"), [2, 7, 12, 17]);
        assert_eq!(at("not protein"), [25, 26, 27, 28]);
    }

    #[test]
    fn keywords_fields_and_ranges_pick_the_atoms_vmd_picks() {
        assert_eq!(atoms("all"), (0..10).collect::<Vec<_>>());
        assert_eq!(atoms("none"), Vec::<u32>::new());
        assert_eq!(atoms("protein"), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(atoms("water"), vec![6, 7, 8]);
        assert_eq!(atoms("not water"), vec![0, 1, 2, 3, 4, 5, 9]);
        assert_eq!(atoms("not not not water"), atoms("not water"));
        assert_eq!(atoms("backbone"), vec![0, 1, 4, 5]);
        assert_eq!(atoms("hydrogen"), vec![2, 7, 8]);
        assert_eq!(atoms("name CA CB"), vec![1, 3]);
        assert_eq!(atoms("type OW"), vec![6]);
        assert_eq!(atoms("name H*"), vec![2, 7, 8]);
        assert_eq!(atoms("name *W*"), vec![6, 7, 8]);
        assert_eq!(atoms("resname GLY HEM"), vec![4, 5, 9]);
        assert_eq!(atoms("element fe"), vec![9]);
        assert_eq!(atoms("element O N"), vec![0, 5, 6]);
        assert_eq!(atoms("chain B"), vec![4, 5]);
        assert_eq!(atoms("index 0 2 to 3"), vec![0, 2, 3]);
        assert_eq!(atoms("serial 1 to 2"), vec![0, 1]);
        assert_eq!(atoms("resid 2 to 3"), vec![4, 5, 6, 7, 8]);
    }

    #[test]
    fn a_selection_that_measures_distances_is_made_again_at_another_frame_and_no_other_is() {
        let (t, here) = (small(), small_positions());
        let near = Selection::parse("water and within 1 of protein", &t, &here, None).unwrap();
        assert!(near.moves());
        assert_eq!(near.atoms(), [6]);
        // the protein moved 10 Å away along x, the water stayed: no water within 1 Å of it
        let away: Vec<[f32; 3]> =
            here.iter().enumerate().map(|(i, p)| if i < 6 { [p[0] - 10.0, p[1], p[2]] } else { *p }).collect();
        assert_eq!(near.at(&t, &away, None).map(|s| s.atoms().to_vec()), Ok(vec![]));
        // the iron moved 1 Å off the water's oxygen (x = 6): √2 Å from the atoms at x = 5 and 7
        let mut iron_near = here.clone();
        iron_near[9] = [6.0, 1.0, 0.0];
        let around = Selection::parse("within 1.5 of resname HEM", &t, &here, None).unwrap();
        assert_eq!(around.at(&t, &iron_near, None).map(|s| s.atoms().to_vec()), Ok(vec![5, 6, 7, 9]));
        // without `within` the atoms cannot depend on the frame: the same selection, not measured
        for text in ["protein", "same residue as name HW2", "not (resid 2 to 3 or chain B)"] {
            let s = Selection::parse(text, &t, &here, None).unwrap();
            assert!(!s.moves(), "{text}");
            assert_eq!(s.at(&t, &away, None), Ok(s.clone()), "{text}");
        }
    }

    #[test]
    fn comparisons_of_numbers_and_coordinates_pick_as_vmd_does() {
        assert_eq!(atoms("resid < 2"), [0, 1, 2, 3]);
        assert_eq!(atoms("resid<2"), atoms("resid < 2"));
        assert_eq!(atoms("resid >= 3"), [6, 7, 8, 9]);
        assert_eq!(atoms("resid == 2"), [4, 5]);
        assert_eq!(atoms("resid = 2"), [4, 5]);
        assert_eq!(atoms("resid != 1 and not water"), [4, 5, 9]);
        assert_eq!(atoms("index > 7"), [8, 9]);
        assert_eq!(atoms("serial <= 2"), [0, 1]);
        // small_positions: atom i at x = i, the iron at 11.5; y = z = 0
        assert_eq!(atoms("x > 6.5"), [7, 8, 9]);
        assert_eq!(atoms("x>=-1 and x<1.5"), [0, 1]);
        assert_eq!(atoms("y == 0"), (0..10).collect::<Vec<_>>());
        assert_eq!(atoms("z > 0"), Vec::<u32>::new());
        assert_eq!(atoms("protein and not x < 3"), [3, 4, 5]);
        // a value x, y or z (a chain, an element) is a value: a field only before a comparison
        let mut t = small();
        t.atoms[9].chain = "x".into();
        let pick = |text: &str| Selection::parse(text, &t, &small_positions(), None).unwrap().atoms().to_vec();
        assert_eq!(pick("chain x"), [9]);
        assert_eq!(pick("chain B x"), [4, 5, 9]);
        assert_eq!(pick("chain x y z and x > 11"), [9]);
        assert_eq!(pick("element y"), Vec::<u32>::new());
        let s = Selection::parse("x > 6.5", &small(), &small_positions(), None).unwrap();
        assert!(s.moves(), "coordinates change with the frame");
        let moved: Vec<[f32; 3]> = small_positions().iter().map(|p| [p[0] - 3.0, 0.0, 0.0]).collect();
        assert_eq!(s.at(&small(), &moved, None).unwrap().atoms(), [9]);
        assert!(!Selection::parse("resid < 2", &small(), &small_positions(), None).unwrap().moves());
        // atoms past the positions given have no coordinates: no comparison holds
        assert_eq!(Selection::parse("x > -100", &small(), &small_positions()[..3], None).unwrap().atoms(), [0, 1, 2]);
    }

    /// `beta` compares the temperature factor (VMD's `beta > 40`), or takes values and ranges of
    /// them (`beta 0`, `beta 10 to 30 90`, as VMD's `mass 5 to 11.5`: they were refused), and does
    /// not move with the frame.
    #[test]
    fn beta_compares_the_temperature_factor() {
        let mut t = small();
        for (i, a) in t.atoms.iter_mut().enumerate() {
            a.beta = 10.0 * i as f32;
        }
        let pick = |text: &str| Selection::parse(text, &t, &small_positions(), None).map(|s| s.atoms().to_vec());
        assert_eq!(pick("beta > 65"), Ok(vec![7, 8, 9]));
        assert_eq!(pick("beta <= 10 or beta == 40"), Ok(vec![0, 1, 4]));
        assert_eq!(pick("protein and beta >= 30"), Ok(vec![3, 4, 5]));
        assert!(!Selection::parse("beta > 1", &t, &small_positions(), None).unwrap().moves());
        assert_eq!(pick("beta 10"), Ok(vec![1]));
        assert_eq!(pick("beta 10 to 30 90"), Ok(vec![1, 2, 3, 9]));
        assert_eq!(pick("beta 10.5 to 29.99 or beta 0"), Ok(vec![0, 2]));
        assert_eq!(pick("beta 40 to 10"), Ok(vec![]), "a range the wrong way round holds nothing");
        let e = pick("beta").unwrap_err();
        assert!(e.contains("`beta` needs a comparison and a number (`beta > 10`), or values"), "{e}");
        let e = pick("beta ten").unwrap_err();
        assert!(e.contains("`ten` at column 6: not a number"), "{e}");
        // and so x, y, z: small_positions has atom i at x = i
        assert_eq!(pick("x 2 to 4"), Ok(vec![2, 3, 4]));
        assert_eq!(pick("x 5 and y 0"), Ok(vec![5]));
        // a file without temperature factors: every atom's is 0
        assert_eq!(Selection::parse("beta == 0", &small(), &small_positions(), None).unwrap().atoms().len(), 10);
    }

    #[test]
    fn pbwithin_measures_to_the_periodic_images_and_within_does_not() {
        let t = small();
        // a cubic cell of 10 Å: atom 0 at x = 0.5 and the iron (9) at x = 9.5 are 1 Å apart
        // through the face at x = 0 (10 Å), 9 Å apart inside the cell
        let mut p = small_positions();
        p[0] = [0.5, 5.0, 5.0];
        p[9] = [9.5, 5.0, 5.0];
        for (i, q) in p.iter_mut().enumerate().take(9).skip(1) {
            *q = [i as f32 + 1.0, 5.0, 5.0];
        }
        let cubic = Some([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]);
        let pick = |text: &str, cell| Selection::parse(text, &t, &p, cell).unwrap().atoms().to_vec();
        assert_eq!(pick("within 1.2 of index 9", cubic), [8, 9]);
        assert_eq!(pick("pbwithin 1.2 of index 9", cubic), [0, 8, 9]);
        // without a cell it is `within`; it moves with the frame as `within` does
        assert_eq!(pick("pbwithin 1.2 of index 9", None), [8, 9]);
        assert!(Selection::parse("pbwithin 1 of index 9", &t, &p, cubic).unwrap().moves());
        // the same cell shifted by whole vectors (atoms outside it) measures the same
        let shifted: Vec<[f32; 3]> = p.iter().map(|q| [q[0] - 20.0, q[1] + 10.0, q[2] - 30.0]).collect();
        let far = Selection::parse("pbwithin 1.2 of index 9", &t, &shifted, cubic).unwrap();
        assert_eq!(far.atoms(), [0, 8, 9]);
        // a distance of several cells: every image layer it reaches (cell 3 Å, 7 Å), then refused
        let small_cell = Some([[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]]);
        let lone = [[0.1f32, 0.1, 0.1], [1.6, 1.6, 1.6]];
        let two = Topology { atoms: t.atoms[..2].to_vec(), bonds: Vec::new() };
        let near = |d: f64, cell| Selection::parse(&format!("pbwithin {d} of index 0"), &two, &lone, cell);
        assert_eq!(near(1.0, small_cell).unwrap().atoms(), [0]);
        assert_eq!(near(2.6, small_cell).unwrap().atoms(), [0, 1]); // √3 · 1.5 = 2.60 to its nearest image
        // a distance past half the edges summed reaches every atom, however many images it spans
        let tiny = Some([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]);
        assert_eq!(near(7.0, tiny).unwrap().atoms(), [0, 1]);
        assert_eq!(near(1e30, small_cell).unwrap().atoms(), [0, 1]);
        // short of that, more than 1000 images of one centre are refused
        let needle = Some([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 1000.0]]);
        let err = near(7.0, needle).unwrap_err();
        assert!(err.contains("7 Å reaches too many periodic images") && err.contains("column 1"), "{err}");
        // a cell that is a sliver along one axis and huge along another: refused, not overflowed
        let sliver = Some([[1.0, 0.0, 0.0], [0.0, 1e-20, 0.0], [0.0, 0.0, 1e20]]);
        assert!(near(10.0, sliver).unwrap_err().contains("too many periodic images"));
        // many centres, each with a few hundred images: refused before the memory is taken
        let crowd: Vec<[f32; 3]> = (0..100_000).map(|i| [(i % 11) as f32 * 0.1, 0.5, 0.5]).collect();
        let many = Topology { atoms: vec![t.atoms[0].clone(); crowd.len()], bonds: Vec::new() };
        let column = Some([[1.1, 0.0, 0.0], [0.0, 1.1, 0.0], [0.0, 0.0, 100.0]]);
        let err = Selection::parse("pbwithin 7 of all", &many, &crowd, column).unwrap_err();
        assert!(err.contains("too many periodic images"), "{err}");
        // a flat cell is no cell
        assert_eq!(near(1.0, Some([[3.0, 0.0, 0.0], [6.0, 0.0, 0.0], [0.0, 0.0, 3.0]])).unwrap().atoms(), [0]);
    }

    /// A glycine's side chain is its hydrogen on Cα's other side in no naming: GROMACS's OPLS-AA (HA1
    /// HA2, and the C-terminal O1 O2 of adk's last residue, a glycine), CHARMM's (HA1 HA2) and the
    /// PDB's (HA2 HA3). An alanine's is its methyl group, CB and three hydrogens.
    #[test]
    fn sidechain_takes_no_main_chain_atom_in_any_naming() {
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/");
        for file in ["adk_oplsaa.gro", "adk_open.pdb", "1hvr.pdb"] {
            let path = std::path::PathBuf::from(format!("{data}{file}"));
            let system = crate::io::open_system(None, &path).unwrap();
            let mut frame = Frame::default();
            system.trajectory.read_frame(0, &mut frame).unwrap();
            let t = &system.topology;
            let at = |text: &str| Selection::parse(text, t, &frame.positions, frame.cell).unwrap();
            assert!(!at("resname GLY").is_empty(), "{file}: glycines");
            assert_eq!(at("sidechain and resname GLY").len(), 0, "{file}");
            let alanines = at("resname ALA and name CA").len();
            assert!(alanines > 0, "{file}");
            let hydrogens = if file == "1hvr.pdb" { 0 } else { 3 };
            assert_eq!(at("sidechain and resname ALA").len(), alanines * (1 + hydrogens), "{file}");
            // the backbone: N, CA, C, O of every residue, and a chain's C-terminal oxygens (O1 and
            // O2, OT1 and OT2, OXT) in place of its last O, as VMD's backbone holds them
            let (residues, chains) = (at("protein and name CA").len(), if file == "1hvr.pdb" { 2 } else { 1 });
            assert_eq!(at("backbone").len(), 4 * residues + chains, "{file}");
            // every protein atom is backbone, side chain, or a hydrogen of the main chain
            assert_eq!(at("protein and not backbone and not sidechain and not hydrogen").len(), 0, "{file}");
        }
        // the same protein in two force fields' names (OPLS's H1–H3, CHARMM's HT1–HT3 on the N
        // terminus): the same side chains
        let sidechains = |file: &str| {
            let path = std::path::PathBuf::from(format!("{data}{file}"));
            let system = crate::io::open_system(None, &path).unwrap();
            let mut frame = Frame::default();
            system.trajectory.read_frame(0, &mut frame).unwrap();
            Selection::parse("sidechain", &system.topology, &frame.positions, frame.cell).unwrap().len()
        };
        assert_eq!(sidechains("adk_open.pdb"), sidechains("adk_oplsaa.gro"));
    }

    /// `pbwithin` on the adk system's triclinic cell (a rhombic dodecahedron) against the test's
    /// own count: every atom's distance to each atom of the protein residue nearest a face of the
    /// cell, over the images shifted by −2 … 2 cell vectors along each axis, in f64.
    #[test]
    fn pbwithin_in_a_triclinic_cell_matches_every_image_counted_by_brute_force() {
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/");
        let gro = std::path::PathBuf::from(format!("{data}adk_oplsaa.gro"));
        let xtc = std::path::PathBuf::from(format!("{data}adk_oplsaa.xtc"));
        let system = crate::io::open_system(Some(&gro), &xtc).unwrap();
        let mut frame = Frame::default();
        system.trajectory.read_frame(5, &mut frame).unwrap();
        let cell = frame.cell.unwrap();
        assert!(cell[2][0] != 0.0, "a triclinic cell");
        let t = &system.topology;
        let v = cell.map(|r| DVec3::from_array(r.map(f64::from)));
        let p = |i: usize| DVec3::from_array(frame.positions[i].map(f64::from));
        // the protein atom nearest a face, in fractional coordinates of the cell
        let inverse = DMat3::from_cols(v[0], v[1], v[2]).inverse();
        let to_face = |i: usize| {
            let f = inverse * p(i);
            let f = f - f.floor();
            f.min(DVec3::ONE - f).min_element()
        };
        let protein: Vec<usize> = (0..t.len()).filter(|&i| is_protein(&t.atoms[i].residue_name)).collect();
        let nearest = protein.iter().copied().min_by(|&a, &b| to_face(a).total_cmp(&to_face(b))).unwrap();
        let resid = t.atoms[nearest].residue_number;
        let of: Vec<usize> = protein.iter().copied().filter(|&i| t.atoms[i].residue_number == resid).collect();
        let shifts: Vec<DVec3> = (-2..=2)
            .flat_map(|x| (-2..=2).flat_map(move |y| (-2..=2).map(move |z| (x, y, z))))
            .map(|(x, y, z)| f64::from(x) * v[0] + f64::from(y) * v[1] + f64::from(z) * v[2])
            .collect();
        for d in [3.0, 8.0] {
            let expected: Vec<u32> = (0..t.len())
                .filter(|&i| of.iter().any(|&j| shifts.iter().any(|&s| (p(i) - p(j) - s).length() <= d)))
                .map(|i| i as u32)
                .collect();
            let text = format!("pbwithin {d} of (protein and resid {resid})");
            let got = Selection::parse(&text, t, &frame.positions, frame.cell).unwrap();
            assert_eq!(got.atoms(), expected, "{text}");
            let plain = format!("within {d} of (protein and resid {resid})");
            let plain = Selection::parse(&plain, t, &frame.positions, frame.cell).unwrap();
            assert!(plain.len() < got.len(), "{d} Å: the images reach atoms across the faces");
        }
    }

    /// A residue is a run of atoms: two waters both numbered 215 (a GRO file wraps its residue
    /// numbers past 99,999, so the 100,215th is 215 again) are two residues, as VMD's `residue`
    /// and MDAnalysis take them.
    #[test]
    fn same_residue_takes_the_run_of_atoms_not_every_residue_of_that_number() {
        let water =
            |n: i64| [atom("OW", "SOL", n, "", "O"), atom("HW1", "SOL", n, "", "H"), atom("HW2", "SOL", n, "", "H")];
        let atoms: Vec<Atom> = [water(215), water(216), water(215)].concat();
        let t = Topology { atoms, bonds: Vec::new() };
        let positions: Vec<[f32; 3]> = (0..9).map(|i| [i as f32 * 50.0, 0.0, 0.0]).collect();
        let at = |text: &str| Selection::parse(text, &t, &positions, None).unwrap().atoms().to_vec();
        assert_eq!(at("same residue as index 0"), [0, 1, 2]);
        assert_eq!(at("same residue as index 8"), [6, 7, 8]);
        assert_eq!(at("same residue as index 4"), [3, 4, 5]);
        // resid still means the number, wherever it is
        assert_eq!(at("resid 215"), [0, 1, 2, 6, 7, 8]);
    }

    /// A C-terminal residue as the PDB names its atoms: OXT is backbone, and its hydrogen HXT is
    /// the main chain's, not the side chain's (CB alone).
    #[test]
    fn a_c_terminus_is_main_chain_with_its_hydrogen() {
        let names = ["N", "CA", "CB", "C", "O", "OXT", "HXT"];
        let t = Topology { atoms: names.map(|n| atom(n, "MET", 1, "A", "")).to_vec(), bonds: Vec::new() };
        let at = |text: &str| Selection::parse(text, &t, &[[0.0; 3]; 7], None).unwrap().atoms().to_vec();
        assert_eq!(at("sidechain"), [2]);
        assert_eq!(at("backbone"), [0, 1, 3, 4, 5]);
    }

    /// A residue of one number and name with an insertion code (82, then 82A) is another residue,
    /// as VMD takes it; atoms a file gives no residue (XYZ, LAMMPS dumps) are each one of their own.
    #[test]
    fn same_residue_parts_insertion_codes_and_atoms_of_no_residue() {
        let gly = |code: Option<std::num::NonZeroU8>| {
            ["N", "CA", "C", "O"].map(|n| Atom { insertion_code: code, ..atom(n, "GLY", 82, "H", "") })
        };
        let a = std::num::NonZeroU8::new(b'A');
        let bare = (0..3).map(|_| Atom { name: "C".into(), ..Atom::default() });
        let atoms: Vec<Atom> = [gly(None), gly(a)].concat().into_iter().chain(bare).collect();
        let t = Topology { atoms, bonds: Vec::new() };
        let positions: Vec<[f32; 3]> = (0..11).map(|i| [i as f32 * 50.0, 0.0, 0.0]).collect();
        let at = |text: &str| Selection::parse(text, &t, &positions, None).unwrap().atoms().to_vec();
        assert_eq!(at("same residue as index 0"), [0, 1, 2, 3]);
        assert_eq!(at("same residue as index 5"), [4, 5, 6, 7]);
        assert_eq!(at("resid 82"), [0, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(at("same residue as index 9"), [9]);
        assert_eq!(at("same residue as index 8 10"), [8, 10]);
    }

    /// VMD's comparisons of words after a text field, and a comparison among its values refused
    /// (they were taken as values: `resname != SOL` gave the waters).
    #[test]
    fn words_compare_as_vmd_compares_strings() {
        assert_eq!(atoms("resname ne SOL"), [0, 1, 2, 3, 4, 5, 9]);
        assert_eq!(atoms("resname != SOL"), [0, 1, 2, 3, 4, 5, 9]);
        assert_eq!(atoms("resname == SOL"), [6, 7, 8]);
        assert_eq!(atoms("name eq CA"), [1]);
        assert_eq!(atoms("resname lt HEM"), [0, 1, 2, 3, 4, 5]);
        assert_eq!(atoms("resname le HEM and not resname lt HEM"), [9]);
        assert_eq!(atoms("chain ge B"), [4, 5]);
        assert_eq!(atoms("resname gt HEM"), [6, 7, 8]);
        assert_eq!(atoms("name ne 'HW1' and water"), [6, 8]);
        assert_eq!(atoms("element ne H"), [0, 1, 3, 4, 5, 6, 9]);
        assert_eq!(atoms("element == fe"), [9]);
        // `<` and the like compare numbers, as a LAMMPS dump's types are
        let types =
            Topology { atoms: ["1", "2", "10", "a"].map(|n| atom(n, "", 0, "", "")).to_vec(), bonds: Vec::new() };
        let typed = |text: &str| Selection::parse(text, &types, &[[0.0; 3]; 4], None).unwrap().atoms().to_vec();
        assert_eq!(typed("type < 3"), [0, 1]);
        assert_eq!(typed("type >= 2"), [1, 2]);
        assert_eq!(typed("type lt 2"), [0, 2]);
        let refused = |text: &str, said: &str| match Selection::parse(text, &small(), &small_positions(), None) {
            Ok(s) => panic!("`{text}` was taken: {:?}", s.atoms()),
            Err(e) => assert!(e.contains(said), "`{text}`: {e}"),
        };
        refused("name O=C", "`=` at column 7: a comparison comes right after its field");
        refused("name CA != CB", "`!=` at column 9");
        refused("resname < SOL", "words compare with lt, le, gt or ge");
        refused("resname ne", "at the end: `resname ne` needs a value");
        refused("name =~ C", "a regular expression goes in double quotes");
        refused("name ~C", "`~` at column 6: not taken: a regular expression goes in double quotes");
        refused("name !~ C", "a regular expression goes in double quotes");
        refused("resname <> SOL", "not a comparison");
        refused("name CA ~", "`~` at column 9: not taken");
        refused("element lt H", "an element compares only as equal");
        refused("resid eq 5", "`resid` compares numbers with <");
    }

    #[test]
    fn within_of_atoms_at_the_end_of_f32s_range_measures_without_overflow() {
        // cells 1e-3 Å wide at 3e38 Å: the cell's index saturates, and the cells beside it overflowed
        let t = Topology { atoms: vec![crate::io::Atom::default(); 3], bonds: vec![] };
        let positions = [[3e38, 0.0, 0.0], [-3e38, 0.0, 0.0], [3e38, 0.0, 0.0]];
        let s = Selection::parse("within 0.0005 of index 0", &t, &positions, None).unwrap();
        assert_eq!(s.atoms(), &[0, 2]);
    }

    #[test]
    fn within_measures_from_the_atoms_of_its_selection_and_same_residue_completes_residues() {
        // the iron at x = 11.5; the last water hydrogen at 8
        assert_eq!(atoms("within 3.5 of resname HEM"), vec![8, 9]);
        assert_eq!(atoms("within 3.4 of resname HEM"), vec![9]);
        assert_eq!(atoms("water and within 1 of protein"), vec![6]);
        assert_eq!(atoms("within 0 of index 3"), vec![3]);
        assert_eq!(atoms("not within 2 of water"), vec![0, 1, 2, 3, 9]);
        assert_eq!(atoms("same residue as within 1 of protein"), vec![0, 1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(atoms("same residue as name HW2"), vec![6, 7, 8]);
        assert_eq!(atoms("within 2 of (resname HEM or name N)"), vec![0, 1, 2, 9]);
        // exwithin, VMD's: the same without the atoms measured from
        assert_eq!(atoms("exwithin 3.5 of resname HEM"), vec![8]);
        assert_eq!(atoms("exwithin 2 of (resname HEM or name N)"), vec![1, 2]);
        assert_eq!(atoms("exwithin 0 of index 3"), Vec::<u32>::new());
        assert_eq!(atoms("water and exwithin 1 of protein"), atoms("water and within 1 of protein"));
        // against every pair, on a cloud wider than the grid's cells
        let cloud: Vec<[f32; 3]> = (0..300)
            .map(|i| {
                let f = |k: u32| ((i * 7919 + k * 104_729) % 1000) as f32 * 0.02;
                [f(1), f(2), f(3)]
            })
            .collect();
        let t = Topology { atoms: vec![crate::io::Atom::default(); 300], bonds: vec![] };
        let of: Vec<bool> = (0..300).map(|i| i % 17 == 0).collect();
        for d in [0.5, 1.7, 4.0] {
            let brute: Vec<bool> = (0..300)
                .map(|i| {
                    let p = glam::Vec3::from_array(cloud[i]);
                    (0..300).any(|j| of[j] && p.as_dvec3().distance(glam::Vec3::from_array(cloud[j]).as_dvec3()) <= d)
                })
                .collect();
            assert_eq!(within(&cloud, &of, d), brute, "{d}");
            let list: Vec<String> = (0..300).filter(|i| i % 17 == 0).map(|i| i.to_string()).collect();
            let picked = Selection::parse(&format!("within {d} of index {}", list.join(" ")), &t, &cloud, None);
            let want: Vec<u32> = (0..300).filter(|&i| brute[i as usize]).collect();
            assert_eq!(picked.map(|s| s.atoms().to_vec()), Ok(want), "{d}");
        }
        // no position: never within
        assert_eq!(within(&[[f32::NAN, 0.0, 0.0], [0.0; 3]], &[true, true], 1.0), [false, true]);
    }

    #[test]
    fn not_binds_tightest_then_and_then_or_and_parentheses_regroup() {
        // and before or: (protein and hydrogen) or resname HEM
        assert_eq!(atoms("protein and hydrogen or resname HEM"), vec![2, 9]);
        assert_eq!(atoms("protein and (hydrogen or resname GLY)"), vec![2, 4, 5]);
        assert_eq!(atoms("not protein and not water"), vec![9]);
        assert_eq!(atoms("not (protein or water)"), vec![9]);
        assert_eq!(atoms("(chain A or chain B) and backbone"), vec![0, 1, 4, 5]);
        // a field's values stop at the next word of the grammar
        assert_eq!(atoms("name CA and chain A"), vec![1]);
    }

    /// VMD's string ranges (`resname ALA to CYS TYR`, its manual's example) in the order of the
    /// bytes, and whole numbers as numbers.
    #[test]
    fn words_take_ranges() {
        assert_eq!(atoms("resname ALA to GLY"), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(atoms("resname GLY to SOL"), vec![4, 5, 6, 7, 8, 9]);
        assert_eq!(atoms("resname ALA to ALA SOL"), vec![0, 1, 2, 3, 6, 7, 8]);
        // byte order: C < CA < CB < FE < HA
        assert_eq!(atoms("name C to CB"), vec![1, 3, 4]);
        assert_eq!(atoms("name CB to HA"), vec![2, 3, 9]);
        // a range whose ends are the wrong way round holds nothing; a quoted 'to' is a value
        assert_eq!(atoms("resname SOL to ALA or name 'to' or chain B"), vec![4, 5]);
        // whole numbers as whole numbers (a LAMMPS dump's types): 10 is not between 1 and 3
        let typed = Topology {
            atoms: (1..=12)
                .map(|k| crate::io::Atom { name: k.to_string().into(), ..crate::io::Atom::default() })
                .collect(),
            bonds: vec![],
        };
        let types = |text: &str| Selection::parse(text, &typed, &[], None).map(|s| s.atoms().to_vec());
        assert_eq!(types("type 1 to 3"), Ok(vec![0, 1, 2]));
        assert_eq!(types("type 9 to 11 or name 'to'"), Ok(vec![8, 9, 10]));
        // an end that is no number: byte order, where every digit comes before A
        assert_eq!(types("type 1 to A"), Ok((0..12).collect()));
    }

    /// A keyword with a selection right after it is both, the selection reaching as far as it goes,
    /// and `within … of`, `same residue as` take all that follows: VMD's grammar (`SINGLE
    /// selection`, `WITHIN number OF selection`, both binding below `or`).
    #[test]
    fn a_keyword_and_the_selection_after_it_bind_as_vmd_binds_them() {
        assert_eq!(atoms("protein (hydrogen or name CA)"), atoms("protein and (hydrogen or name CA)"));
        assert_eq!(atoms("protein (hydrogen or name CA)"), vec![1, 2]);
        assert_eq!(atoms("protein name CA or name C"), vec![1, 4]);
        assert_eq!(atoms("water hydrogen or resname HEM"), vec![7, 8]);
        assert_eq!(atoms("hydrogen within 1 of name OW"), vec![7]);
        assert_eq!(atoms("not protein name CA"), vec![0, 2, 3, 4, 5, 6, 7, 8, 9]);
        // everything after `of` or `as`, up to a closing parenthesis
        assert_eq!(atoms("within 1 of name OW and resname SOL"), atoms("within 1 of (name OW and resname SOL)"));
        assert_eq!(atoms("within 1 of name OW or name N"), vec![0, 1, 5, 6, 7]);
        assert_eq!(atoms("(within 1 of name OW) or name N"), vec![0, 5, 6, 7]);
        assert_eq!(atoms("same residue as name CA or name OW"), vec![0, 1, 2, 3, 6, 7, 8]);
        assert_eq!(atoms("water and within 1 of name O"), vec![6]);
        // a field's values then a keyword: no rule of VMD's joins them
        let t = small();
        let err = Selection::parse("name CA protein", &t, &small_positions(), None).err().unwrap_or_default();
        assert!(err.contains("`protein` at column 9: expected `and`, `or` or the end"), "{err}");
    }

    /// `element X` is the atoms of no known element, the symbol `info` lists them under.
    #[test]
    fn element_x_is_the_atoms_of_no_known_element() {
        let mut t = small();
        t.atoms[9].element = Element::UNKNOWN;
        let picked = |text: &str| Selection::parse(text, &t, &small_positions(), None).map(|s| s.atoms().to_vec());
        assert_eq!(picked("element X"), Ok(vec![9]));
        assert_eq!(picked("element x O"), Ok(vec![5, 6, 9]));
        // the iron was made unknown: no atom is Fe now
        assert_eq!(picked("element Fe"), Ok(vec![]));
    }

    #[test]
    fn a_bad_expression_is_refused_with_the_word_and_its_column() {
        let t = small();
        let err = |text: &str| Selection::parse(text, &t, &small_positions(), None).err().unwrap_or_default();
        let starts: Vec<&str> = GRAMMAR_WORDS.iter().filter(|w| !["and", "or"].contains(w)).copied().collect();
        assert_eq!(
            err("protein and sugar"),
            format!(
                "selection `protein and sugar`: `sugar` at column 13: unknown word; expected one of {}",
                starts.join(", ")
            )
        );
        // a word of the grammar where a term belongs is no unknown word
        assert!(err("name CA or or water").contains("`or` at column 12: out of place: a term begins here"));
        assert!(err("and water").contains("`and` at column 1: out of place"));
        let cases = [
            ("name", "at the end: `name` needs at least one value"),
            ("name and water", "`and` at column 6: `name` needs at least one value"),
            ("resid 1 to", "at the end: `to` needs a number after it"),
            ("resid 1 to and name CA", "`to` at column 9: needs a number after it"),
            ("index ten", "`ten` at column 7: not a whole number"),
            ("x and water", "`and` at column 3: `x` needs a comparison and a number (`x > 10`), or values"),
            ("x 1 to", "at the end: `to` needs a number after it"),
            ("x 1 to and water", "`to` at column 5: needs a number after it"),
            ("z >", "at the end: `>` needs a number after it"),
            ("resid < ten", "`ten` at column 9: `<` needs a number after it"),
            ("resid < 5 6", "`6` at column 11: expected `and`, `or` or the end"),
            ("element Qq", "`Qq` at column 9: not an element symbol (X: of no known element)"),
            ("(protein", "at the end: expected `)`"),
            ("protein)", "`)` at column 8: expected `and`, `or` or the end"),
            ("", "at the end: expected a keyword, a field or `(`"),
            ("water CA", "`CA` at column 7: expected `and`, `or` or the end"),
            ("resname ALA to", "at the end: `to` needs a value after it"),
            ("resname ALA to or water", "`to` at column 13: needs a value after it"),
            ("resname to GLY", "`to` at column 9: needs a value of its own before it (write 'to' for the value)"),
            ("name CA to to CB", "`to` at column 9: needs a value after it"),
            ("name CA to CB to N", "`to` at column 15: needs a value of its own before it"),
            ("name \"C.\" to CB", "`\"C.\"` at column 6: a range takes values as written, not a regular expression"),
            ("name C to C*", "`C*` at column 11: a range takes values as written, not a pattern"),
            ("name CA ) or water", "`)` at column 9: expected `and`, `or` or the end"),
            ("within five of water", "`five` at column 8: `within` needs a distance in Å"),
            ("within 5 water", "`water` at column 10: `within D` needs `of`"),
            ("within 5 of", "at the end: expected a keyword"),
            ("same segid as water", "`segid` at column 6: `same` needs a field and `as`: residue, resid"),
            ("same", "at the end: `same` needs a field and `as`"),
            ("same residue water", "`water` at column 14: `same residue` needs `as`"),
            ("same resname of water", "`of` at column 14: `same resname` needs `as`"),
            ("name C? to CB", "`C?` at column 6: a range takes values as written, not a pattern"),
            ("not", "at the end: expected a keyword"),
        ];
        // a pasted expression nested deeper than the parser goes is refused, not a stack overflow
        let deep = format!("{}water{}", "(".repeat(100_000), ")".repeat(100_000));
        assert!(err(&deep).contains("nested more than 200 deep"), "{}", &err(&deep)[..80]);
        assert!(err(&"not ".repeat(100_000)).contains("nested more than 200 deep"));
        // and quoted in its first 120 characters, not its 600,000
        assert!(err(&"not ".repeat(100_000)).len() < 300, "{}", &err(&deep)[..300]);
        for (text, message) in cases {
            let e = err(text);
            assert!(e.starts_with(&format!("selection `{text}`: {message}")), "{text}: {e}");
        }
    }

    /// A coordinate or temperature factor is compared as the decimal its file wrote: the atom at
    /// x = 10.88 in its file is `x == 10.88` and `x <= 10.88` (10.88 in f64 lies below the f32
    /// 10.88 was read as), and the atom at 3.000 is `x > 2.9999999` and not `x == 3.0000001`,
    /// though both numbers round to its f32 (taken as that f32, the first matched none).
    #[test]
    fn coordinates_and_beta_compare_with_the_number_as_read() {
        let mut t = small();
        t.atoms[3].beta = 40.81;
        let positions: Vec<[f32; 3]> = (0..10).map(|i| [10.88 + i as f32, -28.22, 49.469]).collect();
        let at = |text: &str| Selection::parse(text, &t, &positions, None).unwrap().atoms().to_vec();
        assert!(f64::from(10.88f32) > 10.88, "the case this test is about");
        assert_eq!(at("x == 10.88"), [0]);
        assert_eq!(at("x <= 10.88"), [0]);
        assert_eq!(at("x < 10.88"), Vec::<u32>::new());
        assert_eq!(at("y >= -28.22").len(), 10);
        assert_eq!(at("z != 49.469"), Vec::<u32>::new());
        assert_eq!(at("beta = 40.81"), [3]);
        assert_eq!(at("x > 1e300 or x < -1e300"), Vec::<u32>::new());
        let three: Vec<[f32; 3]> = vec![[3.0, 0.0, 0.0], [2.5, 0.0, 0.0], [3.5, 0.0, 0.0]];
        let at = |text: &str| Selection::parse(text, &t, &three, None).unwrap().atoms().to_vec();
        assert_eq!((2.9999999f64 as f32, 3.0000001f64 as f32), (3.0, 3.0), "the case this test is about");
        assert_eq!(at("x > 2.9999999"), [0, 2]);
        assert_eq!(at("x <= 2.9999999"), [1]);
        assert_eq!(at("x == 3.0000001"), Vec::<u32>::new());
        assert_eq!(at("x < 3.0000001"), [0, 1]);
        assert_eq!(at("x >= 3"), [0, 2]);
        t.atoms[1].beta = 3.0;
        let at = |text: &str| Selection::parse(text, &t, &three, None).unwrap().atoms().to_vec();
        assert_eq!(at("beta > 2.9999999"), [1, 3]);
    }

    #[test]
    fn the_selection_gathers_per_atom_arrays_in_file_order() {
        let s = match Selection::parse("name CA or resname HEM", &small(), &[], None) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(s.len(), 2);
        assert!(!s.is_everything());
        let values: Vec<u32> = (100..110).collect();
        assert_eq!(s.gathered(&values), vec![101, 109]);
        // past the end of a shorter array: the default
        assert_eq!(s.gathered(&values[..5]), vec![101, 0]);
        assert!(Selection::parse("all", &small(), &[], None).is_ok_and(|s| s.is_everything()));
        // the topology of the matched atoms keeps the bonds between them, renumbered
        let mut t = small();
        t.bonds = vec![[0, 1], [1, 9], [6, 7], [1, 3]];
        let sub = match Selection::parse("name CA CB or resname HEM", &t, &[], None) {
            Ok(s) => s.topology(&t),
            Err(e) => panic!("{e}"),
        };
        let names: Vec<&str> = sub.atoms.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["CA", "CB", "FE"]);
        assert_eq!(sub.bonds, vec![[0, 2], [0, 1]]);
        let frame =
            Frame { positions: (0..10).map(|i| [i as f32, 0.0, 0.0]).collect(), time: Some(2.0), ..Frame::default() };
        let mut shown = Frame::default();
        s.frame(&frame, &mut shown);
        assert_eq!(shown.positions, vec![[1.0, 0.0, 0.0], [9.0, 0.0, 0.0]]);
        assert_eq!(shown.time, Some(2.0));
    }

    #[test]
    fn glob_matches_runs_anywhere() {
        assert!(glob("H*", "HW1") && glob("*1", "HW1") && glob("H*1", "HW1") && glob("*", ""));
        assert!(glob("C*A*", "CA") && !glob("C*A*B", "CA") && !glob("O*", "HW1") && !glob("CA", "CB"));
        assert!(!glob("*AA", "A"));
        // `?` is one character, of any width; `*` before a tail must back off to find it
        assert!(glob("HW?", "HW1") && !glob("HW?", "HW") && !glob("HW?", "HW12") && glob("C?'", "C4'"));
        assert!(glob("?", "é") && !glob("??", "é") && glob("*?1", "HW1") && !glob("*?1", "1"));
        assert!(glob("*A*B", "xAyAzB") && !glob("*A*B", "xAyAzBc") && glob("a*a*a", "aaa") && !glob("a*a*a", "aa"));
        assert!(glob("**", "") && glob("*?*", "x") && !glob("*?*", ""));
    }

    /// VMD's `same F as X` over the fields but `residue`: every atom whose F is one an atom of X
    /// has, wherever it lies (`same resid` crosses chains, as VMD's does).
    #[test]
    fn same_field_as_takes_every_atom_of_the_values_of_the_selection() {
        let atoms = vec![
            atom("N", "ALA", 1, "A", "N"),
            atom("CA", "ALA", 1, "A", "C"),
            atom("N", "GLY", 2, "A", "N"),
            atom("CA", "GLY", 2, "A", "C"),
            atom("N", "ALA", 1, "B", "N"),
            atom("CA", "ALA", 1, "B", "C"),
            atom("OW", "SOL", 3, "", "O"),
            atom("NA", "NA", 4, "", "Na"),
        ];
        let t = Topology { atoms, bonds: Vec::new() };
        let positions: Vec<[f32; 3]> = (0..8).map(|i| [i as f32 * 50.0, 0.0, 0.0]).collect();
        let at = |text: &str| Selection::parse(text, &t, &positions, None).unwrap().atoms().to_vec();
        assert_eq!(at("same resname as index 0"), [0, 1, 4, 5]);
        assert_eq!(at("same residue as index 0"), [0, 1]);
        assert_eq!(at("same resid as index 3"), [2, 3]);
        assert_eq!(at("same resid as index 5"), [0, 1, 4, 5]);
        assert_eq!(at("same chain as index 2"), [0, 1, 2, 3]);
        assert_eq!(at("same name as index 6 7"), [6, 7]);
        assert_eq!(at("same element as resname SOL"), [6]);
        assert_eq!(at("same element as index 2"), [0, 2, 4]);
        assert_eq!(at("same type as index 1"), [1, 3, 5]);
        assert_eq!(at("same index as name CA"), [1, 3, 5]);
        assert!(at("same serial as none").is_empty());
        // X is all that follows; `within` inside it still measures
        assert_eq!(at("same resname as within 60 of index 7"), [6, 7]);
        assert_eq!(at("not same chain as chain B"), [0, 1, 2, 3, 6, 7]);
        // `?` in the values of a field; words as written (looked up in a set) beside patterns
        assert_eq!(at("resname ?L?"), [0, 1, 2, 3, 4, 5]);
        assert_eq!(at("name CA 'N' O? N*"), [0, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(at("resname SOL \"N.\" XYZ"), [6, 7]);
    }
}
