//! Reports: turns measurements into figures and tables.
//!
//! - [`plots`]: a small generic figure renderer (lines, dashed lines,
//!   markers, a highlighted point, a legend and a notes box) writing PNG and
//!   SVG with an embedded font, so no system library is needed.
//! - [`chart`]: multi-panel figures with log axes and error bars, on the
//!   same font and palette.
//! - [`sweep`]: `shsdem report DIR`, a sweep directory's records into the
//!   paper's scaling laws, tables and figures (fits from [`crate::analysis`];
//!   no simulation is run).
//!
//! `plots` and `chart` take plain data (numbers, labels) and know no
//! simulation types.

pub mod chart;
pub mod plots;
pub mod sweep;

pub use plots::{Figure, Series, SeriesStyle, save};
