//! Reading the text files users write (scenarios, parameter files, missions), with an error
//! that says where a file stops being UTF-8 rather than only that it does. Depends on
//! nothing of svquad's, so that any module that reads a user's file may use it.
//!
//! Depends on: none.

use std::io;
use std::path::Path;

/// The file at `path` as text. Bytes that are not UTF-8 are an `InvalidData` error naming
/// the line and column where they start and the first such byte.
pub fn read(path: &Path) -> io::Result<String> {
    String::from_utf8(std::fs::read(path)?).map_err(|e| {
        let bytes = e.as_bytes();
        let valid = &bytes[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        // The bytes before the bad one on its line are valid UTF-8: count characters.
        let column = String::from_utf8_lossy(&valid[line_start..])
            .chars()
            .count()
            + 1;
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "line {line}, column {column} is not UTF-8 text (byte 0x{:02X})",
                bytes[valid.len()]
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_read_and_a_byte_that_is_not_utf8_is_placed_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.params");
        std::fs::write(&path, "SV_A 1\n# é\n").unwrap();
        assert_eq!(read(&path).unwrap(), "SV_A 1\n# é\n");
        std::fs::write(&path, b"SV_A 1\n# \xc3\xa9 \xff 2\n").unwrap();
        let err = read(&path).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        assert_eq!(
            err.to_string(),
            "line 2, column 5 is not UTF-8 text (byte 0xFF)"
        );
        assert_eq!(
            read(&dir.path().join("none")).unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
    }
}
