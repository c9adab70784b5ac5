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

/// Where text that should be UTF-8 is not: the first bad byte, its offset and its line and
/// column in the valid text before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotUtf8 {
    pub line: usize,
    pub column: usize,
    pub byte: u8,
    pub offset: usize,
}

/// `bytes` as text, or where they stop being UTF-8.
pub fn utf8(bytes: &[u8]) -> Result<&str, NotUtf8> {
    core::str::from_utf8(bytes).map_err(|e| {
        let offset = e.valid_up_to();
        let before = core::str::from_utf8(&bytes[..offset]).unwrap_or_default();
        let (line, column) = line_column(before, offset);
        NotUtf8 { line, column, byte: bytes[offset], offset }
    })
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
    use super::{line_column, utf8, NotUtf8};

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

    #[test]
    fn not_utf8_names_the_byte_and_its_place() {
        assert_eq!(utf8(b"a = 1\n"), Ok("a = 1\n"));
        assert_eq!(utf8(b"a = 1\nb = \xff"), Err(NotUtf8 { line: 2, column: 5, byte: 0xff, offset: 10 }));
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn visible_keeps_a_value_on_its_line() {
        assert_eq!(super::visible("a\r\nb\u{0}"), "a\\r\\nb\\u{0}");
        assert_eq!(super::visible("Ē_n"), "Ē_n");
    }
}
