//! An error and its causes on one line, as cdsp's tools print it after `error: ` and the Python package raises
//! it: `a: b: c`, each cause named once.
//!
//! Library errors often both show their source in their own message and return it as `source()` (e.g.
//! "cannot read x.mcap: No such file or directory" with the `io::Error` as its source), and callers add
//! context that the inner message already holds; printing the whole chain then repeats the same words two or
//! three times. A cause whose text is already part of what is printed is left out.

use std::error::Error;

/// `e` and its causes, separated by `: `, each cause named once.
pub fn error_text(e: &(dyn Error + 'static)) -> String {
    let mut text = String::new();
    let mut next = Some(e);
    while let Some(cause) = next {
        next = cause.source();
        let cause = cause.to_string();
        if cause.is_empty() || text.contains(&cause) {
            continue;
        }
        if text.is_empty() {
            text = cause;
        } else if cause.contains(&text) {
            // A context that only repeats its cause with more words: keep the longer one.
            text = cause;
        } else {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
