//! # berteam-io
//!
//! Files that survive crashes, shared by every crate that writes state: results written to a
//! temporary file in the same folder, then renamed over the target, so a crash never leaves a
//! half-written file; an exclusive lock per run folder; and [`frame`], the self-checking
//! container of every checkpoint (the selector's, each experiment's).

use std::fs;
use std::io::{Error, ErrorKind, Write};
use std::path::Path;

fn annotate<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(Error) -> Error + 'a {
    move |e| Error::new(e.kind(), format!("cannot {what} {}: {e}", path.display()))
}

/// The largest file [`read_file`] reads (16 GiB: far above any checkpoint this project
/// writes, below what would exhaust a machine's memory).
pub const MAX_FILE_BYTES: u64 = 16 << 30;

/// Reads a whole regular file. Anything else (a folder, a FIFO, a device such as
/// `/dev/zero`, a file larger than [`MAX_FILE_BYTES`]) is refused with the path named
/// instead of blocking or filling memory; symbolic links are followed.
pub fn read_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = fs::metadata(path).map_err(annotate("read", path))?;
    if !meta.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("{} is not a regular file", path.display()),
        ));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!(
                "{} has {} bytes, more than the {MAX_FILE_BYTES} this program reads",
                path.display(),
                meta.len()
            ),
        ));
    }
    fs::read(path).map_err(annotate("read", path))
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_file(path)?).map_err(|_| {
        Error::new(
            ErrorKind::InvalidData,
            format!("{} is not UTF-8 text", path.display()),
        )
    })
}

/// Creates `dir` and its parents; an existing file in its place is named as such.
fn create_folder(dir: &Path) -> std::io::Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::new(
            ErrorKind::AlreadyExists,
            format!("{} exists and is not a folder", dir.display()),
        ));
    }
    fs::create_dir_all(dir).map_err(annotate("create folder", dir))
}

/// Where [`write_atomic`] puts `path`'s new content: `path` itself when it is absent or a
/// regular file, the file a symbolic link points to (so the link stays a link); anything
/// else (a folder, a device such as `/dev/full`, a pipe, a dangling link) is refused, since
/// the rename would replace it by a plain file.
fn write_target(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let refuse = |what: &str| {
        Err(Error::new(
            ErrorKind::InvalidInput,
            format!("{} {what}: choose another output path", path.display()),
        ))
    };
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(path.to_path_buf()),
        Err(e) => Err(annotate("inspect", path)(e)),
        Ok(meta) if meta.is_file() => Ok(path.to_path_buf()),
        Ok(meta) if meta.file_type().is_symlink() => match fs::canonicalize(path) {
            Ok(target) if target.is_file() => Ok(target),
            Ok(_) => refuse("is a link to something that is not a regular file"),
            Err(e) if e.kind() == ErrorKind::NotFound => {
                refuse("is a link to a file that does not exist")
            }
            Err(e) => Err(annotate("resolve the link", path)(e)),
        },
        Ok(meta) if meta.is_dir() => refuse("is a folder"),
        Ok(_) => refuse("is not a regular file (a device, a pipe or a socket)"),
    }
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, synced, then renamed
/// over the target), creating parent folders; through a symbolic link, to the file it points
/// to. A target that is not a regular file is refused. The error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    replace_with(path, |tmp| fs::File::create(tmp)?.write_all(bytes))
}

/// [`write_atomic`] for a writer that needs a path (a plot library's): `write` creates the
/// file at the temporary path it is given, which ends in `path`'s own file name (so its
/// extension, which such writers read, is the same); it is then synced and renamed over
/// `path`.
pub fn replace_with(
    path: &Path,
    write: impl FnOnce(&Path) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if path.file_name().is_none() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("{} is not a file path", path.display()),
        ));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_folder(dir)?;
    }
    let target = write_target(path)?;
    let name = target.file_name().expect("a resolved file path has a name");
    let tmp = target.with_file_name(format!(
        ".tmp{}-{}",
        std::process::id(),
        name.to_string_lossy()
    ));
    // Name the file written, and the link too where it was one.
    let shown = if target == path {
        path.to_path_buf()
    } else {
        std::path::PathBuf::from(format!(
            "{} (linked from {})",
            target.display(),
            path.display()
        ))
    };
    let written = write(&tmp)
        .and_then(|_| fs::File::open(&tmp)?.sync_all())
        .map_err(annotate("write", &shown))
        .and_then(|_| fs::rename(&tmp, &target).map_err(annotate("replace", &shown)));
    if written.is_err() {
        // A full disk or a read-only folder: the previous file stays as it was.
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// Holds an exclusive lock on an output folder (the file `.lock` in it) for as long as the
/// returned file lives; the operating system releases it when the process ends, even by
/// `kill -9`. A second run given the same folder is refused with an error naming it.
pub fn lock_folder(dir: &Path) -> std::io::Result<fs::File> {
    create_folder(dir)?;
    let path = dir.join(".lock");
    let file = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(annotate("open", &path))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(fs::TryLockError::WouldBlock) => Err(Error::new(
            ErrorKind::WouldBlock,
            format!(
                "another berteam run is using {} (wait for it, or choose another --out)",
                dir.display()
            ),
        )),
        Err(fs::TryLockError::Error(e)) => Err(annotate("lock", &path)(e)),
    }
}

/// FNV-1a of `bytes`: the checksum of [`frame`] (and a cheap digest of any state).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A self-checking container for checkpoints: `magic` (8 bytes), the number of sections,
/// each section length-prefixed, then an FNV-1a checksum of everything before it.
pub fn frame(magic: &[u8; 8], sections: &[&[u8]]) -> Vec<u8> {
    let total: usize = sections.iter().map(|s| s.len() + 8).sum();
    let mut out = Vec::with_capacity(total + 24);
    out.extend_from_slice(magic);
    out.extend_from_slice(&(sections.len() as u64).to_le_bytes());
    for s in sections {
        out.extend_from_slice(&(s.len() as u64).to_le_bytes());
        out.extend_from_slice(s);
    }
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// The sections of a [`frame`], or why the bytes are not one: another format version of the
/// same kind (the magic's last byte; named), another magic, a bad checksum (truncated or
/// corrupted), inconsistent lengths.
pub fn unframe<'a>(magic: &[u8; 8], bytes: &'a [u8]) -> Result<Vec<&'a [u8]>, String> {
    if let Some(head) = bytes
        .get(..8)
        .filter(|h| h[..7] == magic[..7] && h[7] != magic[7])
    {
        let by = if head[7] < magic[7] {
            "an older"
        } else {
            "a newer"
        };
        return Err(format!(
            "format version {}, written by {by} berteam; this version reads format {} \
             only (run it again, or read it with the berteam that wrote it)",
            head[7], magic[7]
        ));
    }
    if bytes.len() < 24 || &bytes[..8] != magic {
        return Err(format!(
            "not a {} file (bad magic number)",
            String::from_utf8_lossy(&magic[..7])
        ));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err("checksum mismatch: the file is truncated or corrupted".into());
    }
    let read_u64 = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?))
    };
    let count = read_u64(8).ok_or("truncated")? as usize;
    let mut at = 16;
    let mut out = Vec::new();
    for i in 0..count {
        let len = read_u64(at).ok_or_else(|| format!("truncated at section {i}"))? as usize;
        let end = (at + 8)
            .checked_add(len)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| format!("section {i} runs past the end"))?;
        out.push(&body[at + 8..end]);
        at = end;
    }
    if at != body.len() {
        return Err("trailing bytes after the last section".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_are_read() {
        let dir = std::env::temp_dir().join(format!("berteam-io-read-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a.json");
        fs::write(&file, b"{}").unwrap();
        assert_eq!(read_file(&file).unwrap(), b"{}");
        assert_eq!(read_text(&file).unwrap(), "{}");
        let err = read_file(&dir).unwrap_err().to_string();
        assert!(err.contains("is not a regular file"), "{err}");
        if Path::new("/dev/zero").exists() {
            assert!(read_file(Path::new("/dev/zero")).is_err());
        }
        fs::write(&file, [0xff, 0xfe]).unwrap();
        assert!(read_text(&file)
            .unwrap_err()
            .to_string()
            .contains("not UTF-8"));
        assert!(read_file(&dir.join("missing"))
            .unwrap_err()
            .to_string()
            .contains("missing"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_locked_folder_refuses_a_second_lock_until_released() {
        let dir = std::env::temp_dir().join(format!("berteam-lock-{}", std::process::id()));
        let first = lock_folder(&dir).unwrap();
        let err = lock_folder(&dir).unwrap_err().to_string();
        assert!(err.contains("another berteam run"), "{err}");
        drop(first);
        assert!(lock_folder(&dir).is_ok());
    }

    #[test]
    fn frames_round_trip_and_refuse_damage() {
        let magic = b"TESTFRM\x01";
        let bytes = frame(magic, &[b"ab", b"", b"cde"]);
        let back = unframe(magic, &bytes).unwrap();
        let mut other = bytes.clone();
        other[7] = 0;
        let e = unframe(magic, &other).unwrap_err();
        assert!(e.contains("format version 0") && e.contains("older"), "{e}");
        assert_eq!(back, vec![&b"ab"[..], &b""[..], &b"cde"[..]]);
        assert!(unframe(b"OTHERFM\x01", &bytes).is_err());
        for cut in [0, 10, bytes.len() - 1] {
            assert!(unframe(magic, &bytes[..cut]).is_err());
        }
        for i in 0..bytes.len() {
            let mut flipped = bytes.clone();
            flipped[i] ^= 0x10;
            assert!(unframe(magic, &flipped).is_err(), "flip at {i} accepted");
        }
    }

    #[test]
    fn writes_replace_whole_files() {
        let dir = std::env::temp_dir().join(format!("arena-io-{}", std::process::id()));
        let path = dir.join("sub/out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert!(write_atomic(Path::new("/"), b"x").is_err());
    }

    #[cfg(unix)]
    #[test]
    fn writes_go_through_links_and_never_replace_what_is_not_a_file() {
        let dir = std::env::temp_dir().join(format!("berteam-io-kinds-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("real.txt");
        let link = dir.join("link.txt");
        fs::write(&file, b"old").unwrap();
        let _ = fs::remove_file(&link);
        std::os::unix::fs::symlink(&file, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&file).unwrap(), b"new");

        let dangling = dir.join("dangling.txt");
        let _ = fs::remove_file(&dangling);
        std::os::unix::fs::symlink(dir.join("missing"), &dangling).unwrap();
        let err = write_atomic(&dangling, b"x").unwrap_err().to_string();
        assert!(err.contains("does not exist"), "{err}");

        let err = write_atomic(&dir, b"x").unwrap_err().to_string();
        assert!(err.contains("is a folder"), "{err}");

        let fifo = dir.join("pipe");
        let _ = fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let err = write_atomic(&fifo, b"x").unwrap_err().to_string();
            assert!(err.contains("not a regular file"), "{err}");
            assert!(
                !fs::symlink_metadata(&fifo).unwrap().is_file(),
                "the pipe stays"
            );
        }

        let err = write_atomic(&file.join("below"), b"x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("exists and is not a folder"), "{err}");
        assert!(
            fs::read_dir(&dir).unwrap().all(|e| !e
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains(".tmp")),
            "no temporary file is left"
        );
    }
}
