//! Sampler benchmark (stub until the sampler lands).

use crate::error::{Error, Result};
use std::path::Path;

/// Run the sampler benchmark, print a table and write `out` as CSV.
pub fn run(_out: &Path, _quick: bool) -> Result<()> {
    Err(Error::Other(
        "the sampler benchmark is not implemented yet".into(),
    ))
}
