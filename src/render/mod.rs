//! The renderer: the only code in atomcast that calls GL (through `glow`). The same code draws into
//! the viewer's window and into a headless framebuffer; it never opens windows, reads trajectories or
//! handles input.
//!
//! - [`shaders`]: the teaching stages v0–v4 ([`ShaderVersion`]), their shader files and how they are
//!   compiled.
//! - [`spheres`]: [`SphereRenderer`], the tutorial's four buffers, instanced, drawn in one call.
//! - [`headless`]: a surfaceless EGL context and an offscreen framebuffer ([`Headless`]).
//! - [`cell`]: [`CellLines`], the periodic cell's edges over the atoms.
//! - [`gl_util`]: small GL helpers shared by the above.

pub mod best;
pub mod cell;
pub mod deferred;
pub mod gl_util;
pub mod headless;
pub mod molecule;
pub mod shaders;
pub mod spheres;
pub mod target;

pub use cell::{CellBox, CellLines};
pub use headless::Headless;
pub use molecule::MoleculeRenderer;
pub use shaders::{GlslHeader, ShaderSource, ShaderVersion};
pub use spheres::{DEFAULT_RADIUS, DepthCue, DrawParams, Light, RenderStats, SphereRenderer};

use std::path::Path;

use anyhow::Context as _;

use crate::io::Topology;

/// The radii a renderer holds: one for every atom, or one per atom (file order), Å.
#[derive(Debug, Clone, PartialEq)]
pub enum Radii {
    /// Every atom has this radius.
    Uniform(f32),
    /// One radius per atom.
    PerAtom(Vec<f32>),
}

impl Radii {
    /// `Err` unless `colors` colours and these radii both fit `atoms` atom centres.
    pub fn check_counts(&self, colors: usize, atoms: usize) -> Result<(), String> {
        if colors != atoms {
            return Err(format!("{colors} colours for {atoms} atom centres"));
        }
        match self {
            Radii::PerAtom(r) if r.len() != atoms => Err(format!("{} radii for {atoms} atom centres", r.len())),
            _ => Ok(()),
        }
    }

    /// The largest radius.
    pub fn max(&self) -> f32 {
        match self {
            Radii::Uniform(r) => *r,
            Radii::PerAtom(r) => r.iter().copied().fold(0.0, f32::max),
        }
    }
}

/// How big each sphere is: one radius for all (`--radius 1.2`, the default) or element van der Waals
/// radii (`--radius vdw`), scaled (`--radius vdw:0.5`, VMD's sphere scale of its VDW drawing method,
/// PyMOL's `sphere_scale`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusChoice {
    /// Every atom has this radius, Å.
    Fixed(f32),
    /// Each atom has its element's van der Waals radius times this scale.
    Vdw(f32),
}

impl Default for RadiusChoice {
    fn default() -> Self {
        RadiusChoice::Fixed(DEFAULT_RADIUS)
    }
}

/// The largest radius an atom may be given, Å: far beyond any atom's, and far within what the
/// shaders' f32 arithmetic draws (their squares and products of radii overflowed from 1e9 Å).
pub const MAX_RADIUS: f32 = 1000.0;

/// The smallest radius (and van der Waals scale) taken, Å: a point, far below any atom's, that a
/// fitted view ([`crate::camera::FIT_CLEARANCE`] from its surface) still draws as a disc of
/// pixels. Below it a lone atom is framed from so near that it is smaller than a pixel, and in f32
/// the shaders' squares of its lengths lose their digits (10⁻⁴⁶ Å is 0).
pub const MIN_RADIUS: f32 = 1e-3;

/// The largest scale of van der Waals radii (the largest, ≈ 3 Å, then stays within [`MAX_RADIUS`]).
pub const MAX_VDW_SCALE: f32 = 100.0;

impl std::str::FromStr for RadiusChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let within = |v: &str, most: f32| v.trim().parse::<f32>().ok().filter(|r| *r >= MIN_RADIUS && *r <= most);
        let (word, scale) = s.trim().split_once(':').map_or((s.trim(), None), |(w, v)| (w, Some(v)));
        if word.eq_ignore_ascii_case("vdw") {
            return match scale.map(|k| within(k, MAX_VDW_SCALE)) {
                None => Ok(RadiusChoice::VDW),
                Some(Some(k)) => Ok(RadiusChoice::Vdw(k)),
                Some(None) => Err(format!(
                    "radius `{s}`: the scale after `vdw:` is not a number from {MIN_RADIUS:e} to {MAX_VDW_SCALE}"
                )),
            };
        }
        match (scale, within(s, MAX_RADIUS)) {
            (None, Some(r)) => Ok(RadiusChoice::Fixed(r)),
            _ => Err(format!(
                "radius `{s}` is neither a number of Å from {MIN_RADIUS:e} to {MAX_RADIUS} nor `vdw` (or `vdw:SCALE`)"
            )),
        }
    }
}

impl std::fmt::Display for RadiusChoice {
    /// As [`RadiusChoice::from_str`](std::str::FromStr) reads it back, to the bit (Rust writes the
    /// shortest decimal that parses to the same f32).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            RadiusChoice::Fixed(r) => write!(f, "{r}"),
            RadiusChoice::Vdw(1.0) => write!(f, "vdw"),
            RadiusChoice::Vdw(k) => write!(f, "vdw:{k}"),
        }
    }
}

impl RadiusChoice {
    /// The van der Waals radii as they are.
    pub const VDW: RadiusChoice = RadiusChoice::Vdw(1.0);

    /// Per-atom radii for `topology` (Å).
    pub fn radii(self, topology: &Topology) -> Vec<f32> {
        match self {
            RadiusChoice::Fixed(r) => vec![r; topology.len()],
            RadiusChoice::Vdw(k) => topology.atoms.iter().map(|a| a.vdw_radius() * k).collect(),
        }
    }

    /// The largest radius for `topology` (Å), for fitting the camera.
    pub fn max_radius(self, topology: &Topology) -> f32 {
        match self {
            RadiusChoice::Fixed(r) => r,
            RadiusChoice::Vdw(k) => topology.atoms.iter().map(|a| a.vdw_radius() * k).fold(0.0, f32::max),
        }
    }

    /// Hand these radii to `renderer`: a constant for [`RadiusChoice::Fixed`], the per-atom buffer for
    /// [`RadiusChoice::Vdw`].
    pub fn apply(self, gl: &glow::Context, renderer: &mut SphereRenderer, topology: &Topology) {
        match self {
            RadiusChoice::Fixed(r) => renderer.set_radius(r),
            RadiusChoice::Vdw(_) => renderer.set_radii(gl, &self.radii(topology)),
        }
    }

    /// [`RadiusChoice::apply`] for a [`MoleculeRenderer`] (every version).
    pub fn apply_to(self, renderer: &mut MoleculeRenderer, topology: &Topology) {
        match self {
            RadiusChoice::Fixed(r) => renderer.set_radius(r),
            RadiusChoice::Vdw(_) => renderer.set_radii(&self.radii(topology)),
        }
    }
}

/// Per-atom CPK (Jmol) colours, RGB 0–1, from the elements of `topology`.
pub fn element_colors(topology: &Topology) -> Vec<[f32; 3]> {
    topology.atoms.iter().map(|a| a.element.colour()).collect()
}

/// An RGBA8 image `factor` times smaller on each side: each pixel the mean of a `factor` × `factor`
/// block of `rgba` (`width` × `height`, both multiples of `factor`), rounded to nearest (a box
/// filter of supersampling). Anything short of `width` × `height` pixels reads as 0.
pub fn downsample(rgba: &[u8], width: u32, height: u32, factor: u32) -> Vec<u8> {
    let f = factor.max(1) as usize;
    let (w, h) = (width as usize, height as usize);
    let (ow, oh) = (w / f, h / f);
    let n = (f * f) as u32;
    let mut out = vec![0u8; ow * oh * 4];
    for (k, px) in out.chunks_exact_mut(4).enumerate() {
        let (x0, y0) = ((k % ow.max(1)) * f, (k / ow.max(1)) * f);
        let mut sum = [0u32; 4];
        for y in y0..y0 + f {
            let row = rgba.get((y * w + x0) * 4..(y * w + x0 + f) * 4).unwrap_or_default();
            for p in row.chunks_exact(4) {
                for (s, &v) in sum.iter_mut().zip(p) {
                    *s += u32::from(v);
                }
            }
        }
        for (o, s) in px.iter_mut().zip(sum) {
            *o = ((s + n / 2) / n) as u8;
        }
    }
    out
}

/// Images of more pixels than this (4096²) are compressed with the PNG encoder's fast setting
/// ([`png_compression`]).
const FAST_PNG_PIXELS: u64 = 1 << 24;

/// How an image of `width`×`height` is compressed: the encoder's default (`Balanced`) up to
/// [`FAST_PNG_PIXELS`], `Fast` above. An 8192² image of the bundled sample then takes 4.4 s instead
/// of 8.6 s to render and write (the deflate was half of it), for a file 1.6× larger (19 MB instead
/// of 12); a window's own sizes keep the smaller files.
fn png_compression(width: u32, height: u32) -> png::Compression {
    if u64::from(width) * u64::from(height) > FAST_PNG_PIXELS {
        png::Compression::Fast
    } else {
        png::Compression::Balanced
    }
}

/// Write RGBA8 pixels (row 0 at the top) as a PNG file ([`png_compression`]). The image is written
/// beside its name and renamed once whole ([`crate::placement::Placement`], as `export` writes), so
/// that a write cut short (an interrupted film, a full disk) leaves no PNG of that name half
/// written, and an image already there is replaced only by a whole one, with its permissions; a
/// link keeps leading to it, and a file that may not be written is refused.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> anyhow::Result<()> {
    let place = crate::placement::Placement::new(path)?;
    let written = place.written(path);
    let mut opened = false;
    let encoded = (|| -> anyhow::Result<()> {
        let file = std::fs::File::create(written).with_context(|| format!("cannot create {}", path.display()))?;
        opened = true;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png_compression(width, height));
        let mut writer = encoder.write_header().with_context(|| format!("cannot write {}", path.display()))?;
        writer.write_image_data(rgba).with_context(|| format!("cannot write {}", path.display()))?;
        writer.finish().with_context(|| format!("cannot write {}", path.display()))
    })();
    if let Err(e) = encoded {
        let kept = place.discard(path, opened);
        return Err(anyhow::anyhow!("{e:#}\n({kept})"));
    }
    place.complete(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG is written beside its name and renamed: a link to an image keeps leading to it (the
    /// new one), and a `.partial` file that was there already is left as it was.
    #[cfg(unix)]
    #[test]
    fn a_png_replaces_the_file_a_link_leads_to_and_leaves_partial_files_be() {
        let dir = tempfile::tempdir().unwrap();
        let (real, link) = (dir.path().join("real.png"), dir.path().join("link.png"));
        std::fs::write(&real, b"old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let mine = dir.path().join("link.png.partial");
        std::fs::write(&mine, b"a file of mine").unwrap();
        let rgba = vec![200u8; 4 * 4 * 4];
        write_png(&link, 4, 4, &rgba).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
        assert!(std::fs::read(&real).unwrap().starts_with(b"\x89PNG"), "the file it leads to is the image");
        assert_eq!(std::fs::read(&mine).unwrap(), b"a file of mine");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    /// A PNG of more than [`FAST_PNG_PIXELS`] (written with the fast setting) and one of fewer read
    /// back to the same pixels, and the large one is still compressed (a molecule's image is mostly
    /// flat background).
    #[test]
    fn pngs_large_and_small_read_back_to_their_pixels() {
        let dir = tempfile::tempdir().unwrap();
        for (width, height) in [(64, 48), (4100, 4100)] {
            assert_eq!(matches!(png_compression(width, height), png::Compression::Fast), width > 4096);
            // a background with a disc of shaded colour in it, as an image of atoms looks
            let mut rgba = vec![0u8; width as usize * height as usize * 4];
            let (cx, cy, r) = (f64::from(width) / 2.0, f64::from(height) / 3.0, f64::from(height) / 4.0);
            for (i, px) in rgba.chunks_exact_mut(4).enumerate() {
                let (x, y) = ((i % width as usize) as f64 - cx, (i / width as usize) as f64 - cy);
                let d = (x * x + y * y).sqrt() / r;
                let v = if d < 1.0 { (255.0 * (1.0 - d)) as u8 } else { 30 };
                px.copy_from_slice(&[v, v / 2, 255 - v, 255]);
            }
            let path = dir.path().join(format!("{width}.png"));
            write_png(&path, width, height, &rgba).unwrap();
            let size = std::fs::metadata(&path).unwrap().len();
            assert!(size * 8 < rgba.len() as u64, "{width}×{height}: {size} bytes for {} of pixels", rgba.len());
            let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
            let mut reader = decoder.read_info().unwrap();
            let mut back = vec![0u8; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut back).unwrap();
            assert_eq!((info.width, info.height), (width, height));
            assert!(back == rgba, "{width}×{height}: the pixels read back differ");
        }
    }
}
