//! Progress bars that are drawn only for a person at a terminal: hidden when stderr is a file or a pipe,
//! and with `--quiet`.

pub use indicatif::ProgressBar;
use indicatif::{ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

fn target() -> ProgressDrawTarget {
    if crate::log::quiet() || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    }
}

/// A bar of `len` steps drawn with indicatif's `template`.
pub fn bar(len: u64, template: &str) -> ProgressBar {
    styled(ProgressBar::with_draw_target(Some(len), target()), template)
}

/// A spinner (no known length) drawn with indicatif's `template`.
pub fn spinner(template: &str) -> ProgressBar {
    styled(ProgressBar::with_draw_target(None, target()), template)
}

fn styled(bar: ProgressBar, template: &str) -> ProgressBar {
    // A bad template is a bug in the tool; it would show up in the first test. Keep the default style then.
    match ProgressStyle::with_template(template) {
        Ok(style) => bar.with_style(style),
        Err(_) => bar,
    }
}
