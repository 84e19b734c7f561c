//! Offline datasets: the `.npz` format, collecting them from a world's expert under a noise model, and presets.

pub mod format;
pub mod generate;
pub mod npy;
pub mod npz;
pub mod presets;

pub use format::OfflineDataset;
pub use generate::{CollectionStats, GenerateOptions, generate};
pub use presets::{DatasetConfig, DatasetPreset};
