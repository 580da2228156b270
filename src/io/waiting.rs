//! [`Waiting`]: the trajectory of a job that has only begun, followed before it holds a whole
//! frame (`atomcast view --follow conf.gro traj.xtc` started beside `gmx mdrun`). It holds no
//! frame until a refresh finds the file whole enough to open; from then on it is that file's own
//! reader. No GL here.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use super::{Error, Format, Frame, Result, TrajectoryReader, open_trajectory};

/// A file as a refresh saw it: length, time of the last change, inode.
type Stamp = (u64, Option<SystemTime>, u64);

/// A trajectory file that does not yet hold a whole frame (or does not exist yet), of `atoms`
/// atoms (the topology's): no frame until [`TrajectoryReader::refresh`] opens it.
pub struct Waiting {
    path: PathBuf,
    format: Format,
    atoms: usize,
    opened: Option<Box<dyn TrajectoryReader>>,
    warnings: Vec<String>,
    /// The file at the last refresh, and the one whose atoms were refused (said once).
    seen: Option<Stamp>,
    refused: Option<Stamp>,
}

impl Waiting {
    /// Wait for `path` (its format from its name, as [`Format::from_extension`] gives it) to hold
    /// a whole frame of `atoms` atoms. An error where the name says no format atomcast reads.
    pub fn new(path: &Path, atoms: usize) -> Result<Waiting> {
        let format = Format::from_extension(path).ok_or_else(|| {
            Error::in_file(path, "cannot tell the file format from its name (no frame to look at yet)")
        })?;
        Ok(Waiting {
            path: path.to_path_buf(),
            format,
            atoms,
            opened: None,
            warnings: Vec::new(),
            seen: None,
            refused: None,
        })
    }
}

impl TrajectoryReader for Waiting {
    fn path(&self) -> &Path {
        &self.path
    }
    fn format(&self) -> Format {
        self.opened.as_ref().map_or(self.format, |r| r.format())
    }
    fn atom_count(&self) -> usize {
        self.atoms
    }
    fn frame_count(&self) -> usize {
        self.opened.as_ref().map_or(0, |r| r.frame_count())
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        match &self.opened {
            Some(r) => r.read_frame(index, frame),
            None => Err(Error::in_file(&self.path, format!("no frame {index} yet: the file holds no whole frame"))),
        }
    }
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        match &self.opened {
            Some(r) => r.read_frame_atoms(index, atoms, frame),
            None => self.read_frame(index, frame),
        }
    }
    fn warnings(&self) -> &[String] {
        self.opened.as_ref().map_or(&self.warnings, |r| r.warnings())
    }
    fn notes(&self) -> &[String] {
        self.opened.as_ref().map_or(&[], |r| r.notes())
    }
    fn damaged_tail(&self) -> Option<&str> {
        self.opened.as_ref().and_then(|r| r.damaged_tail())
    }
    /// Until the file opens: try to open it, which fails while it is missing, empty or its first
    /// frame is not whole (nothing then: still waiting), and succeeds once a frame is. A text file's
    /// last frame is left out while its last line is not ended
    /// ([`TrajectoryReader::hold_unfinished_last_frame`]: a writer in the middle of a number has
    /// not written the frame), and atoms that are not the topology's are taken for a frame still being
    /// written while the file changes, and refused (once) once it stays as it is. Then the file's
    /// own refresh.
    fn refresh(&mut self) -> Result<usize> {
        use std::os::unix::fs::MetadataExt;
        if let Some(r) = &mut self.opened {
            return r.refresh();
        }
        let Ok(meta) = std::fs::metadata(&self.path) else { return Ok(0) };
        let stamp = (meta.len(), meta.modified().ok(), meta.ino());
        let settled = self.seen.replace(stamp) == Some(stamp);
        if meta.len() == 0 || self.refused == Some(stamp) {
            return Ok(0);
        }
        // the whole frames it holds (a text file's last, its line not ended, is left for later:
        // waiting for the whole file to end a line, a writer mostly mid-line when looked at was
        // never taken)
        let Ok(mut reader) = open_trajectory(&self.path) else { return Ok(0) };
        reader.hold_unfinished_last_frame();
        if reader.frame_count() == 0 {
            return Ok(0);
        }
        if reader.atom_count() != self.atoms {
            if !settled {
                return Ok(0);
            }
            self.refused = Some(stamp);
            return Err(Error::in_file(
                &self.path,
                format!("its frames hold {} atoms where the topology has {}", reader.atom_count(), self.atoms),
            ));
        }
        let frames = reader.frame_count();
        self.opened = Some(reader);
        Ok(frames)
    }
    fn restarts(&self) -> u64 {
        self.opened.as_ref().map_or(0, |r| r.restarts())
    }
    fn hold_unfinished_last_frame(&mut self) -> bool {
        self.opened.as_mut().is_some_and(|r| r.hold_unfinished_last_frame())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A text trajectory's first frame written in pieces: cut inside a number (no whole last
    /// line), it is not taken, so that `-3` of `-30.482` is never read as -3; once its line ends
    /// it is, and its atoms are the file's.
    #[test]
    fn a_text_frame_cut_inside_its_last_line_is_waited_for() {
        let source = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/2r9r-1b.xyz"))
            .unwrap_or_default();
        let lines: Vec<&str> = source.lines().take(1286).collect();
        assert_eq!(lines.len(), 1286, "2r9r-1b.xyz holds a frame of 1,284 atoms");
        let whole = lines.join("\n") + "\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("traj.xyz");
        let mut w = Waiting::new(&path, 1284).unwrap();
        assert_eq!(w.refresh().ok(), Some(0), "no file yet");
        // the last atom line cut inside its last number
        std::fs::write(&path, &whole[..whole.len() - 4]).unwrap();
        assert_eq!(w.refresh().ok(), Some(0));
        assert_eq!(w.refresh().ok(), Some(0), "still cut: still waiting");
        std::fs::write(&path, &whole).unwrap();
        assert_eq!(w.refresh().ok(), Some(1));
        let mut f = Frame::default();
        w.read_frame(0, &mut f).unwrap();
        let z: f32 = lines[1285].split_whitespace().nth(3).unwrap().parse().unwrap();
        assert_eq!(f.positions.last().map(|p| p[2]), Some(z));
    }

    /// Whole frames, and the next being written (cut inside a line), are taken at once: the whole
    /// ones (the file was opened only once it ended a line, so a writer mostly caught mid-line was
    /// never taken), and the cut one once its line ends.
    #[test]
    fn whole_frames_before_one_being_written_are_taken() {
        let source = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/2r9r-1b.xyz"))
            .unwrap_or_default();
        let lines: Vec<&str> = source.lines().take(3 * 1286).collect();
        assert_eq!(lines.len(), 3 * 1286, "2r9r-1b.xyz holds three frames of 1,284 atoms");
        let whole = lines.join("\n") + "\n";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("traj.xyz");
        let mut w = Waiting::new(&path, 1284).unwrap();
        // two frames and the third's last line cut inside its last number
        std::fs::write(&path, &whole[..whole.len() - 4]).unwrap();
        assert_eq!(w.refresh().ok(), Some(2), "the two whole frames");
        std::fs::write(&path, &whole).unwrap();
        assert_eq!(w.refresh().ok(), Some(3), "the third once its line ends");
        let mut f = Frame::default();
        w.read_frame(2, &mut f).unwrap();
        let z: f32 = lines[3 * 1286 - 1].split_whitespace().nth(3).unwrap().parse().unwrap();
        assert_eq!(f.positions.last().map(|p| p[2]), Some(z));
        assert_eq!(w.restarts(), 0, "no restart: the frames taken stayed as they were");
    }
}
