//! The default layout: the 3D view, the time series and the event log side by side, the octree
//! leaves hidden (toggle them with the eye icon in the blueprint panel).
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
    ContainerBlueprint, EntityBehavior, EyeControls3D, PanelBlueprint, TimePanelBlueprint,
    ViewBlueprint, ViewContents, ViewportBlueprint,
};
use rerun::external::re_sdk_types::blueprint::components::PanelState;

/// A fixed id (blueprints are deterministic: same layout, same bytes).
fn id(n: u8) -> [u8; 16] {
    let mut b = [0x7a_u8; 16];
    b[6] = 0x40; // version 4 layout
    b[8] = 0x80; // RFC 4122 variant
    b[15] = n;
    b
}

fn uuid_str(b: &[u8; 16]) -> String {
    let h: String = b.iter().map(|x| format!("{x:02x}")).collect();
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

/// Where the 3D camera starts: above and in front of the workspace `[min, max]`.
fn eye(ws: &([f64; 3], [f64; 3])) -> EyeControls3D {
    let (lo, hi) = ws;
    let c = [0, 1, 2].map(|i| 0.5 * (lo[i] + hi[i]));
    let size = (0..3)
        .map(|i| hi[i] - lo[i])
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let pos = [c[0], c[1] - 0.3 * size, c[2] + 1.0 * size];
    EyeControls3D::new()
        .with_position([pos[0] as f32, pos[1] as f32, pos[2] as f32])
        .with_look_target([
            c[0] as f32,
            (c[1] + 0.1 * size) as f32,
            (c[2] - 0.5 * size) as f32,
        ])
        .with_eye_up([0.0f32, 0.0, 1.0])
}

/// Sends the layout for sessions under `roots` (`""` for a lone session); `workspace`
/// (min, max) places the 3D camera.
pub(crate) fn send(
    rec: &RecordingStream,
    roots: &[String],
    workspace: Option<([f64; 3], [f64; 3])>,
) -> rerun::RecordingStreamResult<()> {
    let prefixes: Vec<String> = roots
        .iter()
        .map(|r| {
            if r.is_empty() {
                "/".to_string()
            } else {
                format!("/{r}/")
            }
        })
        .collect();
    let (bp, storage) = rerun::RecordingStreamBuilder::new(crate::APPLICATION_ID)
        .blueprint()
        .memory()?;
    bp.set_time_sequence("blueprint", 0);

    let all =
        |rel: &str| -> Vec<String> { prefixes.iter().map(|p| format!("+ {p}{rel}")).collect() };
    let spatial = View {
        id: id(1),
        class: "3D",
        name: "scene, plan and device".into(),
        contents: all("world/**"),
    };
    let series = [
        (2, "authority weight", "series/authority/**"),
        (3, "intent per candidate border", "series/intent/**"),
        (4, "guidance force norm", "series/guidance/**"),
        (5, "random configurations per plan", "series/plan/**"),
    ]
    .map(|(n, name, rel)| View {
        id: id(n),
        class: "TimeSeries",
        name: name.into(),
        contents: all(rel),
    });
    let log = View {
        id: id(6),
        class: "TextLog",
        name: "events".into(),
        contents: all("events"),
    };
    log_view(&bp, &spatial)?;
    if let Some(ws) = &workspace {
        bp.log(format!("{}/EyeControls3D", spatial.path()), &eye(ws))?;
    }
    for v in &series {
        log_view(&bp, v)?;
    }
    log_view(&bp, &log)?;
    // The octree leaves: in the view, hidden (the eye icon brings them back).
    for p in &prefixes {
        bp.log(
            format!(
                "{}/ViewContents/overrides{p}world/geometry/octree/visualizers",
                spatial.path()
            ),
            &EntityBehavior::new().with_visible(false),
        )?;
    }
    let col = container(
        &bp,
        &id(10),
        ContainerKind::Vertical,
        &series.iter().map(View::path).collect::<Vec<_>>(),
        &[1.0, 1.0, 1.0, 0.7],
    )?;
    container(
        &bp,
        &id(11),
        ContainerKind::Horizontal,
        &[spatial.path(), col, log.path()],
        &[0.5, 0.27, 0.23],
    )?;
    bp.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(rerun::datatypes::Uuid { bytes: id(11) }))
            .with_auto_layout(false)
            .with_auto_views(false),
    )?;
    bp.log(
        "selection_panel",
        &PanelBlueprint::new().with_state(PanelState::Collapsed),
    )?;
    bp.log(
        "time_panel",
        &TimePanelBlueprint::new().with_timeline(crate::TIMELINE_TIME),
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
