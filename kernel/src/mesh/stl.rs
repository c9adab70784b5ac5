//! STL reading from `&[u8]`, ASCII or binary, without allocation: each facet is handed to a sink.
//!
//! Format (the de-facto standard, 3D Systems 1989):
//! - binary: 80-byte header, u32 little-endian triangle count n, then n records of 50 bytes:
//!   normal (3 × f32 LE), three vertices (9 × f32 LE), u16 attribute; the file is 84 + 50 n bytes;
//! - ASCII: `solid [name]`, then per facet `facet normal nx ny nz`, `outer loop`, three
//!   `vertex x y z`, `endloop`, `endfacet`, and `endsolid [name]`; tokens separated by any
//!   whitespace; several solids may follow each other.
//!
//! Detection: a file whose size is exactly 84 + 50 n for the count in its header is binary (some
//! binary headers begin with "solid"); otherwise a file beginning with `solid` is ASCII; anything
//! else is binary and checked for truncation.

use super::MeshError;
use crate::math::Vec3;

/// A facet as read: vertices scaled to metres, the file's normal (unscaled, maybe zero), and the
/// 1-based line of its `facet` keyword (0 in a binary file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    pub vertices: [Vec3; 3],
    pub normal: Vec3,
    pub line: usize,
}

/// Whether `bytes` will be read as binary STL.
pub fn is_binary(bytes: &[u8]) -> bool {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            return true;
        }
    }
    !starts_with_solid(bytes)
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
    bytes[start..].starts_with(b"solid")
}

/// Reads every facet of `bytes`, scaling coordinates by `scale` (metres per file unit), and calls
/// `sink` with each in file order. Returns the number of facets.
pub fn read(bytes: &[u8], scale: f64, sink: &mut dyn FnMut(usize, Facet) -> Result<(), MeshError>) -> Result<usize, MeshError> {
    if is_binary(bytes) { read_binary(bytes, scale, sink) } else { read_ascii(bytes, scale, sink) }
}

fn read_binary(bytes: &[u8], scale: f64, sink: &mut dyn FnMut(usize, Facet) -> Result<(), MeshError>) -> Result<usize, MeshError> {
    if bytes.len() < 84 {
        return Err(MeshError::Truncated { triangles: 0, expected_bytes: 84, found_bytes: bytes.len() });
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let expected = n.saturating_mul(50).saturating_add(84);
    // NOTE: trailing bytes after the last record are tolerated (some exporters pad); fewer are not.
    if bytes.len() < expected {
        return Err(MeshError::Truncated { triangles: n, expected_bytes: expected, found_bytes: bytes.len() });
    }
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
    let v = |o: usize| Vec3::new(f(o), f(o + 4), f(o + 8));
    for i in 0..n {
        let o = 84 + 50 * i;
        let normal = v(o);
        let vertices = [v(o + 12) * scale, v(o + 24) * scale, v(o + 36) * scale];
        sink(i, Facet { vertices, normal, line: 0 })?;
    }
    Ok(n)
}

/// Whitespace-separated tokens with their 1-based line numbers.
struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<(&'a [u8], usize)> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            if b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= b.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some((&b[start..self.pos], self.line))
    }

    /// Skips the rest of the current line (a solid's name may hold spaces).
    fn skip_line(&mut self) {
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
    }

    fn keyword(&mut self, word: &'static str) -> Result<usize, MeshError> {
        match self.next() {
            Some((t, line)) if t.eq_ignore_ascii_case(word.as_bytes()) => Ok(line),
            Some((_, line)) => Err(MeshError::Malformed { line, expected: word }),
            None => Err(MeshError::Malformed { line: self.line, expected: word }),
        }
    }

    fn number(&mut self, expected: &'static str) -> Result<f64, MeshError> {
        let (t, line) = self.next().ok_or(MeshError::Malformed { line: self.line, expected })?;
        core::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or(MeshError::Malformed { line, expected })
    }

    fn vec3(&mut self, expected: &'static str) -> Result<Vec3, MeshError> {
        Ok(Vec3::new(self.number(expected)?, self.number(expected)?, self.number(expected)?))
    }
}

fn read_ascii(bytes: &[u8], scale: f64, sink: &mut dyn FnMut(usize, Facet) -> Result<(), MeshError>) -> Result<usize, MeshError> {
    let mut tk = Tokens { bytes, pos: 0, line: 1 };
    let mut n = 0;
    let mut solids = 0;
    loop {
        match tk.next() {
            None if solids > 0 => return Ok(n),
            None => return Err(MeshError::Malformed { line: tk.line, expected: "solid" }),
            Some((t, _)) if t.eq_ignore_ascii_case(b"solid") => tk.skip_line(),
            Some((_, line)) => return Err(MeshError::Malformed { line, expected: "solid" }),
        }
        solids += 1;
        loop {
            let (t, line) = tk.next().ok_or(MeshError::Malformed { line: tk.line, expected: "facet or endsolid" })?;
            if t.eq_ignore_ascii_case(b"endsolid") {
                tk.skip_line();
                break;
            }
            if !t.eq_ignore_ascii_case(b"facet") {
                return Err(MeshError::Malformed { line, expected: "facet or endsolid" });
            }
            tk.keyword("normal")?;
            let normal = tk.vec3("three numbers after 'facet normal'")?;
            tk.keyword("outer")?;
            tk.keyword("loop")?;
            let mut vertices = [Vec3::ZERO; 3];
            for v in vertices.iter_mut() {
                tk.keyword("vertex")?;
                *v = tk.vec3("three numbers after 'vertex'")? * scale;
            }
            tk.keyword("endloop")?;
            tk.keyword("endfacet")?;
            sink(n, Facet { vertices, normal, line })?;
            n += 1;
        }
    }
}
