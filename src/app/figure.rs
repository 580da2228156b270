//! The `atomcast render` command that draws again, headless, the image the window saves at any size
//! (I, or *Image* on the panel): the view and the appearance as options, as PyMOL's `get_view`
//! gives a view to paste into a script. No GL and no window in here.

use std::path::{Path, PathBuf};

use crate::app::appearance::{self, ColorMode, RadiusMode};
use crate::camera::{Camera, DEFAULT_FOV_Y_DEG, Projection};
use crate::render::{Light, ShaderVersion};

/// Everything the window draws with that `atomcast render` has an option for.
#[derive(Debug, Clone)]
pub struct RenderCommand<'a> {
    /// The topology (where it is a file of its own) and the trajectory.
    pub files: &'a [PathBuf],
    /// The frame shown (0-based).
    pub frame: usize,
    /// The image's size, pixels.
    pub size: (u32, u32),
    /// The view.
    pub camera: Camera,
    /// The shader version that draws.
    pub version: ShaderVersion,
    /// Fixed radius (Å), or the van der Waals radii scaled by `radius` / 1.2 Å
    /// ([`appearance::radius_choice`]).
    pub radius_mode: RadiusMode,
    /// The radius slider, Å.
    pub radius: f32,
    /// How the atoms are coloured.
    pub color: ColorMode,
    /// The light of v4 and `best`.
    pub light: Light,
    /// The background, RGB 0–1.
    pub background: [f32; 3],
    /// Whether the periodic cell's edges are drawn.
    pub cell: bool,
    /// `best`'s depth cue and its strength (`None`: off).
    pub depth_cue: Option<f32>,
    /// The distances from the eye along the view over which the cue drew (Å: where it starts, where
    /// it reaches its strength), written out so that render blends over the same depths.
    pub depth_cue_range: Option<(f64, f64)>,
    /// The atoms every frame is fitted on (`--fit`) and the frame fitted onto.
    pub fit: Option<(&'a str, usize)>,
    /// The selection drawn (`None`: every atom).
    pub selection: Option<&'a str>,
    /// The frame a selection that measures the frame (`within`, x, y, z) was made at, where it is
    /// not made again at every frame (`--select-frame`, where it is not the frame shown).
    pub selection_frame: Option<usize>,
    /// Whether the selection is made again at every frame.
    pub update_selection: bool,
    /// Whether molecules are made whole across the cell.
    pub whole: bool,
    /// The atoms whole molecules are put around.
    pub center: Option<&'a str>,
    /// Where the image is written.
    pub output: &'a Path,
    /// Samples a pixel along each side (`--antialias`; 1: none).
    pub antialias: u32,
}

impl RenderCommand<'_> {
    /// The command's words, unquoted, `atomcast` first. Numbers are written as Rust writes them
    /// (the shortest text that reads back to the same value), so the view read back is this one.
    pub fn words(&self) -> Vec<String> {
        self.words_for(("--frame", self.frame.to_string()), self.frame, self.output)
    }

    /// The words with `frames` (an option and its value) for the frames drawn, the first of which
    /// is `first` (where render makes a selection unless told another frame), and `output`.
    fn words_for(&self, frames: (&str, String), first: usize, output: &Path) -> Vec<String> {
        let mut w: Vec<String> = vec!["atomcast".into(), "render".into()];
        w.extend(self.files.iter().map(|f| f.display().to_string()));
        let vec3 = |v: glam::DVec3| format!("{},{},{}", v.x, v.y, v.z);
        let c = &self.camera;
        let (width, height) = self.size;
        for (option, value) in [
            frames,
            ("--size", format!("{width}x{height}")),
            ("--eye", vec3(c.eye)),
            ("--target", vec3(c.target)),
            ("--up", vec3(c.up)),
        ] {
            w.extend([option.to_string(), value]);
        }
        match c.projection {
            Projection::Perspective { fov_y_deg } if fov_y_deg != DEFAULT_FOV_Y_DEG => {
                w.extend(["--fov".into(), fov_y_deg.to_string()]);
            }
            Projection::Perspective { .. } => {}
            Projection::Orthographic { .. } => w.push("--ortho".into()),
        }
        if self.version != ShaderVersion::Best {
            w.extend(["--shader".into(), self.version.name().into()]);
        }
        if self.antialias > 1 {
            w.extend(["--antialias".into(), self.antialias.to_string()]);
        }
        w.extend(["--radius".into(), appearance::radius_choice(self.radius_mode, self.radius).to_string()]);
        w.extend(["--color".into(), self.color.name().into()]);
        if self.light != Light::default() {
            let Light { direction: [x, y, z], intensity } = self.light;
            w.extend(["--light".into(), format!("{x},{y},{z},{intensity}")]);
        }
        let [r, g, b] = self.background;
        w.extend(["--background".into(), format!("{r},{g},{b}")]);
        if self.cell {
            w.push("--cell".into());
        }
        match self.depth_cue {
            Some(s) if s == crate::render::DepthCue::DEFAULT_STRENGTH => w.push("--depth-cue".into()),
            Some(s) => w.push(format!("--depth-cue={s}")),
            None => {}
        }
        if let (Some(_), Some((start, end))) = (self.depth_cue, self.depth_cue_range) {
            w.extend(["--depth-cue-range".into(), format!("{start},{end}")]);
        }
        if let Some(s) = self.selection {
            w.extend(["--select".into(), s.into()]);
            if self.update_selection {
                w.push("--update-selection".into());
            }
            match self.selection_frame {
                Some(made) if made != first && !self.update_selection => {
                    w.extend(["--select-frame".into(), made.to_string()]);
                }
                _ => {}
            }
        }
        match (self.whole, self.center) {
            (true, Some(c)) => w.extend(["--center".into(), c.into()]),
            (true, None) => w.push("--whole".into()),
            (false, _) => {}
        }
        if let Some((atoms, frame)) = self.fit {
            w.extend(["--fit".into(), atoms.into(), "--fit-frame".into(), frame.to_string()]);
        }
        w.extend(["-o".into(), output.display().to_string()]);
        w
    }

    /// The command as one line for a POSIX shell.
    pub fn line(&self) -> String {
        self.words().iter().map(|w| shell_quoted(w)).collect::<Vec<_>>().join(" ")
    }

    /// The film of the same view: the command's words with `--frames START:END:STEP` (END
    /// exclusive) for `--frame`, and `folder` for the output, which render fills with one numbered
    /// PNG per frame (VMD's movie maker, OVITO's animation). Its frame at the command's own is
    /// the command's image.
    pub fn film_words(&self, (start, end, step): (usize, usize, usize), folder: &Path) -> Vec<String> {
        self.words_for(("--frames", format!("{start}:{end}:{step}")), start, folder)
    }

    /// [`RenderCommand::film_words`] as one line for a POSIX shell.
    pub fn film_line(&self, frames: (usize, usize, usize), folder: &Path) -> String {
        self.film_words(frames, folder).iter().map(|w| shell_quoted(w)).collect::<Vec<_>>().join(" ")
    }

    /// What the window draws with that the command cannot say, so that its image differs: empty
    /// where it draws the same.
    pub fn left_out(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Projection::Orthographic { height } = self.camera.projection {
            // render's --ortho is as high as the 45° perspective view is at the target
            let theirs = 2.0 * self.camera.distance() * (DEFAULT_FOV_Y_DEG.to_radians() * 0.5).tan();
            if (height - theirs).abs() > 1e-9 * height.abs() {
                out.push(format!("the orthographic view's height {height} Å (render's --ortho makes it {theirs} Å)"));
            }
        }
        out
    }
}

/// `word` as a POSIX shell reads it back: as it is where it holds only characters no shell
/// treats specially, else in single quotes (a single quote in it written `'\''`).
pub fn shell_quoted(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-+=.,:/@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        return word.to_string();
    }
    format!("'{}'", word.replace('\'', "'\\''"))
}

/// The words of `line` as a POSIX shell splits them: at runs of white space, except inside single
/// quotes (which keep every character as it is) or double quotes (where a backslash keeps the `"`
/// or `\\` after it), a backslash outside quotes keeping the character after it. It reads back
/// what [`shell_quoted`] writes; a quote left open runs to the end of the line.
pub fn shell_words(line: &str) -> Vec<String> {
    #[derive(Clone, Copy, PartialEq)]
    enum In {
        Plain,
        Single,
        Double,
    }
    let (mut words, mut word, mut within, mut any) = (Vec::new(), String::new(), In::Plain, false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (within, c) {
            (In::Plain, '\\') => {
                word.extend(chars.next());
                any = true;
            }
            (In::Plain, '\'') => (within, any) = (In::Single, true),
            (In::Plain, '"') => (within, any) = (In::Double, true),
            (In::Single, '\'') | (In::Double, '"') => within = In::Plain,
            (In::Double, '\\') if chars.peek().is_some_and(|&n| n == '"' || n == '\\') => word.extend(chars.next()),
            (In::Plain, c) if c.is_whitespace() => {
                if any {
                    words.push(std::mem::take(&mut word));
                }
                any = false;
            }
            (_, c) => {
                word.push(c);
                any = true;
            }
        }
    }
    if any {
        words.push(word);
    }
    words
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command};

    #[test]
    fn shell_words_read_back_what_shell_quoted_writes() {
        let words = ["plain", "my dir/1hvr.pdb", "it's", "", "tab\there", "a\"b"];
        let line = words.iter().map(|w| shell_quoted(w)).collect::<Vec<_>>().join(" ");
        assert_eq!(shell_words(&line), words);
        assert_eq!(shell_words("  \"my dir/a.gro\"\tb\\ c.xtc "), ["my dir/a.gro", "b c.xtc"]);
        assert_eq!(shell_words(r#""say \"hi\" \n""#), [r#"say "hi" \n"#]);
        assert_eq!(shell_words("'open to the end"), ["open to the end"]);
    }

    fn command<'a>(files: &'a [PathBuf], output: &'a Path) -> RenderCommand<'a> {
        RenderCommand {
            files,
            frame: 7,
            size: (3840, 2160),
            camera: Camera {
                eye: glam::DVec3::new(-(0.1 + 0.2), -1e-7, 123_456.789_012_345_6),
                target: glam::DVec3::new(-1.0 / 3.0, 2.0, -0.0),
                up: glam::DVec3::new(-0.001, 0.999_999_5, -1e-3),
                projection: Projection::Perspective { fov_y_deg: 30.000_000_1 },
            },
            version: ShaderVersion::V4,
            radius_mode: RadiusMode::Fixed,
            radius: 0.7,
            color: ColorMode::Residue,
            light: Light { direction: [-0.3, -0.2, 1.0], intensity: 0.75 },
            background: [1.0, 0.95, 1.0 / 3.0],
            cell: true,
            depth_cue: Some(0.4),
            depth_cue_range: Some((12.345_678_901_234_5, 1.0 / 3.0 + 100.0)),
            fit: Some(("backbone and resid 2 to 9", 4)),
            selection: Some("protein and name CA 'C1*'"),
            selection_frame: Some(2),
            update_selection: true,
            whole: true,
            center: Some("resname LIG"),
            output,
            antialias: 3,
        }
    }

    /// A selection that measures the frame, made at another frame than the one shown and not made
    /// again at every frame, is said with `--select-frame`; made at the frame shown, or again at
    /// every frame, it needs none.
    #[test]
    fn a_selection_made_at_another_frame_says_which() {
        let files = [PathBuf::from("a.gro"), PathBuf::from("a.xtc")];
        let output = PathBuf::from("a.png");
        let mut c = command(&files, &output);
        c.update_selection = false;
        let Ok(Cli { command: Some(Command::Render(args)), .. }) = Cli::try_parse_from(c.words()) else {
            panic!("not a render command: {}", c.line())
        };
        assert_eq!((args.frame, args.shown.select_frame), (Some(7), Some(2)));
        c.selection_frame = Some(7);
        assert!(!c.words().contains(&"--select-frame".to_string()), "{}", c.line());
        // the film starts at frame 0: made at 7, it says so
        let film = c.film_words((0, 10, 1), Path::new("film"));
        assert!(film.windows(2).any(|w| w == ["--select-frame", "7"]), "{film:?}");
        (c.selection_frame, c.update_selection) = (Some(2), true);
        assert!(!c.words().contains(&"--select-frame".to_string()), "{}", c.line());
    }

    /// The film's line is the command's with `--frames` for `--frame` and a folder for the PNG:
    /// read back, every other option is the same.
    #[test]
    fn the_film_line_reads_back_as_the_frames_of_the_same_view() {
        let files = [PathBuf::from("conf.gro"), PathBuf::from("traj.xtc")];
        let (output, folder) = (PathBuf::from("figure.png"), PathBuf::from("my film"));
        let c = command(&files, &output);
        let words = shell_words(&c.film_line((2, 10, 3), &folder));
        let Ok(Cli { command: Some(Command::Render(args)), .. }) = Cli::try_parse_from(&words) else {
            panic!("not a render command: {words:?}")
        };
        assert_eq!(args.frame, None);
        let frames = args.frames.map(|r| (r.start, r.end, r.step));
        assert_eq!(frames, Some((Some(2), Some(10), 3)));
        assert_eq!(args.output, folder);
        // the rest word for word
        let strip = |mut w: Vec<String>| -> Vec<String> {
            let at = w.iter().position(|x| x == "--frame" || x == "--frames").unwrap();
            w.drain(at..at + 2);
            w.truncate(w.len() - 2);
            w
        };
        assert_eq!(strip(c.film_words((2, 10, 3), &folder)), strip(c.words()));
    }

    /// The line, split as a shell splits it and read by atomcast's own command-line parser, gives
    /// back every value to the bit: the view, the size, the appearance and the expressions with
    /// their spaces and quotes.
    #[test]
    fn the_line_reads_back_as_the_same_render_options() {
        let files = [PathBuf::from("my run/conf.gro"), PathBuf::from("traj's.xtc")];
        let output = PathBuf::from("figure 1.png");
        let c = command(&files, &output);
        let words = shell_words(&c.line());
        assert_eq!(words, c.words(), "{}", c.line());
        let Ok(Cli { command: Some(Command::Render(args)), .. }) = Cli::try_parse_from(&words) else {
            panic!("not a render command: {}", c.line())
        };
        assert_eq!(args.files, files);
        assert_eq!((args.frame, args.size, args.shader), (Some(7), (3840, 2160), ShaderVersion::V4));
        assert_eq!(args.antialias, 3);
        let view = args.camera.choice();
        assert_eq!((view.eye, view.target, view.up), (Some(c.camera.eye), Some(c.camera.target), Some(c.camera.up)));
        assert_eq!(view.fov.map(f64::to_bits), Some(30.000_000_1f64.to_bits()));
        assert!(!args.ortho);
        assert_eq!(args.radius, crate::render::RadiusChoice::Fixed(0.7));
        assert_eq!(args.color, Some(ColorMode::Residue));
        assert_eq!(args.light, Some(c.light));
        assert_eq!(args.background, c.background);
        assert!(args.cell);
        assert_eq!(args.depth_cue, Some(0.4));
        let range = args.depth_cue_range.map(|(a, b)| (a.to_bits(), b.to_bits()));
        assert_eq!(range, Some((12.345_678_901_234_5f64.to_bits(), (1.0f64 / 3.0 + 100.0).to_bits())));
        assert_eq!(args.shown.select.as_deref(), Some("protein and name CA 'C1*'"));
        assert!(args.shown.update_selection);
        assert_eq!(args.shown.center.as_deref(), Some("resname LIG"));
        assert_eq!((args.shown.fit.as_deref(), args.shown.fit_frame), (Some("backbone and resid 2 to 9"), Some(4)));
        assert_eq!(args.output, output);
        assert!(c.left_out().is_empty(), "{:?}", c.left_out());
    }

    /// What render cannot say is named: a selection measured at another frame, and an orthographic
    /// height render's `--ortho` would not make. The defaults are left unsaid. Van der Waals radii
    /// scaled by the slider are said, to the bit.
    #[test]
    fn what_render_cannot_say_is_named_and_defaults_are_left_out() {
        let files = [PathBuf::from("a.pdb")];
        let output = PathBuf::from("a.png");
        let mut c = command(&files, &output);
        (c.radius_mode, c.radius) = (RadiusMode::VanDerWaals, 1.8);
        c.camera.projection = Projection::Orthographic { height: 10.0 };
        let said = c.left_out();
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(said[0].contains("height 10 Å"), "{said:?}");
        // the slider's 1.8 Å stands for 1.5 × the van der Waals radii, and render reads back the
        // very radii the window draws with
        let Ok(Cli { command: Some(Command::Render(scaled)), .. }) = Cli::try_parse_from(c.words()) else {
            panic!("not a render command: {}", c.line())
        };
        assert_eq!(scaled.radius, crate::render::RadiusChoice::Vdw(1.8 / 1.2));
        let t = crate::io::Topology {
            atoms: [crate::io::Element::C, crate::io::Element::H, crate::io::Element::UNKNOWN]
                .map(|element| crate::io::Atom { element, ..crate::io::Atom::default() })
                .to_vec(),
            bonds: vec![],
        };
        let window = appearance::radii(&t, c.radius_mode, c.radius);
        let bits = |v: &[f32]| v.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&scaled.radius.radii(&t)), bits(&window));
        assert!((window[0] - 1.5 * crate::io::Element::C.vdw_radius()).abs() < 1e-6, "{window:?}");
        // the orthographic view O makes from the 45° one is render's
        c.camera = Camera { projection: Projection::Perspective { fov_y_deg: DEFAULT_FOV_Y_DEG }, ..c.camera };
        c.camera = c.camera.toggled_projection();
        c.radius = appearance::DEFAULT_RADIUS;
        assert!(c.left_out().is_empty(), "{:?}", c.left_out());
        assert!(c.words().contains(&"--ortho".to_string()));
        c.camera = c.camera.toggled_projection();
        (c.version, c.light, c.selection, c.whole, c.cell, c.depth_cue, c.fit) =
            (ShaderVersion::Best, Light::default(), None, false, false, None, None);
        let line = c.line();
        for absent in [
            "--fov",
            "--shader",
            "--light",
            "--select",
            "--update-selection",
            "--whole",
            "--center",
            "--cell",
            "--depth-cue",
        ] {
            assert!(!line.contains(absent), "{absent} in {line}");
        }
        assert!(line.contains("--radius vdw"), "{line}");
        // the depth cue at its default strength is `--depth-cue` alone, which reads back as it
        c.depth_cue = Some(crate::render::DepthCue::DEFAULT_STRENGTH);
        assert!(c.words().contains(&"--depth-cue".to_string()), "{}", c.line());
        let Ok(Cli { command: Some(Command::Render(cued)), .. }) = Cli::try_parse_from(c.words()) else {
            panic!("not a render command: {}", c.line())
        };
        assert_eq!(cued.depth_cue, Some(crate::render::DepthCue::DEFAULT_STRENGTH));
        assert_eq!(shell_quoted(""), "''");
        assert_eq!(shell_quoted("it's"), "'it'\\''s'");
    }
}
