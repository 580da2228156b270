//! Damaged binary trajectories, made by the test from real files in a temp folder: truncations at many
//! offsets, noise inside XTC compressed data, and headers that lie about counts and sizes. The readers
//! must keep every complete frame, warn with a byte offset, refuse what cannot be read, and never panic.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::path::{Path, PathBuf};

use atomcast::io::dcd::DcdReader;
use atomcast::io::index_cache::IndexCache;
use atomcast::io::trr::TrrReader;
use atomcast::io::xtc::{XtcReader, XtcWriter};
use atomcast::io::{Frame, TrajectoryReader};

fn data(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/")).join(name)
}

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-damaged-{name}-")).tempdir().unwrap()
}

fn open_xtc(p: &Path) -> atomcast::io::Result<XtcReader> {
    XtcReader::open_with(p, &IndexCache::disabled(), false)
}

fn open_trr(p: &Path) -> atomcast::io::Result<TrrReader> {
    TrrReader::open_with(p, &IndexCache::disabled(), false)
}

fn all_frames(r: &dyn TrajectoryReader) -> Vec<Frame> {
    (0..r.frame_count())
        .map(|i| {
            let mut f = Frame::default();
            r.read_frame(i, &mut f).unwrap();
            f
        })
        .collect()
}

/// Cut `bytes` at each of `cuts`, open the copy, and check it against `ends` (the end offset of every
/// frame of the intact file): every complete frame kept and equal, a warning naming the byte offset
/// of the cut frame whenever the cut is inside a frame, an error when not even frame 0 is complete.
fn check_truncations(
    name: &str,
    bytes: &[u8],
    ends: &[u64],
    header_end: u64,
    intact: &[Frame],
    cuts: impl Iterator<Item = usize>,
    open: &dyn Fn(&Path) -> atomcast::io::Result<Box<dyn TrajectoryReader>>,
) {
    let dir = temp_dir(name);
    let path = dir.path().join(name);
    let mut checked = 0;
    for cut in cuts {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let complete = ends.iter().filter(|&&e| e <= cut as u64).count();
        match open(&path) {
            Ok(r) => {
                assert!(cut as u64 >= header_end, "cut {cut}: opened without a header");
                assert_eq!(r.frame_count(), complete, "cut {cut}");
                assert_eq!(all_frames(r.as_ref()), intact[..complete], "cut {cut}");
                let on_boundary = cut as u64 == header_end || ends.contains(&(cut as u64));
                if !on_boundary {
                    let start = if complete == 0 { header_end } else { ends[complete - 1] };
                    let needle = format!("byte {start}");
                    assert!(
                        r.warnings().iter().any(|w| w.contains(&needle) && w.contains("incomplete")),
                        "cut {cut}: no warning naming {needle}: {:?}",
                        r.warnings()
                    );
                }
            }
            Err(e) => {
                assert!(complete == 0, "cut {cut}: {complete} complete frames refused: {e}");
                let msg = e.to_string();
                assert!(msg.contains(name), "cut {cut}: error does not name the file: {msg}");
            }
        }
        checked += 1;
    }
    assert!(checked > 10);
}

#[test]
fn truncated_xtc_keeps_every_complete_frame() {
    let src = data("adk_oplsaa.xtc");
    let bytes = std::fs::read(&src).unwrap();
    let full = open_xtc(&src).unwrap();
    let intact = all_frames(&full);
    let mut ends: Vec<u64> = full.offsets()[1..].to_vec();
    ends.push(bytes.len() as u64);
    let step = bytes.len() / 37;
    let mut cuts: Vec<usize> = (1..bytes.len()).step_by(step).collect();
    // Around every frame boundary, and inside the first header.
    for &e in &ends {
        let e = e as usize;
        cuts.extend([e - 1, e, e + 1, e + 50].into_iter().filter(|&c| c > 0 && c < bytes.len()));
    }
    cuts.extend([4, 55, 56, 60, 91, 92, 93]);
    check_truncations("cut.xtc", &bytes, &ends, 0, &intact, cuts.into_iter(), &|p| {
        open_xtc(p).map(|r| Box::new(r) as Box<dyn TrajectoryReader>)
    });
}

#[test]
fn truncated_trr_keeps_every_complete_frame() {
    let src = data("trr_test_only_10_frame_10_atoms.trr");
    let bytes = std::fs::read(&src).unwrap();
    let intact = all_frames(&open_trr(&src).unwrap());
    // Every frame of this file is 84 + 36 + 3 × 120 = 480 bytes (header, box, x, v, f).
    let ends: Vec<u64> = (1..=10).map(|i| 480 * i).collect();
    assert_eq!(bytes.len(), 4800);
    check_truncations("cut.trr", &bytes, &ends, 0, &intact, (1..bytes.len()).step_by(13), &|p| {
        open_trr(p).map(|r| Box::new(r) as Box<dyn TrajectoryReader>)
    });
}

#[test]
fn truncated_dcd_keeps_every_complete_frame() {
    let src = data("adk_dims.dcd");
    let bytes = std::fs::read(&src).unwrap();
    let intact = all_frames(&DcdReader::open(&src).unwrap());
    // Header 92 bytes, a title of 3 lines (8 + 4 + 240), the atom count (12); frames 3 × (8 + 4 × 3341).
    let header_end = 92 + 252 + 12;
    let frame_len = 3 * (8 + 4 * 3341);
    assert_eq!(bytes.len() as u64, header_end + 98 * frame_len);
    let ends: Vec<u64> = (1..=98).map(|i| header_end + i * frame_len).collect();
    let mut cuts: Vec<usize> = (1..bytes.len()).step_by(bytes.len() / 41).collect();
    cuts.extend([91, 92, 200, 355, 356, 357, ends[0] as usize, ends[0] as usize + 1, ends[50] as usize - 1]);
    check_truncations("cut.dcd", &bytes, &ends, header_end, &intact, cuts.into_iter(), &|p| {
        DcdReader::open(p).map(|r| Box::new(r) as Box<dyn TrajectoryReader>)
    });
    // A cut exactly between frames still disagrees with the header's frame count: said.
    let dir = temp_dir("dcd-boundary");
    let p = dir.path().join("b.dcd");
    std::fs::write(&p, &bytes[..ends[9] as usize]).unwrap();
    let r = DcdReader::open(&p).unwrap();
    assert_eq!(r.frame_count(), 10);
    assert!(r.warnings().iter().any(|w| w.contains("10 complete frames")), "{:?}", r.warnings());
}

/// xorshift64: deterministic noise.
fn noise(seed: u64, n: usize) -> Vec<u8> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 24) as u8
        })
        .collect()
}

#[test]
fn noise_in_xtc_compressed_data_is_an_error_for_that_frame_only() {
    let src = data("adk_oplsaa.xtc");
    let bytes = std::fs::read(&src).unwrap();
    let full = open_xtc(&src).unwrap();
    let intact = all_frames(&full);
    let offsets = full.offsets().to_vec();
    let dir = temp_dir("noise");
    let path = dir.path().join("noisy.xtc");
    let damaged = 5;
    let at = offsets[damaged] as usize;
    let frame_len = offsets[damaged + 1] as usize - at;
    let mut errors = 0;
    for seed in 0..40u64 {
        // Noise of various lengths at various places inside the compressed bytes (they start at 92).
        // XTC has no checksum: a single changed bit inside one coordinate's bits is undetectable by
        // any reader, so the noise is long enough to scramble the run-length structure.
        let len = [64usize, 256, 1000, 5000, 20_000][seed as usize % 5];
        let start = at + 92 + (seed as usize * 7919) % (frame_len - 92 - len);
        let mut copy = bytes.clone();
        copy[start..start + len].copy_from_slice(&noise(seed, len));
        if copy == bytes {
            continue;
        }
        std::fs::write(&path, &copy).unwrap();
        let r = open_xtc(&path).unwrap();
        assert_eq!(r.frame_count(), 10, "seed {seed}");
        for (i, want) in intact.iter().enumerate().take(damaged) {
            let mut f = Frame::default();
            r.read_frame(i, &mut f).unwrap();
            assert_eq!(&f, want, "seed {seed}, frame {i}");
        }
        let mut f = Frame::default();
        let Err(e) = r.read_frame(damaged, &mut f) else {
            println!("seed {seed} len {len} start {}: damage not detected", start - at);
            continue;
        };
        let msg = e.to_string();
        assert!(msg.contains(&format!("byte {at}")) && msg.contains("noisy.xtc"), "seed {seed}: {msg}");
        errors += 1;
        // Later frames are intact, and still read.
        let mut g = Frame::default();
        r.read_frame(damaged + 1, &mut g).unwrap();
        assert_eq!(g, intact[damaged + 1]);
    }
    assert_eq!(errors, 40);
}

fn patched(dir: &Path, name: &str, src: &[u8], patches: &[(usize, [u8; 4])]) -> PathBuf {
    let path = dir.join(name);
    let mut b = src.to_vec();
    for (at, v) in patches {
        b[*at..*at + 4].copy_from_slice(v);
    }
    std::fs::write(&path, &b).unwrap();
    path
}

fn assert_refused(r: atomcast::io::Result<impl TrajectoryReader>, wants: &[&str]) {
    let msg = match r {
        Ok(r) => panic!("opened with {} atoms, {} frames", r.atom_count(), r.frame_count()),
        Err(e) => e.to_string(),
    };
    assert!(msg.contains("byte "), "{msg}");
    for w in wants {
        assert!(msg.contains(w), "{msg} lacks {w}");
    }
}

#[test]
fn lying_xtc_headers_are_refused_before_allocating() {
    let dir = temp_dir("lie-xtc");
    let src = std::fs::read(data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    let huge = (i32::MAX).to_be_bytes();
    let p = patched(dir.path(), "huge.xtc", &src, &[(4, huge), (52, huge)]);
    assert_refused(open_xtc(&p), &["huge.xtc"]);
    let neg = (-5i32).to_be_bytes();
    let p = patched(dir.path(), "neg.xtc", &src, &[(4, neg), (52, neg)]);
    assert_refused(open_xtc(&p), &["negative atom count -5", "byte 4"]);
    // The two atom counts disagree.
    let p = patched(dir.path(), "two.xtc", &src, &[(4, 11i32.to_be_bytes())]);
    assert_refused(open_xtc(&p), &["byte 52"]);
    // A compressed byte count beyond the file, and beyond what 10 atoms can take: a lie, not a
    // frame still being written
    let p = patched(dir.path(), "nbytes.xtc", &src, &[(88, 0x7fff_fff0u32.to_be_bytes())]);
    assert_refused(open_xtc(&p), &["more than 10 atoms take", "byte 88"]);
    // Millions of atoms in a few compressed bytes.
    let many = 50_000_000i32.to_be_bytes();
    let p = patched(dir.path(), "many.xtc", &src, &[(4, many), (52, many)]);
    assert_refused(open_xtc(&p), &["cannot be held", "byte 88"]);
}

#[test]
fn lying_trr_headers_are_refused_before_allocating() {
    let dir = temp_dir("lie-trr");
    let src = std::fs::read(data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    // natoms is the 11th count after magic + 2 ints + 12 string bytes: byte 24 + 40 = 64.
    let p = patched(dir.path(), "huge.trr", &src, &[(64, i32::MAX.to_be_bytes())]);
    assert_refused(open_trr(&p), &["huge.trr", "disagree"]);
    let p = patched(dir.path(), "neg.trr", &src, &[(64, (-1i32).to_be_bytes())]);
    assert_refused(open_trr(&p), &["negative"]);
    // A consistent but enormous frame: sizes and atoms scaled together, far past the file's end.
    let n = 100_000_000i32;
    let p = patched(
        dir.path(),
        "big.trr",
        &src,
        &[(52, (n * 12).to_be_bytes()), (56, 0i32.to_be_bytes()), (60, 0i32.to_be_bytes()), (64, n.to_be_bytes())],
    );
    assert_refused(open_trr(&p), &["no complete frame"]);
}

#[test]
fn lying_and_unsupported_dcd_headers_are_refused() {
    let dir = temp_dir("lie-dcd");
    let src = std::fs::read(data("adk_dims.dcd")).unwrap();
    let natoms_at = 92 + 252 + 4;
    let p = patched(dir.path(), "huge.dcd", &src, &[(natoms_at, i32::MAX.to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["huge.dcd", "2147483647 atoms"]);
    let p = patched(dir.path(), "neg.dcd", &src, &[(natoms_at, (-3i32).to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["invalid atom count -3"]);
    // An absurd title block size.
    let p = patched(dir.path(), "title.dcd", &src, &[(92, 0x7fff_0000i32.to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["title record", "byte 92"]);
    // Title start and end markers disagree.
    let p = patched(dir.path(), "mark.dcd", &src, &[(92, 84i32.to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["title record ends"]);
    // Fixed atoms (NAMNF) are not supported, and say so.
    let p = patched(dir.path(), "fixed.dcd", &src, &[(40, 100i32.to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["fixed atoms", "not supported"]);
    // A header that announces a unit cell the frames do not have.
    let p = patched(dir.path(), "cell.dcd", &src, &[(48, 1i32.to_le_bytes())]);
    assert_refused(DcdReader::open(&p), &["unit-cell record"]);
    // 64-bit record markers.
    let mut b64 = Vec::new();
    b64.extend_from_slice(&84u64.to_le_bytes());
    b64.extend_from_slice(b"CORD");
    b64.extend_from_slice(&[0u8; 200]);
    let p = dir.path().join("m64.dcd");
    std::fs::write(&p, &b64).unwrap();
    assert_refused(DcdReader::open(&p), &["64-bit record markers", "not supported"]);
    // Not a DCD at all.
    std::fs::write(&p, [7u8; 300]).unwrap();
    assert_refused(DcdReader::open(&p), &["not a DCD"]);
}

/// A frame whose byte count lies puts the next header in the wrong place. The scan stops there,
/// and the frame before it, which then does not decode, is dropped too: every frame the index
/// keeps reads, and the warning names the damaged frame's byte. adk_oplsaa.xtc's frame 3 starts at
/// byte 495,520; its 1995-format byte count is the word at +88.
#[test]
fn a_frame_whose_byte_count_lies_is_dropped_with_what_follows() {
    let dir = temp_dir("nbytes-xtc");
    let src = std::fs::read(data("adk_oplsaa.xtc")).unwrap();
    let intact = all_frames(&open_xtc(&data("adk_oplsaa.xtc")).unwrap());
    let frame3 = open_xtc(&data("adk_oplsaa.xtc")).unwrap().offsets()[3] as usize;
    assert_eq!(frame3, 495_520);
    let count_at = frame3 + 88;
    let nbytes = u32::from_be_bytes(src[count_at..count_at + 4].try_into().unwrap());
    for (name, value, byte) in [
        // 100 bytes short: the next header is looked for inside frame 3's positions
        ("short.xtc", (nbytes - 100).to_be_bytes(), frame3),
        // negative: a count no 1995-format frame has (it read as 4 GB: "the file is cut")
        ("negative.xtc", (-1i32).to_be_bytes(), count_at),
        // 2 GB for 47,681 atoms, more than they can take compressed (it read as a file cut short,
        // which a follower would wait on for ever)
        ("huge.xtc", 0x7fff_fff0u32.to_be_bytes(), count_at),
    ] {
        let p = patched(dir.path(), name, &src, &[(count_at, value)]);
        let mut r = open_xtc(&p).unwrap();
        assert_eq!(r.frame_count(), 3, "{name}: frames 0–2 kept");
        // a refresh (following the file) stops at the same damage, and drops the same frame again
        for _ in 0..2 {
            assert_eq!(r.refresh().unwrap(), 3, "{name}: refreshed");
        }
        assert_eq!(all_frames(&r), intact[..3].to_vec(), "{name}");
        let warned = r.warnings().join("\n");
        assert!(warned.contains(&format!("byte {byte}")) && warned.contains(name), "{name}: {warned}");
        assert!(!warned.contains("cut or still being written"), "{name}: damage, not a cut file: {warned}");
    }
}

/// Millions of atoms announced by a few compressed bytes are refused at the header, before a
/// topology or a frame of that many atoms is allocated: a compressed atom takes at least 9 bits.
/// (16 million atoms in 4 MB made a 1.6 GB process before.)
#[test]
fn more_atoms_than_compressed_bytes_are_refused() {
    let dir = temp_dir("dense-xtc");
    let src = std::fs::read(data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    // frame 0's byte count, then as many atoms plus one
    let nbytes = u32::from_be_bytes(src[88..92].try_into().unwrap());
    let count = (nbytes + 1).to_be_bytes();
    let p = patched(dir.path(), "dense.xtc", &src, &[(4, count), (52, count)]);
    assert_refused(open_xtc(&p), &["cannot be held", "byte 88"]);
}

/// Coordinates that are not finite numbers are an error of their frame, naming its byte, as the
/// text readers' are of their line; the frames before and after it still read. A NaN and an
/// infinity written into frame 1 of a real DCD and TRR, and of an uncompressed XTC (up to 9 atoms).
#[test]
fn coordinates_that_are_not_numbers_are_an_error_of_their_frame() {
    let dir = temp_dir("nan");
    let (nan, inf) = (f32::NAN, f32::INFINITY);
    // DCD: fixed-size frames after the header, each the X, Y and Z records of 3,341 floats
    let dcd = DcdReader::open(&data("adk_dims.dcd")).unwrap();
    let src = std::fs::read(data("adk_dims.dcd")).unwrap();
    let frame_len = 3 * (4 * 3341 + 8);
    let frame1 = src.len() - (dcd.frame_count() - 1) * frame_len;
    let p = patched(dir.path(), "nan.dcd", &src, &[(frame1 + 4, nan.to_le_bytes()), (frame1 + 8, inf.to_le_bytes())]);
    check_nan_frame(Box::new(DcdReader::open(&p).unwrap()), &all_frames(&dcd), frame1, "nan.dcd");
    // TRR of 10 atoms: frames of 480 bytes, whose positions start 120 bytes in (after the 84-byte
    // header and the 36-byte box), before the velocities and forces. Atom 2's y, 10³⁸ nm, is a
    // finite f32 that overflows once made Å.
    let trr = open_trr(&data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    let src = std::fs::read(data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    assert_eq!(src.len(), 10 * 480);
    let p = patched(dir.path(), "huge.trr", &src, &[(480 + 120 + 16, 1e38f32.to_be_bytes())]);
    check_nan_frame(Box::new(open_trr(&p).unwrap()), &all_frames(&trr), 480, "huge.trr");
    // XTC of 4 atoms, written here: uncompressed nm floats after the 56-byte header
    let small = dir.path().join("small.xtc");
    let mut w = XtcWriter::create(&small).unwrap();
    for k in 0..3 {
        let positions = (0..4).map(|i| [i as f32, k as f32, 1.5]).collect();
        w.write_frame(&Frame { positions, ..Frame::default() }).unwrap();
    }
    w.finish().unwrap();
    let xtc = open_xtc(&small).unwrap();
    let src = std::fs::read(&small).unwrap();
    let f1 = xtc.offsets()[1] as usize;
    assert_eq!(xtc.offsets()[2] as usize - f1, 56 + 4 * 12, "4 uncompressed atoms a frame");
    let p = patched(dir.path(), "nan.xtc", &src, &[(f1 + 56, nan.to_be_bytes()), (f1 + 64, inf.to_be_bytes())]);
    check_nan_frame(Box::new(open_xtc(&p).unwrap()), &all_frames(&xtc), f1, "nan.xtc");
}

fn check_nan_frame(r: Box<dyn TrajectoryReader>, intact: &[Frame], at: usize, name: &str) {
    assert_eq!(r.frame_count(), intact.len(), "{name}: every frame is indexed");
    let mut f = Frame::default();
    r.read_frame(0, &mut f).unwrap();
    assert_eq!(f, intact[0], "{name}: frame 0 reads as before");
    let e = r.read_frame(1, &mut f).err().unwrap_or_else(|| panic!("{name}: frame 1 read")).to_string();
    assert!(e.contains("not a finite number") && e.contains(&format!("byte {at}")) && e.contains(name), "{name}: {e}");
    assert!(e.contains(if name == "huge.trr" { "atom 2 " } else { "atom 1 " }), "{name}: {e}");
    r.read_frame(2, &mut f).unwrap();
    assert_eq!(f, intact[2], "{name}: frame 2 reads as before");
}

/// A TRR frame's first version-string length is the string's with its terminating zero (13 after
/// GROMACS's 12): one that disagrees is damage at its byte. In frame 3 the three frames before it
/// are kept and the warning names byte 1444; in frame 0 the file is refused.
#[test]
fn a_trr_version_string_length_that_lies_is_damage_at_its_byte() {
    let dir = temp_dir("slen-trr");
    let src = std::fs::read(data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    let intact = all_frames(&open_trr(&data("trr_test_only_10_frame_10_atoms.trr")).unwrap());
    let p = patched(dir.path(), "slen.trr", &src, &[(3 * 480 + 4, i32::MAX.to_be_bytes())]);
    let r = open_trr(&p).unwrap();
    assert_eq!(all_frames(&r), intact[..3].to_vec());
    let warned = r.warnings().join("\n");
    assert!(warned.contains("byte 1444") && warned.contains("version string"), "{warned}");
    let p = patched(dir.path(), "slen0.trr", &src, &[(4, (-1i32).to_be_bytes())]);
    assert_refused(open_trr(&p), &["byte 4", "version string length -1"]);
}

/// The sizes of a TRR header's ir, e, top and sym blocks, which today's writers leave at 0 (the
/// header keeps them for backward compatibility): a size there is damage at its byte, not a frame past the end of the file that a
/// writer is still finishing (frame 2's ir size, 32 MB in a 4.8 kB file), nor bytes to skip into
/// the next frame (a size of 4). The frames before it are kept, and the reader tells the damage.
#[test]
fn a_trr_header_with_a_legacy_block_size_is_damage_at_its_byte() {
    let dir = temp_dir("legacy-trr");
    let src = std::fs::read(data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    let intact = all_frames(&open_trr(&data("trr_test_only_10_frame_10_atoms.trr")).unwrap());
    // the counts start at byte 24 of a frame (480 bytes each): ir, e, box, vir, pres, top, sym, …
    for (name, size) in [("ir", 1i32 << 25), ("e", 4), ("top", 4), ("sym", 400)] {
        let field = ["ir", "e", "box", "vir", "pres", "top", "sym"].iter().position(|&f| f == name).unwrap();
        let at = 2 * 480 + 24 + 4 * field;
        let p = patched(dir.path(), &format!("{name}.trr"), &src, &[(at, size.to_be_bytes())]);
        let r = open_trr(&p).unwrap();
        assert_eq!(all_frames(&r), intact[..2].to_vec(), "{name}");
        let damage = r.damaged_tail().unwrap_or_else(|| panic!("{name}: no damage: {:?}", r.warnings()));
        assert!(damage.contains(&format!("byte {at}")) && damage.contains(&format!("{name}_size {size}")), "{damage}");
    }
    let p = patched(dir.path(), "ir0.trr", &src, &[(24, 4i32.to_be_bytes())]);
    assert_refused(open_trr(&p), &["byte 24", "ir_size 4"]);
}

/// A 2023-format XTC gives its compressed byte count as 64 bits: a negative one is named as such,
/// at its byte, not taken for a file cut short.
#[test]
fn a_negative_64_bit_xtc_byte_count_is_named() {
    let dir = temp_dir("xtc2023");
    let src = std::fs::read(data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    let xtc = open_xtc(&data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    // each frame as 2023 writes it: magic 2023, and the 32-bit count at byte 88 made 64 bits
    let (mut out, mut starts) = (Vec::new(), Vec::new());
    let mut ends = xtc.offsets().to_vec();
    ends.push(src.len() as u64);
    for (k, w) in ends.windows(2).enumerate() {
        starts.push(out.len());
        let mut f = src[w[0] as usize..w[1] as usize].to_vec();
        f[..4].copy_from_slice(&2023i32.to_be_bytes());
        let count = i64::from(u32::from_be_bytes(f[88..92].try_into().unwrap()));
        let count = if k == 2 { -5 } else { count };
        f.splice(88..92, count.to_be_bytes());
        out.extend(f);
    }
    let path = dir.path().join("neg2023.xtc");
    std::fs::write(&path, &out).unwrap();
    let r = open_xtc(&path).unwrap();
    assert_eq!(all_frames(&r), all_frames(&xtc)[..2].to_vec(), "the frames before the damage read as before");
    let warned = r.warnings().join("\n");
    let at = starts[2] + 88;
    assert!(warned.contains("negative byte count -5") && warned.contains(&format!("byte {at}")), "{warned}");
}

/// A box that holds NaN is damage of its frame (as GRO and LAMMPS refuse one), named at the box's
/// byte: not a frame without a cell. The other frames read as before. Frame 3 of a real XTC and
/// TRR, and frame 1 of a DCD with a cell written here.
#[test]
fn a_box_that_is_not_a_number_is_an_error_of_its_frame() {
    let dir = temp_dir("nan-box");
    let nan = f32::NAN.to_be_bytes();
    let check = |r: &dyn TrajectoryReader, intact: &[Frame], bad: usize, at: usize, name: &str| {
        assert_eq!(r.frame_count(), intact.len(), "{name}: every frame is indexed");
        for (i, want) in intact.iter().enumerate() {
            let mut f = Frame::default();
            match r.read_frame(i, &mut f) {
                Ok(()) => assert!(i != bad && f == *want, "{name}: frame {i}"),
                Err(e) => {
                    let e = e.to_string();
                    assert_eq!(i, bad, "{name}: {e}");
                    assert!(e.contains("not a finite number") && e.contains(&format!("byte {at}")), "{name}: {e}");
                }
            }
        }
    };
    let xtc = open_xtc(&data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    assert!(all_frames(&xtc)[3].cell.is_some());
    let src = std::fs::read(data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap();
    // the box follows magic, atoms, step and time; its second value is NaN
    let at = xtc.offsets()[3] as usize + 16;
    let p = patched(dir.path(), "box.xtc", &src, &[(at + 4, nan)]);
    check(&open_xtc(&p).unwrap(), &all_frames(&xtc), 3, at, "box.xtc");
    // TRR frames of 480 bytes, the box after an 84-byte header
    let trr = open_trr(&data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    assert!(all_frames(&trr)[3].cell.is_some());
    let src = std::fs::read(data("trr_test_only_10_frame_10_atoms.trr")).unwrap();
    let at = 3 * 480 + 84;
    let p = patched(dir.path(), "box.trr", &src, &[(at, nan)]);
    check(&open_trr(&p).unwrap(), &all_frames(&trr), 3, at, "box.trr");
    // a time that is not a number: an error of its frame, as XYZ's `Time=nan` is (it was read as
    // no time, silently). XTC's follows magic, atoms and step; TRR's header ends with it and λ
    let at = xtc.offsets()[3] as usize + 12;
    let p = patched(
        dir.path(),
        "time.xtc",
        &std::fs::read(data("xtc_test_only_10_frame_10_atoms.xtc")).unwrap(),
        &[(at, nan)],
    );
    check(&open_xtc(&p).unwrap(), &all_frames(&xtc), 3, at, "time.xtc");
    let at = 3 * 480 + 84 - 8;
    let p = patched(dir.path(), "time.trr", &src, &[(at, nan)]);
    check(&open_trr(&p).unwrap(), &all_frames(&trr), 3, at, "time.trr");
    // DCD: each frame opens with its unit-cell record (a marker, then A as a little-endian f64)
    let path = dir.path().join("cell.dcd");
    let mut w = atomcast::io::dcd::DcdWriter::create(&path, 4, true).unwrap();
    for k in 0..3 {
        let positions = (0..4).map(|i| [i as f32, k as f32, 1.5]).collect();
        let cell = Some([[20.0, 0.0, 0.0], [0.0, 21.0, 0.0], [0.0, 0.0, 22.0]]);
        w.write_frame(&Frame { positions, cell, ..Frame::default() }).unwrap();
    }
    w.finish().unwrap();
    let dcd = DcdReader::open(&path).unwrap();
    let src = std::fs::read(&path).unwrap();
    let frame_len = 56 + 3 * (8 + 4 * 4);
    let at = src.len() - 2 * frame_len + 4;
    let p = patched(dir.path(), "nan.dcd", &src, &[(at, [0; 4]), (at + 4, [0, 0, 0xf8, 0x7f])]);
    check(&DcdReader::open(&p).unwrap(), &all_frames(&dcd), 1, at, "nan.dcd");
    // lengths and angles no cell has (A 10³⁰⁸ Å, A −80 Å, a cosine of 5): an error of the frame
    // too, naming the record; the frame was read without a cell, and `--check` passed the file
    let f64_at = |v: f64| v.to_le_bytes();
    for (name, offset, value) in [("huge.dcd", 0, 1e308), ("negative.dcd", 0, -80.0), ("cosine.dcd", 8, 5.0)] {
        let mut b = src.clone();
        b[at + offset..at + offset + 8].copy_from_slice(&f64_at(value));
        let p = dir.path().join(name);
        std::fs::write(&p, &b).unwrap();
        let r = DcdReader::open(&p).unwrap();
        let mut f = Frame::default();
        let e = r.read_frame(1, &mut f).unwrap_err().to_string();
        assert!(e.contains("is no cell") && e.contains(&format!("byte {at}")), "{name}: {e}");
        r.read_frame(0, &mut f).unwrap();
        assert_eq!(f, all_frames(&dcd)[0], "{name}");
    }
    // a record of three zero lengths is a writer's record of no cell: no error
    let mut b = src.clone();
    for k in [0, 16, 40] {
        b[at + k..at + k + 8].copy_from_slice(&f64_at(0.0));
    }
    let p = dir.path().join("zeros.dcd");
    std::fs::write(&p, &b).unwrap();
    let mut f = Frame::default();
    DcdReader::open(&p).unwrap().read_frame(1, &mut f).unwrap();
    assert_eq!(f.cell, None);
    assert_eq!(f.positions, all_frames(&dcd)[1].positions);
}

/// A DCD of its header alone (no frame yet) backs its atom count with no byte; one that claims
/// 2³¹ − 1 atoms asked for 189 GB to hold them as unknown atoms, and the program aborted. It is
/// now refused, naming the file; an XTC whose first frame claims one atom per compressed byte
/// (that many could just be written) asks ≈ 90 bytes an atom, and is refused where that is past
/// the machine's memory. Run as the program, since an abort would take the test with it.
#[test]
fn an_atom_count_no_frame_backs_is_refused_not_aborted_on() {
    let dir = temp_dir("count");
    let src = std::fs::read(data("adk_dims.dcd")).unwrap();
    let natoms_at = 92 + 252 + 4;
    let mut header = src[..natoms_at + 8].to_vec();
    header[natoms_at..natoms_at + 4].copy_from_slice(&i32::MAX.to_le_bytes());
    let dcd = dir.path().join("header_only.dcd");
    std::fs::write(&dcd, &header).unwrap();
    // 3 atoms in the same header: a file of no frame, read as such
    let mut small = header.clone();
    small[natoms_at..natoms_at + 4].copy_from_slice(&3i32.to_le_bytes());
    let small_path = dir.path().join("three.dcd");
    std::fs::write(&small_path, &small).unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_atomcast"))
            .args(args)
            .env("ATOMCAST_NO_INDEX_CACHE", "1")
            .output()
            .unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (code, err) = run(&["info".as_ref(), dcd.as_os_str()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("header_only.dcd") && err.contains("2147483647 atoms") && err.contains("no topology"),
        "{err}"
    );
    // 3 atoms or 20 million: the header alone backs neither (20 million took 1.7 GB), and each is
    // refused at once, naming the file
    let mut many = header.clone();
    many[natoms_at..natoms_at + 4].copy_from_slice(&20_000_000i32.to_le_bytes());
    let many_path = dir.path().join("many.dcd");
    std::fs::write(&many_path, &many).unwrap();
    for (path, n) in [(&small_path, "3"), (&many_path, "20000000")] {
        let (code, err) = run(&["info".as_ref(), path.as_os_str()]);
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains(&format!("backs its {n} atoms")) && err.contains(&*path.to_string_lossy()), "{err}");
    }
    let out = dir.path().join("o.xyz");
    let (code, err) = run(&["export".as_ref(), small_path.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("three.dcd") && err.contains("no complete frame"), "{err}");
    // with a topology of its 3 atoms, the header alone is a file of no frame, read as such
    let top = dir.path().join("three.xyz");
    std::fs::write(&top, "3\n\nC 0 0 0\nC 1 0 0\nC 2 0 0\n").unwrap();
    let (code, err) = run(&["info".as_ref(), top.as_os_str(), small_path.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    // an XTC whose first frame claims as many atoms as it has compressed bytes: a sparse file,
    // so that it takes no disk
    let n: i32 = 290_000_000;
    let mut h = Vec::new();
    for w in [1995i32, n, 0] {
        h.extend_from_slice(&w.to_be_bytes());
    }
    h.extend_from_slice(&0f32.to_be_bytes());
    for v in [3f32, 0., 0., 0., 3., 0., 0., 0., 3.] {
        h.extend_from_slice(&v.to_be_bytes());
    }
    h.extend_from_slice(&n.to_be_bytes());
    h.extend_from_slice(&1000f32.to_be_bytes());
    for w in [0i32, 0, 0, 100, 100, 100, 20, n] {
        h.extend_from_slice(&w.to_be_bytes());
    }
    let xtc = dir.path().join("lying.xtc");
    let f = std::fs::File::create(&xtc).unwrap();
    std::io::Write::write_all(&mut &f, &h).unwrap();
    f.set_len(h.len() as u64 + n as u64).unwrap();
    drop(f);
    let (code, err) = run(&["info".as_ref(), xtc.as_os_str()]);
    assert!(!err.contains("memory allocation") && code.is_some(), "aborted: {code:?} {err}");
    // this machine's memory decides whether the atoms are refused; either way, no abort
    let needed = n as u128 * std::mem::size_of::<atomcast::io::Atom>() as u128;
    if atomcast::io::machine_memory().is_some_and(|m| m < needed) {
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains("lying.xtc") && err.contains("290000000 atoms"), "{err}");
    }
}

/// A TRR frame whose header lies about a block's size (its box said to be absent) ends where no
/// header starts: the frame before that place is the damaged one, not what follows it. Read as its
/// header says, its positions would be its box's numbers; it is dropped with what follows, the
/// frames before it read as written, and the warning names its header's byte.
#[test]
fn a_trr_frame_whose_block_size_lies_is_dropped_not_read_from_the_wrong_bytes() {
    let intact_path = data("trr_test_only_10_frame_10_atoms.trr");
    let bytes = std::fs::read(&intact_path).unwrap();
    let intact = all_frames(&open_trr(&intact_path).unwrap());
    let frame_len = bytes.len() / 10;
    let dir = temp_dir("trr-box-lie");
    for lying in [3usize, 9] {
        // box_size is the third of the thirteen counts after the 24-byte magic and version string
        let at = lying * frame_len;
        let path = patched(dir.path(), "lie.trr", &bytes, &[(at + 24 + 8, 0i32.to_be_bytes())]);
        let r = open_trr(&path).unwrap();
        assert_eq!(r.frame_count(), lying, "box of frame {lying} said absent");
        assert_eq!(all_frames(&r)[..], intact[..lying]);
        let w = r.warnings().join("\n");
        assert!(w.contains(&format!("byte {at}")) && w.contains("its header is damaged"), "{w}");
        // damage, also where it is the last frame's and looks like a file cut short: a follower stops
        assert!(r.damaged_tail().is_some(), "frame {lying}");
    }
    // the next frame's header damaged instead: the frame before it is whole and kept
    let at = 4 * frame_len;
    let path = patched(dir.path(), "next.trr", &bytes, &[(at, *b"XXXX")]);
    let r = open_trr(&path).unwrap();
    assert_eq!(r.frame_count(), 4);
    assert_eq!(all_frames(&r)[..], intact[..4]);
    // a record that says it holds no positions (x_size 0, the eighth count) is passed over, and
    // its lie ends it inside its own forces: the damage is that record's, and the frame before it,
    // whose sizes brought the scan to a header, is kept (it was dropped as the damaged one)
    let path = patched(dir.path(), "no-x.trr", &bytes, &[(5 * frame_len + 24 + 28, 0i32.to_be_bytes())]);
    let r = open_trr(&path).unwrap();
    assert_eq!(r.frame_count(), 5, "{:?}", r.warnings());
    assert_eq!(all_frames(&r)[..], intact[..5]);
    let w = r.warnings().join("\n");
    let said = format!("byte {}): it and everything after it are ignored", 5 * frame_len);
    assert!(w.contains("the record of no positions here ends") && w.contains(&said), "{w}");
    // the first frame's: nothing can be read
    let path = patched(dir.path(), "first.trr", &bytes, &[(24 + 8, 0i32.to_be_bytes())]);
    let err = open_trr(&path).unwrap_err().to_string();
    assert!(err.contains("byte 0") && err.contains("its header is damaged"), "{err}");
}
