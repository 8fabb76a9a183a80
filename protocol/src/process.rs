//! What every fleet binary does first: the stop flag for SIGINT/SIGTERM, quiet iceoryx2 logs,
//! and log output on stderr (`FLEET_LOG` sets the filter, e.g. `FLEET_LOG=debug`).

/// Sets up a fleet process; `default_log` is the filter when `FLEET_LOG` is unset.
pub fn start(default_log: &str) {
    // Output piped into `head` and closed: end quietly, as command-line tools do.
    // SAFETY: resetting a signal's disposition to the default touches no memory of ours.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    crate::shutdown::install();
    crate::node::quiet_iceoryx2_logs();
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::Layer;
    let filter = tracing_subscriber::EnvFilter::try_from_env("FLEET_LOG")
        .unwrap_or_else(|_| default_log.into());
    let output = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_target(false)
        // A child's stderr is its log file: no colour codes in it, and a write that fails (a
        // full disk) is dropped rather than reported on that same stderr (which panics).
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .log_internal_errors(false)
        .with_filter(filter);
    let watched = log_watch::Watch.with_filter(log_watch::targets());
    tracing_subscriber::registry()
        .with(output)
        .with(watched)
        .init();
}

/// Log events a process acts on, whatever its log filter shows: the events of the targets in
/// [`log_watch::WATCHED`] are handed to the callbacks given to [`log_watch::on_event`] (the
/// bridge of remote groups counts the joins that Zenoh refused, which Zenoh only logs).
pub mod log_watch {
    use std::sync::{Mutex, OnceLock};

    use tracing::field::{Field, Visit};
    use tracing::{Event, Level, Subscriber};
    use tracing_subscriber::filter::Targets;
    use tracing_subscriber::layer::Context;

    /// Zenoh's links that fail to establish (a join with a wrong secret), at debug level.
    pub const WATCHED: &[(&str, Level)] =
        &[("zenoh_transport::unicast::establishment", Level::DEBUG)];

    type Callback = Box<dyn Fn(&str, &str) + Send + Sync>;

    fn callbacks() -> &'static Mutex<Vec<Callback>> {
        static CALLBACKS: OnceLock<Mutex<Vec<Callback>>> = OnceLock::new();
        CALLBACKS.get_or_init(Mutex::default)
    }

    /// Calls `f(target, message)` for each watched event from now on.
    pub fn on_event(f: impl Fn(&str, &str) + Send + Sync + 'static) {
        callbacks()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(Box::new(f));
    }

    pub(super) fn targets() -> Targets {
        Targets::new().with_targets(WATCHED.iter().copied())
    }

    pub(super) struct Watch;

    struct Message(String);

    impl Visit for Message {
        fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
            if field.name() == "message" {
                self.0 = format!("{value:?}");
            }
        }
    }

    impl<S: Subscriber> tracing_subscriber::Layer<S> for Watch {
        fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
            let mut message = Message(String::new());
            event.record(&mut message);
            let target = event.metadata().target();
            for f in callbacks().lock().unwrap_or_else(|e| e.into_inner()).iter() {
                f(target, &message.0);
            }
        }
    }
}
