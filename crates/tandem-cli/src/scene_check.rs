//! `tandem scene check`: validate a scene and print its model.

use std::fmt::Write as _;
use tandem_model::{EnvironmentModel, ModelSummary};

/// Human-readable summary of a model; each of the summary's warnings (e.g. an open mesh
/// treated as a surface) ends it as a `warning: …` line.
pub fn render_text(model: &EnvironmentModel) -> String {
    let s: ModelSummary = model.summary();
    let mut out = String::new();
    let _ = writeln!(out, "scene {} (digest {})", s.scene, &s.digest[..12]);
    let _ = writeln!(out, "places ({}):", s.places.len());
    for p in &s.places {
        let _ = writeln!(
            out,
            "  {:>3}  {:<6} complexity={:<9} shape={:<11} cluttered={:<5} {} min={:?} max={:?}",
            p.id.0,
            p.name,
            p.complexity.to_string(),
            p.shape.clone().unwrap_or_else(|| "-".into()),
            p.cluttered,
            if p.declared {
                "declared  "
            } else {
                "identified"
            },
            p.region.min,
            p.region.max
        );
    }
    let _ = writeln!(out, "borders ({}):", s.borders.len());
    for b in &s.borders {
        let _ = writeln!(
            out,
            "  {:>3}  {:<8} places {} {}  centre [{:.3}, {:.3}, {:.3}]",
            b.id.0,
            b.label,
            model.place(b.places[0]).name,
            model.place(b.places[1]).name,
            b.center[0],
            b.center[1],
            b.center[2]
        );
    }
    let _ = writeln!(out, "graph edges ({}):", s.edges.len());
    for e in &s.edges {
        let _ = writeln!(
            out,
            "  place {:<6} {} -- {}  distance {:.3} m",
            model.place(e.place).name,
            model.border(e.from).label,
            model.border(e.to).label,
            e.distance
        );
    }
    let _ = writeln!(
        out,
        "octree: depth {}, min cell {:.4} m, leaves free={} fixed={} moving={}",
        s.octree.max_depth,
        s.octree.min_cell,
        s.octree.leaves.free,
        s.octree.leaves.fixed,
        s.octree.leaves.moving
    );
    for w in &s.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    out
}

/// The JSON object printed by `--json`: keys `places`, `borders`, `edges`, `octree`,
/// `warnings` (plus `scene` and `digest`).
pub fn render_json(model: &EnvironmentModel) -> serde_json::Result<String> {
    serde_json::to_string_pretty(&model.summary())
}
