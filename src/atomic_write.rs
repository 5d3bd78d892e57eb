//! Replacing a file so that a crash at any instant leaves either the old or the new
//! contents, never a torn file: write a temporary file in the same directory, fsync it,
//! rename it over the target, fsync the directory (the rename is only durable once the
//! directory entry is on disk). The saved controller and the service state use it.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The temporary file `replace` writes before renaming: `path` with `.tmp` appended, in the
/// same directory (a rename is only atomic within one file system).
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Atomically and durably replaces `path` with `bytes` (see the module doc).
pub fn replace(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temp_path(path);
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // Directories can be opened read-only and fsynced on Unix; elsewhere this is a no-op.
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replace_writes_the_new_contents_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("lbmpc-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.json");
        replace(&path, b"old").unwrap();
        // A stale temporary file from a crash is overwritten, not appended to.
        fs::write(temp_path(&path), b"torn garbage that is longer").unwrap();
        replace(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert!(!temp_path(&path).exists());
        assert_eq!(
            temp_path(Path::new("a/b.json")),
            PathBuf::from("a/b.json.tmp")
        );
        // A file in a missing directory is an error, not a panic.
        assert!(replace(&dir.join("missing/state.json"), b"x").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
