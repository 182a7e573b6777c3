//! Reader for PLY (Stanford polygon format) triangle meshes, as used by pbrt-v3's
//! `Shape "plymesh" "string filename" "mesh.ply"`.
//!
//! Supported: the `ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian 1.0`
//! formats; header lines `comment`, `obj_info`, `element`, `property <type> <name>`,
//! `property list <count type> <item type> <name>` and `end_header` (with `\n` or `\r\n`
//! line endings); every PLY scalar type under both its classic name (`char`, `uchar`,
//! `short`, `ushort`, `int`, `uint`, `float`, `double`) and its sized name (`int8` ...
//! `float64`).
//!
//! What is read:
//! - element `vertex`: `x`, `y`, `z` (required), `nx`, `ny`, `nz` (normals, when all three
//!   are present) and a texture coordinate pair, the first found of `(u, v)`, `(s, t)`,
//!   `(texture_u, texture_v)`, `(texture_s, texture_t)`;
//! - element `face`: the list property `vertex_indices` (or `vertex_index`). Triangles are
//!   kept, quads are split into `(0, 1, 2), (0, 2, 3)` and larger polygons are
//!   fan-triangulated around their first vertex; the input winding is kept.
//!
//! Every other property and element is skipped (in binary files by walking its lists).
//! Malformed or truncated input never panics: it yields a [`PlyError`] saying what was
//! expected, what was found and where (header line, data line, or byte offset).
//!
//! The whole file is read into memory and binary data is decoded with
//! `from_le_bytes` / `from_be_bytes`, without per-element allocation.

use std::fmt;
use std::path::Path;

/// A triangle mesh read from a PLY file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlyMesh {
    /// Vertex positions (`x`, `y`, `z`).
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals; present iff the vertex element has `nx`, `ny` and `nz`.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex texture coordinates; present iff the vertex element has one of the pairs
    /// `(u, v)`, `(s, t)`, `(texture_u, texture_v)`, `(texture_s, texture_t)`.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Triangle vertex indices, 3 per triangle, in the winding of the file's faces.
    pub indices: Vec<u32>,
}

/// Why a PLY file could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyError {
    /// Human-readable description: what was expected, what was found, and where.
    pub message: String,
}

impl PlyError {
    fn new(message: impl Into<String>) -> Self {
        PlyError {
            message: message.into(),
        }
    }
}

impl fmt::Display for PlyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for PlyError {}

type Result<T> = std::result::Result<T, PlyError>;

/// Reads and parses the PLY file at `path`.
///
/// I/O failures and parse errors are reported as a [`PlyError`] whose message starts with
/// the path.
pub fn read_ply(path: &Path) -> Result<PlyMesh> {
    let bytes = crate::fileio::read_regular_file(path)
        .map_err(|e| PlyError::new(format!("{}: cannot read PLY file: {e}", path.display())))?;
    parse_ply(&bytes).map_err(|e| PlyError::new(format!("{}: {}", path.display(), e.message)))
}

/// Parses a complete PLY file held in memory.
pub fn parse_ply(bytes: &[u8]) -> Result<PlyMesh> {
    let header = parse_header(bytes)?;
    let layout = MeshLayout::new(&header)?;
    let mut mesh = PlyMesh::default();
    match header.format {
        Format::Ascii => decode_ascii(bytes, &header, &layout, &mut mesh)?,
        Format::BinaryLittleEndian => decode_binary(bytes, &header, &layout, false, &mut mesh)?,
        Format::BinaryBigEndian => decode_binary(bytes, &header, &layout, true, &mut mesh)?,
    }
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------
// Header
// ---------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    fn from_name(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PropKind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Property {
    name: String,
    kind: PropKind,
    line: usize,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
    line: usize,
}

impl Element {
    /// Byte size of one instance if it has no list properties.
    fn fixed_stride(&self) -> Option<usize> {
        self.props.iter().try_fold(0usize, |acc, p| match p.kind {
            PropKind::Scalar(s) => Some(acc + s.size()),
            PropKind::List { .. } => None,
        })
    }

    fn find(&self, name: &str) -> Option<usize> {
        self.props.iter().position(|p| p.name == name)
    }

    /// How instances of this element are called in messages.
    fn noun(&self) -> String {
        match self.name.as_str() {
            "vertex" => "vertices".to_string(),
            "face" => "faces".to_string(),
            other => format!("'{other}' elements"),
        }
    }

    fn instance(&self) -> &str {
        &self.name
    }
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Byte offset of the first data byte (just after the `end_header` line).
    data_start: usize,
    /// Number of header lines, i.e. the line number of `end_header`.
    lines: usize,
}

/// Shows at most 40 bytes of `raw` as escaped text, for error messages.
fn show(raw: &[u8]) -> String {
    let cut = &raw[..raw.len().min(40)];
    let mut s: String = cut.escape_ascii().to_string();
    if raw.len() > cut.len() {
        s.push_str("...");
    }
    s
}

fn parse_header(bytes: &[u8]) -> Result<Header> {
    if bytes.is_empty() {
        return Err(PlyError::new(
            "not a PLY file: expected 'ply' on line 1, found an empty file",
        ));
    }
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut format: Option<Format> = None;
    let mut elements: Vec<Element> = Vec::new();

    loop {
        if pos >= bytes.len() {
            return Err(PlyError::new(format!(
                "header: expected 'end_header', file ends after line {line_no}"
            )));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        let mut raw = &bytes[pos..end];
        if let Some(stripped) = raw.strip_suffix(b"\r") {
            raw = stripped;
        }
        pos = (end + 1).min(bytes.len());
        line_no += 1;

        if line_no == 1 {
            if raw != b"ply" {
                return Err(PlyError::new(format!(
                    "not a PLY file: expected 'ply' on line 1, found '{}'",
                    show(raw)
                )));
            }
            continue;
        }
        let text = std::str::from_utf8(raw).map_err(|_| {
            PlyError::new(format!(
                "header line {line_no}: expected ASCII text, found '{}'",
                show(raw)
            ))
        })?;
        let words: Vec<&str> = text.split_ascii_whitespace().collect();
        let Some(&keyword) = words.first() else {
            continue; // tolerate blank header lines
        };
        match keyword {
            "comment" | "obj_info" => {}
            "format" => {
                if format.is_some() {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: duplicate 'format' line"
                    )));
                }
                if words.len() != 3 {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0', found '{text}'"
                    )));
                }
                let f = match words[1] {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLittleEndian,
                    "binary_big_endian" => Format::BinaryBigEndian,
                    other => {
                        return Err(PlyError::new(format!(
                            "header line {line_no}: unknown format '{other}', expected 'ascii', 'binary_little_endian' or 'binary_big_endian'"
                        )))
                    }
                };
                if words[2] != "1.0" && words[2] != "1" {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: unsupported PLY version '{}', expected '1.0'",
                        words[2]
                    )));
                }
                format = Some(f);
            }
            "element" => {
                if words.len() != 3 {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: expected 'element <name> <count>', found '{text}'"
                    )));
                }
                let count: usize = words[2].parse().map_err(|_| {
                    PlyError::new(format!(
                        "header line {line_no}: expected a non-negative element count, found '{}'",
                        words[2]
                    ))
                })?;
                if elements.iter().any(|e| e.name == words[1]) {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: duplicate element '{}'",
                        words[1]
                    )));
                }
                elements.push(Element {
                    name: words[1].to_string(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: 'property' before any 'element' line"
                    )));
                };
                let scalar = |name: &str| {
                    Scalar::from_name(name).ok_or_else(|| {
                        PlyError::new(format!(
                            "header line {line_no}: unknown property type '{name}', expected one of char, uchar, short, ushort, int, uint, float, double, int8, uint8, int16, uint16, int32, uint32, float32, float64"
                        ))
                    })
                };
                let (kind, name) = if words.get(1) == Some(&"list") {
                    if words.len() != 5 {
                        return Err(PlyError::new(format!(
                            "header line {line_no}: expected 'property list <count type> <item type> <name>', found '{text}'"
                        )));
                    }
                    let count = scalar(words[2])?;
                    let item = scalar(words[3])?;
                    if !count.is_integer() {
                        return Err(PlyError::new(format!(
                            "header line {line_no}: list count type must be an integer type, found '{}'",
                            words[2]
                        )));
                    }
                    (PropKind::List { count, item }, words[4])
                } else {
                    if words.len() != 3 {
                        return Err(PlyError::new(format!(
                            "header line {line_no}: expected 'property <type> <name>', found '{text}'"
                        )));
                    }
                    (PropKind::Scalar(scalar(words[1])?), words[2])
                };
                if element.find(name).is_some() {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: duplicate property '{name}' in element '{}'",
                        element.name
                    )));
                }
                element.props.push(Property {
                    name: name.to_string(),
                    kind,
                    line: line_no,
                });
            }
            "end_header" => {
                let Some(format) = format else {
                    return Err(PlyError::new(format!(
                        "header line {line_no}: expected a 'format' line before 'end_header'"
                    )));
                };
                return Ok(Header {
                    format,
                    elements,
                    data_start: pos,
                    lines: line_no,
                });
            }
            other => {
                return Err(PlyError::new(format!(
                    "header line {line_no}: unknown header keyword '{other}', expected comment, obj_info, format, element, property or end_header"
                )))
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Which properties make up the mesh
// ---------------------------------------------------------------------------------------

/// Indices (into the header's element list and their property lists) of the data we read.
struct MeshLayout {
    vertex_element: usize,
    face_element: usize,
    /// Property indices of x, y, z.
    position: [usize; 3],
    normal: Option<[usize; 3]>,
    uv: Option<[usize; 2]>,
    /// Property index of the face's vertex index list.
    face_indices: usize,
}

impl MeshLayout {
    fn new(header: &Header) -> Result<MeshLayout> {
        let vertex_element = header
            .elements
            .iter()
            .position(|e| e.name == "vertex")
            .ok_or_else(|| PlyError::new("header: expected an element named 'vertex'"))?;
        let face_element = header
            .elements
            .iter()
            .position(|e| e.name == "face")
            .ok_or_else(|| PlyError::new("header: expected an element named 'face'"))?;
        let vertex = &header.elements[vertex_element];
        let face = &header.elements[face_element];

        // A scalar vertex property by name; lists under these names are an error.
        let scalar = |name: &str| -> Result<Option<usize>> {
            match vertex.find(name) {
                None => Ok(None),
                Some(i) => match vertex.props[i].kind {
                    PropKind::Scalar(_) => Ok(Some(i)),
                    PropKind::List { .. } => Err(PlyError::new(format!(
                        "header line {}: vertex property '{name}' must be a scalar, found a list",
                        vertex.props[i].line
                    ))),
                },
            }
        };
        let mut position = [0usize; 3];
        for (slot, name) in position.iter_mut().zip(["x", "y", "z"]) {
            *slot = scalar(name)?.ok_or_else(|| {
                PlyError::new(format!(
                    "header line {}: element 'vertex' has no property '{name}' (x, y and z are required)",
                    vertex.line
                ))
            })?;
        }
        let normal = match (scalar("nx")?, scalar("ny")?, scalar("nz")?) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let mut uv = None;
        for (u, v) in [
            ("u", "v"),
            ("s", "t"),
            ("texture_u", "texture_v"),
            ("texture_s", "texture_t"),
        ] {
            if let (Some(a), Some(b)) = (scalar(u)?, scalar(v)?) {
                uv = Some([a, b]);
                break;
            }
        }

        let face_indices = face
            .find("vertex_indices")
            .or_else(|| face.find("vertex_index"))
            .ok_or_else(|| {
                PlyError::new(format!(
                    "header line {}: element 'face' has no list property 'vertex_indices' or 'vertex_index'",
                    face.line
                ))
            })?;
        let prop = &face.props[face_indices];
        match prop.kind {
            PropKind::List { item, .. } if item.is_integer() => {}
            PropKind::List { .. } => {
                return Err(PlyError::new(format!(
                    "header line {}: face property '{}' must have an integer item type, found a floating-point type",
                    prop.line, prop.name
                )))
            }
            PropKind::Scalar(_) => {
                return Err(PlyError::new(format!(
                    "header line {}: face property '{}' must be a list, found a scalar",
                    prop.line, prop.name
                )))
            }
        }
        Ok(MeshLayout {
            vertex_element,
            face_element,
            position,
            normal,
            uv,
            face_indices,
        })
    }
}

/// Capacity to reserve for `count` items when at least `min_bytes` input bytes back each
/// one: never more than the input could hold, so a lying header cannot exhaust memory.
fn capacity(count: usize, remaining: usize, min_bytes: usize) -> usize {
    count.min(remaining / min_bytes.max(1))
}

/// Validates a vertex index read for face `face`; `at` describes the location.
fn check_index(face: usize, value: i64, n_vertices: usize, at: impl Fn() -> String) -> Result<u32> {
    if value < 0 || value as u64 >= n_vertices as u64 {
        return Err(PlyError::new(format!(
            "face {face}: vertex index {value} out of range, expected 0..{n_vertices} ({})",
            at()
        )));
    }
    Ok(value as u32)
}

// ---------------------------------------------------------------------------------------
// Binary bodies
// ---------------------------------------------------------------------------------------

/// Reads `N` bytes at `off`, or `None` past the end of `data`.
#[inline(always)]
fn bytes_at<const N: usize>(data: &[u8], off: usize) -> Option<[u8; N]> {
    data.get(off..off.checked_add(N)?)?.try_into().ok()
}

macro_rules! decode_as {
    ($data:expr, $off:expr, $big:expr, $t:ty, $n:literal) => {
        bytes_at::<$n>($data, $off).map(|b| {
            if $big {
                <$t>::from_be_bytes(b)
            } else {
                <$t>::from_le_bytes(b)
            }
        })
    };
}

/// Decodes a scalar of type `ty` at byte `off` as `f64`.
#[inline(always)]
fn read_f64(data: &[u8], off: usize, ty: Scalar, big: bool) -> Option<f64> {
    Some(match ty {
        Scalar::I8 => decode_as!(data, off, big, i8, 1)? as f64,
        Scalar::U8 => decode_as!(data, off, big, u8, 1)? as f64,
        Scalar::I16 => decode_as!(data, off, big, i16, 2)? as f64,
        Scalar::U16 => decode_as!(data, off, big, u16, 2)? as f64,
        Scalar::I32 => decode_as!(data, off, big, i32, 4)? as f64,
        Scalar::U32 => decode_as!(data, off, big, u32, 4)? as f64,
        Scalar::F32 => decode_as!(data, off, big, f32, 4)? as f64,
        Scalar::F64 => decode_as!(data, off, big, f64, 8)?,
    })
}

/// Decodes an integer scalar of type `ty` at byte `off`; floating types yield `None`
/// (the header check rules them out where integers are required).
#[inline(always)]
fn read_int(data: &[u8], off: usize, ty: Scalar, big: bool) -> Option<i64> {
    Some(match ty {
        Scalar::I8 => decode_as!(data, off, big, i8, 1)? as i64,
        Scalar::U8 => decode_as!(data, off, big, u8, 1)? as i64,
        Scalar::I16 => decode_as!(data, off, big, i16, 2)? as i64,
        Scalar::U16 => decode_as!(data, off, big, u16, 2)? as i64,
        Scalar::I32 => decode_as!(data, off, big, i32, 4)? as i64,
        Scalar::U32 => decode_as!(data, off, big, u32, 4)? as i64,
        Scalar::F32 | Scalar::F64 => return None,
    })
}

/// Outcome of walking one binary element instance.
enum Walk {
    /// The instance ends at this byte offset.
    End(usize),
    /// The data ends inside the instance.
    Truncated,
    /// A list count is negative: (property index, count, byte offset of the count).
    NegativeCount(usize, i64, usize),
}

/// Walks the properties of one instance starting at byte `pos`, writing the byte offset of
/// each property (of the count, for lists) into `offsets`.
#[inline]
fn walk_instance(
    data: &[u8],
    mut pos: usize,
    props: &[Property],
    big: bool,
    offsets: &mut [usize],
) -> Walk {
    for (k, p) in props.iter().enumerate() {
        offsets[k] = pos;
        let size = match p.kind {
            PropKind::Scalar(s) => s.size(),
            PropKind::List { count, item } => {
                let Some(n) = read_int(data, pos, count, big) else {
                    return Walk::Truncated;
                };
                if n < 0 {
                    return Walk::NegativeCount(k, n, pos);
                }
                let Some(items) = usize::try_from(n)
                    .ok()
                    .and_then(|n| n.checked_mul(item.size()))
                else {
                    return Walk::Truncated;
                };
                count.size() + items
            }
        };
        match pos.checked_add(size) {
            Some(end) if end <= data.len() => pos = end,
            _ => return Walk::Truncated,
        }
    }
    Walk::End(pos)
}

fn truncated(el: &Element, done: usize, offset: usize) -> PlyError {
    PlyError::new(format!(
        "expected {} {}, file ends after {done} (byte offset {offset})",
        el.count,
        el.noun()
    ))
}

fn decode_binary(
    data: &[u8],
    header: &Header,
    layout: &MeshLayout,
    big: bool,
    mesh: &mut PlyMesh,
) -> Result<()> {
    let mut pos = header.data_start;
    let mut offsets: Vec<usize> = Vec::new();
    for (e, el) in header.elements.iter().enumerate() {
        offsets.clear();
        offsets.resize(el.props.len(), 0);
        if e == layout.vertex_element {
            pos = binary_vertices(data, pos, el, layout, big, &mut offsets, mesh)?;
        } else if e == layout.face_element {
            let n_vertices = header.elements[layout.vertex_element].count;
            pos = binary_faces(data, pos, el, layout, big, &mut offsets, n_vertices, mesh)?;
        } else {
            pos = binary_skip(data, pos, el, big, &mut offsets)?;
        }
    }
    Ok(())
}

fn negative_count(el: &Element, i: usize, k: usize, n: i64, off: usize) -> PlyError {
    PlyError::new(format!(
        "{} {i}: list property '{}' has negative count {n} (byte offset {off})",
        el.instance(),
        el.props[k].name
    ))
}

/// Skips all instances of an element; returns the offset after it.
fn binary_skip(
    data: &[u8],
    pos: usize,
    el: &Element,
    big: bool,
    offsets: &mut [usize],
) -> Result<usize> {
    let remaining = data.len() - pos;
    if let Some(stride) = el.fixed_stride() {
        return match stride.checked_mul(el.count) {
            Some(total) if total <= remaining => Ok(pos + total),
            _ => Err(truncated(el, remaining / stride.max(1), data.len())),
        };
    }
    let mut pos = pos;
    for i in 0..el.count {
        pos = match walk_instance(data, pos, &el.props, big, offsets) {
            Walk::End(end) => end,
            Walk::Truncated => return Err(truncated(el, i, data.len())),
            Walk::NegativeCount(k, n, off) => return Err(negative_count(el, i, k, n, off)),
        };
    }
    Ok(pos)
}

fn scalar_type(el: &Element, k: usize) -> Scalar {
    match el.props[k].kind {
        PropKind::Scalar(s) => s,
        // MeshLayout only selects scalar vertex properties.
        PropKind::List { count, .. } => count,
    }
}

fn binary_vertices(
    data: &[u8],
    start: usize,
    el: &Element,
    layout: &MeshLayout,
    big: bool,
    offsets: &mut [usize],
    mesh: &mut PlyMesh,
) -> Result<usize> {
    let remaining = data.len() - start;
    let stride = el.fixed_stride();
    if let Some(stride) = stride {
        // Fixed-size vertices: check the whole block once, then decode at fixed offsets.
        match stride.checked_mul(el.count) {
            Some(total) if total <= remaining => {}
            _ => return Err(truncated(el, remaining / stride.max(1), data.len())),
        }
        let mut off = 0;
        for (k, p) in el.props.iter().enumerate() {
            offsets[k] = off;
            if let PropKind::Scalar(s) = p.kind {
                off += s.size();
            }
        }
    }
    let cap = capacity(el.count, remaining, 3);
    let mut positions = Vec::with_capacity(cap);
    let mut normals = layout.normal.map(|_| Vec::with_capacity(cap));
    let mut uvs = layout.uv.map(|_| Vec::with_capacity(cap));
    let ty = |k: usize| scalar_type(el, k);
    let p_ty = layout.position.map(ty);
    let n_ty = layout.normal.map(|n| n.map(ty));
    let uv_ty = layout.uv.map(|t| t.map(ty));

    let mut pos = start;
    for i in 0..el.count {
        // `base` + offsets[k] is the byte offset of property k of vertex i.
        let (base, next) = match stride {
            Some(s) => (pos, pos + s),
            None => match walk_instance(data, pos, &el.props, big, offsets) {
                Walk::End(end) => (0, end),
                Walk::Truncated => return Err(truncated(el, i, data.len())),
                Walk::NegativeCount(k, n, off) => return Err(negative_count(el, i, k, n, off)),
            },
        };
        let read = |k: usize, t: Scalar| -> Result<f32> {
            read_f64(data, base + offsets[k], t, big)
                .map(|v| v as f32)
                .ok_or_else(|| truncated(el, i, data.len()))
        };
        let p = layout.position;
        positions.push([
            read(p[0], p_ty[0])?,
            read(p[1], p_ty[1])?,
            read(p[2], p_ty[2])?,
        ]);
        if let (Some(n), Some(nt), Some(out)) = (layout.normal, n_ty, normals.as_mut()) {
            out.push([read(n[0], nt[0])?, read(n[1], nt[1])?, read(n[2], nt[2])?]);
        }
        if let (Some(t), Some(tt), Some(out)) = (layout.uv, uv_ty, uvs.as_mut()) {
            out.push([read(t[0], tt[0])?, read(t[1], tt[1])?]);
        }
        pos = next;
    }
    mesh.positions = positions;
    mesh.normals = normals;
    mesh.uvs = uvs;
    Ok(pos)
}

#[allow(clippy::too_many_arguments)]
fn binary_faces(
    data: &[u8],
    start: usize,
    el: &Element,
    layout: &MeshLayout,
    big: bool,
    offsets: &mut [usize],
    n_vertices: usize,
    mesh: &mut PlyMesh,
) -> Result<usize> {
    let k = layout.face_indices;
    let PropKind::List {
        count: count_ty,
        item: item_ty,
    } = el.props[k].kind
    else {
        return Err(PlyError::new("internal: face index property is not a list"));
    };
    let item_size = item_ty.size();
    let remaining = data.len() - start;
    let mut indices = Vec::with_capacity(capacity(el.count, remaining, 4) * 3);
    let mut pos = start;
    for i in 0..el.count {
        pos = match walk_instance(data, pos, &el.props, big, offsets) {
            Walk::End(end) => end,
            Walk::Truncated => return Err(truncated(el, i, data.len())),
            Walk::NegativeCount(kk, n, off) => return Err(negative_count(el, i, kk, n, off)),
        };
        // The walk validated that the whole list lies inside `data`.
        let count_off = offsets[k];
        let n = read_int(data, count_off, count_ty, big).unwrap_or(0);
        if n < 3 {
            return Err(PlyError::new(format!(
                "face {i}: expected at least 3 vertex indices, found {n} (byte offset {count_off})"
            )));
        }
        let first = count_off + count_ty.size();
        let index = |j: usize| -> Result<u32> {
            let off = first + j * item_size;
            let v =
                read_int(data, off, item_ty, big).ok_or_else(|| truncated(el, i, data.len()))?;
            check_index(i, v, n_vertices, || format!("byte offset {off}"))
        };
        let i0 = index(0)?;
        let mut prev = index(1)?;
        for j in 2..n as usize {
            let cur = index(j)?;
            indices.extend_from_slice(&[i0, prev, cur]);
            prev = cur;
        }
    }
    mesh.indices = indices;
    Ok(pos)
}

// ---------------------------------------------------------------------------------------
// ASCII bodies
// ---------------------------------------------------------------------------------------

/// Whitespace-separated tokens of an ASCII body, with line numbers.
struct Tokens<'a> {
    data: &'a [u8],
    pos: usize,
    /// Line of the next unread byte.
    line: usize,
    /// Line of the token most recently returned.
    token_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<&'a [u8]> {
        let d = self.data;
        while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
            if d[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= d.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < d.len() && !d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        self.token_line = self.line;
        Some(&d[start..self.pos])
    }
}

fn ascii_truncated(el: &Element, done: usize, line: usize) -> PlyError {
    PlyError::new(format!(
        "expected {} {}, file ends after {done} (line {line})",
        el.count,
        el.noun()
    ))
}

fn parse_f32(tok: &[u8]) -> Option<f32> {
    std::str::from_utf8(tok).ok()?.parse::<f32>().ok()
}

fn parse_int(tok: &[u8]) -> Option<i64> {
    std::str::from_utf8(tok).ok()?.parse::<i64>().ok()
}

fn decode_ascii(
    data: &[u8],
    header: &Header,
    layout: &MeshLayout,
    mesh: &mut PlyMesh,
) -> Result<()> {
    let mut tokens = Tokens {
        data,
        pos: header.data_start,
        line: header.lines + 1,
        token_line: header.lines + 1,
    };
    let n_vertices = header.elements[layout.vertex_element].count;
    let mut values: Vec<f32> = Vec::new();
    for (e, el) in header.elements.iter().enumerate() {
        if el.props.is_empty() {
            continue; // instances without properties occupy no tokens
        }
        let remaining = data.len() - tokens.pos.min(data.len());
        let is_vertex = e == layout.vertex_element;
        let is_face = e == layout.face_element;
        let cap = capacity(el.count, remaining, 2 * el.props.len());
        if is_vertex {
            mesh.positions = Vec::with_capacity(cap);
            mesh.normals = layout.normal.map(|_| Vec::with_capacity(cap));
            mesh.uvs = layout.uv.map(|_| Vec::with_capacity(cap));
            values.clear();
            values.resize(el.props.len(), 0.0);
        }
        if is_face {
            mesh.indices = Vec::with_capacity(capacity(el.count, remaining, 8) * 3);
        }
        for i in 0..el.count {
            for (k, p) in el.props.iter().enumerate() {
                let missing = |t: &Tokens| ascii_truncated(el, i, t.line);
                let tok = tokens.next().ok_or_else(|| missing(&tokens))?;
                match p.kind {
                    PropKind::Scalar(_) => {
                        if is_vertex {
                            values[k] = parse_f32(tok).ok_or_else(|| {
                                PlyError::new(format!(
                                    "vertex {i}, property '{}': expected a number, found '{}' (line {})",
                                    p.name,
                                    show(tok),
                                    tokens.token_line
                                ))
                            })?;
                        }
                    }
                    PropKind::List { .. } => {
                        let n = parse_int(tok).ok_or_else(|| {
                            PlyError::new(format!(
                                "{} {i}, list property '{}': expected an integer count, found '{}' (line {})",
                                el.instance(),
                                p.name,
                                show(tok),
                                tokens.token_line
                            ))
                        })?;
                        if n < 0 {
                            return Err(PlyError::new(format!(
                                "{} {i}: list property '{}' has negative count {n} (line {})",
                                el.instance(),
                                p.name,
                                tokens.token_line
                            )));
                        }
                        if is_face && k == layout.face_indices {
                            ascii_face(&mut tokens, el, i, n, n_vertices, &mut mesh.indices)?;
                        } else {
                            for _ in 0..n {
                                tokens.next().ok_or_else(|| missing(&tokens))?;
                            }
                        }
                    }
                }
            }
            if is_vertex {
                let p = layout.position;
                mesh.positions
                    .push([values[p[0]], values[p[1]], values[p[2]]]);
                if let (Some(n), Some(out)) = (layout.normal, mesh.normals.as_mut()) {
                    out.push([values[n[0]], values[n[1]], values[n[2]]]);
                }
                if let (Some(t), Some(out)) = (layout.uv, mesh.uvs.as_mut()) {
                    out.push([values[t[0]], values[t[1]]]);
                }
            }
        }
    }
    Ok(())
}

fn ascii_face(
    tokens: &mut Tokens,
    el: &Element,
    i: usize,
    n: i64,
    n_vertices: usize,
    indices: &mut Vec<u32>,
) -> Result<()> {
    if n < 3 {
        return Err(PlyError::new(format!(
            "face {i}: expected at least 3 vertex indices, found {n} (line {})",
            tokens.token_line
        )));
    }
    let index = |tokens: &mut Tokens| -> Result<u32> {
        let tok = tokens
            .next()
            .ok_or_else(|| ascii_truncated(el, i, tokens.line))?;
        let v = parse_int(tok).ok_or_else(|| {
            PlyError::new(format!(
                "face {i}: expected an integer vertex index, found '{}' (line {})",
                show(tok),
                tokens.token_line
            ))
        })?;
        let line = tokens.token_line;
        check_index(i, v, n_vertices, || format!("line {line}"))
    };
    let i0 = index(tokens)?;
    let mut prev = index(tokens)?;
    for _ in 2..n {
        let cur = index(tokens)?;
        indices.extend_from_slice(&[i0, prev, cur]);
        prev = cur;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Builds binary PLY bodies in either byte order.
    struct Writer {
        big: bool,
        out: Vec<u8>,
    }

    impl Writer {
        fn new(header: &str, big: bool) -> Writer {
            Writer {
                big,
                out: header.as_bytes().to_vec(),
            }
        }
        fn f32(&mut self, v: f32) -> &mut Self {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
            self
        }
        fn f64(&mut self, v: f64) -> &mut Self {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
            self
        }
        fn i32(&mut self, v: i32) -> &mut Self {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
            self
        }
        fn u16(&mut self, v: u16) -> &mut Self {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
            self
        }
        fn i16(&mut self, v: i16) -> &mut Self {
            let b = if self.big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            self.out.extend_from_slice(&b);
            self
        }
        fn u8(&mut self, v: u8) -> &mut Self {
            self.out.push(v);
            self
        }
    }

    fn err(bytes: &[u8]) -> String {
        match parse_ply(bytes) {
            Ok(m) => panic!("expected an error, parsed {m:?}"),
            Err(e) => e.message,
        }
    }

    fn assert_contains(message: &str, parts: &[&str]) {
        for p in parts {
            assert!(
                message.contains(p),
                "message {message:?} does not contain {p:?}"
            );
        }
    }

    const QUAD_POSITIONS: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 1.0],
    ];
    /// A quad (0 1 2 3) and a triangle (0 1 4).
    const QUAD_INDICES: [u32; 9] = [0, 1, 2, 0, 2, 3, 0, 1, 4];

    #[test]
    fn ascii_with_normals_uvs_and_quads() {
        let text = "ply\nformat ascii 1.0\ncomment made by hand\nobj_info nothing\n\
            element vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
            property float nx\nproperty float ny\nproperty float nz\n\
            property float u\nproperty float v\n\
            element face 2\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0  0 0 1  0 0\n1 0 0  0 0 1  1 0\n1 1 0  0 0 1  1 1\n0 1 0  0 0 1  0 1\n\
            0.5 0.5 1  0 1 0  0.5 0.25\n4 0 1 2 3\n3 0 1 4\n";
        let m = parse_ply(text.as_bytes()).unwrap();
        assert_eq!(m.positions, QUAD_POSITIONS);
        assert_eq!(m.indices, QUAD_INDICES);
        let n = m.normals.unwrap();
        assert_eq!(n.len(), 5);
        assert_eq!(n[0], [0.0, 0.0, 1.0]);
        assert_eq!(n[4], [0.0, 1.0, 0.0]);
        let uv = m.uvs.unwrap();
        assert_eq!(
            uv,
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.25]]
        );
    }

    #[test]
    fn ascii_without_normals_or_uvs() {
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\n\
            property double y\nproperty double z\nproperty float nx\nproperty float ny\n\
            property float u\nelement face 1\nproperty list int uint vertex_index\n\
            end_header\n1 2 3 0 0 9\n4 5 6 0 0 9\n7 8 9 0 0 9\n3 2 1 0\n";
        let m = parse_ply(text.as_bytes()).unwrap();
        assert_eq!(
            m.positions,
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
        );
        assert_eq!(m.normals, None, "nz is missing");
        assert_eq!(m.uvs, None, "v is missing");
        assert_eq!(m.indices, vec![2, 1, 0]);
    }

    #[test]
    fn crlf_header_and_pentagon_fan() {
        let text = "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\n\
            property float y\r\nproperty float z\r\nelement face 1\r\n\
            property list uchar uint vertex_indices\r\nend_header\r\n\
            0 0 0\r\n1 0 0\r\n2 1 0\r\n1 2 0\r\n0 1 0\r\n5 0 1 2 3 4\r\n";
        let m = parse_ply(text.as_bytes()).unwrap();
        assert_eq!(m.positions.len(), 5);
        assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3, 0, 3, 4]);
    }

    #[test]
    fn uv_name_variants() {
        for (u, v) in [
            ("s", "t"),
            ("texture_u", "texture_v"),
            ("texture_s", "texture_t"),
        ] {
            let text = format!(
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                 property float z\nproperty float {u}\nproperty float {v}\nelement face 1\n\
                 property list uchar int vertex_indices\nend_header\n\
                 0 0 0 0.25 0.5\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n"
            );
            let m = parse_ply(text.as_bytes()).unwrap();
            assert_eq!(m.uvs.unwrap()[0], [0.25, 0.5], "{u},{v}");
        }
    }

    /// The same mesh as `ascii_with_normals_uvs_and_quads` without uvs, in binary, with
    /// colours, an extra face list, and extra elements before, between and after.
    fn binary_with_extras(big: bool, int_counts: bool) -> Vec<u8> {
        let count = if int_counts { "int" } else { "uchar" };
        let header = format!(
            "ply\nformat {} 1.0\ncomment extras everywhere\n\
             element material 2\nproperty list uchar float rgb\nproperty int id\n\
             element vertex 5\nproperty float x\nproperty uchar red\nproperty double y\n\
             property float z\nproperty short nx\nproperty ushort ny\nproperty float nz\n\
             property list uchar int weights\n\
             element edge 1\nproperty int vertex1\nproperty int vertex2\n\
             element face 2\nproperty list int short face_indices\n\
             property list {count} uint vertex_indices\nproperty uchar flags\n\
             element tail 3\nproperty float w\nend_header\n",
            if big {
                "binary_big_endian"
            } else {
                "binary_little_endian"
            }
        );
        let mut w = Writer::new(&header, big);
        // material: [list of 3 floats, id], [empty list, id]
        w.u8(3).f32(1.0).f32(0.5).f32(0.25).i32(7);
        w.u8(0).i32(8);
        for (i, p) in QUAD_POSITIONS.iter().enumerate() {
            w.f32(p[0]).u8(200).f64(p[1] as f64).f32(p[2]);
            w.i16(-(i as i16)).u16(i as u16).f32(0.5);
            // A list of i weights.
            w.u8(i as u8);
            for _ in 0..i {
                w.i32(99);
            }
        }
        w.i32(0).i32(1);
        let faces: [&[u32]; 2] = [&[0, 1, 2, 3], &[0, 1, 4]];
        for f in faces {
            w.i32(2).i16(-5).i16(6);
            if int_counts {
                w.i32(f.len() as i32);
            } else {
                w.u8(f.len() as u8);
            }
            for &i in f {
                w.i32(i as i32);
            }
            w.u8(1);
        }
        w.f32(1.0).f32(2.0).f32(3.0);
        w.out
    }

    #[test]
    fn binary_both_endians_with_extra_properties_and_elements() {
        for big in [false, true] {
            for int_counts in [false, true] {
                let bytes = binary_with_extras(big, int_counts);
                let m = parse_ply(&bytes).unwrap();
                assert_eq!(m.positions, QUAD_POSITIONS, "big={big}");
                assert_eq!(m.indices, QUAD_INDICES, "big={big}");
                let n = m.normals.unwrap();
                for (i, n) in n.iter().enumerate() {
                    assert_eq!(*n, [-(i as f32), i as f32, 0.5]);
                }
                assert_eq!(m.uvs, None);
            }
        }
    }

    #[test]
    fn binary_all_scalar_types_and_sized_names() {
        let header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
            property int8 x\nproperty uint8 y\nproperty int16 z\nproperty uint16 u\n\
            property int32 v\nproperty uint32 a\nproperty float32 b\nproperty float64 c\n\
            element face 1\nproperty list uint16 int8 vertex_indices\nend_header\n";
        let mut w = Writer::new(header, false);
        for i in 0..3i32 {
            w.u8((-(i + 1)) as i8 as u8)
                .u8(250)
                .i16(-300 * i as i16)
                .u16(60000);
            w.i32(-70000).i32(5).f32(1.5).f64(2.5);
        }
        w.u16(3).u8(2).u8(1).u8(0);
        let m = parse_ply(&w.out).unwrap();
        assert_eq!(m.positions[0], [-1.0, 250.0, 0.0]);
        assert_eq!(m.positions[2], [-3.0, 250.0, -600.0]);
        assert_eq!(m.uvs.unwrap()[1], [60000.0, -70000.0]);
        assert_eq!(m.indices, vec![2, 1, 0]);
    }

    #[test]
    fn face_element_before_vertex_element() {
        let text =
            "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n\
            element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n\
            3 0 2 1\n0 0 0\n1 0 0\n0 1 0\n";
        let m = parse_ply(text.as_bytes()).unwrap();
        assert_eq!(m.indices, vec![0, 2, 1]);
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
    }

    fn small_header(format: &str) -> String {
        format!(
            "ply\nformat {format} 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        )
    }

    fn small_binary(big: bool) -> Vec<u8> {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let mut w = Writer::new(&small_header(fmt), big);
        for v in [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            w.f32(v);
        }
        w.u8(3).i32(0).i32(1).i32(2);
        w.out
    }

    #[test]
    fn error_bad_magic() {
        assert_contains(&err(b"plx\nformat ascii 1.0\n"), &["expected 'ply'", "plx"]);
        assert_contains(&err(b""), &["expected 'ply'", "empty"]);
        assert_contains(&err(b"\x89PNG\r\n"), &["expected 'ply'", "line 1"]);
    }

    #[test]
    fn error_unknown_format_and_version() {
        let m = err(b"ply\nformat binary_middle_endian 1.0\nend_header\n");
        assert_contains(&m, &["line 2", "unknown format 'binary_middle_endian'"]);
        let m = err(b"ply\nformat ascii 2.0\nend_header\n");
        assert_contains(&m, &["line 2", "version '2.0'"]);
        let m = err(b"ply\nelement vertex 0\nend_header\n");
        assert_contains(&m, &["'format'"]);
    }

    #[test]
    fn error_unknown_property_type() {
        let text = small_header("ascii").replace("property float y", "property float3 y");
        assert_contains(
            &err(text.as_bytes()),
            &["header line 5", "unknown property type 'float3'"],
        );
        let text = small_header("ascii").replace("list uchar int", "list float int");
        assert_contains(
            &err(text.as_bytes()),
            &["line 8", "count type must be an integer"],
        );
        let text = small_header("ascii").replace("list uchar int", "list uchar double");
        assert_contains(&err(text.as_bytes()), &["line 8", "integer item type"]);
    }

    #[test]
    fn error_missing_end_header() {
        let text = small_header("ascii").replace("end_header\n", "");
        assert_contains(
            &err(text.as_bytes()),
            &["expected 'end_header'", "after line 8"],
        );
        assert_contains(&err(b"ply\nformat ascii 1.0"), &["expected 'end_header'"]);
    }

    #[test]
    fn error_bad_header_lines() {
        let m = err(b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n");
        assert_contains(&m, &["header line 3", "element count", "-3"]);
        let m = err(b"ply\nformat ascii 1.0\nproperty float x\nend_header\n");
        assert_contains(&m, &["header line 3", "before any 'element'"]);
        let m = err(b"ply\nformat ascii 1.0\nvertices 3\nend_header\n");
        assert_contains(&m, &["header line 3", "unknown header keyword 'vertices'"]);
    }

    #[test]
    fn error_missing_required_properties() {
        let text = small_header("ascii").replace("property float y\n", "");
        assert_contains(&err(text.as_bytes()), &["no property 'y'", "line 3"]);
        let text = small_header("ascii").replace("vertex_indices", "corners");
        assert_contains(&err(text.as_bytes()), &["'vertex_indices'", "line 7"]);
        let text = small_header("ascii").replace("element face 1\n", "element faces 1\n");
        assert_contains(&err(text.as_bytes()), &["element named 'face'"]);
        let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\n\
            property float y\nproperty float z\nelement face 0\n\
            property list uchar int vertex_indices\nend_header\n";
        assert_contains(&err(text.as_bytes()), &["'x' must be a scalar"]);
    }

    #[test]
    fn error_truncated_binary() {
        for big in [false, true] {
            let full = small_binary(big);
            let header_len = full.len() - 3 * 12 - 13;
            // Cut inside the third vertex.
            let cut = &full[..header_len + 2 * 12 + 5];
            assert_contains(
                &err(cut),
                &["expected 3 vertices, file ends after 2", "byte offset"],
            );
            // Cut inside the face.
            let cut = &full[..full.len() - 2];
            assert_contains(&err(cut), &["expected 1 faces, file ends after 0"]);
            assert!(parse_ply(&full).is_ok());
        }
    }

    #[test]
    fn error_truncated_ascii() {
        let text = format!("{}0 0 0\n1 0 0\n0 1", small_header("ascii"));
        assert_contains(
            &err(text.as_bytes()),
            &["expected 3 vertices, file ends after 2", "line 12"],
        );
        let text = format!("{}0 0 0\n1 0 0\n0 1 0\n3 0 1", small_header("ascii"));
        assert_contains(
            &err(text.as_bytes()),
            &["expected 1 faces, file ends after 0"],
        );
    }

    #[test]
    fn error_index_out_of_range() {
        let text = format!(
            "{}0 0 0\n1 0 0\n0 1 0\n",
            small_header("ascii").replace("face 1", "face 2")
        ) + "3 0 1 2\n3 0 3 1\n";
        assert_contains(
            &err(text.as_bytes()),
            &["face 1", "vertex index 3 out of range", "0..3", "line 14"],
        );
        let mut bytes = small_binary(false);
        let n = bytes.len();
        bytes[n - 4..].copy_from_slice(&(-1i32).to_le_bytes());
        assert_contains(&err(&bytes), &["face 0", "vertex index -1", "byte offset"]);
    }

    #[test]
    fn error_small_faces_and_negative_counts() {
        let text = format!("{}0 0 0\n1 0 0\n0 1 0\n2 0 1\n", small_header("ascii"));
        assert_contains(&err(text.as_bytes()), &["face 0", "at least 3", "found 2"]);
        let header = small_header("ascii").replace("uchar int", "int int");
        let text = format!("{header}0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n");
        assert_contains(&err(text.as_bytes()), &["face 0", "negative count -3"]);

        let header = small_header("binary_little_endian").replace("uchar int", "short int");
        let mut w = Writer::new(&header, false);
        for _ in 0..9 {
            w.f32(0.0);
        }
        w.i16(-2).i32(0).i32(1).i32(2);
        assert_contains(
            &err(&w.out),
            &["face 0", "negative count -2", "byte offset"],
        );
    }

    #[test]
    fn error_bad_ascii_numbers() {
        let text = format!("{}0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", small_header("ascii"));
        assert_contains(
            &err(text.as_bytes()),
            &["vertex 1", "'y'", "zero", "line 11"],
        );
        let text = format!("{}0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", small_header("ascii"));
        assert_contains(&err(text.as_bytes()), &["face 0", "integer", "1.5"]);
    }

    #[test]
    fn read_ply_reports_path() {
        let missing = std::path::Path::new("/nonexistent/dir/mesh.ply");
        let e = read_ply(missing).unwrap_err();
        assert_contains(&e.message, &["/nonexistent/dir/mesh.ply"]);
        assert_contains(&e.to_string(), &["cannot read"]);

        let path = std::env::temp_dir().join(format!("ply_test_{}.ply", std::process::id()));
        std::fs::write(&path, small_binary(true)).unwrap();
        let m = read_ply(&path).unwrap();
        assert_eq!(m.indices, vec![0, 1, 2]);
        std::fs::write(&path, b"ply\nformat ascii 1.0\n").unwrap();
        let e = read_ply(&path).unwrap_err();
        assert!(e.message.starts_with(&path.display().to_string()));
        std::fs::remove_file(&path).unwrap();
    }

    /// Tiny deterministic xorshift64* generator.
    struct XorShift(u64);

    impl XorShift {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    #[test]
    fn robustness_truncation_and_mutation_never_panic() {
        let ascii =             "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\nproperty float y\r\n\
             property float z\r\nproperty float s\r\nproperty float t\r\nelement face 2\r\n\
             property list uchar int vertex_indices\r\nelement edge 1\r\n\
             property list uchar int pair\r\nend_header\r\n\
             0 0 0 0 0\r\n1 0 0 1 0\r\n1 1 0 1 1\r\n0 1 0 0 1\r\n0.5 0.5 1 0 0\r\n\
             4 0 1 2 3\r\n3 0 1 4\r\n2 0 1\r\n"
            .to_string();
        let inputs = [
            binary_with_extras(false, false),
            binary_with_extras(true, true),
            small_binary(false),
            ascii.into_bytes(),
        ];
        for input in &inputs {
            assert!(parse_ply(input).is_ok());
            for cut in 0..input.len() {
                // Must return (Ok for cuts in trailing whitespace), never panic.
                let _ = parse_ply(&input[..cut]);
            }
        }
        let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
        let interesting = [0u8, 1, 2, 3, 0x7f, 0x80, 0xff, b' ', b'\n', b'-', b'9'];
        for round in 0..20_000 {
            let mut bytes = inputs[round % inputs.len()].clone();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(bytes.len());
                bytes[at] = if rng.below(2) == 0 {
                    interesting[rng.below(interesting.len())]
                } else {
                    rng.next() as u8
                };
            }
            if rng.below(8) == 0 {
                let cut = rng.below(bytes.len());
                bytes.truncate(cut);
            }
            if let Ok(m) = parse_ply(&bytes) {
                let n = m.positions.len() as u32;
                assert!(m.indices.iter().all(|&i| i < n));
                assert_eq!(m.indices.len() % 3, 0);
            }
        }
    }

    #[test]
    fn huge_counts_fail_cleanly() {
        let header =
            small_header("binary_little_endian").replace("vertex 3", "vertex 18446744073709551615");
        let bytes = header.into_bytes();
        assert_contains(&err(&bytes), &["expected 18446744073709551615 vertices"]);
        let text = small_header("ascii").replace("face 1", "face 99999999999999");
        let text = format!("{text}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
        assert_contains(
            &err(text.as_bytes()),
            &["expected 99999999999999 faces, file ends after 1"],
        );
        let text = small_header("ascii").replace("uchar int", "uint int");
        let text = format!("{text}0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n");
        assert_contains(&err(text.as_bytes()), &["file ends after 0"]);
        let mut bytes = small_binary(false);
        let n = bytes.len();
        bytes[n - 13] = 255; // uchar count 255 with only 12 bytes of items
        assert_contains(&err(&bytes), &["expected 1 faces, file ends after 0"]);
    }
}
