//! Reading scene files from disk (the model itself does no IO).

use anyhow::{Context, Result};
use std::path::{Component, Path};
use tandem_model::{BuildOptions, EnvironmentModel, Scene};

/// The built-in default scene (environment 1 of the paper), embedded in the binary.
pub const DEFAULT_SCENE_NAME: &str = "env1.toml";
/// Its text.
pub const DEFAULT_SCENE: &str = include_str!("../../../experiments/scenes/env1.toml");

/// Resolves a mesh path written in a scene, relative to the scene's folder. Absolute paths
/// and `..` are refused so that a scene (or a recording's attachment) cannot reach elsewhere.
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
    std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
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
