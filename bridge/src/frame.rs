//! The bytes a bridge puts on zenoh: a magic, the protocol version, the postcard-encoded header of the iceoryx2 message and its payload unchanged; decoding untrusted bytes never panics.

use serde::Serialize;
use serde::de::DeserializeOwned;
use sisl_protocol::PROTOCOL_VERSION;

/// The first four bytes of every frame.
const MAGIC: [u8; 4] = *b"SISB";
/// Magic, protocol version (u32), header length (u32).
const PREFIX: usize = 12;

/// Why a frame from the network was dropped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("not a sisl bridge frame ({0} bytes)")]
    NotAFrame(usize),
    #[error("frame of protocol version {0} (this build speaks {PROTOCOL_VERSION})")]
    Protocol(u32),
    #[error("undecodable header: {0}")]
    Header(String),
    #[error("payload of {0} bytes is not a whole number of floats")]
    Floats(usize),
}

/// A frame of `header` and `payload`.
pub fn encode<H: Serialize>(header: &H, payload: &[u8]) -> Vec<u8> {
    let head = postcard::to_allocvec(header).expect("message headers always serialise");
    let mut out = Vec::with_capacity(PREFIX + head.len() + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.extend_from_slice(&(head.len() as u32).to_le_bytes());
    out.extend_from_slice(&head);
    out.extend_from_slice(payload);
    out
}

/// The header and payload of a frame.
pub fn decode<H: DeserializeOwned>(frame: &[u8]) -> Result<(H, &[u8]), FrameError> {
    if frame.len() < PREFIX || frame[..4] != MAGIC {
        return Err(FrameError::NotAFrame(frame.len()));
    }
    let word = |i: usize| u32::from_le_bytes(frame[i..i + 4].try_into().expect("four bytes"));
    let protocol = word(4);
    if protocol != PROTOCOL_VERSION {
        return Err(FrameError::Protocol(protocol));
    }
    let head_len = word(8) as usize;
    let Some(head) = frame.get(PREFIX..PREFIX.saturating_add(head_len)) else {
        return Err(FrameError::Header(format!("header of {head_len} bytes in a frame of {}", frame.len())));
    };
    let header = postcard::from_bytes(head).map_err(|e| FrameError::Header(e.to_string()))?;
    Ok((header, &frame[PREFIX + head_len..]))
}

/// Floats as little-endian bytes (a trajectory's payload).
pub fn float_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The floats of little-endian `bytes`.
pub fn floats(bytes: &[u8]) -> Result<Vec<f32>, FrameError> {
    if !bytes.len().is_multiple_of(4) {
        return Err(FrameError::Floats(bytes.len()));
    }
    Ok(bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("four bytes"))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sisl_protocol::{BlobHeader, TrajectoryHeader};

    #[test]
    fn a_trajectory_frame_round_trips() {
        let header = TrajectoryHeader { actor: 3, seq: 9, episode: 77, len: 12, ret: 0.5, state_dim: 4, ..Default::default() };
        let payload = [1.0f32, -2.5, f32::MAX, 0.0];
        let frame = encode(&header, &float_bytes(&payload));
        let (back, bytes): (TrajectoryHeader, _) = decode(&frame).unwrap();
        assert_eq!(back, header);
        assert_eq!(floats(bytes).unwrap(), payload);
    }

    #[test]
    fn garbage_truncation_and_other_versions_are_errors_not_panics() {
        let header = BlobHeader { protocol: PROTOCOL_VERSION, kind: 2, version: 5, len: 3, ..Default::default() };
        let frame = encode(&header, &[1, 2, 3]);
        assert!(matches!(decode::<BlobHeader>(&frame[..5]), Err(FrameError::NotAFrame(5))));
        assert!(matches!(decode::<BlobHeader>(b"hello, world, this is not a frame"), Err(FrameError::NotAFrame(_))));
        let mut other = frame.clone();
        other[4..8].copy_from_slice(&(PROTOCOL_VERSION + 1).to_le_bytes());
        assert_eq!(decode::<BlobHeader>(&other).unwrap_err(), FrameError::Protocol(PROTOCOL_VERSION + 1));
        let mut long = frame.clone();
        long[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(decode::<BlobHeader>(&long), Err(FrameError::Header(_))));
        // Every prefix of a valid frame decodes or errs; none panics.
        for n in 0..frame.len() {
            let _ = decode::<BlobHeader>(&frame[..n]);
        }
        assert_eq!(floats(&[0u8; 7]).unwrap_err(), FrameError::Floats(7));
        let (back, bytes): (BlobHeader, _) = decode(&frame).unwrap();
        assert_eq!((back, bytes), (header, &[1u8, 2, 3][..]));
    }
}
