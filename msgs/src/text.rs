//! Positions and quoting for one-line error messages about text files (scenario and bridge
//! TOML, measured CSV, command logs): where in a file an error is, and a quoted value that
//! stays on its line. Shared by the lab and the bridge so both report a file the same way.

/// Line and column (1-based, in characters) of byte offset `pos` in `text`; a `pos` past the
/// end or inside a character counts from the character it falls in.
pub fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, column)
}

/// `s` with its control characters escaped (`\r`, `\u{0}`): a value quoted in a one-line
/// message stays on its line.
#[cfg(feature = "alloc")]
pub fn visible(s: &str) -> alloc::string::String {
    use alloc::string::ToString;
    s.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

#[cfg(test)]
mod tests {
    use super::line_column;

    #[test]
    fn line_and_column_in_characters() {
        let text = "a = 1\nbé = x\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        // `x` is byte 12 (é is two bytes) but the sixth character of its line.
        assert_eq!(line_column(text, 12), (2, 6));
        // Inside é: the character it falls in.
        assert_eq!(line_column(text, 8), (2, 2));
        assert_eq!(line_column(text, 1000), (3, 1));
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn visible_keeps_a_value_on_its_line() {
        assert_eq!(super::visible("a\r\nb\u{0}"), "a\\r\\nb\\u{0}");
        assert_eq!(super::visible("Ē_n"), "Ē_n");
    }
}
