//! What Ctrl-C (SIGINT) or SIGTERM does to a tool: the outputs it is writing are removed, and it exits with
//! [`INTERRUPTED`].

/// Exit status after an interrupt (128 + SIGINT), what shells report for a process killed by Ctrl-C.
pub const INTERRUPTED: i32 = 130;

/// Installs the handler of SIGINT and SIGTERM: it removes the temporary file of every output being
/// written (`contract::output::remove_partial_outputs`; outputs already in place stay, each is complete),
/// says so on stderr and exits with [`INTERRUPTED`]. A tool calls this first thing in `main`; the default
/// action of the signals would kill it without running destructors, leaving `.partial` files behind.
pub fn remove_outputs_on_interrupt() {
    let installed = ctrlc::set_handler(|| {
        // Held until the process ends: no output is renamed into place after the removal.
        let removed = contract::output::remove_partial_outputs();
        if removed.completed_any() {
            eprintln!(
                "interrupted: the outputs completed before it stay, unfinished ones were removed"
            );
        } else {
            eprintln!("interrupted: no output was written");
        }
        std::process::exit(INTERRUPTED);
    });
    if let Err(e) = installed {
        // Only a second call or a system refusing the handler gets here; the run itself can go on.
        eprintln!(
            "warning: no handler of Ctrl-C: an interrupted run may leave .partial files: {e}"
        );
    }
}
