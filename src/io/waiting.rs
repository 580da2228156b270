//! [`Waiting`]: the trajectory of a job that has only begun, followed before it holds a whole
//! frame (`atomcast view --follow conf.gro traj.xtc` started beside `gmx mdrun`). It holds no
//! frame until a refresh finds the file whole enough to open; from then on it is that file's own
//! reader. No GL here.

use std::path::{Path, PathBuf};

use super::{Error, Format, Frame, Result, TrajectoryReader, open_trajectory};

/// A trajectory file that does not yet hold a whole frame (or does not exist yet), of `atoms`
/// atoms (the topology's): no frame until [`TrajectoryReader::refresh`] opens it.
pub struct Waiting {
    path: PathBuf,
    format: Format,
    atoms: usize,
    opened: Option<Box<dyn TrajectoryReader>>,
    warnings: Vec<String>,
}

impl Waiting {
    /// Wait for `path` (its format from its name, as [`Format::from_extension`] gives it) to hold
    /// a whole frame of `atoms` atoms. An error where the name says no format atomcast reads.
    pub fn new(path: &Path, atoms: usize) -> Result<Waiting> {
        let format = Format::from_extension(path).ok_or_else(|| {
            Error::in_file(path, "cannot tell the file format from its name (no frame to look at yet)")
        })?;
        Ok(Waiting { path: path.to_path_buf(), format, atoms, opened: None, warnings: Vec::new() })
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
    /// Until the file opens: try to open it, which fails while it is missing, empty or its first
    /// frame is not whole (nothing then: still waiting), and succeeds once a frame is (an error
    /// where its atoms are not the topology's). Then the file's own refresh.
    fn refresh(&mut self) -> Result<usize> {
        if let Some(r) = &mut self.opened {
            return r.refresh();
        }
        let Ok(reader) = open_trajectory(&self.path) else { return Ok(0) };
        if reader.atom_count() != self.atoms {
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
}
