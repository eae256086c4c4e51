//! What a tool prints on stdout: with `--json` one pretty-printed JSON object, else its text lines.

use std::io::Write;

/// Prints `object` (with `json`) or `text`. A reader that closed the pipe early (`cdsp-learn info | head`)
/// is not an error: what it read is what it wanted.
pub fn print(
    json: bool,
    object: &serde_json::Value,
    text: &dyn std::fmt::Display,
) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let written = if json {
        serde_json::to_writer_pretty(&mut out, object)
            .map_err(std::io::Error::from)
            .and_then(|()| writeln!(out))
    } else {
        writeln!(out, "{text}")
    };
    match written.and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
