//! `fleet`: the fleet manager's command line.

use std::process::ExitCode;

use clap::Parser;
use fleet_manager::cli::Cli;

fn main() -> ExitCode {
    fleet_protocol::shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("FLEET_LOG")
                .unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let cli = Cli::parse();
    ExitCode::from(fleet_manager::commands::execute(cli))
}
