//! Localization: the particle filter (`Predict`, `Weigh`, `Resample`, `Estimate`
//! stages). The algorithm files are plain functions; `plugin.rs` adapts them.

pub mod confidence;
pub mod config;
pub mod field_kernel;
pub mod field_update;
pub mod free_space;
pub mod kld;
pub mod motion_model;
pub mod particles;
pub mod plugin;
pub mod quality;
pub mod recovery;
mod refine;
pub mod report_model;
pub mod resample;
pub mod scan_match;
pub mod sensor_model;

pub use kld::KldConfig;
pub use motion_model::ActionModelConfig;
pub use particles::Particles;
pub use recovery::RecoveryConfig;
pub use resample::ResamplePolicy;
pub use scan_match::{Refinement, ScanMatchConfig};
pub use sensor_model::{SensorModel, SensorModelConfig};
