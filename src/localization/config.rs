//! The particle filter's parameters (the `filter:` part of the stack configuration).

use bevy_ecs::prelude::Resource;
use serde::{Deserialize, Serialize};

use super::kld::KldConfig;
use super::motion_model::ActionModelConfig;
use super::recovery::RecoveryConfig;
use super::resample::ResamplePolicy;
use super::scan_match::Refinement;
use super::sensor_model::{LikelihoodKernel, SensorModelConfig};

/// The most particles a configuration may ask for (about 160 times what two cores
/// weigh at 10 Hz; some 400 MB of particles).
pub const MAX_PARTICLES: usize = 10_000_000;

/// The particle filter's parameters.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Number of particles, at most [`MAX_PARTICLES`]. Default 1000.
    pub particles: usize,
    /// Odometry action model noise (defaults cover real MBot odometry; `report` values
    /// are rot 0.01, trans 0.05).
    pub action_model: ActionModelConfig,
    /// Sensor model. Default: likelihood field.
    pub sensor_model: SensorModelConfig,
    /// How the sensor model's per-beam loop runs: `Simd` (default; eight particles at once
    /// for the likelihood field, eight rays at once for the report's casts) or `Scalar`,
    /// the reference kept for tests and the benchmark. Both give the same bits.
    pub likelihood_kernel: LikelihoodKernel,
    /// When to resample. Default: when N_eff < 0.5 N.
    pub resample: ResamplePolicy,
    /// Initial position spread around the start pose, m. Default 0 (the start is known).
    pub initial_xy_std_m: f64,
    /// Initial heading spread, rad. Default 0.
    pub initial_theta_std_rad: f64,
    /// Correct beams for the motion during a scan with odometry. Default true.
    pub deskew: bool,
    /// Global start, confidence, the lost state and augmented MCL recovery (acting in
    /// localization mode only; see `localization::recovery`).
    pub recovery: RecoveryConfig,
    /// Adaptive particle count (KLD sampling). Default off.
    pub kld: KldConfig,
    /// Refine the estimate by matching the scan to the map (`scan_match.rs`; the map is
    /// then built at the refined pose and the particles follow it), or `Off`. Default
    /// `Off`.
    pub refine: Refinement,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            particles: 1000,
            action_model: ActionModelConfig::default(),
            sensor_model: SensorModelConfig::default(),
            likelihood_kernel: LikelihoodKernel::default(),
            resample: ResamplePolicy::default(),
            initial_xy_std_m: 0.0,
            initial_theta_std_rad: 0.0,
            deskew: true,
            recovery: RecoveryConfig::default(),
            kld: KldConfig::default(),
            refine: Refinement::default(),
        }
    }
}

impl FilterConfig {
    /// The report's models: Table II action noise, Algorithm 2 scoring, resampling every
    /// scan. Kept selectable as the baseline; it localizes no better than odometry.
    pub fn report() -> Self {
        Self {
            action_model: ActionModelConfig::report(),
            sensor_model: SensorModelConfig::Report(Default::default()),
            resample: ResamplePolicy::Always,
            deskew: false,
            ..Default::default()
        }
    }
}

impl FilterConfig {
    /// Checks all values but the particle count's lower bound (which depends on the
    /// mode); the error names the field path under `filter.`.
    pub fn validate(&self) -> Result<(), String> {
        // The particles are allocated when the run starts: a count past this is a typo,
        // and 2^64 - 1 failed the allocation instead of naming the field.
        if self.particles > MAX_PARTICLES {
            return Err(format!(
                "filter.particles must be at most {MAX_PARTICLES} (got {})",
                self.particles
            ));
        }
        if !(self.initial_xy_std_m >= 0.0 && self.initial_theta_std_rad >= 0.0) {
            return Err("filter.initial_xy_std_m and initial_theta_std_rad must be >= 0".into());
        }
        if let ResamplePolicy::BelowEffectiveFraction(v) = self.resample
            && !(v > 0.0 && v <= 1.0)
        {
            return Err(format!(
                "filter.resample: BelowEffectiveFraction must be in (0, 1] (got {v})"
            ));
        }
        self.action_model
            .validate()
            .map_err(|e| format!("filter.action_model.{e}"))?;
        self.sensor_model
            .validate()
            .map_err(|e| format!("filter.sensor_model.{e}"))?;
        self.recovery
            .validate()
            .map_err(|e| format!("filter.recovery.{e}"))?;
        if let Refinement::ScanToMap(m) = &self.refine {
            m.validate()
                .map_err(|e| format!("filter.refine.ScanToMap.{e}"))?;
        }
        self.kld.validate().map_err(|e| format!("filter.kld.{e}"))
    }
}
