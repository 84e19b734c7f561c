//! Offline datasets (the `.npz` format, collecting them from a world's expert under a noise model, presets), the offline episodes SISL's online buffer `B_on` starts from, and a run's recorded evaluation episodes.

pub mod format;
pub mod generate;
pub mod npy;
pub mod npz;
pub mod online_start;
pub mod presets;
pub mod recorded;

pub use format::OfflineDataset;
pub use generate::{CollectionStats, GenerateOptions, generate};
pub use online_start::offline_start;
pub use presets::{DatasetConfig, DatasetPreset};
pub use recorded::{EpisodeInfo, RecordedEpisodes};
