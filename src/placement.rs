//! Where an output file is written: beside the file it names, renamed over it once whole, so that a
//! file already there is lost only to a whole new one ([`Placement`]). `export`, `generate` and
//! every PNG ([`crate::render::write_png`]) write through it. No GL here.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// How the output is put in place: written beside the file it names (its links followed) and
/// renamed over it once whole, so that a file already there is lost only to a whole new one; or,
/// where that cannot be, written in place as it is opened: a file with other names (hard links)
/// that a rename would part from it, one that is no plain file (a device, a pipe), one of another
/// owner that this user cannot give the new file, one in a folder that takes no new file.
pub enum Placement {
    Beside {
        /// The file written (`<name>.partial`, or `<name>.partial.N` beside a partial file left
        /// by an earlier export), made with the permissions and owner of the file it replaces.
        partial: PathBuf,
        /// The file it becomes: the output, or the file a link of that name leads to.
        target: PathBuf,
        /// Whether a file was at `target`.
        replaces: bool,
    },
    InPlace {
        /// Whether anything (a file, a link, a device) was at the output: what was not is removed
        /// again where no frame was written.
        existed: bool,
        /// Whether that is a plain file (what a message may call replaced, or empty).
        plain: bool,
    },
}

impl Placement {
    /// Where `output` (no folder) is written: an error where it cannot be (a file that cannot be
    /// written).
    pub fn new(output: &Path) -> anyhow::Result<Placement> {
        // a name that ends in a separator names a folder: no file is made for it (its `.partial`
        // could not be renamed to it)
        if output.as_os_str().as_encoded_bytes().ends_with(std::path::MAIN_SEPARATOR_STR.as_bytes()) {
            anyhow::bail!("{} names a folder (it ends in {}), not a file", output.display(), std::path::MAIN_SEPARATOR);
        }
        let link = std::fs::symlink_metadata(output);
        let in_place =
            Placement::InPlace { existed: link.is_ok(), plain: std::fs::metadata(output).is_ok_and(|m| m.is_file()) };
        // a link's own file is replaced, and the link kept
        let target = match link {
            Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(output) {
                Ok(t) => t,
                // a link that leads to no file yet: the file it names, made beside (one that leads
                // round in a loop, or through a missing folder, is left to the writer)
                Err(_) => match dangling_target(output) {
                    Some(to) => to,
                    None => return Ok(in_place),
                },
            },
            _ => output.to_path_buf(),
        };
        let old = std::fs::metadata(&target).ok();
        if let Some(old) = &old {
            // a device or a pipe is written as it is (opening a pipe to try it would end the
            // reader's stream)
            if !old.is_file() {
                return Ok(in_place);
            }
            // refused as writing in place would refuse it (a read-only file)
            std::fs::OpenOptions::new()
                .write(true)
                .open(&target)
                .with_context(|| format!("cannot write {}", output.display()))?;
            #[cfg(unix)]
            if std::os::unix::fs::MetadataExt::nlink(old) > 1 {
                return Ok(in_place);
            }
        }
        let mut name = target.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
        name.push(".partial");
        for n in 0..100 {
            let mut partial = target.with_file_name(&name);
            if n > 0 {
                partial.as_mut_os_string().push(format!(".{n}"));
            }
            // made new, so that no file already there (a partial file left by an earlier export)
            // is written over
            match std::fs::File::create_new(&partial) {
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                // the folder takes no new file, or the name no suffix more: in place (the file
                // there was found writable above; a new one's error comes when the writer makes it)
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::PermissionDenied
                            | std::io::ErrorKind::ReadOnlyFilesystem
                            | std::io::ErrorKind::InvalidFilename
                            | std::io::ErrorKind::NotFound
                    ) =>
                {
                    return Ok(in_place);
                }
                Err(e) => return Err(e).with_context(|| format!("cannot create {}", partial.display())),
            }
            if let Some(old) = &old
                && !Placement::made_like(&partial, old)
            {
                let _ = std::fs::remove_file(&partial);
                return Ok(in_place);
            }
            return Ok(Placement::Beside { partial, target, replaces: old.is_some() });
        }
        anyhow::bail!("cannot create {}: a hundred partial files of it are in the way", output.display())
    }

    /// Give `partial` the permissions and owner of `old`; `false` where it cannot have that owner
    /// (a file of another user, where this one may not give files away).
    fn made_like(partial: &Path, old: &std::fs::Metadata) -> bool {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let Ok(new) = std::fs::metadata(partial) else { return false };
            if (new.uid(), new.gid()) != (old.uid(), old.gid())
                && std::os::unix::fs::chown(partial, Some(old.uid()), Some(old.gid())).is_err()
            {
                return false;
            }
        }
        std::fs::set_permissions(partial, old.permissions()).is_ok()
    }

    /// The file the frames are written to.
    pub fn written<'a>(&'a self, output: &'a Path) -> &'a Path {
        match self {
            Placement::Beside { partial, .. } => partial,
            Placement::InPlace { .. } => output,
        }
    }

    /// Whether a plain file was at the output before.
    pub fn replaces(&self) -> bool {
        match self {
            Placement::Beside { replaces, .. } => *replaces,
            Placement::InPlace { plain, .. } => *plain,
        }
    }

    /// The whole file put at the output.
    pub fn complete(&self, output: &Path) -> anyhow::Result<()> {
        let Placement::Beside { partial, target, .. } = self else { return Ok(()) };
        std::fs::rename(partial, target).with_context(|| {
            format!(
                "the frames were written to {}, but it cannot be renamed to {}",
                partial.display(),
                output.display()
            )
        })
    }

    /// After a failure where no frame of the output is worth keeping (a generated file, whose
    /// every frame is asked for): the new file is removed, and the words say what is at the output.
    /// `opened`: whether the file was opened for writing (the writer made or emptied it) before the
    /// failure; where not, a file written in place is as it was.
    pub fn discard(&self, output: &Path, opened: bool) -> String {
        let out = output.display();
        match self {
            Placement::Beside { partial, replaces, .. } => {
                let _ = std::fs::remove_file(partial);
                if *replaces { format!("{out} is as it was") } else { format!("nothing is left at {out}") }
            }
            Placement::InPlace { existed: false, .. } => {
                if opened {
                    let _ = std::fs::remove_file(output);
                }
                format!("nothing is left at {out}")
            }
            Placement::InPlace { .. } if !opened => format!("nothing was written to {out}"),
            Placement::InPlace { plain: true, .. } => {
                format!("{out} was written in place (it could not be written beside and renamed) and is left cut")
            }
            Placement::InPlace { .. } => format!("{out} (no plain file) was written to as it is"),
        }
    }

    /// After a failure with `written` frames in the file (`opened`: the writer made or emptied
    /// it; `whole`: its length after the last of them): where they are, and what became of the
    /// file that was at the output (as words for the message). What a failed frame left after them
    /// is cut off, so that the file holds whole frames only.
    pub fn after_failure(&self, output: &Path, written: usize, opened: bool, whole: Option<u64>) -> String {
        if written > 0
            && let Some(len) = whole
        {
            let file = self.written(output);
            if std::fs::metadata(file).is_ok_and(|m| m.is_file() && m.len() > len) {
                let _ = std::fs::OpenOptions::new().write(true).open(file).and_then(|f| f.set_len(len));
            }
        }
        let frames = match written {
            1 => "the frame before it is".to_string(),
            n => format!("the {n} frames before it are"),
        };
        let out = output.display();
        let as_it_was = format!("no frame was written, and {out} is as it was");
        let nothing = format!("no frame was written, and nothing is left at {out}");
        match self {
            // a file of no frame is no file any reader opens: not left behind
            Placement::Beside { partial, replaces, .. } if written == 0 => {
                let _ = std::fs::remove_file(partial);
                if *replaces { as_it_was } else { nothing }
            }
            Placement::Beside { partial, replaces: true, .. } => {
                format!("{frames} in {}; {out} is as it was", partial.display())
            }
            Placement::Beside { partial, target, replaces: false } => match std::fs::rename(partial, target) {
                Ok(()) => format!("{frames} in {out}"),
                Err(e) => format!("{frames} in {}, which cannot be renamed to {out}: {e}", partial.display()),
            },
            Placement::InPlace { existed: false, .. } if written == 0 => {
                // made here, if at all (nothing was at the output)
                if opened {
                    let _ = std::fs::remove_file(output);
                }
                nothing
            }
            Placement::InPlace { .. } if written == 0 && !opened => as_it_was,
            Placement::InPlace { plain: true, .. } if written == 0 => {
                format!("no frame was written, and {out} is empty")
            }
            Placement::InPlace { .. } if written == 0 => format!("no frame was written to {out}"),
            Placement::InPlace { .. } => format!("{frames} in {out}"),
        }
    }
}

/// The file a link `output` names where it leads to nothing yet, in a folder that is there.
fn dangling_target(output: &Path) -> Option<PathBuf> {
    let to = output.parent().unwrap_or(Path::new("")).join(std::fs::read_link(output).ok()?);
    let folder = match to.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    (folder.is_dir() && std::fs::symlink_metadata(&to).is_err()).then_some(to)
}
