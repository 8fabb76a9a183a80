//! Process plumbing every fleet process shares: a termination flag set by SIGINT/SIGTERM, and
//! dying with the parent.
//!
//! iceoryx2's own signal handling is disabled in every node (`SignalHandlingMode::Disabled`):
//! the processes install this handler at start-up, before any node exists, so a SIGTERM that
//! arrives early still ends the process through its normal cleanup path.

use std::sync::atomic::{AtomicI32, Ordering};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(signal: libc::c_int) {
    SIGNAL.store(signal, Ordering::SeqCst);
}

/// Installs the SIGINT/SIGTERM handler. Blocking system calls are interrupted (no
/// `SA_RESTART`), so waits return early and the caller sees [`requested`].
pub fn install() {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores into an atomic, which is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = 0;
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}

/// Runs `f` (which starts threads) with SIGINT and SIGTERM blocked in the calling thread, so
/// that every thread it starts inherits the block and the signals keep landing on the threads
/// that wait for them (the process's main loop), interrupting their waits; restores the mask.
pub fn with_stop_signals_blocked<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: sigset_t is plain data, initialised by sigemptyset; pthread_sigmask only reads
    // `set` and writes `old`.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, &mut old);
        let out = f();
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        out
    }
}

/// The signal that asked this process to stop, if one did.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Asks for a stop as if `signal` had arrived (used when a process decides to stop itself).
pub fn request(signal: i32) {
    SIGNAL.store(signal, Ordering::SeqCst);
}

/// The conventional exit code for a process stopped by `signal` (128 + signal number).
pub fn exit_code_for(signal: i32) -> u8 {
    (128 + signal).clamp(0, 255) as u8
}

/// Makes the kernel send SIGTERM to this process when its parent dies. Call it in the child
/// between fork and exec (it is async-signal-safe).
pub fn die_with_parent() -> std::io::Result<()> {
    // SAFETY: prctl with PR_SET_PDEATHSIG takes an integer argument and touches no memory.
    let rc = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}
