//! `.npz` archives (a zip of `.npy` members, stored uncompressed like `np.savez`), written byte-for-byte reproducibly and read back with checks.

use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipArchive, ZipWriter};

use super::npy::{self, Dtype};
use crate::EnvError;

/// Writes named arrays; every member gets the same fixed timestamp, so equal data gives equal bytes.
pub struct NpzWriter<W: Write + Seek> {
    zip: ZipWriter<W>,
    path: PathBuf,
}

impl<W: Write + Seek> NpzWriter<W> {
    /// `path` is only used in error messages.
    pub fn new(inner: W, path: &Path) -> Self {
        NpzWriter { zip: ZipWriter::new(inner), path: path.into() }
    }

    fn err(&self, e: impl std::fmt::Display) -> EnvError {
        EnvError::Write { path: self.path.clone(), source: std::io::Error::other(e.to_string()) }
    }

    fn member(&mut self, name: &str, dtype: Dtype, shape: &[usize], data: &[u8]) -> Result<(), EnvError> {
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Stored)
            .last_modified_time(DateTime::default())
            .large_file(data.len() >= u32::MAX as usize / 2);
        self.zip.start_file(format!("{name}.npy"), options).map_err(|e| self.err(e))?;
        let header = npy::header(dtype, shape);
        self.zip.write_all(&header).map_err(|e| self.err(e))?;
        self.zip.write_all(data).map_err(|e| self.err(e))
    }

    /// Adds a float32 array of `shape` (row-major).
    pub fn add_f32(&mut self, name: &str, shape: &[usize], data: &[f32]) -> Result<(), EnvError> {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.member(name, Dtype::F32, shape, &bytes)
    }

    /// Adds a float64 array of `shape` (row-major).
    pub fn add_f64(&mut self, name: &str, shape: &[usize], data: &[f64]) -> Result<(), EnvError> {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.member(name, Dtype::F64, shape, &bytes)
    }

    /// Adds a boolean vector.
    pub fn add_bool(&mut self, name: &str, data: &[bool]) -> Result<(), EnvError> {
        let bytes: Vec<u8> = data.iter().map(|&b| u8::from(b)).collect();
        self.member(name, Dtype::Bool, &[data.len()], &bytes)
    }

    /// Adds a 0-d string array (`str(npz[name])` in numpy gives the text back).
    pub fn add_str(&mut self, name: &str, text: &str) -> Result<(), EnvError> {
        let chars: Vec<char> = text.chars().collect();
        let bytes: Vec<u8> = chars.iter().flat_map(|&c| (c as u32).to_le_bytes()).collect();
        self.member(name, Dtype::Unicode(chars.len().max(1)), &[], if bytes.is_empty() { &[0; 4] } else { &bytes })
    }

    /// Writes the central directory and returns the inner writer.
    pub fn finish(self) -> Result<W, EnvError> {
        let path = self.path.clone();
        self.zip.finish().map_err(|e| EnvError::Write { path, source: std::io::Error::other(e.to_string()) })
    }
}

/// Reads named arrays from an `.npz` file, checking dtype and size of each.
pub struct NpzReader<R: Read + Seek> {
    archive: ZipArchive<R>,
    path: PathBuf,
}

impl NpzReader<std::fs::File> {
    /// Opens `path`; a file that is not a zip archive is an error naming it.
    pub fn open(path: &Path) -> Result<Self, EnvError> {
        let file = std::fs::File::open(path).map_err(|source| EnvError::Read { path: path.into(), source })?;
        let archive = ZipArchive::new(file).map_err(|e| EnvError::malformed(path, format!("not an .npz archive ({e})")))?;
        Ok(NpzReader { archive, path: path.into() })
    }
}

impl<R: Read + Seek> NpzReader<R> {
    /// Member names without the `.npy` suffix.
    pub fn names(&self) -> Vec<String> {
        self.archive.file_names().filter_map(|n| n.ok()).map(|n| n.trim_end_matches(".npy").to_string()).collect()
    }

    fn raw(&mut self, name: &str, want: fn(Dtype) -> bool) -> Result<(npy::Header, Vec<u8>), EnvError> {
        let path = self.path.clone();
        let bad = |m: String| EnvError::malformed(&path, format!("array '{name}': {m}"));
        let mut member =
            self.archive.by_name(&format!("{name}.npy")).map_err(|_| EnvError::malformed(&path, format!("no array '{name}'")))?;
        let mut bytes = Vec::with_capacity(member.size() as usize);
        member.read_to_end(&mut bytes).map_err(|e| bad(format!("unreadable ({e})")))?;
        let header = npy::parse_header(&bytes).map_err(bad)?;
        if !want(header.dtype) {
            return Err(bad(format!("unexpected dtype {:?}", header.dtype)));
        }
        let elements: usize = header.shape.iter().product();
        if bytes.len() - header.data_offset != elements * header.dtype.size() {
            return Err(bad(format!(
                "holds {} data bytes, its shape {:?} needs {}",
                bytes.len() - header.data_offset,
                header.shape,
                elements * header.dtype.size()
            )));
        }
        bytes.drain(..header.data_offset);
        Ok((header, bytes))
    }

    /// A float32 array: its shape and row-major values.
    pub fn f32(&mut self, name: &str) -> Result<(Vec<usize>, Vec<f32>), EnvError> {
        let (h, bytes) = self.raw(name, |d| d == Dtype::F32)?;
        Ok((h.shape, bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()))
    }

    /// A float64 array: its shape and row-major values.
    pub fn f64(&mut self, name: &str) -> Result<(Vec<usize>, Vec<f64>), EnvError> {
        let (h, bytes) = self.raw(name, |d| d == Dtype::F64)?;
        Ok((h.shape, bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect()))
    }

    /// A boolean vector.
    pub fn bools(&mut self, name: &str) -> Result<Vec<bool>, EnvError> {
        let (h, bytes) = self.raw(name, |d| d == Dtype::Bool)?;
        if h.shape.len() != 1 {
            return Err(EnvError::malformed(&self.path, format!("array '{name}' must be 1-D, has shape {:?}", h.shape)));
        }
        Ok(bytes.into_iter().map(|b| b != 0).collect())
    }

    /// A 0-d string array.
    pub fn string(&mut self, name: &str) -> Result<String, EnvError> {
        let (h, bytes) = self.raw(name, |d| matches!(d, Dtype::Unicode(_)))?;
        if !h.shape.is_empty() {
            return Err(EnvError::malformed(&self.path, format!("array '{name}' must be a 0-d string")));
        }
        bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .take_while(|&u| u != 0)
            .map(|u| char::from_u32(u).ok_or_else(|| EnvError::malformed(&self.path, format!("array '{name}' is not valid text"))))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn arrays_round_trip_in_memory() {
        let mut w = NpzWriter::new(Cursor::new(Vec::new()), Path::new("mem"));
        w.add_f32("x", &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, -6.5]).unwrap();
        w.add_bool("b", &[true, false, true]).unwrap();
        w.add_str("meta", "{\"σ\": 1}").unwrap();
        let bytes = w.finish().unwrap().into_inner();
        let mut r = NpzReader { archive: ZipArchive::new(Cursor::new(bytes)).unwrap(), path: "mem".into() };
        assert_eq!(r.f32("x").unwrap(), (vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5]));
        assert_eq!(r.bools("b").unwrap(), vec![true, false, true]);
        assert_eq!(r.string("meta").unwrap(), "{\"σ\": 1}");
        assert!(r.f32("b").is_err(), "dtype is checked");
        assert!(r.f32("missing").is_err());
    }
}
