//! dina's own reader of the OBJ records that scans and exporters write: `v x y z`, `vt`, `vn`,
//! `f` with 3 or more corners (`v`, `v/vt`, `v//vn`, `v/vt/vn`, negative indices), `o` and `g`,
//! and the records tobj ignores (comments, `s`, `mtllib`, `usemtl`, unknown keywords). It gives
//! the mesh tobj gives (multi-index, triangulated), vertex for vertex, several times faster
//! (tobj reads each line into a `String` of its own, keeps the faces as corner lists, then looks
//! every corner up in a SipHash `HashMap`).
//!
//! Anything else (a `w` or a colour on a `v`, a continuation line, a face of fewer than 3
//! corners, a polyline, a NaN, any record it cannot read, an index out of range or a face before
//! the vertices it uses) makes it give up: the file then goes to the general reader (tobj), which
//! reads it or says what is wrong and on which line, exactly as when it read every file.

use crate::geometry::Point3;

/// Positions and triangles (0-based indices into the positions).
type Read = (Vec<Point3<f64>>, Vec<[u64; 3]>);

/// Positions and triangles (0-based, not yet checked against the vertex count) as tobj gives
/// them for `text`, objects concatenated; `None` when `text` is outside the subset above.
pub(super) fn parse(text: &str) -> Option<Read> {
    // tobj splits words at Unicode white space; for ASCII text without a vertical tab (the one
    // ASCII character `char::is_whitespace` takes and `u8::is_ascii_whitespace` does not) the
    // faster ASCII split finds the same words.
    if text.is_ascii() && !text.as_bytes().contains(&0x0b) {
        parse_ascii(text.as_bytes())
    } else {
        parse_with(text, str::split_whitespace)
    }
}

/// The object (`o` or `g` group) being read: whether it has faces, and whether its faces'
/// texture and normal indices would all be accepted by tobj at the object's end.
#[derive(Default)]
struct Object {
    faces: bool,
    texcoord: IndexRange,
    normal: IndexRange,
}

/// The texture (or normal) indices an object's faces give: tobj checks them against the count
/// of `vt` (`vn`) records when the object ends, and only if the file has any.
#[derive(Default)]
struct IndexRange {
    /// One past the largest index given (0-based).
    end: usize,
    /// An index before the first record (0, or a negative one reaching too far back).
    before_first: bool,
}

impl IndexRange {
    /// Notes a face corner's texture (normal) index `word` (empty: none), given `count` records
    /// so far; `None` when it is not a number.
    fn note(&mut self, word: &[u8], count: usize) -> Option<()> {
        if word.is_empty() {
            return Some(());
        }
        let i = integer(word)?;
        match resolve_number(i, count) {
            Some(index) => self.end = self.end.max(index + 1),
            None => self.before_first = true,
        }
        Some(())
    }

    fn accepted(&self, records: usize) -> bool {
        records == 0 || (!self.before_first && self.end <= records)
    }
}

/// What the objects read so far make: vertices numbered per object in the order its triangles
/// first use them (tobj's numbering), triangles offset by the vertices of the objects before.
struct Output {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u64; 3]>,
    /// For each file vertex, the object that last used it and its number there.
    seen: Vec<(u32, u32)>,
    /// The object being read (from 1) and the vertices before it.
    object: u32,
    offset: u64,
}

impl Output {
    /// For a text of `len` bytes.
    fn new(len: usize) -> Self {
        Output {
            vertices: Vec::with_capacity(len / 64),
            triangles: Vec::with_capacity(len / 32),
            seen: Vec::new(),
            object: 1,
            offset: 0,
        }
    }

    /// The number in the output of file vertex `v` (0-based) as a corner of the object being
    /// read. `None` for a vertex not read yet: tobj takes one given later in the object, which
    /// is the general reader's to do.
    fn corner(&mut self, v: usize, positions: &[Point3<f64>]) -> Option<u64> {
        let position = *positions.get(v)?;
        if self.seen.len() < positions.len() {
            self.seen.resize(positions.len(), (0, 0));
        }
        let seen = &mut self.seen[v];
        if seen.0 != self.object {
            *seen = (self.object, u32::try_from(self.vertices.len() as u64 - self.offset).ok()?);
            self.vertices.push(position);
        }
        Some(self.offset + u64::from(seen.1))
    }

    /// Ends the object being read; `None` where tobj fails (a texture or normal index out of
    /// range).
    fn end(&mut self, object: &mut Object, texcoords: usize, normals: usize) -> Option<()> {
        if !object.texcoord.accepted(texcoords) || !object.normal.accepted(normals) {
            return None;
        }
        *object = Object::default();
        self.object = self.object.checked_add(1)?;
        self.offset = self.vertices.len() as u64;
        Some(())
    }
}

/// The words of an ASCII text, line by line: what `str::lines` and
/// `str::split_ascii_whitespace` give, in one loop over the bytes.
struct Words<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Words<'a> {
    /// The line's next word; `None` at its end (the `\n` is left for [`Words::next_line`]).
    fn word(&mut self) -> Option<&'a [u8]> {
        let b = self.bytes;
        while self.at < b.len() && b[self.at] != b'\n' && b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        let start = self.at;
        while self.at < b.len() && !b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start).then(|| &b[start..self.at])
    }

    /// Skips the line's other words; `None` when the line ends in `\\` (a continuation line,
    /// which the general reader joins to the next).
    fn rest(&mut self) -> Option<()> {
        let mut last: &[u8] = b"";
        while let Some(w) = self.word() {
            last = w;
        }
        (!last.ends_with(b"\\")).then_some(())
    }

    fn next_line(&mut self) {
        if self.at < self.bytes.len() {
            self.at += 1;
        }
    }
}

/// [`parse_with`] for ASCII text without a vertical tab, in one loop over its bytes (the same
/// records read the same way: the tests compare the two).
fn parse_ascii(text: &[u8]) -> Option<Read> {
    let mut positions: Vec<Point3<f64>> = Vec::with_capacity(text.len() / 64);
    let (mut texcoords, mut normals) = (0usize, 0usize);
    let mut object = Object::default();
    let mut out = Output::new(text.len());
    let mut corners: Vec<u64> = Vec::with_capacity(8);
    let mut words = Words { bytes: text, at: 0 };
    while words.at < text.len() {
        let line_start = words.at;
        match words.word() {
            Some(b"v") => {
                let mut c = [0.0; 3];
                for x in &mut c {
                    *x = float(words.word()?)?;
                }
                if words.word().is_some() || !c.iter().all(|x| x.is_finite()) {
                    return None;
                }
                positions.push(Point3::new(c[0], c[1], c[2]));
            }
            Some(b"vt") => {
                for _ in 0..2 {
                    float(words.word()?)?;
                }
                words.rest()?;
                texcoords += 1;
            }
            Some(b"vn") => {
                for _ in 0..3 {
                    float(words.word()?)?;
                }
                words.rest()?;
                normals += 1;
            }
            Some(b"f") => {
                corners.clear();
                while let Some(word) = words.word() {
                    corners.push(corner(word, &positions, (texcoords, normals), &mut object, &mut out)?);
                }
                if corners.len() < 3 {
                    return None;
                }
                object.faces = true;
                for j in 1..corners.len() - 1 {
                    out.triangles.push([corners[0], corners[j], corners[j + 1]]);
                }
            }
            Some(b"l") => return None,
            Some(b"o" | b"g") => {
                words.rest()?;
                if object.faces {
                    out.end(&mut object, texcoords, normals)?;
                }
            }
            Some(b"usemtl") => {
                words.rest()?;
                let line = &text[line_start..words.at];
                let name = line.iter().position(|&b| b == b' ').map_or(&line[..0], |k| &line[k + 1..]);
                if name.trim_ascii().is_empty() {
                    return None;
                }
            }
            _ => words.rest()?,
        }
        words.next_line();
    }
    out.end(&mut object, texcoords, normals)?;
    if out.triangles.is_empty() {
        return None;
    }
    Some((out.vertices, out.triangles))
}

/// `word` as `f64::from_str` reads it. A plain decimal of at most 15 digits (most of a scan's
/// coordinates) is read here by Clinger's fast path, as std's own parser reads it: the digits as
/// an integer and the power of ten are exact in f64, so their quotient is the correctly rounded
/// value; any other word goes to std.
fn float(word: &[u8]) -> Option<f64> {
    const POW10: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];
    let std_parse = || std::str::from_utf8(word).ok()?.parse::<f64>().ok();
    let (negative, body) = match word.first()? {
        b'-' => (true, &word[1..]),
        b'+' => (false, &word[1..]),
        _ => (false, word),
    };
    let (int, frac) = match body.iter().position(|&b| b == b'.') {
        Some(k) => (&body[..k], &body[k + 1..]),
        None => (body, &body[..0]),
    };
    if int.is_empty() || int.len() + frac.len() > 15 {
        return std_parse();
    }
    let mut m: u64 = 0;
    for part in [int, frac] {
        for &d in part {
            if !d.is_ascii_digit() {
                return std_parse();
            }
            m = m * 10 + u64::from(d - b'0');
        }
    }
    let x = m as f64 / POW10[frac.len()];
    Some(if negative { -x } else { x })
}

fn parse_with<'a, W: Iterator<Item = &'a str>>(text: &'a str, words_of: impl Fn(&'a str) -> W) -> Option<Read> {
    let mut positions: Vec<Point3<f64>> = Vec::with_capacity(text.len() / 64);
    let (mut texcoords, mut normals) = (0usize, 0usize);
    let mut object = Object::default();
    let mut out = Output::new(text.len());
    let mut corners: Vec<u64> = Vec::with_capacity(8);
    for line in text.lines() {
        let mut words = words_of(line);
        match words.next() {
            Some("v") => {
                let mut c = [0.0; 3];
                for x in &mut c {
                    *x = words.next()?.parse::<f64>().ok()?;
                }
                // A `w` or a colour, and a NaN, are the general reader's to handle.
                if words.next().is_some() || !c.iter().all(|x| x.is_finite()) {
                    return None;
                }
                positions.push(Point3::new(c[0], c[1], c[2]));
            }
            // tobj reads the first 2 (3) numbers of a `vt` (`vn`) and ignores the rest.
            Some("vt") => {
                for _ in 0..2 {
                    words.next()?.parse::<f64>().ok()?;
                }
                texcoords += 1;
            }
            Some("vn") => {
                for _ in 0..3 {
                    words.next()?.parse::<f64>().ok()?;
                }
                normals += 1;
            }
            Some("f") => {
                corners.clear();
                for word in words {
                    corners.push(corner(word.as_bytes(), &positions, (texcoords, normals), &mut object, &mut out)?);
                }
                if corners.len() < 3 {
                    return None;
                }
                object.faces = true;
                // Polygons fanned from their first corner, as tobj does.
                for j in 1..corners.len() - 1 {
                    out.triangles.push([corners[0], corners[j], corners[j + 1]]);
                }
            }
            Some("l") => return None,
            Some("o" | "g") if object.faces => out.end(&mut object, texcoords, normals)?,
            // tobj refuses a `usemtl` with no name after a space.
            Some("usemtl") if line.split_once(' ').is_none_or(|(_, name)| name.trim().is_empty()) => return None,
            _ => {}
        }
        // A line ending in `\` goes on on the next: the general reader joins them.
        if line.trim_end().ends_with('\\') {
            return None;
        }
    }
    out.end(&mut object, texcoords, normals)?;
    if out.triangles.is_empty() {
        return None;
    }
    Some((out.vertices, out.triangles))
}

/// A face corner `word` (`v`, `v/vt`, `v//vn`, `v/vt/vn`) as a vertex number of the output,
/// noting its texture and normal indices in `object` (against the `vt` and `vn` records so far).
fn corner(
    word: &[u8],
    positions: &[Point3<f64>],
    (texcoords, normals): (usize, usize),
    object: &mut Object,
    out: &mut Output,
) -> Option<u64> {
    let (v, rest) = match word.iter().position(|&b| b == b'/') {
        None => (word, None),
        Some(k) => (&word[..k], Some(&word[k + 1..])),
    };
    let number = out.corner(resolve(v, positions.len())?, positions)?;
    if let Some(rest) = rest {
        let mut parts = rest.split(|&b| b == b'/');
        object.texcoord.note(parts.next()?, texcoords)?;
        if let Some(vn) = parts.next() {
            object.normal.note(vn, normals)?;
        }
        // tobj reads at most 3 parts; empty ones after them are allowed.
        if parts.any(|p| !p.is_empty()) {
            return None;
        }
    }
    Some(number)
}

/// A 1-based OBJ index (negative: counted back from the last of `count` records so far) as a
/// 0-based one; `None` for what tobj refuses or reads as before the first record.
fn resolve(word: &[u8], count: usize) -> Option<usize> {
    resolve_number(integer(word)?, count)
}

/// `word` as `isize::from_str` reads it (a sign, then decimal digits), in a loop over its bytes
/// when it is short enough not to overflow.
fn integer(word: &[u8]) -> Option<isize> {
    let (negative, digits) = match word.first()? {
        b'-' => (true, &word[1..]),
        b'+' => (false, &word[1..]),
        _ => (false, word),
    };
    if digits.is_empty() || digits.len() > 18 {
        return std::str::from_utf8(word).ok()?.parse().ok();
    }
    let mut n: isize = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        n = n * 10 + isize::from(d - b'0');
    }
    Some(if negative { -n } else { n })
}

/// [`resolve`] of a parsed index.
fn resolve_number(i: isize, count: usize) -> Option<usize> {
    match i {
        0 => None,
        i if i > 0 => Some(i as usize - 1),
        i => count.checked_sub(i.unsigned_abs()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// `parse(text)` is what tobj reads, or gives the text to tobj; `Some` says which is expected.
    fn same_as_tobj(text: &str, fast: bool) {
        let general = super::super::read_obj_text(Path::new("t.obj"), text);
        match parse(text) {
            Some((vertices, faces)) => {
                assert!(fast, "read by dina's reader, expected to go to tobj: {text:?}");
                let general = general.unwrap_or_else(|e| panic!("tobj refuses what dina's reader read: {e}\n{text}"));
                assert_eq!(vertices, general.vertices, "{text:?}");
                assert_eq!(faces, general.faces, "{text:?}");
                assert!(general.warnings.is_empty());
            }
            None => assert!(!fast, "given to tobj, expected to be read: {text:?}"),
        }
    }

    const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

    #[test]
    fn the_common_records_read_as_tobj_reads_them() {
        same_as_tobj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", true);
        same_as_tobj(&format!("{QUAD}f 1 2 3 4\n"), true);
        same_as_tobj(&format!("{QUAD}v 0.5 2 0\nf 1 2 3 5 4\n"), true);
        // Vertices numbered in the order faces first use them; unused ones dropped.
        same_as_tobj(&format!("{QUAD}v 9 9 9\nf 4 2 3\nf 3 1 4\n"), true);
        same_as_tobj(&format!("{QUAD}f -4 -3 -2\nv 2 2 2\nf -1 -2 -3\n"), true);
        same_as_tobj(
            &format!("{QUAD}vt 0 0\nvt 1 0\nvn 0 0 1\nf 1/1/1 2/2/1 3/1/1\nf 1//1 3//1 4//1\nf 1/2 3/1 4/-1\n"),
            true,
        );
        same_as_tobj(&format!("{QUAD}f 1/1/1/ 2 3\n"), true);
        // Objects and groups: each numbers its vertices afresh; shared ones appear in both.
        same_as_tobj(&format!("o a\n{QUAD}f 1 2 3\ng b c\nf 1 3 4\no\ng\nf 4 3 2\n"), true);
        same_as_tobj(
            &format!(
                "# made by hand é\r\nmtllib x.mtl\r\n{}s off\r\nusemtl m\r\nf 1 2 3\r\n\r\n",
                QUAD.replace('\n', "\r\n")
            ),
            true,
        );
        same_as_tobj(&format!("{QUAD}f\t1  2\t 3 \nvp 1 2\np 1\nfoo bar\n#\n"), true);
        // A face before its vertices (tobj resolves indices at the object's end): tobj's.
        same_as_tobj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", false);
        same_as_tobj("v 1e-3 -2.5E+2 .5\nv +1 -0 5.\nv 0.1000000000000000055511151231257827 1 1\nf 1 2 3\n", true);
        // Texture and normal indices out of range are ignored by tobj when there are none.
        same_as_tobj(&format!("{QUAD}f 1/7/9 2/7/9 3/0/-5\n"), true);
        // Non-ASCII words, and white space that only Unicode calls so, split as tobj splits them.
        same_as_tobj(&format!("{QUAD}f 1\u{a0}2 3 4\n"), true);
        same_as_tobj(&format!("{QUAD}f 1\u{b}2\u{b}3\n"), true);
    }

    #[test]
    fn everything_else_goes_to_tobj() {
        for text in [
            format!("{QUAD}f 1 2\nf 1 2 3\n"),
            format!("{QUAD}l 1 2\nf 1 2 3\n"),
            format!("{QUAD}v 1 2 3 0.5\nf 1 2 5\n"),
            format!("{QUAD}v 1 2 3 0.5 0.5 0.5\nf 1 2 5\n"),
            format!("{QUAD}v 1 2 3 4 5\nf 1 2 3\n"),
            format!("{QUAD}f 1 2 \\\n 3\n"),
            format!("{QUAD}f 1 2 5\n"),
            format!("{QUAD}f 0 1 2\n"),
            format!("{QUAD}f -5 1 2\n"),
            format!("{QUAD}f 1 2 x\n"),
            format!("{QUAD}f 1 2 3.0\n"),
            format!("{QUAD}f 1/1/1/1 2 3\n"),
            format!("{QUAD}f /1 2 3\n"),
            format!("{QUAD}vt 0 0\nf 1/2 2/1 3/1\n"),
            format!("{QUAD}vt 0 0\nf 1/0 2/1 3/1\n"),
            format!("{QUAD}vn 0 0 1\nf 1//-2 2//1 3//1\n"),
            format!("{QUAD}vt 0\nf 1 2 3\n"),
            format!("{QUAD}vn 0 0 x\nf 1 2 3\n"),
            format!("{QUAD}v nan 0 0\nf 1 2 3\n"),
            format!("{QUAD}v 1 inf 0\nf 1 2 3\n"),
            format!("{QUAD}v 1 2\nf 1 2 3\n"),
            format!("{QUAD}v 1 2 zz\nf 1 2 3\n"),
            format!("{QUAD}usemtl\nf 1 2 3\n"),
            format!("{QUAD}usemtl\tm\nf 1 2 3\n"),
            format!("{QUAD}f 1 2 99999999999999999999\n"),
            QUAD.to_string(),
            String::new(),
            "# nothing\n".to_string(),
        ] {
            same_as_tobj(&text, false);
        }
    }

    #[test]
    fn floats_read_as_f64_reads_them() {
        let mut words: Vec<String> = [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.000000",
            "5.",
            ".5",
            "-.5",
            "+.",
            ".",
            "-",
            "",
            "1e5",
            "1.5E-3",
            "inf",
            "-nan",
            "0.1",
            "0.3",
            "123456789012345",
            "1234567890123456",
            "12345678.9012345",
            "1234567.89012345",
            "1.2.3",
            "1,5",
            "0x10",
            "9007199254740993",
            "-0.012100",
            "0.000000000000001",
            "00000000000000.1",
        ]
        .iter()
        .map(|w| w.to_string())
        .collect();
        let mut state = 0x9e3779b97f4a7c15u64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let digits = format!("{}", state % 10u64.pow((state >> 60) as u32 % 16 + 1));
            let point = (state >> 40) as usize % (digits.len() + 1);
            let sign = ["", "-", "+"][(state >> 20) as usize % 3];
            words.push(format!("{sign}{}.{}", &digits[..point], &digits[point..]));
        }
        for w in &words {
            let std = w.parse::<f64>().ok();
            assert_eq!(float(w.as_bytes()).map(f64::to_bits), std.map(f64::to_bits), "{w:?}");
        }
    }

    #[test]
    fn integers_read_as_isize_reads_them() {
        for w in [
            "0",
            "1",
            "-1",
            "+7",
            "-",
            "+",
            "",
            "12a",
            "007",
            "-0",
            "+-1",
            "1 ",
            "9223372036854775807",
            "9223372036854775808",
            "-9223372036854775808",
            "123456789012345678",
            "999999999999999999",
            "1234567890123456789",
            "-000000000000000000000000001",
        ] {
            assert_eq!(integer(w.as_bytes()), w.parse::<isize>().ok(), "{w:?}");
        }
    }

    #[test]
    fn random_texts_never_panic_and_agree_with_tobj() {
        // Lines drawn from a small vocabulary of good records, now and then a bad one.
        let good = [
            "v 0 0 0",
            "v 1 0 0",
            "v 0 1 0",
            "v 0 0 1",
            "v 1 1 1",
            "f 1 2 3",
            "f -1 -2 -3",
            "f 1 2 3 4 5",
            "f 2/1 3/1 4/1",
            "f 1//1 2//1 3//1",
            "f 5 6 7",
            "vt 0.5 0.5",
            "vn 0 0 1",
            "o x",
            "g",
            "s 1",
            "usemtl a",
            "# c",
            "",
            "v -0.012100 1.5e-3 +7.",
            "v\t.5 \t2\r -0.0",
            "f 1/1/1 2/1/1 3/1/1  \r",
            "v 123456789.123456 0.1000000000000000055511151231257827 1e300",
            "\x0c f 4 3 2",
            "mtllib a b.mtl",
        ];
        let bad = [
            "f 0 1 2",
            "f 1 2",
            "l 1 2",
            "v 1 2 3 1",
            "f 1/9 2 3",
            "f 1 2 x",
            "v 1 2",
            "vt 1 2 \\",
            "# x \\",
            "usemtl ",
            "v 1 2 1e999",
        ];
        let mut state = 0x2545f4914f6cdd1du64;
        let mut draw = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        let mut read = 0;
        for k in 0..3000 {
            // Most texts start with the vertices their faces use; the others may not.
            let mut text = if k % 4 == 0 { String::new() } else { QUAD.repeat(2) };
            for _ in 0..12 {
                text.push_str(if draw(30) == 0 { bad[draw(bad.len())] } else { good[draw(good.len())] });
                text.push('\n');
            }
            let general = super::super::read_obj_text(Path::new("t.obj"), &text);
            // The ASCII words and the Unicode ones agree on ASCII text.
            assert_eq!(parse(&text), parse_with(&text, str::split_whitespace), "{text}");
            if let Some((vertices, faces)) = parse(&text) {
                read += 1;
                let general = general.unwrap_or_else(|e| panic!("{e}\n{text}"));
                assert_eq!((vertices, faces), (general.vertices, general.faces), "{text}");
            }
        }
        assert!(read > 1000, "{read} of the texts read by dina's reader");
    }
}
