//! Random truncations and byte flips of the real text files (copies in a temp dir) never panic
//! through open, reading every frame, and read_topology: each either reads or returns an error.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use atomcast::io::{self, Frame};
use proptest::prelude::*;

/// The real text files, each cut to at most this many bytes so that a case stays cheap.
const MAX_BYTES: usize = 120_000;
const FILES: [&str; 10] = [
    "2r9r-1b.xyz",
    "1hvr.pdb",
    "nmr_neopetrosiamide.pdb",
    "adk_oplsaa.gro",
    "two_water_gro_multiframe.gro",
    "image_vf.lammpstrj",
    "albite_triclinic.dump",
    "bad/incomplete.pdb",
    "bad/missing_atomname.gro",
    "bad/empty_atom.gro",
];

static CASE: AtomicUsize = AtomicUsize::new(0);

fn source(i: usize) -> (Vec<u8>, String) {
    let name = FILES[i % FILES.len()];
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(name);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(MAX_BYTES);
    let ext = path.extension().unwrap().to_str().unwrap().to_string();
    (bytes, ext)
}

/// Open, read every frame, read the topology; the errors met, never a panic.
fn exercise(path: &std::path::Path) -> Vec<String> {
    let mut errors = Vec::new();
    match io::open_trajectory(path) {
        Ok(r) => {
            let mut f = Frame::default();
            for i in 0..r.frame_count() {
                if let Err(e) = r.read_frame(i, &mut f) {
                    errors.push(e.to_string());
                } else {
                    assert_eq!(f.positions.len(), r.atom_count());
                    assert!(f.positions.iter().flatten().all(|v| v.is_finite()));
                }
            }
        }
        Err(e) => errors.push(e.to_string()),
    }
    if let Err(e) = io::read_topology(path) {
        errors.push(e.to_string());
    }
    errors
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn damaged_text_files_never_panic(
        file in 0..FILES.len(),
        keep in 0.0f64..=1.0,
        flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..12),
        renamed in any::<bool>(),
    ) {
        let (mut bytes, ext) = source(file);
        let keep = (bytes.len() as f64 * keep) as usize;
        bytes.truncate(keep.max(1));
        let len = bytes.len();
        for (at, value) in flips {
            let i = ((len as f64 * at) as usize).min(len - 1);
            bytes[i] = value;
        }
        // a folder of this case's own, removed when `dir` drops (a failed case included)
        let dir = tempfile::Builder::new().prefix("atomcast-fuzz-text-").tempdir().unwrap();
        let n = CASE.fetch_add(1, Ordering::Relaxed);
        let path = dir.path().join(format!("case{n}.{}", if renamed { "dat" } else { &ext }));
        std::fs::write(&path, &bytes).unwrap();
        // Every error names the file.
        let name = path.display().to_string();
        for e in exercise(&path) {
            prop_assert!(e.contains(&name), "{}", e);
        }
    }
}
