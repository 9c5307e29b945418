//! The default layout: the 3D view (one per scene), the time series with fixed ranges, the
//! legend and the event log side by side; the octree leaves, the place fills and the graph's
//! edge distances hidden (the eye icon in the blueprint panel brings them back); time follows
//! the newest data, so a converted file opens on the whole trial.
//!
//! Built with the blueprint archetypes directly (the Rust SDK's high-level
//! `rerun::blueprint::Blueprint` cannot hide an entity: `EntityBehavior` overrides are only in
//! the Python API), logged to a blueprint store and sent through the recording stream, which
//! writes it into the `.rrd` file (or streams it to the viewer) and activates it.

use rerun::RecordingStream;
use rerun::blueprint::components::{
    ColumnShare, ContainerKind, IncludedContent, QueryExpression, RootContainer, RowShare,
    ViewClass,
};
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EntityBehavior, EyeControls3D, PanelBlueprint, ScalarAxis, TimeAxis,
    TimePanelBlueprint, ViewBlueprint, ViewContents, ViewportBlueprint,
};
use rerun::external::re_sdk_types::blueprint::components::{LinkAxis, PanelState, PlayState};

/// A fixed id (blueprints are deterministic: same layout, same bytes).
fn id(n: u8) -> [u8; 16] {
    let mut b = [0x7a_u8; 16];
    b[6] = 0x40; // version 4 layout
    b[8] = 0x80; // RFC 4122 variant
    b[15] = n;
    b
}

fn uuid_str(b: &[u8; 16]) -> String {
    let h = hex::encode(b);
    format!(
        "{}-{}-{}-{}-{}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

struct View {
    id: [u8; 16],
    class: &'static str,
    name: String,
    contents: Vec<String>,
    /// Fixed y range of a time series view.
    range: Option<[f64; 2]>,
}

impl View {
    fn path(&self) -> String {
        format!("view/{}", uuid_str(&self.id))
    }
}

fn log_view(bp: &RecordingStream, v: &View) -> rerun::RecordingStreamResult<()> {
    bp.log(
        format!("{}/ViewContents", v.path()),
        &ViewContents::new(v.contents.iter().map(|q| QueryExpression(q.clone().into()))),
    )?;
    bp.log(
        v.path(),
        &ViewBlueprint::new(ViewClass(v.class.into()))
            .with_display_name(v.name.clone())
            .with_space_origin("/"),
    )
}

fn container(
    bp: &RecordingStream,
    id: &[u8; 16],
    kind: ContainerKind,
    children: &[String],
    shares: &[f32],
) -> rerun::RecordingStreamResult<String> {
    let mut c = ContainerBlueprint::new(kind)
        .with_contents(children.iter().map(|p| IncludedContent(p.clone().into())));
    match kind {
        ContainerKind::Horizontal => {
            c = c.with_col_shares(shares.iter().map(|s| ColumnShare((*s).into())))
        }
        ContainerKind::Vertical => {
            c = c.with_row_shares(shares.iter().map(|s| RowShare((*s).into())))
        }
        _ => {}
    }
    let path = format!("container/{}", uuid_str(id));
    bp.log(path.clone(), &c)?;
    Ok(path)
}

/// A scene shown in its own 3D view: the root of its entities (`""` or `"<root>/"`), its name
/// and its workspace (min, max), which places the camera.
#[derive(Clone, Debug)]
pub(crate) struct SceneView {
    pub(crate) root: String,
    pub(crate) name: String,
    pub(crate) workspace: Option<([f64; 3], [f64; 3])>,
}

/// What the layout is made for.
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    /// One 3D view per scene.
    pub(crate) scenes: Vec<SceneView>,
    /// The device's force limit, N: the top of the guidance plot.
    pub(crate) force_limit: f64,
    /// Several trials: one series per trial, no intent plot (one line per border and trial
    /// would be unreadable).
    pub(crate) comparison: bool,
}

/// Where the 3D camera starts: high above the middle of the workspace `[min, max]`, looking
/// down (2° off the vertical, x to the right, y up the screen) at a point a fifth of the way
/// up: a floor plan in perspective, as the paper's top views. Full-height walls read as
/// their top faces and hide nothing; a view tilted by 12° already hid the trail behind the
/// middle wall of environment 1. The distance frames the larger horizontal side in the
/// viewer's default 55° field of view, plus a fifth; dragging orbits around the target.
fn eye(ws: &([f64; 3], [f64; 3])) -> EyeControls3D {
    let (lo, hi) = ws;
    let size = [0, 1, 2].map(|i| (hi[i] - lo[i]).max(1e-3));
    let target = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        lo[2] + 0.2 * size[2],
    ];
    let dir = [0.0f64, -0.035, 1.0];
    let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    let half = 0.62 * size[0].max(size[1]);
    let dist = half / 27.5f64.to_radians().tan() + (hi[2] - target[2]);
    let pos = [0, 1, 2].map(|i| target[i] + dist * dir[i] / n);
    EyeControls3D::new()
        .with_position(pos.map(|x| x as f32))
        .with_look_target(target.map(|x| x as f32))
        .with_eye_up([0.0f32, 0.0, 1.0])
}

fn spatial_views(l: &Layout) -> Vec<View> {
    l.scenes
        .iter()
        .enumerate()
        .map(|(i, s)| View {
            id: id(20 + (i.min(200) as u8)),
            class: "3D",
            name: if l.scenes.len() == 1 {
                "scene, plan and device".into()
            } else {
                format!("{}: scene, plans and trials", s.name)
            },
            contents: vec![format!("+ /{}world/**", s.root)],
            range: None,
        })
        .collect()
}

fn series_views(l: &Layout) -> Vec<View> {
    let limit = if l.force_limit.is_finite() && l.force_limit > 0.0 {
        l.force_limit
    } else {
        10.0
    };
    let mut v = vec![(
        2,
        "authority weight α",
        "series/authority/**",
        Some([0.0, 1.05]),
    )];
    if !l.comparison {
        v.push((
            3,
            "intent per candidate border",
            "series/intent/**",
            Some([0.0, 1.05]),
        ));
    }
    v.push((
        4,
        "guidance force |F| (N)",
        "series/guidance/**",
        Some([0.0, 1.1 * limit]),
    ));
    v.push((5, "random configurations per plan", "series/plan/**", None));
    v.into_iter()
        .map(|(n, name, q, range)| View {
            id: id(n),
            class: "TimeSeries",
            name: name.into(),
            contents: vec![format!("+ /{q}")],
            range,
        })
        .collect()
}

/// Hides, in a 3D view, what crowds it by default (one click brings each back).
fn hide_defaults(
    bp: &RecordingStream,
    view: &View,
    root: &str,
) -> rerun::RecordingStreamResult<()> {
    for rel in ["geometry/octree", "semantic/places", "topology/distances"] {
        bp.log(
            format!(
                "{}/ViewContents/overrides/{root}world/{rel}/visualizers",
                view.path()
            ),
            &EntityBehavior::new().with_visible(false),
        )?;
    }
    Ok(())
}

/// Logs the views and containers; returns the root container's id.
fn log_layout(bp: &RecordingStream, l: &Layout) -> rerun::RecordingStreamResult<[u8; 16]> {
    let spatial = spatial_views(l);
    for (v, s) in spatial.iter().zip(&l.scenes) {
        log_view(bp, v)?;
        if let Some(ws) = &s.workspace {
            bp.log(format!("{}/EyeControls3D", v.path()), &eye(ws))?;
        }
        hide_defaults(bp, v, &s.root)?;
    }
    let series = series_views(l);
    for v in &series {
        log_view(bp, v)?;
        // One time range for every plot (a lone point does not get a µs-wide axis of its own).
        bp.log(
            format!("{}/TimeAxis", v.path()),
            &TimeAxis::new().with_link(LinkAxis::LinkToGlobal),
        )?;
        if let Some(r) = v.range {
            bp.log(
                format!("{}/ScalarAxis", v.path()),
                &ScalarAxis::new().with_range(r),
            )?;
        }
    }
    let first_root = l.scenes.first().map(|s| s.root.clone()).unwrap_or_default();
    let legend = View {
        id: id(7),
        class: "TextDocument",
        name: "legend".into(),
        contents: vec![format!("+ /{first_root}legend")],
        range: None,
    };
    let events = View {
        id: id(6),
        class: "TextLog",
        name: "events".into(),
        contents: vec!["+ /events/**".into()],
        range: None,
    };
    log_view(bp, &legend)?;
    log_view(bp, &events)?;
    let paths = |vs: &[View]| vs.iter().map(View::path).collect::<Vec<_>>();
    let worlds = container(bp, &id(12), ContainerKind::Vertical, &paths(&spatial), &[])?;
    let shares: Vec<f32> = series
        .iter()
        .map(|v| if v.range.is_some() { 1.0 } else { 0.7 })
        .collect();
    let col = container(
        bp,
        &id(10),
        ContainerKind::Vertical,
        &paths(&series),
        &shares,
    )?;
    let side = container(
        bp,
        &id(13),
        ContainerKind::Vertical,
        &[legend.path(), events.path()],
        &[0.45, 0.55],
    )?;
    container(
        bp,
        &id(11),
        ContainerKind::Horizontal,
        &[worlds, col, side],
        &[0.52, 0.28, 0.2],
    )?;
    Ok(id(11))
}

/// Sends the layout for `l` as the active and default blueprint of `rec`.
pub(crate) fn send(rec: &RecordingStream, l: &Layout) -> rerun::RecordingStreamResult<()> {
    let (bp, storage) = rerun::RecordingStreamBuilder::new(crate::APPLICATION_ID)
        .blueprint()
        .memory()?;
    bp.set_time_sequence("blueprint", 0);
    let root = log_layout(&bp, l)?;
    bp.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(rerun::datatypes::Uuid { bytes: root }))
            .with_auto_layout(false)
            .with_auto_views(false),
    )?;
    bp.log(
        "selection_panel",
        &PanelBlueprint::new().with_state(PanelState::Collapsed),
    )?;
    bp.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_timeline(crate::TIMELINE_TIME)
            .with_play_state(PlayState::Following),
    )?;
    bp.flush_blocking().ok();
    let msgs: Vec<LogMsg> = storage.take();
    let Some(blueprint_id) = msgs.iter().find_map(|m| match m {
        LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
        _ => None,
    }) else {
        return Ok(());
    };
    rec.send_blueprint(
        msgs,
        BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}
