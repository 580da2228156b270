//! Frame-index cache: the byte offsets of a trajectory's frames, kept in the user cache folder so that
//! reopening a large XTC or TRR file costs one small read instead of a scan of every frame header.
//!
//! Where: `dirs::cache_dir()/atomcast/index/`, or `$ATOMCAST_CACHE_DIR/index/`; `ATOMCAST_NO_INDEX_CACHE=1`
//! turns the cache off. One file per trajectory, named by a hash of its canonical path; inside, the
//! path, the file's size, modification time, status-change time and inode (the key: a file that
//! changed in any of them misses; the status-change time is one no copy or `touch` can set back, so a
//! file written again as long, its mtime then set as before, misses too), the atom count, the
//! offsets and a checksum. Format (little endian): `b"ACIX"`, version `u32`, format tag `u32`, path
//! length `u32`, path bytes, size `u64`, mtime in ns `u64`, ctime in ns `u64`, inode `u64`, atoms
//! `u64`, frame count `u64`, end of the last frame `u64`, records passed over `u64` (a TRR's of no
//! positions), offsets `u64 × count`, FNV-1a-64 checksum
//! `u64` of everything before it.
//!
//! When an index is written, and no more than once a day (the mtime of a file `pruned` in the
//! folder says when it last happened), the entries of trajectories that no longer exist are
//! removed, so that the folder does not grow with every file that was opened once and deleted
//! (temporary outputs, test runs). A trajectory that cannot be looked at (a permission, a mount
//! that is gone) keeps its entry.
//!
//! A cache file is never trusted: anything that fails validation (checksum, key, offsets not strictly
//! increasing or past the end of the file) is ignored, and the reader rescans. Failing to write the
//! cache (read-only home, full disk) is not an error. Nothing here panics or allocates more than the
//! trajectory's size could justify.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

const MAGIC: &[u8; 4] = b"ACIX";
const VERSION: u32 = 3;

/// Where (and whether) frame indexes are cached.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IndexCache {
    dir: Option<PathBuf>,
    /// How long after a prune of the folder the next may run.
    prune_every: std::time::Duration,
}

/// How often the entries of deleted trajectories are looked for.
const PRUNE_EVERY: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// The frame index of one trajectory file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FrameIndex {
    /// Atoms per frame.
    pub atoms: u64,
    /// Byte offset of the start of every complete frame, strictly increasing.
    pub offsets: Vec<u64>,
    /// Byte offset just past the last complete frame.
    pub end: u64,
    /// Records passed over between the frames because they carry no positions (a TRR's frames of
    /// velocities or forces only).
    pub skipped: u64,
}

/// What identifies a version of a file: its canonical path, size, modification and status-change
/// times, and inode.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FileKey {
    path: Vec<u8>,
    size: u64,
    mtime_ns: u64,
    ctime_ns: u64,
    inode: u64,
}

impl FileKey {
    fn of(path: &Path) -> Option<FileKey> {
        use std::os::unix::ffi::OsStrExt;
        use std::os::unix::fs::MetadataExt;
        let canonical = std::fs::canonicalize(path).ok()?;
        let meta = std::fs::metadata(&canonical).ok()?;
        let mtime = meta.modified().ok()?.duration_since(UNIX_EPOCH).ok()?;
        Some(FileKey {
            path: canonical.as_os_str().as_bytes().to_vec(),
            size: meta.len(),
            mtime_ns: u64::try_from(mtime.as_nanos()).ok()?,
            ctime_ns: u64::try_from(meta.ctime())
                .ok()?
                .checked_mul(1_000_000_000)?
                .checked_add(meta.ctime_nsec() as u64)?,
            inode: meta.ino(),
        })
    }
}

/// FNV-1a, 64 bit: stable across builds, unlike `std`'s hasher.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl IndexCache {
    /// The cache as the environment asks: off with `ATOMCAST_NO_INDEX_CACHE=1`, in
    /// `$ATOMCAST_CACHE_DIR/index` where set, else in `dirs::cache_dir()/atomcast/index`.
    pub fn from_env() -> Self {
        if std::env::var_os("ATOMCAST_NO_INDEX_CACHE").is_some_and(|v| v == "1") {
            return Self::disabled();
        }
        let base = match std::env::var_os("ATOMCAST_CACHE_DIR") {
            Some(d) if !d.is_empty() => Some(PathBuf::from(d)),
            _ => dirs::cache_dir().map(|d| d.join("atomcast")),
        };
        IndexCache { dir: base.map(|b| b.join("index")), prune_every: PRUNE_EVERY }
    }

    /// No cache: every open scans.
    pub fn disabled() -> Self {
        IndexCache { dir: None, prune_every: PRUNE_EVERY }
    }

    /// A cache kept in `dir` (created on the first write).
    pub fn in_dir(dir: &Path) -> Self {
        IndexCache { dir: Some(dir.to_path_buf()), prune_every: PRUNE_EVERY }
    }

    /// The same cache, looking for the entries of deleted trajectories at most once per `every`.
    pub fn pruning_every(self, every: std::time::Duration) -> Self {
        IndexCache { prune_every: every, ..self }
    }

    /// The folder the cache files go in, if caching is on.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    fn file_for(&self, key: &FileKey) -> Option<PathBuf> {
        Some(self.dir.as_ref()?.join(format!("{:016x}.idx", fnv1a(&key.path))))
    }

    /// The cached index of `path` for format `tag`, if a valid one matches the file as it is now.
    /// `min_frame_bytes` bounds the number of frames the file could hold.
    pub fn load(&self, path: &Path, tag: u32, min_frame_bytes: u64) -> Option<FrameIndex> {
        let key = FileKey::of(path)?;
        let file = self.file_for(&key)?;
        let max_frames = key.size / min_frame_bytes.max(1);
        // magic, version, tag and path length; eight u64s; the offsets; the checksum
        let max_len = 16 + key.path.len() as u64 + 8 * 8 + 8 * max_frames + 8;
        if std::fs::metadata(&file).ok()?.len() > max_len {
            return None;
        }
        let bytes = std::fs::read(&file).ok()?;
        decode(&bytes, &key, tag)
    }

    /// Remember the index of `path` for format `tag`. Failures are logged and otherwise ignored.
    pub fn store(&self, path: &Path, tag: u32, index: &FrameIndex) {
        let Some(key) = FileKey::of(path) else { return };
        let Some(file) = self.file_for(&key) else { return };
        let bytes = encode(&key, tag, index);
        let result = (|| -> std::io::Result<()> {
            let dir = file.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir)?;
            // Write aside and rename, so a reader never sees half a file.
            let tmp = file.with_extension(format!("tmp{}", std::process::id()));
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&bytes)?;
            drop(f);
            std::fs::rename(&tmp, &file)
        })();
        if let Err(e) = result {
            log::debug!("cannot write the frame-index cache {}: {e}", file.display());
        }
        if let Some(dir) = file.parent() {
            let stamp = dir.join("pruned");
            let since = std::fs::metadata(&stamp).and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok());
            if since.is_none_or(|s| s >= self.prune_every) {
                // the stamp first: two processes writing at once need not both prune
                let _ = std::fs::write(&stamp, b"");
                prune(dir);
            }
        }
    }
}

/// Remove the entries in `dir` whose trajectory no longer exists. Only files that begin as an
/// entry does (`ACIX`, a version, a tag, a path) are looked at; what cannot be read is left.
fn prune(dir: &Path) {
    use std::io::Read;
    use std::os::unix::ffi::OsStrExt;
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let file = entry.path();
        if file.extension().is_none_or(|e| e != "idx") {
            continue;
        }
        // the head: magic, version, tag, path length, then the path (at most PATH_MAX bytes)
        let mut head = Vec::with_capacity(16 + 4096);
        let Ok(f) = std::fs::File::open(&file) else { continue };
        if f.take(16 + 4096).read_to_end(&mut head).is_err() {
            continue;
        }
        let Some((magic, rest)) = head.split_at_checked(4) else { continue };
        let Some(len) = rest.get(8..12).and_then(|b| b.try_into().ok()).map(u32::from_le_bytes) else { continue };
        let Some(path) = rest.get(12..12 + len as usize) else { continue };
        let trajectory = Path::new(std::ffi::OsStr::from_bytes(path));
        // only a trajectory known to be gone: not one that cannot be looked at now
        if magic == MAGIC && trajectory.is_absolute() && matches!(trajectory.try_exists(), Ok(false)) {
            let _ = std::fs::remove_file(&file);
        }
    }
}

fn encode(key: &FileKey, tag: u32, index: &FrameIndex) -> Vec<u8> {
    let mut b = Vec::with_capacity(80 + key.path.len() + 8 * index.offsets.len());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&tag.to_le_bytes());
    b.extend_from_slice(&(key.path.len() as u32).to_le_bytes());
    b.extend_from_slice(&key.path);
    let (count, end) = (index.offsets.len() as u64, index.end);
    for v in [key.size, key.mtime_ns, key.ctime_ns, key.inode, index.atoms, count, end, index.skipped] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for o in &index.offsets {
        b.extend_from_slice(&o.to_le_bytes());
    }
    let sum = fnv1a(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

fn decode(bytes: &[u8], key: &FileKey, tag: u32) -> Option<FrameIndex> {
    let (body, sum) = bytes.split_at_checked(bytes.len().checked_sub(8)?)?;
    if fnv1a(body) != u64::from_le_bytes(sum.try_into().ok()?) {
        return None;
    }
    let mut r = super::binary::Bytes::new(body, super::binary::Endian::Little);
    let u32_of = |r: &mut super::binary::Bytes| r.i32().map(|v| v as u32);
    if r.take(4)? != MAGIC || u32_of(&mut r)? != VERSION || u32_of(&mut r)? != tag {
        return None;
    }
    let path_len = u32_of(&mut r)? as usize;
    if r.take(path_len)? != key.path.as_slice() {
        return None;
    }
    let (size, mtime, ctime, inode) = (r.u64()?, r.u64()?, r.u64()?, r.u64()?);
    let (atoms, count, end, skipped) = (r.u64()?, r.u64()?, r.u64()?, r.u64()?);
    if (size, mtime, ctime, inode) != (key.size, key.mtime_ns, key.ctime_ns, key.inode) || end > size {
        return None;
    }
    let rest = body.len().checked_sub(r.pos())?;
    if count.checked_mul(8)? != rest as u64 {
        return None;
    }
    let mut offsets = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let o = r.u64()?;
        if offsets.last().is_some_and(|&p| o <= p) || o >= end {
            return None;
        }
        offsets.push(o);
    }
    Some(FrameIndex { atoms, offsets, end, skipped })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> FileKey {
        FileKey { path: b"/data/run.xtc".to_vec(), size: 1000, mtime_ns: 42, ctime_ns: 43, inode: 7 }
    }

    #[test]
    fn writing_an_index_removes_those_of_trajectories_deleted() {
        let dir = tempfile::Builder::new().prefix("atomcast-index-cache-").tempdir().unwrap();
        let cache = IndexCache::in_dir(&dir.path().join("cache")).pruning_every(std::time::Duration::ZERO);
        let index = FrameIndex { atoms: 1, offsets: vec![0], end: 8, skipped: 0 };
        let (kept, gone) = (dir.path().join("kept.xtc"), dir.path().join("gone.xtc"));
        std::fs::write(&kept, [0u8; 8]).unwrap();
        std::fs::write(&gone, [0u8; 8]).unwrap();
        cache.store(&gone, 1, &index);
        cache.store(&kept, 1, &index);
        let entries = || {
            let listing = std::fs::read_dir(cache.dir().unwrap()).unwrap();
            listing.filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "idx")).count()
        };
        assert_eq!(entries(), 2);
        // a file that is not an entry is left alone
        std::fs::write(cache.dir().unwrap().join("notes.idx"), b"not an index").unwrap();
        std::fs::remove_file(&gone).unwrap();
        cache.store(&kept, 1, &index);
        assert_eq!(entries(), 2, "the deleted trajectory's entry went, the other file stayed");
        assert_eq!(cache.load(&kept, 1, 8), Some(index.clone()));
        // at most once a day by default: an entry whose trajectory goes stays until then
        let daily = IndexCache::in_dir(cache.dir().unwrap());
        std::fs::write(&gone, [0u8; 8]).unwrap();
        daily.store(&gone, 1, &index);
        std::fs::remove_file(&gone).unwrap();
        daily.store(&kept, 1, &index);
        assert_eq!(entries(), 3, "pruned a moment ago: not again");
    }

    #[test]
    fn round_trip_and_rejections() {
        let index = FrameIndex { atoms: 10, offsets: vec![0, 100, 250], end: 400, skipped: 3 };
        let bytes = encode(&key(), 1, &index);
        assert_eq!(decode(&bytes, &key(), 1), Some(index.clone()));
        // Another format, another file version, a flipped bit, a truncation: all ignored.
        assert_eq!(decode(&bytes, &key(), 2), None);
        assert_eq!(decode(&bytes, &FileKey { size: 1001, ..key() }, 1), None);
        assert_eq!(decode(&bytes, &FileKey { mtime_ns: 43, ..key() }, 1), None);
        assert_eq!(decode(&bytes, &FileKey { ctime_ns: 44, ..key() }, 1), None);
        assert_eq!(decode(&bytes, &FileKey { inode: 8, ..key() }, 1), None);
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            assert_eq!(decode(&bad, &key(), 1), None, "flipped byte {i}");
            assert_eq!(decode(&bytes[..i], &key(), 1), None, "cut at {i}");
        }
        // Offsets out of order or past the end are refused even with a valid checksum.
        let bad = FrameIndex { atoms: 10, offsets: vec![0, 250, 100], end: 400, skipped: 0 };
        assert_eq!(decode(&encode(&key(), 1, &bad), &key(), 1), None);
        let bad = FrameIndex { atoms: 10, offsets: vec![0, 500], end: 400, skipped: 0 };
        assert_eq!(decode(&encode(&key(), 1, &bad), &key(), 1), None);
        let bad = FrameIndex { atoms: 10, offsets: vec![0, 500], end: 1200, skipped: 0 };
        assert_eq!(decode(&encode(&key(), 1, &bad), &key(), 1), None);
    }
}
