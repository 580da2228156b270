//! Random selections, made of the grammar's words, quotes of both kinds, parentheses, numbers,
//! regular-expression characters and stray bytes, never panic: each either selects atoms of the
//! topology (ascending, in range) or is refused with a message that names the selection.

use atomcast::io::{Atom, Element, Topology};
use atomcast::select::{GRAMMAR_WORDS, Selection};
use proptest::prelude::*;

/// What a random selection is made of besides the grammar's words ([`GRAMMAR_WORDS`], so that a
/// word added to the grammar is fuzzed too): parentheses, the words after `same`, `within D` and
/// ranges, comparisons, numbers, names, both quotes (alone and around values), a regex bracket
/// and a non-ASCII letter.
const EXTRA: [&str; 18] = [
    "(",
    ")",
    "residue",
    "as",
    "of",
    "to",
    "<",
    ">=",
    "3",
    "1.5",
    "-2",
    "CA",
    "C*",
    "\"",
    "'",
    "\"C[AB]\"",
    "'O=C'",
    "[",
];

/// Piece `k` of the words and the extras, and a non-ASCII letter past them.
fn piece(k: usize) -> &'static str {
    GRAMMAR_WORDS.iter().chain(&EXTRA).nth(k).copied().unwrap_or("é")
}

/// A water, an alanine and a DNA residue, in a line 1 Å apart, in a cubic cell of 20 Å.
fn system() -> (Topology, Vec<[f32; 3]>) {
    let atoms: Vec<Atom> = [
        ("OW", "SOL", "O"),
        ("HW1", "SOL", "H"),
        ("N", "ALA", "N"),
        ("CA", "ALA", "C"),
        ("CB", "ALA", "C"),
        ("P", "DA", "P"),
        ("C1'", "DA", "C"),
        ("NA", "NA", "Na"),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(name, residue, element))| Atom {
        name: name.into(),
        element: Element::from_symbol(element).unwrap_or(Element::UNKNOWN),
        residue_name: residue.into(),
        residue_number: i as i64 / 2 + 1,
        chain: "A".into(),
        ..Atom::default()
    })
    .collect();
    let positions = (0..atoms.len()).map(|i| [i as f32, 0.0, 0.0]).collect();
    (Topology { atoms, bonds: Vec::new() }, positions)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_random_selection_selects_or_is_refused_by_name(
        picks in proptest::collection::vec((0..GRAMMAR_WORDS.len() + EXTRA.len() + 1, any::<bool>()), 0..12),
    ) {
        let (topology, positions) = system();
        let cell = Some([[20.0, 0.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, 20.0]]);
        // pieces with or without a space between them (`name"CA"`, `resid<3`)
        let text: String = picks.iter().map(|&(k, space)| format!("{}{}", piece(k), if space { " " } else { "" })).collect();
        match Selection::parse(&text, &topology, &positions, cell) {
            Ok(s) => {
                prop_assert!(s.atoms().windows(2).all(|w| w[0] < w[1]), "{text}: {:?}", s.atoms());
                prop_assert!(s.atoms().iter().all(|&i| (i as usize) < topology.atoms.len()), "{text}");
            }
            Err(e) => prop_assert!(e.starts_with("selection `"), "{text}: {e}"),
        }
    }
}
