//! What `diagnose` leaves behind beside the library's result: the reports and their plots. The
//! diagnosis itself (configuration, plan, simulations, surrogates, fits, ranking) is the
//! `dem-diagnose` crate; the reports stay here because they draw with xtask's plotting
//! (`plots.rs`) and write Markdown with `markdown.rs`, which the calibration's report shares.

pub mod report;
pub mod selftest_report;
