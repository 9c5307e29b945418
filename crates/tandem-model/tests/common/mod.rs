//! Helpers shared by the integration tests: loading scene files, matching places.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use tandem_model::environment::{BuildOptions, EnvironmentModel, PlaceSource};
use tandem_model::place::Region;
use tandem_model::{ModelError, Scene};

/// The five paper scenes.
pub const PAPER_SCENES: [&str; 5] = ["env1", "env2", "env3", "env4", "shapes"];

/// `experiments/scenes` of the workspace.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes")
}

/// Parses `text` as if it were the file `path` (meshes resolved next to it).
pub fn parse_at(path: &Path, text: &str) -> Result<Scene, ModelError> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let file = path.file_name().unwrap().to_string_lossy().to_string();
    Scene::parse(&file, text, &mut |name| {
        std::fs::read(dir.join(name)).map_err(|e| format!("cannot read '{name}': {e}"))
    })
}

/// Reads and parses a scene file.
pub fn parse_file(path: &Path) -> Result<Scene, ModelError> {
    let text = std::fs::read_to_string(path).unwrap();
    parse_at(path, &text)
}

/// The text of a paper scene.
pub fn scene_text(name: &str) -> String {
    std::fs::read_to_string(scenes_dir().join(format!("{name}.toml"))).unwrap()
}

/// Builds a paper scene with the given place source.
pub fn build(name: &str, places: PlaceSource) -> EnvironmentModel {
    let path = scenes_dir().join(format!("{name}.toml"));
    let scene = parse_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    EnvironmentModel::build(scene, &BuildOptions { places }).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Intersection over union of two regions.
pub fn iou(a: &Region, b: &Region) -> f64 {
    let inter = a.intersection(b).map(|r| r.volume()).unwrap_or(0.0);
    inter / (a.volume() + b.volume() - inter)
}

/// Largest distance between corresponding bounds of two regions.
pub fn bound_gap(a: &Region, b: &Region) -> f64 {
    (0..3)
        .map(|i| (a.min[i] - b.min[i]).abs().max((a.max[i] - b.max[i]).abs()))
        .fold(0.0, f64::max)
}
