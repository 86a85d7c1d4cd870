//! Writing results safely: to a temporary file in the same folder, then renamed over the
//! target, so a crash never leaves a half-written file.

use std::fs;
use std::io::{Error, ErrorKind, Write};
use std::path::Path;

fn annotate<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(Error) -> Error + 'a {
    move |e| Error::new(e.kind(), format!("cannot {what} {}: {e}", path.display()))
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, synced, then renamed
/// over the target), creating parent folders. The error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(annotate("create folder", dir))?;
    }
    let name = path.file_name().ok_or_else(|| {
        Error::new(
            ErrorKind::InvalidInput,
            format!("{} is not a file path", path.display()),
        )
    })?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let mut f = fs::File::create(&tmp).map_err(annotate("write", &tmp))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(annotate("write", &tmp))?;
    fs::rename(&tmp, path).map_err(annotate("replace", path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replace_whole_files() {
        let dir = std::env::temp_dir().join(format!("arena-io-{}", std::process::id()));
        let path = dir.join("sub/out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert!(write_atomic(Path::new("/"), b"x").is_err());
    }
}
