//! `fleet plot RUN_DIR`: draws a finished run.

use anyhow::Result;

use crate::cli::PlotArgs;

pub fn execute(_args: &PlotArgs) -> Result<u8> {
    anyhow::bail!("fleet plot: not yet built")
}
