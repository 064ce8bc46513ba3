//! What `calibrate` leaves behind beside the library's result: the report and its plots. The
//! pipeline itself (configuration, simulation, analysis, comparison) is the `dem-calibrate`
//! crate; the report stays here because it draws with xtask's plotting (`plots.rs`,
//! `rsm_figures.rs`) and writes Markdown with `markdown.rs`.

pub mod report;
