//! Helpers shared by the integration tests: loading scene files, matching places.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use tandem_model::Region;
use tandem_model::{BuildOptions, EnvironmentModel, PlaceSource};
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
    EnvironmentModel::build(scene, &BuildOptions { places })
        .unwrap_or_else(|e| panic!("{name}: {e}"))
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

/// A box shape with the given half extents.
pub fn box_shape(he: [f64; 3]) -> tandem_model::Shape {
    let spec = tandem_model::ShapeSpec::Box { half_extents: he };
    tandem_model::build_shape(&spec, &mut |_| {
        Err(tandem_model::MeshLoadError::Unavailable("no meshes".into()))
    })
    .unwrap()
}

/// A topological path found by brute force: the places crossed (names), its eq. 3 cost and
/// its length (sum of edge distances).
#[derive(Clone, Debug, PartialEq)]
pub struct BrutePath {
    pub places: Vec<String>,
    pub cost: f64,
    pub distance: f64,
}

/// Every simple path from the object's start to its goal through the border graph, with
/// eq. 3 costs (paper cost model, the object's shape tag), cheapest first (ties: shorter).
/// Start and goal are joined to the borders of the place they are in, the edge crossing that
/// place over the distance to each border centre.
pub fn all_paths(model: &EnvironmentModel, object: &str) -> Vec<BrutePath> {
    use tandem_model::SemanticInterpreter;
    let si = SemanticInterpreter::default();
    let obj = model.object(object).unwrap();
    let tag = obj.shape_tag.as_deref();
    let pos = |iso: &nalgebra::Isometry3<f64>| {
        let t = iso.translation.vector;
        [t.x, t.y, t.z]
    };
    let (s, g) = (pos(&obj.start), pos(&obj.goal));
    let ps = model.place_at(&s).unwrap();
    let pg = model.place_at(&g).unwrap();
    let d = |a: &[f64; 3], b: &[f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let node_cost = |b: usize| {
        let (x, y) = model.borders[b].places;
        si.node_cost(model.place(x), model.place(y), tag)
    };
    let edges = model.graph.edges();
    let mut out = Vec::new();
    // DFS over border sequences.
    fn dfs(
        at: usize,
        visited: &mut Vec<usize>,
        places: &mut Vec<tandem_model::PlaceId>,
        cost: f64,
        dist: f64,
        ctx: &dyn Fn(
            usize,
            &[usize],
            &[tandem_model::PlaceId],
            f64,
            f64,
            &mut Vec<(Vec<tandem_model::PlaceId>, f64, f64)>,
        ),
        nexts: &dyn Fn(usize) -> Vec<(usize, tandem_model::PlaceId, f64)>,
        acc: &mut Vec<(Vec<tandem_model::PlaceId>, f64, f64)>,
        step: &dyn Fn(tandem_model::PlaceId, f64, usize) -> f64,
    ) {
        ctx(at, visited, places, cost, dist, acc);
        for (nb, place, len) in nexts(at) {
            if visited.contains(&nb) {
                continue;
            }
            visited.push(nb);
            places.push(place);
            dfs(
                nb,
                visited,
                places,
                cost + step(place, len, nb),
                dist + len,
                ctx,
                nexts,
                acc,
                step,
            );
            places.pop();
            visited.pop();
        }
    }
    let nexts = |b: usize| -> Vec<(usize, tandem_model::PlaceId, f64)> {
        edges
            .iter()
            .filter_map(|e| {
                if e.from.index() == b {
                    Some((e.to.index(), e.place, e.distance))
                } else if e.to.index() == b {
                    Some((e.from.index(), e.place, e.distance))
                } else {
                    None
                }
            })
            .collect()
    };
    let step = |place: tandem_model::PlaceId, len: f64, nb: usize| {
        si.edge_cost(model.place(place), len, tag) + node_cost(nb)
    };
    let finish = |at: usize,
                  _v: &[usize],
                  places: &[tandem_model::PlaceId],
                  cost: f64,
                  dist: f64,
                  acc: &mut Vec<(Vec<tandem_model::PlaceId>, f64, f64)>| {
        let b = &model.borders[at];
        if b.touches(pg) {
            let len = d(&b.center, &g);
            let mut p = places.to_vec();
            p.push(pg);
            acc.push((
                p,
                cost + si.edge_cost(model.place(pg), len, tag),
                dist + len,
            ));
        }
    };
    let mut acc = Vec::new();
    for b in model.borders.iter().filter(|b| b.touches(ps)) {
        let len = d(&s, &b.center);
        let mut visited = vec![b.id.index()];
        let mut places = vec![ps];
        dfs(
            b.id.index(),
            &mut visited,
            &mut places,
            si.edge_cost(model.place(ps), len, tag) + node_cost(b.id.index()),
            len,
            &finish,
            &nexts,
            &mut acc,
            &step,
        );
    }
    for (places, cost, distance) in acc {
        let mut names: Vec<String> = places
            .iter()
            .map(|p| model.place(*p).name.clone())
            .collect();
        names.dedup();
        out.push(BrutePath {
            places: names,
            cost,
            distance,
        });
    }
    out.sort_by(|a, b| {
        let c = if (a.cost - b.cost).abs() < 1e-9 {
            std::cmp::Ordering::Equal
        } else {
            a.cost.total_cmp(&b.cost)
        };
        c.then(a.distance.total_cmp(&b.distance))
            .then(a.places.cmp(&b.places))
    });
    out
}
