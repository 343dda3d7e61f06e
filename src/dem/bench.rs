//! DEM benchmark (stub until the solver lands).

use crate::error::{Error, Result};
use std::path::Path;

/// Run the DEM benchmark, print a table and write `out` as CSV.
pub fn run(_out: &Path, _quick: bool) -> Result<()> {
    Err(Error::Other(
        "the DEM benchmark is not implemented yet".into(),
    ))
}
