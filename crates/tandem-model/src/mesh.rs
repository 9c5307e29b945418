//! Triangle-mesh readers for OBJ (text) and STL (ASCII and binary), from bytes.
//!
//! The model does no IO: the caller (CLI, tests) reads the file and hands over its bytes.

/// A triangle mesh as plain data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions, metres (after the scene's scale).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Parses a mesh from bytes, choosing the format by the file extension (`.obj` or `.stl`).
pub fn parse_mesh(name: &str, bytes: &[u8]) -> Result<TriangleMesh, String> {
    let lower = name.to_ascii_lowercase();
    let mesh = if lower.ends_with(".obj") {
        parse_obj(bytes)?
    } else if lower.ends_with(".stl") {
        parse_stl(bytes)?
    } else {
        return Err("unknown mesh format (expected a .obj or .stl file)".to_string());
    };
    validate(&mesh)?;
    Ok(mesh)
}

fn validate(mesh: &TriangleMesh) -> Result<(), String> {
    if mesh.triangles.is_empty() {
        return Err("mesh has no triangles".to_string());
    }
    if let Some(v) = mesh
        .vertices
        .iter()
        .find(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(format!("vertex {v:?} is not finite"));
    }
    let n = mesh.vertices.len() as u32;
    for (i, t) in mesh.triangles.iter().enumerate() {
        if let Some(bad) = t.iter().find(|&&ix| ix >= n) {
            return Err(format!(
                "triangle {i} uses vertex index {bad} but the mesh has {n} vertices"
            ));
        }
    }
    Ok(())
}

/// Parses the vertices (`v`) and faces (`f`, polygons fanned into triangles) of an OBJ file.
pub fn parse_obj(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))?;
    let mut mesh = TriangleMesh::default();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut v = [0.0; 3];
                for (k, slot) in v.iter_mut().enumerate() {
                    let tok = it
                        .next()
                        .ok_or_else(|| format!("line {}: vertex needs 3 coordinates", ln + 1))?;
                    *slot = tok.parse().map_err(|_| {
                        format!(
                            "line {}: coordinate {} '{tok}' is not a number",
                            ln + 1,
                            k + 1
                        )
                    })?;
                }
                mesh.vertices.push(v);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        format!("line {}: face index '{tok}' is not an integer", ln + 1)
                    })?;
                    let n = mesh.vertices.len() as i64;
                    let resolved = if i > 0 { i - 1 } else { n + i };
                    if resolved < 0 || resolved >= n {
                        return Err(format!(
                            "line {}: face index {i} out of range (have {n} vertices)",
                            ln + 1
                        ));
                    }
                    idx.push(resolved as u32);
                }
                if idx.len() < 3 {
                    return Err(format!("line {}: a face needs at least 3 vertices", ln + 1));
                }
                for k in 1..idx.len() - 1 {
                    mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// Parses an ASCII or binary STL file (vertices are not welded).
pub fn parse_stl(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let looks_ascii = bytes.starts_with(b"solid")
        && std::str::from_utf8(bytes)
            .map(|t| t.contains("facet"))
            .unwrap_or(false);
    if looks_ascii {
        return parse_stl_ascii(bytes);
    }
    if bytes.len() < 84 {
        return Err(format!(
            "binary STL is {} bytes, shorter than its 84-byte header",
            bytes.len()
        ));
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let need = 84usize.saturating_add(count.saturating_mul(50));
    if bytes.len() < need {
        return Err(format!(
            "binary STL declares {count} triangles ({need} bytes) but has {} bytes",
            bytes.len()
        ));
    }
    let mut mesh = TriangleMesh::default();
    for t in 0..count {
        let base = 84 + t * 50 + 12;
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let mut v = [0.0; 3];
            for (c, out) in v.iter_mut().enumerate() {
                let o = base + k * 12 + c * 4;
                *out =
                    f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
            }
            *slot = mesh.vertices.len() as u32;
            mesh.vertices.push(v);
        }
        mesh.triangles.push(tri);
    }
    Ok(mesh)
}

fn parse_stl_ascii(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))?;
    let mut mesh = TriangleMesh::default();
    let mut pending: Vec<u32> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("vertex") => {
                let mut v = [0.0; 3];
                for slot in v.iter_mut() {
                    let tok = it
                        .next()
                        .ok_or_else(|| format!("line {}: vertex needs 3 coordinates", ln + 1))?;
                    *slot = tok
                        .parse()
                        .map_err(|_| format!("line {}: '{tok}' is not a number", ln + 1))?;
                }
                pending.push(mesh.vertices.len() as u32);
                mesh.vertices.push(v);
            }
            Some("endfacet") => {
                if pending.len() != 3 {
                    return Err(format!(
                        "line {}: facet has {} vertices, expected 3",
                        ln + 1,
                        pending.len()
                    ));
                }
                mesh.triangles.push([pending[0], pending[1], pending[2]]);
                pending.clear();
            }
            _ => {}
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_are_fanned_and_bad_indices_rejected() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let m = parse_mesh("a.obj", obj).expect("valid");
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(parse_mesh("a.obj", b"v 0 0 0\nf 1 2 3\n").is_err());
        assert!(parse_mesh("a.obj", b"v 0 0 x\n").is_err());
        assert!(parse_mesh("a.obj", b"").is_err());
        assert!(parse_mesh("a.ply", obj).is_err());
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
    }
}
