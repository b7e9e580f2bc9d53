//! Localization: the particle filter (`Predict`, `Weigh`, `Resample`, `Estimate`
//! stages).
