//! The filter's confidence over a run: the per-scan `localization.csv` and its summary
//! in `metrics.json`.
//!
//! `localization.csv` has one row per weighed scan: the figures of
//! `localization::plugin::FilterQuality` and, where the run has a reference (simulator
//! truth, motion capture), the estimate's position error against it interpolated at the
//! scan's time (empty otherwise).

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::core::LocalizationState;
use crate::geometry::{StampedPose, interpolate_track};
use crate::localization::plugin::{FilterHealth, FilterQuality};

/// The summary of a run's confidence figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LocalizationMetrics {
    /// Times the filter converged (became Tracking from Searching or Lost), s.
    pub converged_at_s: Vec<f64>,
    /// Times the filter declared itself lost, s.
    pub lost_at_s: Vec<f64>,
    /// Scans weighed.
    pub scans_weighed: usize,
    /// Scans weighed while not Tracking.
    pub scans_not_tracking: usize,
    /// Scans weighed while Lost.
    pub scans_lost: usize,
    /// Scans weighed while Searching (a global start not converged yet).
    pub scans_searching: usize,
    /// Particles injected by augmented MCL.
    pub injected_particles: u64,
    /// Scans at whose resampling particles were injected.
    pub injection_scans: usize,
    /// Largest injection probability seen.
    pub injection_probability_max: f64,
    /// Fewest particles after a resampling.
    pub particles_min: usize,
    /// Most particles after a resampling.
    pub particles_max: usize,
    /// Mean particle count over the scans.
    pub particles_mean: f64,
    /// Mean of N_eff / N after weighing.
    pub neff_fraction_mean: f64,
    /// Mean fit of the scans at the estimate.
    pub fit_mean: f64,
    /// Lowest fit.
    pub fit_min: f64,
    /// Mean position error of the estimates made while Tracking, m (None without a
    /// reference).
    pub tracking_error_mean_m: Option<f64>,
}

/// The estimate error at each row's time (None where the reference does not cover it).
fn row_errors(
    rows: &[FilterQuality],
    estimates: &[StampedPose],
    truth: &[StampedPose],
) -> Vec<Option<f64>> {
    rows.iter()
        .map(|q| {
            let i = estimates.partition_point(|e| e.t < q.time_s);
            let e = estimates.get(i).filter(|e| e.t == q.time_s)?;
            interpolate_track(truth, e.t).map(|r| e.pose.distance(&r))
        })
        .collect()
}

/// The summary of `health` and its rows.
pub fn summarize(
    health: &FilterHealth,
    rows: &[FilterQuality],
    estimates: &[StampedPose],
    truth: &[StampedPose],
) -> LocalizationMetrics {
    let n = rows.len().max(1) as f64;
    let errors = row_errors(rows, estimates, truth);
    let tracking: Vec<f64> = rows
        .iter()
        .zip(&errors)
        .filter(|(q, _)| q.state == LocalizationState::Tracking)
        .filter_map(|(_, e)| *e)
        .collect();
    LocalizationMetrics {
        converged_at_s: health.converged_at_s.clone(),
        lost_at_s: health.lost_at_s.clone(),
        scans_weighed: rows.len(),
        scans_not_tracking: rows
            .iter()
            .filter(|q| q.state != LocalizationState::Tracking)
            .count(),
        scans_lost: rows
            .iter()
            .filter(|q| q.state == LocalizationState::Lost)
            .count(),
        scans_searching: rows
            .iter()
            .filter(|q| q.state == LocalizationState::Searching)
            .count(),
        injected_particles: health.injected_total,
        injection_scans: rows.iter().filter(|q| q.injected > 0).count(),
        injection_probability_max: rows
            .iter()
            .map(|q| q.injection_probability)
            .fold(0.0, f64::max),
        particles_min: rows.iter().map(|q| q.particles).min().unwrap_or(0),
        particles_max: rows.iter().map(|q| q.particles).max().unwrap_or(0),
        particles_mean: rows.iter().map(|q| q.particles as f64).sum::<f64>() / n,
        neff_fraction_mean: rows
            .iter()
            .map(|q| q.neff / q.particles.max(1) as f64)
            .sum::<f64>()
            / n,
        fit_mean: rows.iter().map(|q| q.fit).sum::<f64>() / n,
        fit_min: rows
            .iter()
            .map(|q| q.fit)
            .fold(f64::INFINITY, f64::min)
            .min(1.0),
        tracking_error_mean_m: (!tracking.is_empty())
            .then(|| tracking.iter().sum::<f64>() / tracking.len() as f64),
    }
}

/// Writes `localization.csv`.
pub fn write_localization_csv(
    path: &Path,
    rows: &[FilterQuality],
    estimates: &[StampedPose],
    truth: &[StampedPose],
) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        out,
        "time_s,state,particles,neff,fit,spread_m,spread_rad,log_likelihood_per_beam,w_slow,w_fast,injection_probability,injected,resampled,error_m"
    )?;
    for (q, e) in rows.iter().zip(row_errors(rows, estimates, truth)) {
        writeln!(
            out,
            "{:.3},{:?},{},{:.1},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5},{:.4},{},{},{}",
            q.time_s,
            q.state,
            q.particles,
            q.neff,
            q.fit,
            q.spread_m,
            q.spread_rad,
            q.log_likelihood_per_beam,
            q.w_slow,
            q.w_fast,
            q.injection_probability,
            q.injected,
            q.resampled as u8,
            e.map_or(String::new(), |e| format!("{e:.4}"))
        )?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::fixtures::pose_on_x as at;

    #[test]
    fn summary_separates_tracking_from_lost_rows() {
        let rows = [0.1, 0.2, 0.3].map(|t| FilterQuality {
            time_s: t,
            particles: 100,
            neff: 50.0,
            fit: 0.8,
            ..Default::default()
        });
        let mut rows = rows.to_vec();
        rows[1].state = LocalizationState::Lost;
        rows[1].injected = 7;
        let estimates = [at(0.1, 0.01), at(0.2, 2.0), at(0.3, 0.03)];
        let truth = [at(0.0, 0.0), at(1.0, 0.0)];
        let m = summarize(&FilterHealth::default(), &rows, &estimates, &truth);
        assert_eq!(m.scans_not_tracking, 1);
        assert_eq!(
            (m.scans_weighed, m.scans_lost, m.scans_searching),
            (rows.len(), 1, 0)
        );
        assert_eq!(m.injection_scans, 1);
        assert!((m.tracking_error_mean_m.unwrap() - 0.02).abs() < 1e-12);
        assert!((m.neff_fraction_mean - 0.5).abs() < 1e-12);
        let dir = std::env::temp_dir().join(format!("botlab-loc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("localization.csv");
        write_localization_csv(&path, &rows, &estimates, &truth).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[2].starts_with("0.200,Lost,100,") && lines[2].ends_with(",7,0,2.0000"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
