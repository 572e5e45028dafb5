//! SIGINT/SIGTERM as both programs see them. iceoryx2's signal handler keeps the last
//! signal in one slot that other iceoryx2 calls clear (its shared-memory set-up stores
//! "none" into it before each `memset`), so a Ctrl-C that arrives while an end is opened,
//! or at another wrong moment, can be lost to iceoryx2's own flag. [`install`] puts a
//! handler in front of iceoryx2's that records the request in a flag of its own, then
//! calls iceoryx2's handler (or none, where iceoryx2 has not installed one), so both keep
//! working; [`requested`] reads the flag, and so does
//! [`crate::transport::ipc::termination_requested`]. Opening an iceoryx2 end installs it
//! (before the node's files are written); a program calls it first thing to catch a signal
//! that arrives before its end is open (a fluid-only run has no end at all).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
/// The handlers installed before ours, for SIGINT and SIGTERM.
static PREVIOUS: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];

/// Whether SIGINT or SIGTERM reached this process since [`install`]. Once true it stays
/// true.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

#[cfg(unix)]
extern "C" fn on_signal(signal: libc::c_int) {
    REQUESTED.store(true, Ordering::SeqCst);
    let k = usize::from(signal == libc::SIGTERM);
    let previous = PREVIOUS[k].load(Ordering::SeqCst);
    if previous != libc::SIG_DFL && previous != libc::SIG_IGN && previous != 0 {
        // SAFETY: `previous` is the handler address sigaction reported for this signal
        // (a plain `fn(c_int)` handler: iceoryx2 installs one without SA_SIGINFO).
        let f: extern "C" fn(libc::c_int) = unsafe { std::mem::transmute(previous) };
        f(signal);
    }
}

/// Installs the flag's handler for SIGINT and SIGTERM in front of the current ones; a
/// second call puts it in front again of a handler installed since (iceoryx2's), and is
/// otherwise harmless. Elsewhere than on Unix it does nothing.
pub fn install() {
    #[cfg(unix)]
    for (k, signal) in [libc::SIGINT, libc::SIGTERM].into_iter().enumerate() {
        // SAFETY: sigaction with a zeroed, then filled action and a valid output pointer;
        // the handler only touches atomics and calls the previous async-signal handler.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            let mut old: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            if libc::sigaction(signal, &action, &mut old) == 0 {
                let previous = old.sa_sigaction;
                if previous != on_signal as extern "C" fn(libc::c_int) as usize {
                    PREVIOUS[k].store(previous, Ordering::SeqCst);
                }
            }
        }
    }
}
