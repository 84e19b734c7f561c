//! The `.npy` array format (version 1.0): headers written and parsed for the few dtypes datasets use.

/// Element types the datasets store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    /// `<f4`
    F32,
    /// `<f8`
    F64,
    /// `|b1`
    Bool,
    /// `<U{n}`: a fixed-width UTF-32 string of `n` characters.
    Unicode(usize),
}

impl Dtype {
    fn descr(self) -> String {
        match self {
            Dtype::F32 => "<f4".into(),
            Dtype::F64 => "<f8".into(),
            Dtype::Bool => "|b1".into(),
            Dtype::Unicode(n) => format!("<U{n}"),
        }
    }

    fn parse(descr: &str) -> Option<Self> {
        match descr {
            "<f4" => Some(Dtype::F32),
            "<f8" => Some(Dtype::F64),
            "|b1" => Some(Dtype::Bool),
            _ => descr.strip_prefix("<U").and_then(|n| n.parse().ok()).map(Dtype::Unicode),
        }
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 => 8,
            Dtype::Bool => 1,
            Dtype::Unicode(n) => 4 * n,
        }
    }
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// The full header (magic, version, length, dict) for a C-ordered array, padded to 64 bytes as numpy does.
pub fn header(dtype: Dtype, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [] => String::new(),
        [n] => format!("{n},"),
        _ => shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "),
    };
    let mut dict = format!("{{'descr': '{}', 'fortran_order': False, 'shape': ({dims}), }}", dtype.descr());
    let unpadded = MAGIC.len() + 4 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = Vec::with_capacity(MAGIC.len() + 4 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// A parsed header: dtype, shape and where the data starts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub data_offset: usize,
}

/// Parses the header of an `.npy` file held in `bytes` (versions 1.0 and 2.0, C order only).
pub fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an .npy array".into());
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let dict = bytes.get(start..start + len).ok_or("truncated .npy header")?;
    let dict = std::str::from_utf8(dict).map_err(|_| "header is not text")?;
    let field = |key: &str| -> Result<&str, String> {
        let at = dict.find(&format!("'{key}':")).ok_or(format!("header has no '{key}'"))?;
        Ok(dict[at + key.len() + 3..].trim_start())
    };
    let descr = field("descr")?;
    let descr = descr.strip_prefix('\'').and_then(|d| d.split('\'').next()).ok_or("malformed 'descr'")?;
    let dtype = Dtype::parse(descr).ok_or(format!("unsupported dtype '{descr}'"))?;
    if field("fortran_order")?.starts_with("True") {
        return Err("Fortran-ordered arrays are not supported".into());
    }
    let shape = field("shape")?;
    let shape = shape.strip_prefix('(').and_then(|s| s.split(')').next()).ok_or("malformed 'shape'")?;
    let shape = shape
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| format!("malformed shape entry '{s}'")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Header { dtype, shape, data_offset: start + len })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trips_and_is_aligned() {
        for (dtype, shape) in [(Dtype::F32, vec![500_000, 4]), (Dtype::Bool, vec![7]), (Dtype::Unicode(12), vec![])] {
            let h = header(dtype, &shape);
            assert_eq!(h.len() % 64, 0);
            let parsed = parse_header(&h).unwrap();
            assert_eq!(parsed, Header { dtype, shape, data_offset: h.len() });
        }
    }

    #[test]
    fn numpy_written_header_parses() {
        // What numpy 1.26 writes for np.zeros((3, 2), np.float32).
        let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 2), }";
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        let padded = format!("{dict}{}\n", " ".repeat(118 - dict.len() - 1));
        bytes.extend_from_slice(&(padded.len() as u16).to_le_bytes());
        bytes.extend_from_slice(padded.as_bytes());
        assert_eq!(parse_header(&bytes).unwrap().shape, vec![3, 2]);
        assert!(parse_header(b"PK\x03\x04junkjunk").is_err());
    }
}
