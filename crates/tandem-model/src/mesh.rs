//! Triangle-mesh readers for OBJ (text) and STL (ASCII and binary), from bytes, and the
//! checks that turn a mesh into collision geometry ([`prepare_mesh`]).
//!
//! The model does no IO: the caller (CLI, tests) reads the file and hands over its bytes.
//!
//! **Limits** (so that no input can take unbounded memory): a mesh file may hold at most
//! [`MAX_MESH_FILE_BYTES`] bytes, [`MAX_MESH_TRIANGLES`] triangles (checked against a binary
//! STL's header count before anything is allocated, and while counting faces in OBJ / ASCII
//! STL) and [`MAX_MESH_VERTICES`] vertices. After the scene's `scale`, every coordinate must
//! lie within ±[`MAX_MESH_COORDINATE`] m and the mesh's largest side must be at least
//! [`MIN_MESH_EXTENT`] m.
//!
//! **Degenerate triangles** (two equal corners after welding, or exactly zero area) are
//! dropped; a mesh with nothing left is an error ([`MeshError::AllDegenerate`]).
//!
//! **Closed meshes are solids.** [`prepare_mesh`] welds exactly equal vertices and checks that
//! every edge is shared by exactly two triangles that run along it in opposite directions
//! (watertight and consistently oriented) and that the mesh encloses a volume. Such a mesh is
//! *closed*: its inside is part of the obstacle. A mesh wound inside out (negative signed
//! volume) is reversed. Any other mesh is *open* and stays a surface.

use thiserror::Error;

/// Most triangles a mesh file may hold.
pub const MAX_MESH_TRIANGLES: usize = 2_000_000;
/// Most vertices a mesh file may hold (three per triangle, as an unwelded STL has).
pub const MAX_MESH_VERTICES: usize = 3 * MAX_MESH_TRIANGLES;
/// Largest mesh file, bytes (512 MiB): readers of mesh files stop there.
pub const MAX_MESH_FILE_BYTES: u64 = 512 * 1024 * 1024;
/// Smallest largest side of a mesh after scale, metres.
pub const MIN_MESH_EXTENT: f64 = 1e-9;
/// Largest absolute vertex coordinate after scale, metres.
pub const MAX_MESH_COORDINATE: f64 = 1e9;

/// A triangle mesh as plain data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions, metres (after the scene's scale).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// What is wrong with a mesh file or its geometry.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum MeshError {
    /// The file has no bytes.
    #[error("the file is empty")]
    Empty,
    /// The file name ends neither in `.obj` nor in `.stl`.
    #[error("unknown mesh format (expected a .obj or .stl file)")]
    UnknownFormat,
    /// The file is larger than [`MAX_MESH_FILE_BYTES`].
    #[error("the file has {size} bytes, more than the limit of {limit}")]
    TooLarge {
        /// Its size, bytes.
        size: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// A text format (OBJ, ASCII STL) that is not UTF-8: binary data, not a mesh.
    #[error("not a text mesh file: invalid UTF-8 at byte {offset}")]
    NotText {
        /// Byte offset of the first invalid sequence.
        offset: usize,
    },
    /// A vertex line with fewer than three coordinates.
    #[error("line {line}: a vertex needs 3 coordinates")]
    MissingCoordinate {
        /// 1-based line.
        line: usize,
    },
    /// A coordinate that is not a number.
    #[error("line {line}: coordinate '{token}' is not a number")]
    BadNumber {
        /// 1-based line.
        line: usize,
        /// The token.
        token: String,
    },
    /// A vertex with a NaN or infinite coordinate (text formats).
    #[error("line {line}: vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// 1-based line.
        line: usize,
        /// 1-based vertex number in the file.
        vertex: usize,
    },
    /// A vertex with a NaN or infinite coordinate (binary STL).
    #[error("facet {facet}: a vertex has a non-finite coordinate")]
    NonFiniteFacet {
        /// 1-based facet number.
        facet: usize,
    },
    /// An OBJ face index that is not an integer.
    #[error("line {line}: face index '{token}' is not an integer")]
    BadIndex {
        /// 1-based line.
        line: usize,
        /// The token.
        token: String,
    },
    /// An OBJ face index naming a vertex not defined (yet).
    #[error("line {line}: face index {index} out of range (have {vertices} vertices)")]
    IndexOutOfRange {
        /// 1-based line.
        line: usize,
        /// The index as written.
        index: i64,
        /// Vertices defined so far.
        vertices: usize,
    },
    /// A face with fewer than three corners.
    #[error("line {line}: a face needs at least 3 vertices, got {count}")]
    ShortFace {
        /// 1-based line.
        line: usize,
        /// Corners given.
        count: usize,
    },
    /// An ASCII STL facet without exactly three vertices.
    #[error("line {line}: facet has {count} vertices, expected 3")]
    FacetVertices {
        /// 1-based line of `endfacet`.
        line: usize,
        /// Vertices given.
        count: usize,
    },
    /// More triangles than [`MAX_MESH_TRIANGLES`].
    #[error("more than {limit} triangles (at least {count})")]
    TooManyTriangles {
        /// Triangles declared or counted so far.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// More vertices than [`MAX_MESH_VERTICES`].
    #[error("more than {limit} vertices (at least {count})")]
    TooManyVertices {
        /// Vertices counted so far.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// A binary STL shorter than its 84-byte header.
    #[error("binary STL is {len} bytes, shorter than its 84-byte header")]
    StlHeader {
        /// File size.
        len: usize,
    },
    /// A binary STL shorter than its header's triangle count says.
    #[error(
        "binary STL header declares {declared} triangles ({needed} bytes) but the file has {len} bytes: truncated, or not an STL file"
    )]
    StlTruncated {
        /// Triangles in the header.
        declared: usize,
        /// Bytes they need.
        needed: usize,
        /// File size.
        len: usize,
    },
    /// No triangle at all.
    #[error("mesh has no triangles")]
    NoTriangles,
    /// A triangle naming a vertex that does not exist.
    #[error("triangle {triangle} uses vertex index {index} but the mesh has {vertices} vertices")]
    BadTriangle {
        /// 0-based triangle.
        triangle: usize,
        /// The index.
        index: u32,
        /// Vertices.
        vertices: usize,
    },
    /// Every triangle is degenerate (zero area).
    #[error("all {count} triangles are degenerate (zero area)")]
    AllDegenerate {
        /// Triangles in the file.
        count: usize,
    },
    /// `scale` is not a positive finite number.
    #[error("mesh scale must be a positive finite number, got {scale:e}")]
    BadScale {
        /// The scale.
        scale: f64,
    },
    /// A coordinate beyond ±[`MAX_MESH_COORDINATE`] (or not finite) after scale.
    #[error("with scale {scale:e}, a vertex coordinate is {value:e} m, beyond ±{limit:e} m")]
    TooFar {
        /// The scale.
        scale: f64,
        /// The coordinate.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// The mesh is smaller than [`MIN_MESH_EXTENT`] after scale.
    #[error("with scale {scale:e}, the mesh's largest side is {extent:e} m, below {limit:e} m")]
    TooSmall {
        /// The scale.
        scale: f64,
        /// Largest side of its bounds.
        extent: f64,
        /// The limit.
        limit: f64,
    },
}

/// Parses a mesh from bytes, choosing the format by the file extension (`.obj` or `.stl`).
pub fn parse_mesh(name: &str, bytes: &[u8]) -> Result<TriangleMesh, MeshError> {
    let lower = name.to_ascii_lowercase();
    let is_obj = lower.ends_with(".obj");
    if !is_obj && !lower.ends_with(".stl") {
        return Err(MeshError::UnknownFormat);
    }
    if bytes.is_empty() {
        return Err(MeshError::Empty);
    }
    if bytes.len() as u64 > MAX_MESH_FILE_BYTES {
        return Err(MeshError::TooLarge {
            size: bytes.len() as u64,
            limit: MAX_MESH_FILE_BYTES,
        });
    }
    let mesh = if is_obj {
        parse_obj(bytes)?
    } else {
        parse_stl(bytes)?
    };
    validate(&mesh)?;
    Ok(mesh)
}

fn validate(mesh: &TriangleMesh) -> Result<(), MeshError> {
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoTriangles);
    }
    let n = mesh.vertices.len();
    for (i, t) in mesh.triangles.iter().enumerate() {
        if let Some(&bad) = t.iter().find(|&&ix| ix as usize >= n) {
            return Err(MeshError::BadTriangle {
                triangle: i,
                index: bad,
                vertices: n,
            });
        }
    }
    Ok(())
}

fn text(bytes: &[u8]) -> Result<&str, MeshError> {
    std::str::from_utf8(bytes).map_err(|e| MeshError::NotText {
        offset: e.valid_up_to(),
    })
}

/// Reads three coordinates from `it` (line `line`, the file's `vertex`-th vertex).
fn read_vertex<'a>(
    it: &mut impl Iterator<Item = &'a str>,
    line: usize,
    vertex: usize,
) -> Result<[f64; 3], MeshError> {
    let mut v = [0.0f64; 3];
    for slot in v.iter_mut() {
        let tok = it.next().ok_or(MeshError::MissingCoordinate { line })?;
        *slot = tok.parse().map_err(|_| MeshError::BadNumber {
            line,
            token: tok.chars().take(32).collect(),
        })?;
    }
    if v.iter().any(|c| !c.is_finite()) {
        return Err(MeshError::NonFinite { line, vertex });
    }
    if vertex > MAX_MESH_VERTICES {
        return Err(MeshError::TooManyVertices {
            count: vertex,
            limit: MAX_MESH_VERTICES,
        });
    }
    Ok(v)
}

fn check_triangles(count: usize) -> Result<(), MeshError> {
    if count > MAX_MESH_TRIANGLES {
        return Err(MeshError::TooManyTriangles {
            count,
            limit: MAX_MESH_TRIANGLES,
        });
    }
    Ok(())
}

/// Resolves one OBJ face corner (`i`, `i/t`, `i//n`, `i/t/n`; negative = from the end).
fn obj_index(tok: &str, line: usize, vertices: usize) -> Result<u32, MeshError> {
    let first = tok.split('/').next().unwrap_or("");
    let i: i64 = first.parse().map_err(|_| MeshError::BadIndex {
        line,
        token: tok.chars().take(32).collect(),
    })?;
    let n = vertices as i64;
    let resolved = if i > 0 { i - 1 } else { n + i };
    if resolved < 0 || resolved >= n {
        return Err(MeshError::IndexOutOfRange {
            line,
            index: i,
            vertices,
        });
    }
    Ok(resolved as u32)
}

/// Parses the vertices (`v`) and faces (`f`, polygons fanned into triangles) of an OBJ file.
pub fn parse_obj(bytes: &[u8]) -> Result<TriangleMesh, MeshError> {
    let text = text(bytes)?;
    let mut mesh = TriangleMesh::default();
    let mut idx = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let v = read_vertex(&mut it, line_no, mesh.vertices.len() + 1)?;
                mesh.vertices.push(v);
            }
            Some("f") => {
                idx.clear();
                for tok in it {
                    idx.push(obj_index(tok, line_no, mesh.vertices.len())?);
                    if idx.len() > MAX_MESH_TRIANGLES + 2 {
                        break; // already too many triangles: refused below
                    }
                }
                if idx.len() < 3 {
                    return Err(MeshError::ShortFace {
                        line: line_no,
                        count: idx.len(),
                    });
                }
                check_triangles(mesh.triangles.len() + idx.len() - 2)?;
                for k in 1..idx.len() - 1 {
                    mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// Parses an ASCII or binary STL file (vertices are not welded here; see [`prepare_mesh`]).
pub fn parse_stl(bytes: &[u8]) -> Result<TriangleMesh, MeshError> {
    let looks_ascii = bytes.starts_with(b"solid")
        && std::str::from_utf8(bytes)
            .map(|t| t.contains("facet"))
            .unwrap_or(false);
    if looks_ascii {
        return parse_stl_ascii(bytes);
    }
    if bytes.len() < 84 {
        return Err(MeshError::StlHeader { len: bytes.len() });
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let need = count.saturating_mul(50).saturating_add(84);
    if bytes.len() < need {
        return Err(MeshError::StlTruncated {
            declared: count,
            needed: need,
            len: bytes.len(),
        });
    }
    check_triangles(count)?;
    let mut mesh = TriangleMesh {
        vertices: Vec::with_capacity(3 * count),
        triangles: Vec::with_capacity(count),
    };
    for (t, rec) in bytes[84..need].chunks_exact(50).enumerate() {
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let mut v = [0.0; 3];
            for (c, out) in v.iter_mut().enumerate() {
                let o = 12 + k * 12 + c * 4;
                *out = f64::from(f32::from_le_bytes([
                    rec[o],
                    rec[o + 1],
                    rec[o + 2],
                    rec[o + 3],
                ]));
            }
            if v.iter().any(|c| !c.is_finite()) {
                return Err(MeshError::NonFiniteFacet { facet: t + 1 });
            }
            *slot = mesh.vertices.len() as u32;
            mesh.vertices.push(v);
        }
        mesh.triangles.push(tri);
    }
    Ok(mesh)
}

fn parse_stl_ascii(bytes: &[u8]) -> Result<TriangleMesh, MeshError> {
    let text = text(bytes)?;
    let mut mesh = TriangleMesh::default();
    let mut pending = [0u32; 3];
    let mut corners = 0usize;
    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("vertex") => {
                let v = read_vertex(&mut it, line_no, mesh.vertices.len() + 1)?;
                if let Some(slot) = pending.get_mut(corners) {
                    *slot = mesh.vertices.len() as u32;
                    mesh.vertices.push(v);
                }
                corners += 1;
            }
            Some("endfacet") => {
                if corners != 3 {
                    return Err(MeshError::FacetVertices {
                        line: line_no,
                        count: corners,
                    });
                }
                check_triangles(mesh.triangles.len() + 1)?;
                mesh.triangles.push(pending);
                corners = 0;
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// What [`prepare_mesh`] found and did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshTopology {
    /// Watertight, consistently oriented and enclosing a volume: a solid.
    pub closed: bool,
    /// Edges not shared by exactly two triangles in opposite directions (boundary,
    /// non-manifold or inconsistently oriented edges); 0 for a closed mesh.
    pub open_edges: usize,
    /// The closed mesh was wound inside out and has been reversed.
    pub flipped: bool,
    /// Degenerate triangles dropped.
    pub dropped_degenerate: usize,
    /// Vertices removed by welding exact duplicates or because no triangle used them.
    pub removed_vertices: usize,
}

/// Scales a parsed mesh and makes it collision geometry: checks the scale, coordinates and
/// extent (see the module's limits), welds exactly equal vertices, drops unused vertices and
/// degenerate triangles, then finds whether the mesh is closed (and reverses it if it is
/// closed and inside out).
pub fn prepare_mesh(
    mut mesh: TriangleMesh,
    scale: f64,
) -> Result<(TriangleMesh, MeshTopology), MeshError> {
    if !scale.is_finite() || scale <= 0.0 {
        return Err(MeshError::BadScale { scale });
    }
    validate(&mesh)?;
    scale_and_check(&mut mesh, scale)?;
    let mut topo = MeshTopology {
        removed_vertices: weld(&mut mesh),
        ..MeshTopology::default()
    };
    let before = mesh.triangles.len();
    drop_degenerate(&mut mesh);
    topo.dropped_degenerate = before - mesh.triangles.len();
    if mesh.triangles.is_empty() {
        return Err(MeshError::AllDegenerate { count: before });
    }
    topo.open_edges = open_edges(&mesh.triangles);
    let ext = extent(&mesh.vertices);
    let volume = signed_volume(&mesh);
    topo.closed = topo.open_edges == 0 && volume.abs() > 1e-12 * ext * ext * ext;
    if topo.closed && volume < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
        topo.flipped = true;
    }
    Ok((mesh, topo))
}

fn scale_and_check(mesh: &mut TriangleMesh, scale: f64) -> Result<(), MeshError> {
    for v in &mut mesh.vertices {
        for c in v.iter_mut() {
            // `+ 0.0` turns -0.0 into 0.0, so that welding sees them equal.
            *c = *c * scale + 0.0;
            if !c.is_finite() || c.abs() > MAX_MESH_COORDINATE {
                return Err(MeshError::TooFar {
                    scale,
                    value: *c,
                    limit: MAX_MESH_COORDINATE,
                });
            }
        }
    }
    let ext = extent(&mesh.vertices);
    if ext.is_nan() || ext < MIN_MESH_EXTENT {
        return Err(MeshError::TooSmall {
            scale,
            extent: ext,
            limit: MIN_MESH_EXTENT,
        });
    }
    Ok(())
}

/// Largest side of the vertices' bounds.
fn extent(vertices: &[[f64; 3]]) -> f64 {
    (0..3)
        .map(|k| {
            let (lo, hi) = vertices
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v[k]), b.max(v[k])));
            hi - lo
        })
        .fold(0.0, f64::max)
}

fn cmp3(a: &[f64; 3], b: &[f64; 3]) -> std::cmp::Ordering {
    a[0].total_cmp(&b[0])
        .then(a[1].total_cmp(&b[1]))
        .then(a[2].total_cmp(&b[2]))
}

/// Merges exactly equal vertices and drops unused ones, keeping the first occurrences in
/// file order. Returns how many vertices were removed. Sort-based: deterministic.
fn weld(mesh: &mut TriangleMesh) -> usize {
    let n = mesh.vertices.len();
    let verts = &mesh.vertices;
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by(|&a, &b| cmp3(&verts[a as usize], &verts[b as usize]).then(a.cmp(&b)));
    let mut rep: Vec<u32> = (0..n as u32).collect();
    for w in 1..order.len() {
        let (prev, cur) = (order[w - 1] as usize, order[w] as usize);
        if verts[prev] == verts[cur] {
            rep[cur] = rep[prev];
        }
    }
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        for &i in t {
            used[rep[i as usize] as usize] = true;
        }
    }
    let mut new_ix = vec![u32::MAX; n];
    let mut kept = Vec::with_capacity(n);
    for i in 0..n {
        if used[i] {
            new_ix[i] = kept.len() as u32;
            kept.push(verts[i]);
        }
    }
    for t in &mut mesh.triangles {
        for i in t.iter_mut() {
            *i = new_ix[rep[*i as usize] as usize];
        }
    }
    let removed = n - kept.len();
    mesh.vertices = kept;
    removed
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Drops triangles with two equal corners or exactly zero area.
fn drop_degenerate(mesh: &mut TriangleMesh) {
    let v = &mesh.vertices;
    mesh.triangles.retain(|t| {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return false;
        }
        let (a, b, c) = (&v[t[0] as usize], &v[t[1] as usize], &v[t[2] as usize]);
        cross(&sub(b, a), &sub(c, a)) != [0.0; 3]
    });
}

/// Undirected edges that are not shared by exactly two triangles running along them in
/// opposite directions. Sort-based (no hashing).
fn open_edges(triangles: &[[u32; 3]]) -> usize {
    let mut directed: Vec<u64> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (u64::from(a) << 32) | u64::from(b))
        .collect();
    directed.sort_unstable();
    let count_of = |key: u64| {
        let lo = directed.partition_point(|&k| k < key);
        let hi = directed.partition_point(|&k| k <= key);
        hi - lo
    };
    let mut bad = 0;
    let mut i = 0;
    while i < directed.len() {
        let key = directed[i];
        let mut j = i;
        while j < directed.len() && directed[j] == key {
            j += 1;
        }
        let (a, b) = (key >> 32, key & 0xffff_ffff);
        let reverse = count_of((b << 32) | a);
        // Each undirected edge is judged once: from its smaller-first direction, or from
        // the other direction when that one does not occur.
        if (a < b || reverse == 0) && !(j - i == 1 && reverse == 1) {
            bad += 1;
        }
        i = j;
    }
    bad
}

/// Signed volume enclosed by the triangles (positive when they face outwards), about the
/// centre of the bounds for precision.
fn signed_volume(mesh: &TriangleMesh) -> f64 {
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let o = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| sub(&mesh.vertices[i as usize], &o));
            let n = cross(&b, &c);
            a[0] * n[0] + a[1] * n[1] + a[2] * n[2]
        })
        .sum::<f64>()
        / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE: &[u8] = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

    #[test]
    fn obj_quads_are_fanned_and_bad_indices_rejected() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let m = parse_mesh("a.obj", obj).expect("valid");
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(matches!(
            parse_mesh("a.obj", b"v 0 0 0\nf 1 2 3\n"),
            Err(MeshError::IndexOutOfRange {
                line: 2,
                index: 2,
                ..
            })
        ));
        assert!(matches!(
            parse_mesh("a.obj", b"v 0 0 x\n"),
            Err(MeshError::BadNumber { line: 1, .. })
        ));
        assert_eq!(parse_mesh("a.obj", b""), Err(MeshError::Empty));
        assert_eq!(parse_mesh("a.ply", obj), Err(MeshError::UnknownFormat));
        assert!(matches!(
            parse_mesh("a.obj", b"v 0 0 0\nv 1 nan 0\n"),
            Err(MeshError::NonFinite { line: 2, vertex: 2 })
        ));
    }

    #[test]
    fn stl_ascii_and_binary() {
        let ascii = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let m = parse_mesh("t.stl", ascii).expect("ascii");
        assert_eq!(m.triangles.len(), 1);
        let mut bin = vec![0u8; 80];
        bin.extend_from_slice(&1u32.to_le_bytes());
        bin.extend_from_slice(&[0u8; 12]);
        for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        bin.extend_from_slice(&[0u8; 2]);
        let m = parse_mesh("t.STL", &bin).expect("binary");
        assert_eq!(m.vertices[1], [1.0, 0.0, 0.0]);
        assert!(parse_mesh("t.stl", &bin[..100]).is_err());
        assert!(parse_mesh("t.stl", b"short").is_err());
        // A header claiming more triangles than the file holds is refused before allocating.
        bin[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            parse_mesh("t.stl", &bin),
            Err(MeshError::StlTruncated { .. })
        ));
    }

    #[test]
    fn a_cube_is_closed_and_inside_out_is_reversed() {
        let m = parse_mesh("c.obj", CUBE).expect("cube");
        let (p, t) = prepare_mesh(m.clone(), 2.0).expect("prepared");
        assert!(t.closed && !t.flipped && t.open_edges == 0, "{t:?}");
        assert!((signed_volume(&p) - 8.0).abs() < 1e-12);
        let mut inv = m.clone();
        for tri in &mut inv.triangles {
            tri.swap(0, 1);
        }
        let (p, t) = prepare_mesh(inv, 1.0).expect("prepared");
        assert!(t.closed && t.flipped);
        assert!((signed_volume(&p) - 1.0).abs() < 1e-12);
        // Missing a face (two triangles): 4 boundary edges.
        let mut open = m.clone();
        open.triangles.truncate(10);
        let (_, t) = prepare_mesh(open, 1.0).expect("prepared");
        assert!(!t.closed);
        assert_eq!(t.open_edges, 4);
        // One face flipped: inconsistent orientation.
        let mut bad = m;
        bad.triangles[0].swap(1, 2);
        let (_, t) = prepare_mesh(bad, 1.0).expect("prepared");
        assert!(!t.closed && t.open_edges > 0);
    }

    #[test]
    fn scale_extent_and_degenerate_limits() {
        let m = parse_mesh("c.obj", CUBE).expect("cube");
        assert!(matches!(
            prepare_mesh(m.clone(), 1e-308),
            Err(MeshError::TooSmall { .. })
        ));
        assert!(matches!(
            prepare_mesh(m.clone(), 1e300),
            Err(MeshError::TooFar { .. })
        ));
        assert!(matches!(
            prepare_mesh(m.clone(), f64::NAN),
            Err(MeshError::BadScale { .. })
        ));
        let flat =
            parse_mesh("f.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n").expect("parses");
        assert_eq!(
            prepare_mesh(flat, 1.0),
            Err(MeshError::AllDegenerate { count: 2 })
        );
    }
}
