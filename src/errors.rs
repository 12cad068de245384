//! How errors reach people: one line, each cause once.

/// The error and its causes on one line, skipping a cause that its parent's message already
/// quotes (our error types put the OS error in their own message).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}
