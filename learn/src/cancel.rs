//! Stopping a fit from another thread (the Python package's Ctrl-C): every iterative loop of a fit looks at
//! the flag once per iteration, so a fit stops within one iteration of [`Cancel::cancel`] with
//! [`crate::FitError::Cancelled`].

use std::sync::atomic::{AtomicBool, Ordering};

/// A flag that asks a running fit to stop.
#[derive(Debug, Default)]
pub struct Cancel(AtomicBool);

/// The flag of fits nobody cancels.
static NEVER: Cancel = Cancel(AtomicBool::new(false));

impl Cancel {
    /// A flag not (yet) set.
    pub fn new() -> Cancel {
        Cancel::default()
    }

    /// The flag of a fit that runs to its end.
    pub fn never() -> &'static Cancel {
        &NEVER
    }

    /// Asks the fit to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether the fit has been asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
