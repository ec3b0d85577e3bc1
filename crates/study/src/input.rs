//! Reading the text files users give (study files, case files, baselines, locks): with
//! a size limit, so that `plan /dev/zero` is refused instead of filling memory, and with
//! the line and column of the first byte that is not UTF-8.

use std::io::Read;
use std::path::Path;

use crate::StudyError;

/// The largest text file read: 16 MiB is a thousand times the largest shipped study.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// Reads `path` as UTF-8 text of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String, StudyError> {
    // A FIFO would block the open, a device never end: only plain files are read.
    // A file the user names that cannot be read is an input error, like a bad key.
    let unreadable = |e: std::io::Error| StudyError::Parse {
        origin: path.display().to_string(),
        message: format!("cannot be read: {e}"),
    };
    let meta = std::fs::metadata(path).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(StudyError::Parse {
            origin: path.display().to_string(),
            message: "is not a plain file (a folder, FIFO or device); give a text file".into(),
        });
    }
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let mut bytes = Vec::new();
    file.take(MAX_TEXT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(unreadable)?;
    let refuse = |message: String| StudyError::Parse {
        origin: path.display().to_string(),
        message,
    };
    if bytes.len() as u64 > MAX_TEXT_BYTES {
        return Err(refuse(format!(
            "is larger than {} MiB, the most a text input may hold (is it the right file?)",
            MAX_TEXT_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        refuse(format!("is not UTF-8 text: {}", position(e.as_bytes(), at)))
    })
}

/// "line L, column C (byte B)" of byte offset `at` in `bytes` (all 1-based but the byte;
/// the column counts characters).
fn position(bytes: &[u8], at: usize) -> String {
    let before = &bytes[..at];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = String::from_utf8_lossy(&before[start..]).chars().count() + 1;
    format!(
        "invalid byte 0x{:02x} at line {line}, column {column} (byte {at})",
        bytes[at]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_located() {
        let bytes = "name = \"x\"\nseed = 1 # é\nbad = \"\u{0}".as_bytes();
        let mut v = bytes.to_vec();
        let at = v.len() - 1;
        v[at] = 0xff;
        assert_eq!(
            position(&v, at),
            format!("invalid byte 0xff at line 3, column 8 (byte {at})")
        );
        let dir = std::env::temp_dir().join(format!("rollsweep-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("bad.toml");
        std::fs::write(&f, &v).unwrap();
        let e = read_text(&f).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("line 3, column 8"),
            "{e}"
        );
        // A file of more than the limit is refused without reading it all.
        let big = std::fs::File::create(dir.join("big.toml")).unwrap();
        big.set_len(MAX_TEXT_BYTES + 10).unwrap();
        let e = read_text(&dir.join("big.toml")).unwrap_err().to_string();
        assert!(e.contains("larger than 16 MiB"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
