//! The skill-trainer role: cuts a dataset into H_s-step windows, trains the SPiRL skill model with held-out evaluation, metrics and checkpoints, broadcasts versions over iceoryx2, and in SISL runs refines the skills on relabelled offline and online data.

pub mod broadcast;
pub mod checkpoint;
pub mod online;
pub mod refine;
pub mod refine_checkpoint;
pub mod relabel;
pub mod rollout;
pub mod run;
pub mod serve;
pub mod trainer;
pub mod windows;

pub use run::{SkillRunOptions, SkillRunSummary, train_skills};
pub use trainer::{SkillTrainer, StepMetrics};
pub use windows::Windows;
