//! Checkpoint files that hold several binary records: an 8-byte magic, a count, then length-prefixed frames, little-endian, written atomically; and the small readers their record formats share.

use std::path::Path;

use crate::atomic_file::write_atomic;

/// A record file that is missing, truncated, foreign or of another shape; the message names the
/// file where one is known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct FrameError(pub String);

impl From<&str> for FrameError {
    fn from(s: &str) -> Self {
        FrameError(s.to_string())
    }
}

impl From<FrameError> for String {
    fn from(e: FrameError) -> Self {
        e.0
    }
}

/// Writes `frames` to `path` (replaced atomically) behind `magic`.
pub fn write_frames(path: &Path, magic: &[u8; 8], frames: &[Vec<u8>]) -> std::io::Result<()> {
    let mut out = magic.to_vec();
    out.extend((frames.len() as u64).to_le_bytes());
    for f in frames {
        out.extend((f.len() as u64).to_le_bytes());
        out.extend(f);
    }
    write_atomic(path, &out)
}

/// Reads the `count` frames of a file written by [`write_frames`] with `magic`; a missing,
/// truncated or foreign file (not a `what` file), or another count, is an error naming the file.
pub fn read_frames(path: &Path, magic: &[u8; 8], what: &str, count: usize) -> Result<Vec<Vec<u8>>, FrameError> {
    let bytes = std::fs::read(path).map_err(|e| FrameError(format!("cannot read {}: {e}", path.display())))?;
    let bad = |why: FrameError| FrameError(format!("{}: {why}", path.display()));
    let mut r = Reader::new(&bytes);
    if r.take(8).map_err(&bad)? != magic {
        return Err(bad(FrameError(format!("not a {what} file"))));
    }
    let n = r.u64().map_err(&bad)? as usize;
    if n != count {
        return Err(bad(FrameError(format!("holds {n} buffers, this run has {count}"))));
    }
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let len = r.u64().map_err(&bad)? as usize;
        out.push(r.take(len).map_err(&bad)?.to_vec());
    }
    if !r.is_empty() {
        return Err(bad("trailing bytes after the last buffer".into()));
    }
    Ok(out)
}

/// Little-endian fields read off a byte slice, each failing with "truncated" past its end.
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes }
    }

    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    pub fn take(&mut self, n: usize) -> Result<&'a [u8], FrameError> {
        let (head, tail) = self.rest.split_at_checked(n).ok_or("truncated")?;
        self.rest = tail;
        Ok(head)
    }

    pub fn u64(&mut self) -> Result<u64, FrameError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }

    pub fn f64(&mut self) -> Result<f64, FrameError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }

    /// `n` f32 values.
    pub fn f32s(&mut self, n: usize) -> Result<Vec<f32>, FrameError> {
        let bytes = self.take(n.checked_mul(4).ok_or("truncated")?)?;
        Ok(bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
    }
}

/// Appends `values` as little-endian f32.
pub fn put_f32s(out: &mut Vec<u8>, values: &[f32]) {
    out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_come_back_and_damage_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.bin");
        write_frames(&path, b"TESTFRM1", &[vec![1, 2, 3], vec![]]).unwrap();
        assert_eq!(read_frames(&path, b"TESTFRM1", "test", 2).unwrap(), vec![vec![1, 2, 3], vec![]]);
        assert!(read_frames(&path, b"TESTFRM1", "test", 3).unwrap_err().0.contains("holds 2 buffers, this run has 3"));
        assert!(read_frames(&path, b"OTHERFR1", "other", 2).unwrap_err().0.contains("not a other file"));
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 12]).unwrap();
        assert!(read_frames(&path, b"TESTFRM1", "test", 2).unwrap_err().0.contains("truncated"));
        std::fs::write(&path, [&bytes[..], &[0]].concat()).unwrap();
        assert!(read_frames(&path, b"TESTFRM1", "test", 2).unwrap_err().0.contains("trailing bytes"));
        assert!(read_frames(&dir.path().join("none"), b"TESTFRM1", "test", 2).unwrap_err().0.contains("cannot read"));
    }

    #[test]
    fn fields_read_back_as_written() {
        let mut out = 7u64.to_le_bytes().to_vec();
        out.extend(2.5f64.to_le_bytes());
        put_f32s(&mut out, &[1.0, -0.5]);
        let mut r = Reader::new(&out);
        assert_eq!((r.u64().unwrap(), r.f64().unwrap(), r.f32s(2).unwrap()), (7, 2.5, vec![1.0, -0.5]));
        assert!(r.is_empty());
        assert_eq!(r.u64().unwrap_err().0, "truncated");
    }
}
