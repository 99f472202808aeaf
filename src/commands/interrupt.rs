//! Ctrl-C: the first stops shooting, the second exits at once.
//!
//! Progressive refinement is an anytime algorithm: after any shot the solution
//! is valid, only less converged. So the first Ctrl-C only raises a flag that the
//! solve observer checks after each shot; the command then meters and writes the
//! current solution and exits with [`EXIT_CODE`]. A second Ctrl-C means "now":
//! the process exits with [`EXIT_CODE`] without writing anything more (outputs
//! are renamed into place whole, so none is left half-written, and the
//! temporary file of a write under way is removed).

use std::sync::Once;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Exit code of an interrupted run (128 + SIGINT, what shells report).
pub const EXIT_CODE: u8 = 130;

/// Ctrl-C presses so far.
static PRESSES: AtomicUsize = AtomicUsize::new(0);

/// Installs the handler (once; later calls do nothing). Until it is installed,
/// Ctrl-C has its default effect of ending the process at once, which is right
/// for the phases before a solve, when there is nothing to save.
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if let Err(e) = ctrlc::set_handler(on_ctrl_c) {
            eprintln!("warning: Ctrl-C will end the run without writing ({e})");
        }
    });
}

/// Runs on ctrlc's own thread, not in the signal handler, so it may print and exit.
fn on_ctrl_c() {
    if PRESSES.fetch_add(1, Ordering::SeqCst) >= 1 {
        eprintln!("\ninterrupted again: exiting without writing");
        // A write under way is abandoned: its temporary file goes, its target
        // stays as it was.
        diffusor::output_file::remove_unfinished();
        std::process::exit(EXIT_CODE.into());
    }
}

/// Whether Ctrl-C has been pressed.
pub fn requested() -> bool {
    PRESSES.load(Ordering::SeqCst) > 0
}
