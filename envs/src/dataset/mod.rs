//! Offline datasets (the `.npz` format, collecting them from a world's expert under a noise model, presets) and SISL's online buffer of the best trajectories.

pub mod format;
pub mod generate;
pub mod npy;
pub mod npz;
pub mod online;
pub mod online_start;
pub mod presets;

pub use format::OfflineDataset;
pub use generate::{CollectionStats, GenerateOptions, generate};
pub use online::{OFFLINE_ORIGIN, OnlineBuffer, OnlineError, OnlineTrajectory, load_online_buffers, save_online_buffers};
pub use online_start::offline_start;
pub use presets::{DatasetConfig, DatasetPreset};
