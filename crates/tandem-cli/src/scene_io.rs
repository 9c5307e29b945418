//! Reading scene files from disk (the model itself does no IO).

use anyhow::Result;
use std::path::Path;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};

/// The built-in default scene (environment 1 of the paper), embedded in the binary.
pub const DEFAULT_SCENE_NAME: &str = "env1.toml";
/// Its text.
pub const DEFAULT_SCENE: &str = include_str!("../../../experiments/scenes/env1.toml");

/// Parses a scene file from disk (see [`tandem_recording::load_scene`]).
pub fn load_scene(path: &Path) -> Result<Scene> {
    Ok(tandem_recording::load_scene(path)?)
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
