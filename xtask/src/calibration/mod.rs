//! The calibration pipeline shared by `calibrate` (and later `diagnose`): its configuration, the
//! statistical analysis of a design's responses, and the report.

pub mod analysis;
pub mod comparison;
pub mod config;
pub mod report;
pub mod simulate;
