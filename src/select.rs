//! Atom selections in the words VMD uses: `protein`, `not water`, `name CA CB`, `resid 10 to 20`,
//! `element C N and not hydrogen`, `(chain A or chain B) and backbone`. A [`Selection`] is the atoms
//! (file indices, ascending) that an expression matches in a [`Topology`]; the viewer and
//! `atomcast render` draw only those. No GL and no file reading here.
//!
//! The grammar, loosest first:
//!
//! ```text
//! expression := term ("or" term)*
//! term       := factor ("and" factor)*
//! factor     := "not" factor | "(" expression ")" | KEYWORD | FIELD value+
//! KEYWORD    := all | none | protein | backbone | water | hydrogen
//! FIELD      := name | type | resname | element | chain       (words; `*` matches any run)
//!             | index | serial | resid                        (whole numbers, or `A to B`)
//! ```
//!
//! `index` counts atoms from 0 in the file's order, `serial` from 1 (the number the viewer shows for
//! a picked atom). `type` is `name` under LAMMPS's word. Names, residue names and chains compare as
//! written; elements by symbol, in any case. A field takes values up to the next word of the grammar.

use std::collections::HashSet;

use crate::io::{Element, Frame, Topology};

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

/// Atom names of the protein backbone.
const BACKBONE: [&str; 4] = ["N", "CA", "C", "O"];

/// The words of the grammar that end a field's values.
const GRAMMAR_WORDS: [&str; 17] = [
    "and", "or", "not", "all", "none", "protein", "backbone", "water", "hydrogen", "name", "type", "resname",
    "element", "chain", "index", "serial", "resid",
];

/// The atoms an expression matched (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Selection {
    text: String,
    atoms: Vec<u32>,
    total: usize,
}

impl Selection {
    /// The atoms of `topology` that `text` matches. An error names the word and its column (from 1)
    /// where the expression stops making sense.
    pub fn parse(text: &str, topology: &Topology) -> Result<Selection, String> {
        let tokens = tokens(text);
        let mut parser = Parser { text, tokens: &tokens, next: 0, topology };
        let mask = parser.expression()?;
        if let Some(t) = parser.peek() {
            return Err(parser.error_at(t, "expected `and`, `or` or the end"));
        }
        let atoms = mask.iter().enumerate().filter(|&(_, &m)| m).map(|(i, _)| i as u32).collect();
        Ok(Selection { text: text.trim().to_string(), atoms, total: topology.len() })
    }

    /// The expression, as given (trimmed).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The atoms matched, file indices in increasing order.
    pub fn atoms(&self) -> &[u32] {
        &self.atoms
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

fn tokens(text: &str) -> Vec<Token<'_>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices() {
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
    out
}

struct Parser<'a> {
    text: &'a str,
    tokens: &'a [Token<'a>],
    next: usize,
    topology: &'a Topology,
}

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
        let column = self.text.get(..t.at).map_or(0, |s| s.chars().count()) + 1;
        format!("selection `{}`: `{}` at column {column}: {what}", self.text.trim(), t.text)
    }

    fn error_at_end(&self, what: &str) -> String {
        format!("selection `{}`: at the end: {what}", self.text.trim())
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
            "all" => vec![true; atoms.len()],
            "none" => vec![false; atoms.len()],
            "protein" => each(&|a| is_protein(&a.residue_name)),
            "backbone" => each(&|a| is_protein(&a.residue_name) && BACKBONE.contains(&a.name.as_str())),
            "water" => each(&|a| WATER.contains(&a.residue_name.as_str())),
            "hydrogen" => each(&|a| a.element == Element::from_symbol("H").unwrap_or(Element::UNKNOWN)),
            "name" | "type" | "resname" | "chain" => {
                let patterns = self.words(t)?;
                let kind = t.text;
                each(&|a| patterns.iter().any(|p| glob(p, text_field(a, kind))))
            }
            "element" => {
                let mut wanted = HashSet::new();
                for w in self.word_tokens(t)? {
                    let e = Element::from_symbol(w.text).ok_or_else(|| self.error_at(w, "not an element symbol"))?;
                    wanted.insert(e);
                }
                each(&|a| wanted.contains(&a.element))
            }
            "index" | "serial" | "resid" => {
                let ranges = self.ranges(t)?;
                let value = |i: usize, a: &crate::io::Atom| match t.text {
                    "index" => i as i64,
                    "serial" => i as i64 + 1,
                    _ => a.residue_number,
                };
                atoms.iter().enumerate().map(|(i, a)| ranges.iter().any(|r| r.contains(&value(i, a)))).collect()
            }
            _ => {
                let what = if t.text == ")" { "unexpected `)`" } else { "unknown word" };
                return Err(self.error_at(t, &format!("{what}; expected one of {}", GRAMMAR_WORDS.join(", "))));
            }
        };
        Ok(mask)
    }

    /// The values after `field`: the words up to the next word of the grammar or parenthesis (at
    /// least one).
    fn word_tokens(&mut self, field: Token) -> Result<Vec<Token<'a>>, String> {
        let mut out = Vec::new();
        while let Some(t) = self.peek() {
            if t.text == "(" || t.text == ")" || GRAMMAR_WORDS.contains(&t.text) {
                break;
            }
            out.push(t);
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

    fn words(&mut self, field: Token) -> Result<Vec<&'a str>, String> {
        Ok(self.word_tokens(field)?.into_iter().map(|t| t.text).collect())
    }

    /// Whole numbers and `A to B` ranges (inclusive) after `field`.
    fn ranges(&mut self, field: Token) -> Result<Vec<std::ops::RangeInclusive<i64>>, String> {
        let words = self.word_tokens(field)?;
        let number = |t: Token| t.text.parse::<i64>().map_err(|_| self.error_at(t, "not a whole number"));
        let mut out = Vec::new();
        let mut i = 0;
        while let Some(&w) = words.get(i) {
            let lo = number(w)?;
            if words.get(i + 1).is_some_and(|t| t.text == "to") {
                let hi = match words.get(i + 2) {
                    Some(&h) => number(h)?,
                    None => return Err(self.error_at(w, "`to` needs a number after it")),
                };
                out.push(lo..=hi);
                i += 3;
            } else {
                out.push(lo..=lo);
                i += 1;
            }
        }
        Ok(out)
    }
}

fn is_protein(residue_name: &str) -> bool {
    PROTEIN.contains(&residue_name)
}

/// The atom's word that a text field (`name`, `type`, `resname`, `chain`) compares.
fn text_field<'a>(a: &'a crate::io::Atom, field: &str) -> &'a str {
    match field {
        "resname" => &a.residue_name,
        "chain" => &a.chain,
        _ => &a.name,
    }
}

/// Whether `text` matches `pattern`, where `*` stands for any run of characters (none included).
fn glob(pattern: &str, text: &str) -> bool {
    let Some((first, rest)) = pattern.split_once('*') else { return pattern == text };
    let Some(mut left) = text.strip_prefix(first) else { return false };
    let mut parts: Vec<&str> = rest.split('*').collect();
    let last = parts.pop().unwrap_or_default();
    for part in parts {
        match left.find(part) {
            Some(at) => left = left.get(at + part.len()..).unwrap_or_default(),
            None => return false,
        }
    }
    left.len() >= last.len() && left.ends_with(last)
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

    fn atoms(text: &str) -> Vec<u32> {
        match Selection::parse(text, &small()) {
            Ok(s) => s.atoms().to_vec(),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn keywords_fields_and_ranges_pick_the_atoms_vmd_picks() {
        assert_eq!(atoms("all"), (0..10).collect::<Vec<_>>());
        assert_eq!(atoms("none"), Vec::<u32>::new());
        assert_eq!(atoms("protein"), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(atoms("water"), vec![6, 7, 8]);
        assert_eq!(atoms("not water"), vec![0, 1, 2, 3, 4, 5, 9]);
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

    #[test]
    fn a_bad_expression_is_refused_with_the_word_and_its_column() {
        let t = small();
        let err = |text: &str| Selection::parse(text, &t).err().unwrap_or_default();
        assert_eq!(
            err("protein and sugar"),
            format!(
                "selection `protein and sugar`: `sugar` at column 13: unknown word; expected one of {}",
                GRAMMAR_WORDS.join(", ")
            )
        );
        let cases = [
            ("name", "at the end: `name` needs at least one value"),
            ("name and water", "`and` at column 6: `name` needs at least one value"),
            ("resid 1 to", "`1` at column 7: `to` needs a number after it"),
            ("index x", "`x` at column 7: not a whole number"),
            ("element Qq", "`Qq` at column 9: not an element symbol"),
            ("(protein", "at the end: expected `)`"),
            ("protein)", "`)` at column 8: expected `and`, `or` or the end"),
            ("", "at the end: expected a keyword, a field or `(`"),
            ("water water", "`water` at column 7: expected `and`, `or` or the end"),
            ("name CA ) or water", "`)` at column 9: expected `and`, `or` or the end"),
            ("not", "at the end: expected a keyword"),
        ];
        for (text, message) in cases {
            let e = err(text);
            assert!(e.starts_with(&format!("selection `{text}`: {message}")), "{text}: {e}");
        }
    }

    #[test]
    fn the_selection_gathers_per_atom_arrays_in_file_order() {
        let s = match Selection::parse("name CA or resname HEM", &small()) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(s.len(), 2);
        assert!(!s.is_everything());
        let values: Vec<u32> = (100..110).collect();
        assert_eq!(s.gathered(&values), vec![101, 109]);
        // past the end of a shorter array: the default
        assert_eq!(s.gathered(&values[..5]), vec![101, 0]);
        assert!(Selection::parse("all", &small()).is_ok_and(|s| s.is_everything()));
        // the topology of the matched atoms keeps the bonds between them, renumbered
        let mut t = small();
        t.bonds = vec![[0, 1], [1, 9], [6, 7], [1, 3]];
        let sub = match Selection::parse("name CA CB or resname HEM", &t) {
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
    }
}
