//! [`FrameWriter`]: frames written in the format a file's name asks for (XYZ, GRO, XTC, TRR, DCD),
//! for `atomcast export` and `atomcast generate` alike. A name whose format atomcast cannot write is
//! refused before anything is created.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::dcd::DcdWriter;
use super::trr::TrrWriter;
use super::xtc::XtcWriter;
use super::{Error, Format, Frame, Result, Topology, gro, xyz};

/// Writes frames, one after the other, to one file in one format (see the module documentation).
pub enum FrameWriter {
    /// XYZ (extended, with `Lattice=` where there is a cell) or GRO: text, a title per frame.
    Text { format: Format, out: BufWriter<std::fs::File>, path: PathBuf },
    /// XTC, with molly's encoder.
    Xtc(XtcWriter),
    /// TRR (positions and cell).
    Trr(TrrWriter),
    /// DCD (CHARMM, little-endian, with a cell): every frame has the first one's atom count.
    Dcd(DcdWriter),
}

impl FrameWriter {
    /// Create (or truncate) `path` for frames of `atoms` atoms (DCD fixes the count in its header;
    /// the other formats take any count per frame), in the format its extension names. An error
    /// naming the formats atomcast writes where it names another, or none.
    pub fn create(path: &Path, atoms: usize) -> Result<FrameWriter> {
        FrameWriter::create_at(path, path, atoms)
    }

    /// [`FrameWriter::create`] for the file `named`, written at `path` (a file to be renamed to
    /// `named` once it is complete): the format is the one `named`'s extension gives, and the
    /// errors of the frames written name `named`.
    pub fn create_for(named: &Path, path: &Path, atoms: usize) -> Result<FrameWriter> {
        let mut w = FrameWriter::create_at(named, path, atoms).map_err(|e| e.in_place_of(named))?;
        let named = named.to_path_buf();
        match &mut w {
            FrameWriter::Text { path, .. } => *path = named,
            FrameWriter::Xtc(x) => x.path = named,
            FrameWriter::Trr(t) => t.path = named,
            FrameWriter::Dcd(d) => d.path = named,
        }
        Ok(w)
    }

    /// The format a file of this name is written in: an error naming the formats atomcast writes
    /// where the name asks for another, or none.
    pub fn format_for(path: &Path) -> Result<Format> {
        let format = Format::from_extension(path).ok_or_else(|| {
            Error::in_file(path, "cannot tell the format to write: name the file .xyz, .gro, .xtc, .trr or .dcd")
        })?;
        match format {
            Format::Xyz | Format::Gro | Format::Xtc | Format::Trr | Format::Dcd => Ok(format),
            other => Err(Error::in_file(
                path,
                format!("atomcast cannot write {other} files: name the file .xyz, .gro, .xtc, .trr or .dcd"),
            )),
        }
    }

    fn create_at(named: &Path, path: &Path, atoms: usize) -> Result<FrameWriter> {
        let format = FrameWriter::format_for(named)?;
        Ok(match format {
            Format::Xyz | Format::Gro => {
                let file = std::fs::File::create(path).map_err(|e| Error::io(path, "cannot create the file", e))?;
                FrameWriter::Text { format, out: BufWriter::with_capacity(1 << 20, file), path: path.to_path_buf() }
            }
            Format::Xtc => FrameWriter::Xtc(XtcWriter::create(path)?),
            Format::Trr => FrameWriter::Trr(TrrWriter::create(path)?),
            Format::Dcd => FrameWriter::Dcd(DcdWriter::create(path, atoms, true)?),
            other => {
                return Err(Error::in_file(
                    named,
                    format!("atomcast cannot write {other} files: name the file .xyz, .gro, .xtc, .trr or .dcd"),
                ));
            }
        })
    }

    /// The format written.
    pub fn format(&self) -> Format {
        match self {
            FrameWriter::Text { format, .. } => *format,
            FrameWriter::Xtc(_) => Format::Xtc,
            FrameWriter::Trr(_) => Format::Trr,
            FrameWriter::Dcd(_) => Format::Dcd,
        }
    }

    /// Whether `frame` goes into a file of `format` moved by minus the corner its cell starts
    /// from: a cell away from 0 (a LAMMPS dump's `xlo ylo zlo`) where the format starts every cell
    /// at 0 (all but XYZ, whose `Origin=` keeps the corner), so that the atoms lie in the cell
    /// written.
    pub fn moves_to_origin(format: Format, frame: &Frame) -> bool {
        format != Format::Xyz && frame.cell.is_some() && frame.cell_origin != [0.0; 3]
    }

    /// Whether `frame` goes into a file of `format` turned, atoms and cell together, so that its
    /// cell's a lies along +x and b in the xy plane with b's y above 0: the cell of a general
    /// triclinic LAMMPS box, whose edges point anywhere, where the format's readers take a cell in
    /// that orientation (GROMACS's GRO, XTC and TRR; DCD, whose lengths and angles place it so).
    /// XYZ's `Lattice=` keeps any three vectors.
    pub fn turns_to_standard(format: Format, frame: &Frame) -> bool {
        let standard = |[a, b, _]: super::Cell| a[0] > 0.0 && a[1] == 0.0 && a[2] == 0.0 && b[1] > 0.0 && b[2] == 0.0;
        format != Format::Xyz && frame.cell.is_some_and(|c| !standard(c) && standard_axes(c).is_some())
    }

    /// Append `frame`, whose atoms `topology` names (the text formats write names and elements;
    /// the binary ones positions, cell, step and time only). `title` heads a text frame. A frame
    /// whose cell starts away from 0 is written moved by minus that corner where the format keeps
    /// no corner ([`FrameWriter::moves_to_origin`]), and one whose cell's edges point elsewhere
    /// than the format's readers take them turned ([`FrameWriter::turns_to_standard`]).
    pub fn write_frame(&mut self, topology: &Topology, frame: &Frame, title: &str) -> Result<()> {
        let format = self.format();
        let moves = Self::moves_to_origin(format, frame);
        let turn = frame.cell.filter(|_| Self::turns_to_standard(format, frame)).and_then(standard_axes);
        let moved;
        let frame = if moves || turn.is_some() {
            let corner = if moves { frame.cell_origin.map(f64::from) } else { [0.0; 3] };
            // a vector in the turned axes (as it is where there is no turn)
            let turned = |v: [f64; 3]| turn.map_or(v, |axes| axes.map(|e| e[0] * v[0] + e[1] * v[1] + e[2] * v[2]));
            let positions = frame
                .positions
                .iter()
                .map(|p| turned(std::array::from_fn(|k| f64::from(p[k]) - corner[k])).map(|x| x as f32))
                .collect();
            // the cell's edges turned with the atoms (vectors: no corner to take off)
            let cell = frame.cell.map(|cell| {
                let mut edges = cell.map(|v| turned(v.map(f64::from)).map(|x| x as f32));
                if turn.is_some() {
                    // zeros by the axes' making, not the rounding's 10⁻⁸ (a GRO's `-0.00000`)
                    [edges[0][1], edges[0][2], edges[1][2]] = [0.0; 3];
                }
                edges
            });
            let cell_origin = if moves { [0.0; 3] } else { frame.cell_origin };
            moved = Frame { positions, cell, cell_origin, time: frame.time, step: frame.step };
            &moved
        } else {
            frame
        };
        match self {
            FrameWriter::Text { format, out, path } => {
                let written = if *format == Format::Gro {
                    gro::write_frame(out, topology, frame, title)
                } else {
                    xyz::write_frame(out, topology, frame, title)
                };
                // the writers' own refusals (a coordinate GRO's columns cannot hold) read as the
                // OS's do: the reason, then the file
                written.map_err(|e| Error::in_file(path, e.to_string()))
            }
            FrameWriter::Xtc(w) => w.write_frame(frame),
            FrameWriter::Trr(w) => w.write_frame(frame),
            FrameWriter::Dcd(w) => w.write_frame(frame),
        }
    }

    /// Push the frames written so far to the file (and a DCD's header counts): they are then in
    /// the file whatever happens to the frames after them. The writer stays open.
    pub fn flush(&mut self) -> Result<()> {
        match self {
            FrameWriter::Text { out, path, .. } => out.flush().map_err(|e| Error::io(path, "cannot write", e)),
            FrameWriter::Xtc(w) => w.flush(),
            FrameWriter::Trr(w) => w.flush(),
            FrameWriter::Dcd(w) => w.flush(),
        }
    }

    /// Write out everything buffered (and a DCD's header counts).
    pub fn finish(self) -> Result<()> {
        match self {
            FrameWriter::Text { mut out, path, .. } => out.flush().map_err(|e| Error::io(&path, "cannot write", e)),
            FrameWriter::Xtc(w) => w.finish(),
            FrameWriter::Trr(w) => w.finish(),
            FrameWriter::Dcd(w) => w.finish(),
        }
    }
}

/// The axes (rows: unit vectors) in which `cell`'s a lies along x and b in the xy plane, y above
/// 0: x along a, y along b's part across a, z their cross product; `None` where a and b are
/// parallel or not numbers (then nothing is turned).
fn standard_axes(cell: [[f32; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let [a, b, _] = cell.map(|v| v.map(f64::from));
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let unit = |u: [f64; 3]| {
        let l = dot(u, u).sqrt();
        (l.is_finite() && l > 0.0).then(|| u.map(|x| x / l))
    };
    let x = unit(a)?;
    let along = dot(b, x);
    let y = unit(std::array::from_fn(|k| b[k] - along * x[k]))?;
    let z = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
    // b nearly along a leaves a y of rounding: no axes worth turning into
    (dot(b, y) > 1e-9 * dot(b, b).sqrt()).then_some([x, y, z])
}
