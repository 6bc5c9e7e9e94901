//! dina's own reader of the PLY files that scanners and exporters write: `ascii`,
//! `binary_little_endian` or `binary_big_endian`, a `vertex` element (any scalar properties,
//! `x`, `y` and `z` among them) and then a `face` element (a `vertex_indices` or `vertex_index`
//! list among its properties), with comments and `obj_info` lines. It gives what ply-rs gives
//! (the same parse of each number by its declared type, polygons fanned the same way), several
//! times faster: ply-rs keeps every element as a map from property names to values.
//!
//! Anything else (another element, a property it cannot read, a number out of its type's range,
//! a short or long line or body, a negative index) makes it give up: the file then goes to
//! ply-rs, which reads it or says what is wrong.

use crate::geometry::Point3;

/// Positions and triangles (0-based indices, not yet checked against the vertex count).
type Read = (Vec<Point3<f64>>, Vec<[u64; 3]>);

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn named(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// A word of an ASCII body, parsed as its type is: ply-rs takes the words of its grammar's
    /// numbers ([`is_number`]) and parses them with `str::parse`.
    fn parse(self, word: &str) -> Option<f64> {
        if !is_number(word.as_bytes()) {
            return None;
        }
        Some(match self {
            Self::I8 => word.parse::<i8>().ok()? as f64,
            Self::U8 => word.parse::<u8>().ok()? as f64,
            Self::I16 => word.parse::<i16>().ok()? as f64,
            Self::U16 => word.parse::<u16>().ok()? as f64,
            Self::I32 => word.parse::<i32>().ok()? as f64,
            Self::U32 => word.parse::<u32>().ok()? as f64,
            Self::F32 => word.parse::<f32>().ok()? as f64,
            Self::F64 => word.parse::<f64>().ok()?,
        })
    }

    /// The value at the start of `bytes` in a binary body.
    fn decode(self, bytes: &[u8], little: bool) -> Option<f64> {
        let b = bytes.get(..self.size())?;
        macro_rules! num {
            ($t:ty) => {{
                let a = b.try_into().ok()?;
                (if little { <$t>::from_le_bytes(a) } else { <$t>::from_be_bytes(a) }) as f64
            }};
        }
        Some(match self {
            Self::I8 => b[0] as i8 as f64,
            Self::U8 => b[0] as f64,
            Self::I16 => num!(i16),
            Self::U16 => num!(u16),
            Self::I32 => num!(i32),
            Self::U32 => num!(u32),
            Self::F32 => num!(f32),
            Self::F64 => num!(f64),
        })
    }
}

/// Whether `w` is a number as ply-rs's grammar writes one: `[-+]?[0-9]+(.[0-9]+)?([eE][-+]?[0-9]+)?`
/// (no `inf`, `nan`, `.5` or `5.`).
fn is_number(w: &[u8]) -> bool {
    let digits = |i: usize| w[i.min(w.len())..].iter().take_while(|b| b.is_ascii_digit()).count();
    let mut i = usize::from(matches!(w.first(), Some(b'-' | b'+')));
    let d = digits(i);
    if d == 0 {
        return false;
    }
    i += d;
    if w.get(i) == Some(&b'.') {
        let d = digits(i + 1);
        if d == 0 {
            return false;
        }
        i += 1 + d;
    }
    if matches!(w.get(i), Some(b'e' | b'E')) {
        i += 1 + usize::from(matches!(w.get(i + 1), Some(b'-' | b'+')));
        let d = digits(i);
        if d == 0 {
            return false;
        }
        i += d;
    }
    i == w.len()
}

/// Whether `line` is laid out as ply-rs's grammar reads lines: words separated by spaces and
/// tabs, none before the first.
fn plain_words(line: &str) -> bool {
    !line.starts_with([' ', '\t']) && line.bytes().all(|b| b == b' ' || b == b'\t' || b.is_ascii_graphic())
}

/// Whether `name` is an identifier of ply-rs's grammar.
fn is_ident(name: &str) -> bool {
    let mut b = name.bytes();
    b.next().is_some_and(|c| c.is_ascii_alphabetic() || c == b'_')
        && b.all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'-')
}

/// A property: a scalar, or a list (its count's type, its items' type).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Property {
    Scalar(Scalar),
    List(Scalar, Scalar),
}

struct Element {
    count: usize,
    properties: Vec<Property>,
    /// Where x, y, z are (vertex) or the index list is (face) among the properties.
    wanted: Vec<usize>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Binary { little: bool },
}

/// A property of the header with its name.
type Named = (Property, String);

/// The header: format, the vertex and face elements, and where the body starts.
fn header(bytes: &[u8]) -> Option<(Format, Element, Element, usize)> {
    let mut format = None;
    let mut elements: Vec<(String, usize, Vec<Named>)> = Vec::new();
    let mut at = 0;
    let mut first = true;
    loop {
        let end = at + bytes.get(at..)?.iter().position(|&b| b == b'\n')?;
        let line = std::str::from_utf8(&bytes[at..end]).ok()?.trim_end_matches('\r');
        at = end + 1;
        // A comment may hold any text; every other line only plain words.
        if !(line.starts_with("comment") || line.starts_with("obj_info") || plain_words(line)) {
            return None;
        }
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if std::mem::take(&mut first) {
            if words != ["ply"] {
                return None;
            }
            continue;
        }
        match words.as_slice() {
            ["format", f, "1.0"] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { little: true },
                    "binary_big_endian" => Format::Binary { little: false },
                    _ => return None,
                })
            }
            ["comment", ..] | ["obj_info", ..] => {}
            ["element", name, n] => elements.push((name.to_string(), n.parse().ok()?, Vec::new())),
            ["property", .., name] if !is_ident(name) => return None,
            ["property", "list", c, i, name] => {
                let p = Property::List(Scalar::named(c)?, Scalar::named(i)?);
                elements.last_mut()?.2.push((p, name.to_string()));
            }
            ["property", t, name] => {
                elements.last_mut()?.2.push((Property::Scalar(Scalar::named(t)?), name.to_string()))
            }
            ["end_header"] => break,
            _ => return None,
        }
    }
    let [(vn, vc, vp), (fname, fc, fp)] = <[_; 2]>::try_from(elements).ok()?;
    if vn != "vertex" || fname != "face" {
        return None;
    }
    // A property named twice: ply-rs keeps the last one's value.
    let position = |props: &[Named], name: &str, scalar: bool| {
        let last = props.iter().rposition(|(_, n)| n == name)?;
        (matches!(props[last].0, Property::Scalar(_)) == scalar).then_some(last)
    };
    let xyz = ["x", "y", "z"].iter().map(|n| position(&vp, n, true)).collect::<Option<Vec<_>>>()?;
    let list = position(&fp, "vertex_indices", false).or_else(|| position(&fp, "vertex_index", false))?;
    let element = |count, props: Vec<Named>, wanted| Element {
        count,
        properties: props.into_iter().map(|(p, _)| p).collect(),
        wanted,
    };
    Some((format?, element(vc, vp, xyz), element(fc, fp, vec![list]), at))
}

/// The mesh `bytes` (a PLY file, its byte-order mark removed) hold, or `None` when it is
/// outside the subset above.
pub(super) fn parse(bytes: &[u8]) -> Option<Read> {
    let (format, vertex, face, body) = header(bytes)?;
    // Each element's values, in order; a list's items follow its count.
    let mut values: Vec<f64> = Vec::new();
    let mut vertices = Vec::with_capacity(vertex.count.min(1 << 24));
    let mut faces = Vec::with_capacity(face.count.min(1 << 24));
    let mut reader = Reader::new(format, &bytes[body..]);
    for _ in 0..vertex.count {
        reader.element(&vertex.properties, &mut values)?;
        let at = |k: usize| values[reader.offsets[vertex.wanted[k]]];
        vertices.push(Point3::new(at(0), at(1), at(2)));
    }
    for _ in 0..face.count {
        reader.element(&face.properties, &mut values)?;
        let start = reader.offsets[face.wanted[0]];
        let n = values[start] as usize;
        let idx = &values[start + 1..start + 1 + n];
        if idx.iter().any(|&i| i < 0.0) {
            return None;
        }
        for j in 1..n.saturating_sub(1) {
            faces.push([idx[0] as u64, idx[j] as u64, idx[j + 1] as u64]);
        }
    }
    reader.finished().then_some((vertices, faces))
}

/// Reads one element at a time from a body.
struct Reader<'a> {
    format: Format,
    body: &'a [u8],
    at: usize,
    /// Where each property of the last element starts in its values.
    offsets: Vec<usize>,
}

impl<'a> Reader<'a> {
    fn new(format: Format, body: &'a [u8]) -> Self {
        Self { format, body, at: 0, offsets: Vec::new() }
    }

    /// The next element's values into `values` (cleared first).
    fn element(&mut self, properties: &[Property], values: &mut Vec<f64>) -> Option<()> {
        values.clear();
        self.offsets.clear();
        match self.format {
            Format::Ascii => {
                // One element per line, every word used.
                let rest = self.body.get(self.at..)?;
                let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
                let line = std::str::from_utf8(&rest[..end]).ok()?;
                let line = line.strip_suffix('\r').unwrap_or(line);
                if !plain_words(line) {
                    return None;
                }
                self.at += end + 1;
                let mut words = line.split_ascii_whitespace();
                for p in properties {
                    self.offsets.push(values.len());
                    match *p {
                        Property::Scalar(t) => values.push(t.parse(words.next()?)?),
                        Property::List(c, t) => {
                            let n = c.parse(words.next()?)?;
                            values.push(n);
                            for _ in 0..n as usize {
                                values.push(t.parse(words.next()?)?);
                            }
                        }
                    }
                }
                words.next().is_none().then_some(())
            }
            Format::Binary { little } => {
                for p in properties {
                    self.offsets.push(values.len());
                    match *p {
                        Property::Scalar(t) => values.push(self.decode(t, little)?),
                        Property::List(c, t) => {
                            let n = self.decode(c, little)?;
                            if n < 0.0 {
                                return None;
                            }
                            values.push(n);
                            for _ in 0..n as usize {
                                values.push(self.decode(t, little)?);
                            }
                        }
                    }
                }
                Some(())
            }
        }
    }

    fn decode(&mut self, t: Scalar, little: bool) -> Option<f64> {
        let v = t.decode(self.body.get(self.at..)?, little)?;
        self.at += t.size();
        Some(v)
    }

    /// Whether the body ends here (an ASCII body may end in blank space).
    fn finished(&self) -> bool {
        let rest = self.body.get(self.at.min(self.body.len())..).unwrap_or(&[]);
        match self.format {
            Format::Ascii => rest.iter().all(|b| b.is_ascii_whitespace()),
            Format::Binary { .. } => rest.is_empty(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 255\n1 0 0 0\n0 1 0 0\n0.1 0.2 1e-1 7\n3 0 1 2\n4 0 1 2 3\n";

    #[test]
    fn reads_an_ascii_file_and_fans_polygons() {
        let (v, f) = parse(ASCII.as_bytes()).unwrap();
        assert_eq!(v.len(), 4);
        assert_eq!(v[3], Point3::new(0.1f32 as f64, 0.2f32 as f64, 1e-1f32 as f64));
        assert_eq!(f, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn reads_binary_files_of_either_order() {
        for little in [true, false] {
            let mut bytes = format!(
                "ply\nformat {} 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n",
                if little { "binary_little_endian" } else { "binary_big_endian" }
            )
            .into_bytes();
            for p in [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.5], [0.0, 1.0, -2.0]] {
                for x in p {
                    bytes.extend(if little { x.to_le_bytes() } else { x.to_be_bytes() });
                }
            }
            bytes.push(3);
            for i in [0u32, 1, 2] {
                bytes.extend(if little { i.to_le_bytes() } else { i.to_be_bytes() });
            }
            let (v, f) = parse(&bytes).unwrap();
            assert_eq!(v[2], Point3::new(0.0, 1.0, -2.0));
            assert_eq!(f, vec![[0, 1, 2]]);
            bytes.push(0);
            assert!(parse(&bytes).is_none(), "a byte after the last element");
        }
    }

    #[test]
    fn numbers_are_the_words_of_ply_rs_grammar() {
        for ok in ["0", "-1", "+2.5", "1e5", "1.25E-3", "007"] {
            assert!(is_number(ok.as_bytes()), "{ok}");
        }
        for bad in ["", "-", "inf", "nan", ".5", "5.", "1e", "1e+", "1.e3", "0x10", "1,5", "--1"] {
            assert!(!is_number(bad.as_bytes()), "{bad}");
        }
    }

    #[test]
    fn gives_up_outside_its_subset() {
        let cases = [
            ASCII.replace("element face 2", "element edge 1\nproperty int a\nelement face 2"),
            ASCII.replace("0 1 0 0\n", "0 1 0\n"),
            ASCII.replace("0 1 0 0\n", "0 1 0 0 9\n"),
            ASCII.replace("0 0 0 255", "0 0 0 256"),
            ASCII.replace("3 0 1 2", "3 0 -1 2"),
            ASCII.replace("property float z\n", ""),
            ASCII.replace("format ascii 1.0", "format ascii 2.0"),
            ASCII.replace("4 0 1 2 3\n", ""),
            ASCII.replace("ply\n", "plx\n"),
            ASCII.replace("end_header\n", ""),
            ASCII.replace("0 1 0 0\n", "inf 1 0 0\n"),
            ASCII.replace("0 1 0 0\n", " 0 1 0 0\n"),
            ASCII.replace("0 1 0 0\n", "0 1\x0c0 0\n"),
            ASCII.replace("property uchar red", "property uchar 1red"),
            ASCII.replace("element vertex 4", " element vertex 4"),
        ];
        for c in &cases {
            assert!(parse(c.as_bytes()).is_none(), "read:\n{c}");
        }
    }
}
