//! Whether a drive file's bytes are text at all, before any format reads them: an empty
//! file or binary data gets a message that says so, not a missing-column one.

use super::DriveError;
use std::path::Path;

/// Checks that `bytes` hold some text: not empty (nor only white space), and
/// [`not_binary`].
pub fn check(bytes: &[u8], path: &Path) -> Result<(), DriveError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(DriveError::Empty {
            path: path.into(),
            message: if bytes.is_empty() {
                "file is empty".into()
            } else {
                "file holds only white space".into()
            },
        });
    }
    not_binary(bytes, path)
}

/// Checks that `bytes` are text: no NUL byte, valid UTF-8. The error names the file, and the
/// line and byte where binary data starts. (Formats with their own message for an empty file,
/// KITTI's and CarSim's, check only this.)
pub fn not_binary(bytes: &[u8], path: &Path) -> Result<(), DriveError> {
    let nul = bytes.iter().position(|&b| b == 0);
    let bad_utf8 = std::str::from_utf8(bytes).err().map(|e| e.valid_up_to());
    let first = match (nul, bad_utf8) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    match first {
        Some(byte) => Err(DriveError::NotText {
            path: path.into(),
            line: 1 + bytes[..byte].iter().filter(|&&b| b == b'\n').count() as u64,
            byte,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(bytes: &[u8]) -> String {
        check(bytes, Path::new("d.csv")).unwrap_err().to_string()
    }

    #[test]
    fn empty_and_binary_files_are_named_as_such() {
        assert_eq!(message(b""), "d.csv: file is empty");
        assert_eq!(message(b" \n\r\n"), "d.csv: file holds only white space");
        assert_eq!(
            message(b"t,a_long,a_lat\n0,1\x00,2\n"),
            "d.csv:2: not text: binary data at byte 18"
        );
        assert_eq!(
            message(b"t,a\xff"),
            "d.csv:1: not text: binary data at byte 3"
        );
        assert!(check(b"t,a_long,a_lat\n0,0,0\n", Path::new("d.csv")).is_ok());
    }
}
