//! What every fleet binary does first: the stop flag for SIGINT/SIGTERM, quiet iceoryx2 logs,
//! and log output on stderr (`FLEET_LOG` sets the filter, e.g. `FLEET_LOG=debug`).

/// Sets up a fleet process; `default_log` is the filter when `FLEET_LOG` is unset.
pub fn start(default_log: &str) {
    // Output piped into `head` and closed: end quietly, as command-line tools do.
    // SAFETY: resetting a signal's disposition to the default touches no memory of ours.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    crate::shutdown::install();
    crate::node::quiet_iceoryx2_logs();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("FLEET_LOG")
                .unwrap_or_else(|_| default_log.into()),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        // A child's stderr is its log file: no colour codes in it, and a write that fails (a
        // full disk) is dropped rather than reported on that same stderr (which panics).
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .log_internal_errors(false)
        .init();
}
