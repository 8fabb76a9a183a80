//! `fleet plot RUN_DIR`: draws a finished run.

use anyhow::Result;

use crate::cli::PlotArgs;
use crate::plot::plot_run;

pub fn execute(args: &PlotArgs) -> Result<u8> {
    let files = plot_run(&args.run_dir)?;
    println!("{}", files.trajectories.display());
    println!("{}", files.errors.display());
    Ok(0)
}
