//! Reading text files. Every text input (demo TOML, keypoints and hand JSON, manifests, pose
//! files, OBJ meshes, transforms) is read here, so that a UTF-8 byte-order mark, which some
//! editors write at the start of a file, is accepted everywhere, and UTF-16 text is named as such.

use std::path::Path;

/// The UTF-8 byte-order mark (U+FEFF).
const BOM: char = '\u{feff}';

/// `text` without a leading byte-order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix(BOM).unwrap_or(text)
}

/// `bytes` without a leading UTF-8 byte-order mark (for text formats read as bytes: ASCII PLY
/// and STL).
pub fn strip_bom_bytes(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix("\u{feff}".as_bytes()).unwrap_or(bytes)
}

/// A file's text, without a leading byte-order mark. UTF-16 text (its own byte-order mark) and
/// other bytes that are not UTF-8 are an `InvalidData` error that says what to do.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    decode(std::fs::read(path)?)
}

fn decode(bytes: Vec<u8>) -> std::io::Result<String> {
    let invalid = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_string());
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        return Err(invalid("the file is UTF-16 text; save it as UTF-8"));
    }
    let mut text = String::from_utf8(bytes)
        .map_err(|e| invalid(&format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))?;
    if text.starts_with(BOM) {
        text.drain(..BOM.len_utf8());
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_byte_order_mark_is_dropped_and_utf16_is_named() {
        assert_eq!(strip_bom("\u{feff}{\"a\": 1}"), "{\"a\": 1}");
        assert_eq!(strip_bom("plain"), "plain");
        assert_eq!(strip_bom_bytes(b"\xef\xbb\xbfply\n"), b"ply\n");
        assert_eq!(strip_bom_bytes(b"solid"), b"solid");
        assert_eq!(decode(b"\xef\xbb\xbfv 0 0 0\n".to_vec()).unwrap(), "v 0 0 0\n");
        assert_eq!(decode(b"v 1 2 3".to_vec()).unwrap(), "v 1 2 3");
        let e = decode(vec![0xff, 0xfe, b'v', 0]).unwrap_err();
        assert!(e.to_string().contains("UTF-16") && e.to_string().contains("UTF-8"), "{e}");
        let e = decode(vec![b'v', b' ', 0xc3, 0x28]).unwrap_err();
        assert!(e.to_string().contains("not UTF-8 text (byte 2)"), "{e}");
    }
}
