//! Text that fits: word wrapping for panels whose width the terminal decides, so that nothing on
//! screen is cut mid-word.

/// `text` broken into lines of at most `width` characters, at spaces where it can be, inside
/// words only when one word is longer than a line. Never empty: an empty text is one empty line.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut lines = Vec::new();
    let mut line = String::new();
    let mut len = 0;
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let mut word: Vec<char> = word.chars().collect();
        let sep = usize::from(len > 0);
        if len + sep + word.len() > width && len > 0 {
            lines.push(std::mem::take(&mut line));
            len = 0;
        }
        while word.len() > width {
            let rest = word.split_off(width);
            lines.push(word.into_iter().collect());
            word = rest;
        }
        if len > 0 {
            line.push(' ');
            len += 1;
        }
        len += word.len();
        line.extend(word);
    }
    if len > 0 || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// The first line of `text` wrapped to `width`, ending in `…` when more was cut (the ellipsis
/// takes the last column), for a one-line slot.
pub fn abbreviate(text: &str, width: usize) -> String {
    let mut lines = wrap(text, width.saturating_sub(1).max(1)).into_iter();
    let first = lines.next().unwrap_or_default();
    if lines.next().is_some() { format!("{first}…") } else { first }
}

#[cfg(test)]
mod tests {
    use super::{abbreviate, wrap};

    #[test]
    fn wraps_at_spaces_and_breaks_only_overlong_words() {
        assert_eq!(
            wrap("give control back to the model", 12),
            ["give control", "back to the", "model"]
        );
        assert_eq!(wrap("abcdefghij xy", 4), ["abcd", "efgh", "ij", "xy"]);
        assert_eq!(wrap("", 5), [""]);
        assert_eq!(abbreviate("choose at least one session", 12), "choose at…");
        assert_eq!(abbreviate("choose", 12), "choose");
        for line in wrap("End an intervention now: give control back to the model.", 20) {
            assert!(line.chars().count() <= 20, "{line}");
        }
    }
}
