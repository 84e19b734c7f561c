//! Output files that appear whole or not at all: written unnamed (Linux `O_TMPFILE`) and linked into place on commit.

use std::fs::File;
use std::path::{Path, PathBuf};

/// A file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// A file being written to `dest`. Until [`AtomicFile::commit`] nothing is visible at `dest`;
/// if the process dies first — even by SIGKILL — no file is left behind on Linux, where the data
/// lives in an unnamed inode. Elsewhere a hidden temporary file is removed on drop.
pub struct AtomicFile {
    file: File,
    dest: PathBuf,
    tmp: PathBuf,
    named: bool,
}

fn write_err(path: &Path, source: std::io::Error) -> WriteError {
    WriteError { path: path.into(), source }
}

impl AtomicFile {
    /// Prepares to write `dest`; fails at once if its directory is missing or not writable, or `dest` is a directory.
    pub fn create(dest: &Path) -> Result<Self, WriteError> {
        if dest.is_dir() {
            return Err(write_err(dest, std::io::Error::other("it is a directory")));
        }
        let name = dest.file_name().ok_or_else(|| write_err(dest, std::io::Error::other("no file name")))?;
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(write_err(dest, std::io::Error::other(format!("directory {} does not exist", dir.display()))));
        }
        let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
        let (file, named) = open_unnamed(&dir)
            .map(|f| (f, false))
            .or_else(|_| File::options().read(true).write(true).create_new(true).open(&tmp).map(|f| (f, true)))
            .map_err(|e| write_err(dest, e))?;
        Ok(AtomicFile { file, dest: dest.into(), tmp, named })
    }

    /// The file to write into (readable and seekable too).
    pub fn file(&mut self) -> &mut File {
        &mut self.file
    }

    /// Flushes the data to disk and makes the file appear at its destination, replacing any old one.
    pub fn commit(mut self) -> Result<(), WriteError> {
        self.file.sync_all().map_err(|e| write_err(&self.dest, e))?;
        if !self.named {
            link_unnamed(&self.file, &self.tmp).map_err(|e| write_err(&self.dest, e))?;
            self.named = true;
        }
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| write_err(&self.dest, e))?;
        self.named = false;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.named {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(target_os = "linux")]
fn open_unnamed(dir: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    File::options().read(true).write(true).custom_flags(libc::O_TMPFILE).mode(0o644).open(dir)
}

#[cfg(target_os = "linux")]
fn link_unnamed(file: &File, to: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::io::AsRawFd;
    let from = CString::new(format!("/proc/self/fd/{}", file.as_raw_fd())).map_err(std::io::Error::other)?;
    let to = CString::new(to.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
    let rc = unsafe { libc::linkat(libc::AT_FDCWD, from.as_ptr(), libc::AT_FDCWD, to.as_ptr(), libc::AT_SYMLINK_FOLLOW) };
    if rc == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
}

#[cfg(not(target_os = "linux"))]
fn open_unnamed(_dir: &Path) -> std::io::Result<File> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

#[cfg(not(target_os = "linux"))]
fn link_unnamed(_file: &File, _to: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

/// Writes `bytes` to `path` atomically: readers see the old file or the whole new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = AtomicFile::create(path).map_err(std::io::Error::other)?;
    f.file().write_all(bytes)?;
    f.commit().map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn nothing_appears_until_commit_and_drop_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.bin");
        let mut f = AtomicFile::create(&dest).unwrap();
        f.file().write_all(b"hello").unwrap();
        assert!(!dest.exists());
        drop(f);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "an uncommitted file leaves nothing");
        let mut f = AtomicFile::create(&dest).unwrap();
        f.file().write_all(b"hello").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"hello");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn unwritable_destinations_fail_early() {
        let dir = tempfile::tempdir().unwrap();
        assert!(AtomicFile::create(&dir.path().join("missing/out.bin")).is_err());
        assert!(AtomicFile::create(dir.path()).is_err());
    }
}
