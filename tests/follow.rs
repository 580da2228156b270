//! Following a trajectory that is still being written: frames appended after opening are picked up by
//! `refresh` (XTC and TRR scan on from the end of the last indexed frame, DCD reads its header
//! again, the text formats index the file again); a half-written frame is not counted until it is
//! complete, and a file written again from its start or replaced counts as a restart.

#![allow(clippy::unwrap_used)] // helpers outside #[test] functions unwrap too

use std::io::Write;
use std::path::Path;

use atomcast::io::dcd::{DcdReader, DcdWriter};
use atomcast::io::index_cache::IndexCache;
use atomcast::io::trr::{TrrReader, TrrWriter};
use atomcast::io::xtc::{XtcReader, XtcWriter};
use atomcast::io::{Frame, TrajectoryReader};

/// A fresh folder under the system temp folder, removed when the guard drops (a panic included).
fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("atomcast-follow-{name}-")).tempdir().unwrap()
}

fn frames(n: usize, count: usize) -> Vec<Frame> {
    (0..count)
        .map(|i| Frame {
            positions: (0..n)
                .map(|a| {
                    let a = a as f32;
                    [a * 1.5 + i as f32, (a * 0.7).sin() * 20.0, 30.0 - a * 0.25 - i as f32 * 0.5]
                })
                .collect(),
            cell: Some([[40.0, 0.0, 0.0], [0.0, 41.0, 0.0], [0.0, 0.0, 42.0]]),
            time: Some(i as f64),
            step: Some(10 * i as i64),
            ..Frame::default()
        })
        .collect()
}

fn read(r: &dyn TrajectoryReader, i: usize) -> Frame {
    let mut f = Frame::default();
    r.read_frame(i, &mut f).unwrap();
    f
}

fn close(a: &Frame, b: &Frame, tol: f32) -> bool {
    a.step == b.step
        && a.positions.len() == b.positions.len()
        && a.positions.iter().zip(&b.positions).all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= tol))
}

/// Write `frames` to `p` whole, as the file's extension names the format (atoms named C, so that
/// the text formats' readers take them as carbon).
fn write_whole(p: &Path, frames: &[Frame]) {
    let n = frames[0].positions.len();
    let atom = atomcast::io::Atom { name: "C".into(), ..Default::default() };
    let topology = atomcast::io::Topology { atoms: vec![atom; n], bonds: vec![] };
    let mut w = atomcast::io::write::FrameWriter::create(p, n).unwrap();
    frames.iter().for_each(|f| w.write_frame(&topology, f, "run").unwrap());
    w.finish().unwrap();
}

/// Each format's reader of a file, by its extension (the binary ones without the index cache).
type Opener = fn(&Path, &IndexCache) -> Box<dyn TrajectoryReader>;
const OPENERS: [(&str, Opener); 5] = [
    ("xtc", |p, c| Box::new(XtcReader::open_with(p, c, false).unwrap())),
    ("trr", |p, c| Box::new(TrrReader::open_with(p, c, false).unwrap())),
    ("dcd", |p, _| Box::new(DcdReader::open(p).unwrap())),
    ("gro", |p, _| atomcast::io::open_trajectory(p).unwrap()),
    ("xyz", |p, _| atomcast::io::open_trajectory(p).unwrap()),
];

/// Writer-agnostic driver: `write(i)` appends frame i through a live writer and flushes.
fn follow(
    name: &str,
    path: &Path,
    want: &[Frame],
    tol: f32,
    mut write: impl FnMut(usize),
    open: impl Fn(&Path) -> Box<dyn TrajectoryReader>,
) {
    for i in 0..3 {
        write(i);
    }
    let mut r = open(path);
    assert_eq!(r.frame_count(), 3, "{name}");

    // Two more frames, then half of a third, as a simulation writes them.
    write(3);
    write(4);
    let complete = std::fs::read(path).unwrap();
    write(5);
    let with_sixth = std::fs::read(path).unwrap();
    let sixth = &with_sixth[complete.len()..];
    std::fs::write(path, &complete).unwrap();
    let mut f = std::fs::OpenOptions::new().append(true).open(path).unwrap();
    f.write_all(&sixth[..sixth.len() / 2]).unwrap();
    f.flush().unwrap();

    // Prove that refresh does not reread what it indexed: scribble over frame 0's first bytes, a
    // header that a rescan would reject; refresh must not notice. (A DCD's frames all have one
    // size, so its refresh reads only the file's size and the header's frame count: nothing of any
    // frame, whether it rescanned or not. Its scribble, inside frame 0's coordinates, only shows
    // that the frames after it still read.)
    let scribble_at = if name == "dcd" { complete.len() - 5 * (sixth.len()) + 8 } else { 0 };
    let mut bytes = std::fs::read(path).unwrap();
    let saved: Vec<u8> = bytes[scribble_at..scribble_at + 4].to_vec();
    bytes[scribble_at..scribble_at + 4].copy_from_slice(&[0xde, 0xad, 0xbe, 0xef]);
    std::fs::write(path, &bytes).unwrap();

    assert_eq!(r.refresh().unwrap(), 5, "{name}: the half-written frame must not count");
    assert_eq!(r.frame_count(), 5);
    assert!(r.warnings().iter().any(|w| w.contains("incomplete")), "{name}: {:?}", r.warnings());
    for (i, w) in want.iter().enumerate().take(5).skip(1) {
        assert!(close(&read(r.as_ref(), i), w, tol), "{name}: frame {i}");
    }

    // The rest of the frame arrives; frame 0 is put back.
    bytes = with_sixth.clone();
    bytes[scribble_at..scribble_at + 4].copy_from_slice(&saved);
    std::fs::write(path, &bytes).unwrap();
    assert_eq!(r.refresh().unwrap(), 6, "{name}");
    assert!(r.warnings().iter().all(|w| !w.contains("incomplete")), "{name}: {:?}", r.warnings());
    for (i, w) in want.iter().enumerate().take(6) {
        assert!(close(&read(r.as_ref(), i), w, tol), "{name}: frame {i}");
    }
    // Nothing new: the count stays; and frames appended are no restart.
    assert_eq!(r.refresh().unwrap(), 6);
    assert_eq!(r.restarts(), 0, "{name}: appending is no restart");
}

#[test]
fn follow_xtc() {
    let dir = temp_dir("xtc");
    let path = dir.path().join("run.xtc");
    let want = frames(120, 6);
    let mut w = XtcWriter::create(&path).unwrap();
    follow(
        "xtc",
        &path,
        &want,
        0.0051,
        |i| {
            w.write_frame(&want[i]).unwrap();
            w.flush().unwrap();
        },
        |p| Box::new(XtcReader::open_with(p, &IndexCache::disabled(), false).unwrap()),
    );
}

#[test]
fn follow_trr() {
    let dir = temp_dir("trr");
    let path = dir.path().join("run.trr");
    let want = frames(50, 6);
    let mut w = TrrWriter::create(&path).unwrap();
    follow(
        "trr",
        &path,
        &want,
        1e-4,
        |i| {
            w.write_frame(&want[i]).unwrap();
            w.flush().unwrap();
        },
        |p| Box::new(TrrReader::open_with(p, &IndexCache::disabled(), false).unwrap()),
    );
}

#[test]
fn follow_dcd() {
    let dir = temp_dir("dcd");
    let path = dir.path().join("run.dcd");
    let want = frames(40, 6);
    let mut w = DcdWriter::create(&path, 40, true).unwrap();
    follow(
        "dcd",
        &path,
        &want,
        0.0,
        |i| {
            w.write_frame(&want[i]).unwrap();
            w.flush().unwrap();
        },
        |p| Box::new(DcdReader::open(p).unwrap()),
    );
}

/// A job restarted (its file cut and written again from the start) and a file replaced at its path
/// (a new run's output moved over it): `refresh` indexes each from its start, counts it in
/// `restarts`, and reads the new frames, where it used to keep the old index (a frame that no longer
/// existed) and then scan on from the old end, from the middle of a new frame.
fn restart_and_replace(name: &str, tol: f32, open: impl Fn(&Path) -> Box<dyn TrajectoryReader>) {
    // written whole each time, as the file's extension names the format
    let write = write_whole;
    let dir = temp_dir(&format!("{name}-restart"));
    let path = dir.path().join(format!("run.{name}"));
    let want = frames(30, 10);
    write(&path, &want[..4]);
    let mut r = open(&path);
    assert_eq!((r.frame_count(), r.restarts()), (4, 0), "{name}");
    // restarted: one frame, then more appended (written again whole, as a writer appending does)
    write(&path, &want[5..6]);
    assert_eq!((r.refresh().unwrap(), r.restarts()), (1, 1), "{name}: cut to one frame");
    assert!(close(&read(r.as_ref(), 0), &want[5], tol), "{name}: the new frame 0");
    write(&path, &want[5..9]);
    assert_eq!((r.refresh().unwrap(), r.restarts()), (4, 1), "{name}: appended after the restart");
    assert!(close(&read(r.as_ref(), 3), &want[8], tol), "{name}: the new frame 3");
    // written again in place between two looks, as long as before (TRR's and DCD's frames are all
    // of one size): the last frame's header tells
    write(&path, &want[1..5]);
    assert_eq!((r.refresh().unwrap(), r.restarts()), (4, 2), "{name}: written again, as long");
    assert!(close(&read(r.as_ref(), 0), &want[1], tol), "{name}: the rewritten frame 0");
    // replaced by another file of as many frames
    let other = dir.path().join(format!("other.{name}"));
    write(&other, &want[6..10]);
    std::fs::rename(&other, &path).unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (4, 3), "{name}: replaced");
    assert!(close(&read(r.as_ref(), 0), &want[6], tol), "{name}: the replacing file's frame 0");
    assert!(close(&read(r.as_ref(), 3), &want[9], tol), "{name}: the replacing file's frame 3");
    // and frames of another system are refused
    write(&other, &frames(31, 1));
    std::fs::rename(&other, &path).unwrap();
    let e = r.refresh().unwrap_err().to_string();
    assert!(e.contains("31 atoms where it had 30"), "{name}: {e}");
    assert_eq!(r.frame_count(), 0, "{name}");
}

#[test]
fn a_restarted_or_replaced_file_is_read_from_its_start() {
    restart_and_replace("xtc", 0.0051, |p| Box::new(XtcReader::open_with(p, &IndexCache::disabled(), false).unwrap()));
    restart_and_replace("trr", 1e-4, |p| Box::new(TrrReader::open_with(p, &IndexCache::disabled(), false).unwrap()));
    restart_and_replace("dcd", 1e-4, |p| Box::new(DcdReader::open(p).unwrap()));
}

/// A followed file written again with frames of another atom count is refused, and the refusal
/// kept while the file stays as it was (its inode, length and modification time): a follower asks
/// once a second, and each asking indexed the whole file again to refuse it again. Bytes changed
/// under the same length and time are not read (the same refusal comes back); a file written again
/// with the first count is followed again.
#[test]
fn a_refused_file_is_not_indexed_again_until_it_changes() {
    let dir = temp_dir("refused");
    let cache = IndexCache::disabled();
    for (name, open) in OPENERS {
        let path = dir.path().join(format!("run.{name}"));
        write_whole(&path, &frames(30, 3));
        let mut r = open(&path, &cache);
        assert_eq!(r.frame_count(), 3, "{name}");
        write_whole(&path, &frames(31, 2));
        let refused = r.refresh().unwrap_err().to_string();
        assert!(refused.contains("31 atoms where it had 30"), "{name}: {refused}");
        assert_eq!(r.refresh().unwrap_err().to_string(), refused, "{name}: asked again");
        // the same length and time, other bytes: not read again
        let when = std::fs::metadata(&path).unwrap().modified().unwrap();
        let len = std::fs::metadata(&path).unwrap().len() as usize;
        std::fs::write(&path, vec![b'x'; len]).unwrap();
        std::fs::File::options().write(true).open(&path).unwrap().set_modified(when).unwrap();
        assert_eq!(r.refresh().unwrap_err().to_string(), refused, "{name}: the file as it was refused");
        // written again with the first count: followed again
        write_whole(&path, &frames(30, 2));
        assert_eq!(r.refresh().unwrap(), 2, "{name}: written again with 30 atoms a frame");
        let (got, want) = (read(r.as_ref(), 1), &frames(30, 2)[1]);
        let moved = got.positions.iter().zip(&want.positions).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()));
        assert!(moved.flatten().all(|d| d <= 0.0051), "{name}: frame 1 as written");
    }
}

/// A job that restarts empties its file first: frames of another atom count written after that,
/// found at a later look than the emptying, are refused as well (an XTC or TRR took them, the
/// index being empty: "frame 8 of 10" of a 10-atom file under a 3341-atom topology, and every draw
/// failed), and frames of the first count after them are followed again.
#[test]
fn frames_of_another_count_after_the_file_was_emptied_are_refused() {
    let dir = temp_dir("emptied");
    let cache = IndexCache::disabled();
    for (name, open) in OPENERS {
        let path = dir.path().join(format!("run.{name}"));
        write_whole(&path, &frames(30, 4));
        let mut r = open(&path, &cache);
        std::fs::write(&path, b"").unwrap();
        assert_eq!(r.refresh().unwrap(), 0, "{name}: emptied");
        write_whole(&path, &frames(10, 3));
        let e = r.refresh().unwrap_err().to_string();
        assert!(e.contains("10 atoms where it had 30"), "{name}: {e}");
        assert_eq!((r.frame_count(), r.atom_count()), (0, 30), "{name}");
        write_whole(&path, &frames(30, 2));
        assert_eq!(r.refresh().unwrap(), 2, "{name}: the first count again");
        assert_eq!(read(r.as_ref(), 1).positions.len(), 30, "{name}");
    }
}

/// A followed text file opened while its last line is being written holds that frame back until
/// a refresh finds the line ended: opened as it stood, the XYZ's last `-30.374`, written as far
/// as `-3`, drew its atom at −3 Å, and when the line was done the frame's bytes no longer were
/// what had been read: a restart was said ("written again from its start?") where none was.
#[test]
fn a_followed_text_file_opened_mid_line_holds_its_last_frame_back() {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    let source = std::fs::read_to_string(data.join("2r9r-1b.xyz")).unwrap();
    let lines: Vec<&str> = source.lines().take(2 * 1286).collect();
    let whole = lines.join("\n") + "\n";
    let dir = temp_dir("mid-line");
    let path = dir.path().join("run.xyz");
    // the last number cut two characters in, no newline
    let last = lines[2 * 1286 - 1];
    let z = last.split_whitespace().nth(3).unwrap();
    let cut = whole.len() - 1 - (z.len() - 2);
    std::fs::write(&path, &whole[..cut]).unwrap();
    let mut r = atomcast::io::open_trajectory(&path).unwrap();
    assert_eq!(r.frame_count(), 2, "opened as it stands");
    assert!(r.hold_unfinished_last_frame());
    assert_eq!(r.frame_count(), 1, "the frame being written is held back");
    assert!(!r.hold_unfinished_last_frame(), "the first frame is whole");
    assert_eq!(r.refresh().unwrap(), 1, "still mid-line");
    std::fs::write(&path, &whole).unwrap();
    assert_eq!(r.refresh().unwrap(), 2, "its line ended");
    assert_eq!(r.restarts(), 0, "no restart");
    let want: f32 = z.parse().unwrap();
    assert_eq!(read(r.as_ref(), 1).positions.last().map(|p| p[2]), Some(want));
}

/// DCD has no magic number, and its frames are counted from the file's size: rubbish appended to
/// it was counted as frames (a followed file showed "frame 5 of 11" and failed at frame 10). The
/// frames whose record markers are not a frame's are left out, said once as damage, as XTC and TRR
/// say theirs. A restarted job's header, or its first frame, still being written is a quiet wait
/// (it was "3341 atoms need 40172 bytes a frame, but the file holds only 5000 bytes of frames").
#[test]
fn a_dcd_leaves_out_rubbish_appended_and_waits_for_a_first_frame() {
    let dir = temp_dir("dcd-rubbish");
    let path = dir.path().join("run.dcd");
    let want = frames(40, 6);
    let mut w = DcdWriter::create(&path, 40, true).unwrap();
    for f in &want[..4] {
        w.write_frame(f).unwrap();
    }
    w.flush().unwrap();
    let mut r = DcdReader::open(&path).unwrap();
    assert_eq!(r.frame_count(), 4);
    assert!(r.damaged_tail().is_none());
    let frame_bytes = std::fs::metadata(&path).unwrap().len() / 4; // about a frame's size
    let rubbish: Vec<u8> = (0..2 * frame_bytes + 17).map(|i| (i * 7919 % 251) as u8).collect();
    std::fs::OpenOptions::new().append(true).open(&path).unwrap().write_all(&rubbish).unwrap();
    assert_eq!(r.refresh().unwrap(), 4, "the rubbish is no frame");
    let said = r.damaged_tail().map(str::to_string).unwrap_or_default();
    assert!(said.contains("record markers") && said.contains("run.dcd"), "{said}");
    assert!(close(&read(&r, 3), &want[3], 1e-4));
    // opened afresh, the same
    let fresh = DcdReader::open(&path).unwrap();
    assert_eq!(fresh.frame_count(), 4);
    assert!(fresh.warnings().iter().any(|w| w.contains("record markers")), "{:?}", fresh.warnings());

    // a restart: the file written again from its start, its first frame not whole yet
    let mut w = DcdWriter::create(&path, 40, true).unwrap();
    w.write_frame(&want[0]).unwrap();
    w.flush().unwrap();
    let len = std::fs::metadata(&path).unwrap().len();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..len as usize - 100]).unwrap();
    assert_eq!(r.refresh().unwrap(), 0, "its first frame being written: a wait, no error");
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(r.refresh().unwrap(), 1, "the first frame whole");
}

/// A followed file deleted (a job cleaning up before it writes the file anew) keeps its frames,
/// read through the file held open, in every format (XTC and TRR did; GRO and DCD said "cannot
/// look at … No such file" in red at every look), and a file written again at the path is one
/// restart, not two (a GRO counted one as it found no frame, and another at the next look).
#[test]
fn a_deleted_file_keeps_its_frames_and_its_successor_is_one_restart() {
    let dir = temp_dir("deleted");
    let cache = IndexCache::disabled();
    for (name, open) in OPENERS {
        let path = dir.path().join(format!("run.{name}"));
        let want = frames(30, 6);
        write_whole(&path, &want[..4]);
        let mut r = open(&path, &cache);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(r.refresh().unwrap(), 4, "{name}: deleted, the frames read stay");
        assert_eq!(r.restarts(), 0, "{name}");
        let moved = read(r.as_ref(), 3).positions;
        assert!(moved.iter().zip(&want[3].positions).all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= 0.0051)));
        // a new file at the path: first empty, then two frames
        std::fs::write(&path, b"").unwrap();
        assert_eq!(r.refresh().unwrap(), 0, "{name}: the new file holds no frame yet");
        write_whole(&path, &want[4..6]);
        assert_eq!(r.refresh().unwrap(), 2, "{name}: its frames");
        assert_eq!(r.refresh().unwrap(), 2, "{name}: looked at again");
        assert_eq!(r.restarts(), 1, "{name}: one restart");
    }
}

/// Text trajectories are followed too (they were not: their frame count never changed): a real file
/// written out bit by bit, often stopping in the middle of a line, shows at each refresh only whole
/// frames, each the frame the whole file holds there, and all of them at the end; cut back to its
/// start and written again (a restarted job), it counts a restart.
#[test]
fn text_trajectories_are_followed_a_line_at_a_time() {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    for name in ["two_water_gro_multiframe.gro", "2r9r-1b.xyz", "image_vf.lammpstrj", "nmr_neopetrosiamide.pdb"] {
        let bytes = std::fs::read(data.join(name)).unwrap();
        let whole = atomcast::io::open_trajectory(&data.join(name)).unwrap();
        let all: Vec<Frame> = (0..whole.frame_count()).map(|i| read(whole.as_ref(), i)).collect();
        let dir = temp_dir("text");
        let live = dir.path().join(name);
        // opened on the first prefix past a third of the file that ends a line and holds a frame,
        // then written on in 23 steps
        let lines = bytes.iter().enumerate().filter(|&(_, &b)| b == b'\n').map(|(i, _)| i + 1);
        let (first, mut r) = lines
            .filter(|&end| end >= bytes.len() / 3)
            .find_map(|end| {
                std::fs::write(&live, &bytes[..end]).unwrap();
                atomcast::io::open_trajectory(&live).ok().map(|r| (end, r))
            })
            .unwrap();
        let mut seen = r.frame_count();
        let mut file = std::fs::OpenOptions::new().append(true).open(&live).unwrap();
        let steps: Vec<usize> = (1..=23).map(|k| first + (bytes.len() - first) * k / 23).collect();
        let mut at = first;
        for end in steps {
            file.write_all(&bytes[at..end]).unwrap();
            at = end;
            let n = r.refresh().unwrap();
            assert!(n >= seen && n <= all.len(), "{name}: {n} frames after {seen}, at byte {end}");
            for (i, want) in all.iter().enumerate().take(n) {
                assert_eq!(read(r.as_ref(), i).positions, want.positions, "{name}: frame {i} at byte {end}");
            }
            seen = n;
        }
        // a frame is taken once its last line ends: where the file's last line has no newline,
        // its last frame waits for one (it could be `-3` of `-30.374`)
        let whole = all.len() - usize::from(bytes.last() != Some(&b'\n'));
        assert_eq!((seen, r.restarts()), (whole, 0), "{name}: every frame once written whole");
        if whole < all.len() {
            file.write_all(b"\n").unwrap();
            assert_eq!(r.refresh().unwrap(), all.len(), "{name}: its last line ended");
            assert_eq!(read(r.as_ref(), all.len() - 1).positions, all[all.len() - 1].positions, "{name}");
        }
        // a restarted job: the file cut back and written from its start again, its first frame
        // seen half written at two looks (no frame, and no error), then whole
        for cut in [12, 40] {
            std::fs::write(&live, &bytes[..cut]).unwrap();
            assert_eq!(r.refresh().unwrap(), 0, "{name}: the first frame half written again");
        }
        std::fs::write(&live, &bytes[..first]).unwrap();
        let n = r.refresh().unwrap();
        assert!(n > 0 && n < all.len() && r.restarts() == 1, "{name}: {n} frames, {} restarts", r.restarts());
        if n > 0 {
            assert_eq!(read(r.as_ref(), n - 1).positions, all[n - 1].positions, "{name}");
        }
    }
    // the next frame's first line begun (`ITE` of `ITEM: TIMESTEP`): no frame lost, no restart
    let dir = temp_dir("lammps-header");
    let live = dir.path().join("run.lammpstrj");
    std::fs::copy(data.join("image_vf.lammpstrj"), &live).unwrap();
    let mut r = atomcast::io::open_trajectory(&live).unwrap();
    for piece in [&b"ITE"[..], b"M: T"] {
        std::fs::OpenOptions::new().append(true).open(&live).unwrap().write_all(piece).unwrap();
        assert_eq!((r.refresh().unwrap(), r.restarts()), (3, 0), "a header begun");
    }
    // a frame's last line written in two pieces: not taken as `-3` in between
    let dir = temp_dir("half-line");
    let live = dir.path().join("half.xyz");
    std::fs::write(&live, "2\nc\nH 0 0 0\nH 1 1 1\n").unwrap();
    let mut r = atomcast::io::open_trajectory(&live).unwrap();
    let mut file = std::fs::OpenOptions::new().append(true).open(&live).unwrap();
    file.write_all(b"2\nc\nH 0 0 0\nH 1 1 -3").unwrap();
    assert_eq!(r.refresh().unwrap(), 1);
    file.write_all(b"0.374\n").unwrap();
    assert_eq!(r.refresh().unwrap(), 2);
    assert_eq!(read(r.as_ref(), 1).positions[1], [1.0, 1.0, -30.374]);
}

/// Frames smaller than the bytes a refresh compares (three atoms): appending to them is no restart
/// (the check read past the last frame's end, into the frames appended after it).
#[test]
fn appending_tiny_frames_is_no_restart() {
    let dir = temp_dir("tiny");
    let want = frames(3, 4);
    let xtc = dir.path().join("tiny.xtc");
    let mut w = XtcWriter::create(&xtc).unwrap();
    want[..2].iter().for_each(|f| w.write_frame(f).unwrap());
    w.flush().unwrap();
    let mut r = XtcReader::open_with(&xtc, &IndexCache::disabled(), false).unwrap();
    w.write_frame(&want[2]).unwrap();
    w.flush().unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (3, 0), "xtc");
    let dcd = dir.path().join("tiny.dcd");
    let mut w = DcdWriter::create(&dcd, 3, true).unwrap();
    want[..2].iter().for_each(|f| w.write_frame(f).unwrap());
    w.flush().unwrap();
    let mut r = DcdReader::open(&dcd).unwrap();
    w.write_frame(&want[2]).unwrap();
    w.flush().unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (3, 0), "dcd");
}

/// A PDB model is taken once its ENDMDL is written, not before (its ENDMDL then changed the entry
/// and counted as a restart); a restart caught in the middle of its first model holds no frame.
#[test]
fn a_pdb_model_is_taken_once_ended() {
    let dir = temp_dir("pdb-models");
    let live = dir.path().join("models.pdb");
    let atom = |k: usize, z: f32| {
        format!("ATOM  {k:5}  CA  ALA A{k:4}    {:8.3}{:8.3}{z:8.3}  1.00  0.00           C\n", k as f32, 0.0)
    };
    let model = |m: usize, z: f32| format!("MODEL     {m:4}\n{}{}{}", atom(1, z), atom(2, z), atom(3, z));
    std::fs::write(&live, format!("{}ENDMDL\n", model(1, 1.0))).unwrap();
    let mut r = atomcast::io::open_trajectory(&live).unwrap();
    let mut file = std::fs::OpenOptions::new().append(true).open(&live).unwrap();
    file.write_all(model(2, 2.0).as_bytes()).unwrap();
    assert_eq!(r.refresh().unwrap(), 1, "all its atoms, no ENDMDL yet");
    file.write_all(b"ENDMDL\n").unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (2, 0), "ended");
    assert_eq!(read(r.as_ref(), 1).positions[2], [3.0, 0.0, 2.0]);
    // written again from its start: two of the first model's three atoms so far
    std::fs::write(&live, format!("MODEL        1\n{}{}", atom(1, 5.0), atom(2, 5.0))).unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (0, 1), "the first model half written");
    let mut file = std::fs::OpenOptions::new().append(true).open(&live).unwrap();
    file.write_all(format!("{}ENDMDL\n", atom(3, 5.0)).as_bytes()).unwrap();
    assert_eq!((r.refresh().unwrap(), r.restarts()), (1, 1), "the first model again");
    assert_eq!(read(r.as_ref(), 0).positions[2], [3.0, 0.0, 5.0]);
}

/// A text file written again in place between two looks, frame for frame as long as before (GRO's
/// fixed columns), is a restart: its offsets are the same, its last frame's bytes are not.
#[test]
fn a_text_file_written_again_as_long_is_a_restart() {
    use atomcast::io::write::FrameWriter;
    let dir = temp_dir("gro-again");
    let live = dir.path().join("run.gro");
    let want = frames(5, 4);
    let topology = atomcast::io::Topology {
        atoms: vec![atomcast::io::Atom { name: "CA".into(), residue_name: "ALA".into(), ..Default::default() }; 5],
        bonds: vec![],
    };
    let write = |frames: &[Frame]| {
        let mut w = FrameWriter::create(&live, 5).unwrap();
        frames.iter().for_each(|f| w.write_frame(&topology, f, "run").unwrap());
        w.finish().unwrap();
    };
    write(&want[..2]);
    let mut r = atomcast::io::open_trajectory(&live).unwrap();
    write(&want[..3]);
    assert_eq!((r.refresh().unwrap(), r.restarts()), (3, 0), "appended");
    write(&[want[3].clone(), want[1].clone(), want[0].clone()]);
    assert_eq!((r.refresh().unwrap(), r.restarts()), (3, 1), "written again, as long");
    assert!(close(&read(r.as_ref(), 0), &Frame { step: None, ..want[3].clone() }, 0.006));
}

/// A refresh scans a growing text file from its last frame on, not from its start (a long file
/// appended to once a second): a frame before the last, changed in place, is not looked at again,
/// as the binary formats' refresh does not look at it (it reads the changed frame as it now is).
/// Changed here is each file's first frame, where a scan from the start would stop.
#[test]
fn a_refresh_scans_a_text_file_from_its_last_frame_on() {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    // what a scan from the start reads of the first frame, and the same bytes spoiled
    let cases: [(&str, &[u8], &[u8]); 4] = [
        ("two_water_gro_multiframe.gro", b"\n    6\n", b"\n    x\n"),
        ("2r9r-1b.xyz", b"", b"x"),
        ("image_vf.lammpstrj", b"ITEM: NUMBER OF ATOMS", b"ITEM: NUMBER OF ATOMx"),
        ("nmr_neopetrosiamide.pdb", b"\nATOM  ", b"\nXTOM  "),
    ];
    for (name, marker, spoiled) in cases {
        // three times over (its last line ended): frames enough before and after the cut
        let mut one = std::fs::read(data.join(name)).unwrap();
        if one.last() != Some(&b'\n') {
            one.push(b'\n');
        }
        let bytes = one.repeat(3);
        let dir = temp_dir("resume");
        let live = dir.path().join(name);
        std::fs::write(&live, &bytes).unwrap();
        let whole = atomcast::io::open_trajectory(&live).unwrap();
        let all: Vec<Frame> = (0..whole.frame_count()).map(|i| read(whole.as_ref(), i)).collect();
        let half = bytes.len() / 2;
        let cut = half + bytes.get(half..).unwrap().iter().position(|&b| b == b'\n').unwrap() + 1;
        std::fs::write(&live, &bytes[..cut]).unwrap();
        let mut r = atomcast::io::open_trajectory(&live).unwrap();
        let opened = r.frame_count();
        assert!(opened >= 2, "{name}: {opened} frames in the first half");
        let at = memchr::memmem::find(&bytes, marker).unwrap();
        let mut changed = bytes.clone();
        changed[at..at + spoiled.len()].copy_from_slice(spoiled);
        std::fs::write(&live, &changed).unwrap();
        let from_start = atomcast::io::open_trajectory(&live).map(|r| r.frame_count()).ok();
        assert!(from_start.is_none_or(|n| n < all.len()), "{name}: a scan from the start stops early");
        assert_eq!(
            (r.refresh().unwrap(), r.restarts()),
            (all.len(), 0),
            "{name}: scanned on from frame {}",
            opened - 1
        );
        for (i, want) in all.iter().enumerate().skip(1) {
            assert_eq!(read(r.as_ref(), i).positions, want.positions, "{name}: frame {i}");
        }
    }
}
