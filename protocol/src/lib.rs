//! The wire contract between roles: `#[repr(C)]` zero-copy messages, service names, protocol version and weight-blob framing over iceoryx2 (skills issue onward).
