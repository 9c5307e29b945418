//! Scene files on disk, as a session records them: the scene's TOML and the meshes it names,
//! read with the limits that keep a scene (or a recording's attachment) from reaching
//! elsewhere or never ending. The model itself does no IO; the CLI and the study loader
//! both read scenes through here.

use std::fs::File;
use std::io::Read;
use std::path::{Component, Path};
use tandem_model::MAX_MESH_FILE_BYTES;
use tandem_model::{ModelError, Scene};

/// The largest scene file read, bytes (64 MiB; the largest scene shipped is a few kB, a
/// generated building floor a few hundred).
pub const MAX_SCENE_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// What a file is read as: it decides the size limit and how the file is named in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A scene's TOML, at most [`MAX_SCENE_FILE_BYTES`].
    Scene,
    /// A mesh named by a scene, at most [`MAX_MESH_FILE_BYTES`].
    Mesh,
    /// A configuration, operator script, experiment or study file, at most
    /// [`MAX_TEXT_FILE_BYTES`].
    Text,
}

/// Largest configuration, script, experiment or study file, bytes.
pub const MAX_TEXT_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a whole text file (configuration, script, experiment, study) with the limits of
/// [`read_bounded`]; not UTF-8 is an error.
pub fn read_text(path: &Path) -> Result<String, SceneFileError> {
    String::from_utf8(read_bounded(path, FileKind::Text)?)
        .map_err(|_| SceneFileError::NotUtf8(path.display().to_string()))
}

impl FileKind {
    /// The size limit, bytes.
    pub const fn limit(self) -> u64 {
        match self {
            FileKind::Scene => MAX_SCENE_FILE_BYTES,
            FileKind::Mesh => MAX_MESH_FILE_BYTES,
            FileKind::Text => MAX_TEXT_FILE_BYTES,
        }
    }

    /// The files of this kind, in messages ("scene files", "mesh files").
    const fn files(self) -> &'static str {
        match self {
            FileKind::Scene => "scene files",
            FileKind::Mesh => "mesh files",
            FileKind::Text => "configuration, script, experiment and study files",
        }
    }

    /// What comes before a path in an IO error ("scene file " or nothing).
    const fn prefix(self) -> &'static str {
        match self {
            FileKind::Scene => "scene file ",
            FileKind::Mesh | FileKind::Text => "",
        }
    }
}

/// Why a scene file or one of its meshes could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SceneFileError {
    /// A mesh path is absolute or climbs out of the scene's folder.
    #[error("mesh paths must be relative to the scene file and stay below it, got '{0}'")]
    OutsideScene(String),
    /// The file could not be opened or read.
    #[error("cannot read {}{path}: {source}", kind.prefix())]
    Io {
        /// Scene or mesh.
        kind: FileKind,
        /// File.
        path: String,
        /// Error.
        #[source]
        source: std::io::Error,
    },
    /// Not a regular file once symlinks are followed.
    #[error("{0} is not a regular file (a directory, device, FIFO or socket)")]
    NotAFile(String),
    /// Larger than its kind's limit by its metadata.
    #[error("{path} has {len} bytes, more than the {}-byte limit for {}", kind.limit(), kind.files())]
    TooLarge {
        /// Scene or mesh.
        kind: FileKind,
        /// File.
        path: String,
        /// Its size.
        len: u64,
    },
    /// Grew past its kind's limit while it was read.
    #[error("{path} is larger than the {}-byte limit for {}", kind.limit(), kind.files())]
    GrewTooLarge {
        /// Scene or mesh.
        kind: FileKind,
        /// File.
        path: String,
    },
    /// The scene file is not UTF-8 text.
    #[error("{0} is not UTF-8 text")]
    NotUtf8(String),
    /// The scene does not parse (with its file:line:column).
    #[error(transparent)]
    Scene(#[from] ModelError),
}

/// Reads a whole file of `kind`. Refused, with the reason: anything but a regular file once
/// symlinks are followed (a FIFO would block, `/dev/zero` would never end) and files larger
/// than the kind's limit, checked on the metadata and again while reading.
pub fn read_bounded(path: &Path, kind: FileKind) -> Result<Vec<u8>, SceneFileError> {
    let shown = path.display().to_string();
    let io = |source| SceneFileError::Io {
        kind,
        path: shown.clone(),
        source,
    };
    // Checked before opening: opening a FIFO blocks until someone writes to it.
    check_file(&std::fs::metadata(path).map_err(io)?, kind, &shown)?;
    let file = File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    check_file(&meta, kind, &shown)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(kind.limit() + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > kind.limit() {
        return Err(SceneFileError::GrewTooLarge { kind, path: shown });
    }
    Ok(bytes)
}

fn check_file(meta: &std::fs::Metadata, kind: FileKind, shown: &str) -> Result<(), SceneFileError> {
    if !meta.is_file() {
        return Err(SceneFileError::NotAFile(shown.to_string()));
    }
    if meta.len() > kind.limit() {
        return Err(SceneFileError::TooLarge {
            kind,
            path: shown.to_string(),
            len: meta.len(),
        });
    }
    Ok(())
}

/// Resolves a mesh path written in a scene, relative to the scene's folder, and reads it
/// with [`read_bounded`] (at most [`MAX_MESH_FILE_BYTES`], 512 MiB). Absolute paths and `..`
/// are refused: a scene, or a recording's attachment, cannot reach elsewhere.
pub fn read_mesh(scene_dir: &Path, name: &str) -> Result<Vec<u8>, SceneFileError> {
    let rel = Path::new(name);
    if rel.is_absolute()
        || rel
            .components()
            .any(|c| matches!(c, Component::ParentDir | Component::Prefix(_)))
    {
        return Err(SceneFileError::OutsideScene(name.to_string()));
    }
    read_bounded(&scene_dir.join(rel), FileKind::Mesh)
}

/// Parses a scene file from disk (read with [`read_bounded`], at most
/// [`MAX_SCENE_FILE_BYTES`]), its meshes read by [`read_mesh`] (a refused mesh is reported at
/// its line in the scene).
pub fn load_scene(path: &Path) -> Result<Scene, SceneFileError> {
    let file = path.display().to_string();
    let text = String::from_utf8(read_bounded(path, FileKind::Scene)?)
        .map_err(|_| SceneFileError::NotUtf8(file.clone()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    // The model's resolver reports mesh errors as text, placed at the mesh's line.
    Ok(Scene::parse(&file, &text, &mut |name| {
        read_mesh(dir, name).map_err(|e| e.to_string())
    })?)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn temp_dir(tag: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("tandem-scene-file-{tag}-{}", std::process::id()));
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
            assert!(matches!(e, SceneFileError::OutsideScene(_)), "{bad}: {e}");
            assert!(e.to_string().contains("must be relative"), "{bad}: {e}");
        }
        let e = read_mesh(&d, "missing.obj").unwrap_err();
        assert!(e.to_string().contains("cannot read"), "{e}");
        let e = read_mesh(&d, "meshes").unwrap_err();
        assert!(matches!(e, SceneFileError::NotAFile(_)), "{e}");
        std::os::unix::fs::symlink("/dev/zero", d.join("zero.obj")).unwrap();
        let e = read_mesh(&d, "zero.obj").unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        // A sparse file over the limit is refused on its size, without reading it.
        let big = File::create(d.join("big.stl")).unwrap();
        big.set_len(MAX_MESH_FILE_BYTES + 1).unwrap();
        let e = read_mesh(&d, "big.stl").unwrap_err();
        assert!(e.to_string().contains("more than the"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn scene_files_are_bounded_too() {
        let d = temp_dir("bounded");
        let e = load_scene(&d.join("missing.toml")).unwrap_err().to_string();
        assert!(e.starts_with("cannot read scene file "), "{e}");
        std::os::unix::fs::symlink("/dev/zero", d.join("zero.toml")).unwrap();
        let e = load_scene(&d.join("zero.toml")).unwrap_err();
        assert!(matches!(e, SceneFileError::NotAFile(_)), "{e}");
        let big = File::create(d.join("big.toml")).unwrap();
        big.set_len(MAX_SCENE_FILE_BYTES + 1).unwrap();
        let e = load_scene(&d.join("big.toml")).unwrap_err().to_string();
        assert!(e.ends_with("-byte limit for scene files"), "{e}");
        std::fs::write(d.join("latin1.toml"), b"name = \"\xe9\"\n").unwrap();
        let e = load_scene(&d.join("latin1.toml")).unwrap_err();
        assert!(matches!(e, SceneFileError::NotUtf8(_)), "{e}");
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
