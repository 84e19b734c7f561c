//! Module weights to and from bytes (burn's burnpack records): the form they are checkpointed in and broadcast as.

use burn::module::Module;
use burn::tensor::Bytes;

use burn::store::{ModuleRecord, RecordError};

use crate::NetsError;

/// The weights of `module` as bytes.
pub fn to_bytes<M: Module>(module: &M) -> Vec<u8> {
    module.clone().into_record().into_bytes().expect("a module record always serialises").to_vec()
}

/// Loads weights into `module`, which must have the same architecture and sizes: a record of
/// another layout is an error naming what differs, never a panic or a partial load.
pub fn load_bytes<M: Module>(module: M, bytes: &[u8]) -> Result<M, NetsError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(|e| NetsError::Unreadable(e.to_string()))?;
    module.try_load_record(record).map_err(|e| match e {
        RecordError::Validation(m) => NetsError::Layout(m),
        RecordError::Io(m) => NetsError::Unreadable(m),
    })
}
