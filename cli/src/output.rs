//! What a tool prints on stdout: with `--json` one pretty-printed JSON object, else its text lines.

/// Prints `object` (with `json`) or `text`.
pub fn print(
    json: bool,
    object: &serde_json::Value,
    text: &dyn std::fmt::Display,
) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(object)?);
    } else {
        println!("{text}");
    }
    Ok(())
}
