//! Reading scene files from disk (the model itself does no IO).

use anyhow::{Context, Result};
use std::fs::File;
use std::io::Read;
use std::path::{Component, Path};
use tandem_model::mesh::MAX_MESH_FILE_BYTES;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};

/// The built-in default scene (environment 1 of the paper), embedded in the binary.
pub const DEFAULT_SCENE_NAME: &str = "env1.toml";
/// Its text.
pub const DEFAULT_SCENE: &str = include_str!("../../../experiments/scenes/env1.toml");

/// Resolves a mesh path written in a scene, relative to the scene's folder, and reads it.
/// Refused, with the reason: absolute paths and `..` (a scene, or a recording's attachment,
/// cannot reach elsewhere); anything but a regular file once symlinks are followed (a FIFO
/// would block, `/dev/zero` would never end); files larger than
/// [`MAX_MESH_FILE_BYTES`] (512 MiB), checked on the metadata and again while reading.
pub fn read_mesh(scene_dir: &Path, name: &str) -> std::result::Result<Vec<u8>, String> {
    let rel = Path::new(name);
    if rel.is_absolute()
        || rel
            .components()
            .any(|c| matches!(c, Component::ParentDir | Component::Prefix(_)))
    {
        return Err(format!(
            "mesh paths must be relative to the scene file and stay below it, got '{name}'"
        ));
    }
    let path = scene_dir.join(rel);
    let shown = path.display();
    // Checked before opening: opening a FIFO blocks until someone writes to it.
    let meta = std::fs::metadata(&path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    check_mesh_file(&meta, &shown)?;
    let file = File::open(&path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    check_mesh_file(&meta, &shown)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_MESH_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    if bytes.len() as u64 > MAX_MESH_FILE_BYTES {
        return Err(format!(
            "{shown} is larger than the {MAX_MESH_FILE_BYTES}-byte limit for mesh files"
        ));
    }
    Ok(bytes)
}

fn check_mesh_file(
    meta: &std::fs::Metadata,
    shown: &std::path::Display<'_>,
) -> std::result::Result<(), String> {
    if !meta.is_file() {
        return Err(format!(
            "{shown} is not a regular file (a directory, device, FIFO or socket)"
        ));
    }
    if meta.len() > MAX_MESH_FILE_BYTES {
        return Err(format!(
            "{shown} has {} bytes, more than the {MAX_MESH_FILE_BYTES}-byte limit for mesh files",
            meta.len()
        ));
    }
    Ok(())
}

/// Parses a scene file from disk.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene file {}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let file = path.display().to_string();
    Ok(Scene::parse(&file, &text, &mut |name| {
        read_mesh(&dir, name)
    })?)
}

/// Parses the built-in default scene.
pub fn default_scene() -> Result<Scene> {
    Ok(Scene::parse_str(
        &format!("<built-in {DEFAULT_SCENE_NAME}>"),
        DEFAULT_SCENE,
    )?)
}

/// Builds the full model of a scene.
pub fn build_model(scene: Scene) -> Result<EnvironmentModel> {
    Ok(EnvironmentModel::build(scene, &BuildOptions::default())?)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn temp_dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("tandem-scene-io-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("meshes")).unwrap();
        d
    }

    #[test]
    fn mesh_paths_and_files_are_checked() {
        let d = temp_dir("paths");
        std::fs::write(d.join("meshes/a.obj"), b"v 0 0 0\n").unwrap();
        assert_eq!(read_mesh(&d, "meshes/a.obj").unwrap(), b"v 0 0 0\n");
        for bad in ["../a.obj", "meshes/../../a.obj", "/etc/passwd"] {
            let e = read_mesh(&d, bad).unwrap_err();
            assert!(e.contains("must be relative"), "{bad}: {e}");
        }
        assert!(
            read_mesh(&d, "missing.obj")
                .unwrap_err()
                .contains("cannot read")
        );
        let e = read_mesh(&d, "meshes").unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        std::os::unix::fs::symlink("/dev/zero", d.join("zero.obj")).unwrap();
        let e = read_mesh(&d, "zero.obj").unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        // A sparse file over the limit is refused on its size, without reading it.
        let big = File::create(d.join("big.stl")).unwrap();
        big.set_len(MAX_MESH_FILE_BYTES + 1).unwrap();
        let e = read_mesh(&d, "big.stl").unwrap_err();
        assert!(e.contains("more than the"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_refused_mesh_is_reported_at_its_scene_line() {
        let d = temp_dir("scene");
        let scene = "name = \"x\"\n[workspace]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n\n[[obstacles]]\nname = \"m\"\nshape = { kind = \"mesh\", file = \"../up.obj\" }\npose = { position = [0.5, 0.5, 0.5] }\n";
        std::fs::write(d.join("s.toml"), scene).unwrap();
        let e = load_scene(&d.join("s.toml")).unwrap_err().to_string();
        assert!(
            e.ends_with("s.toml:8:9: mesh '../up.obj': mesh paths must be relative to the scene file and stay below it, got '../up.obj'"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
