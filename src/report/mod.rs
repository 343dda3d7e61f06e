//! Reports: turns measurements into figures and tables, nothing else.
//!
//! This module takes plain data (numbers, labels, text lines) and writes
//! files. It knows no simulation types and computes no physics; whatever
//! produced the numbers (probes, analysis) stays upstream.
//!
//! - [`plots`]: a small generic figure renderer (lines, dashed lines,
//!   markers, a highlighted point, a legend and a notes box) writing PNG and
//!   SVG with an embedded font, so no system library is needed.

pub mod plots;

pub use plots::{Figure, Series, SeriesStyle, save};
