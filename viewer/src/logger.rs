//! One session's layers logged to a Rerun stream: the static scene model, then tick data.

use crate::{SessionStats, TIMELINE_TICK, TIMELINE_TIME, ViewOptions};
use rerun::{AsComponents, RecordingStream};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use tandem_model::{BorderId, EnvironmentModel, ObstacleId, PlaceId, Pose};
use tandem_session::{
    AuthorityMsg, EventKind, EventMsg, GeometricPlanMsg, GuidanceMsg, IntentMsg, MilestoneKind,
    ObstaclesMsg, PlanReason, PoseMsg, RejectReason, TopologicalPlanMsg,
};
use tandem_session::{TickInput, TickOutput};

/// How many log errors are kept as text.
const MAX_LOG_ERRORS: usize = 8;

/// Values of one time series not sent yet, with their times.
#[derive(Default)]
struct SeriesColumn {
    ticks: Vec<i64>,
    times_ns: Vec<i64>,
    values: Vec<f64>,
}

/// Values a series collects before they are sent as one column, offline: a 10-minute
/// recording at the default view rate sends each series in 8 columns instead of 30 000 rows.
pub(crate) const SERIES_COLUMN: usize = 4096;

/// The stream plus what was logged to it (entity paths, timelines, refused calls).
pub(crate) struct Out {
    pub(crate) rec: RecordingStream,
    pub(crate) paths: BTreeSet<String>,
    pub(crate) timelines: BTreeSet<String>,
    pub(crate) error_count: u64,
    pub(crate) errors: Vec<String>,
    /// The time set last ([`Out::set_time`]): tick, session time in ns.
    now: (i64, i64),
    /// Scalars waiting to be sent by column ([`Out::scalar`]), by entity path.
    series: BTreeMap<String, SeriesColumn>,
    /// How many values a series collects before they are sent (1: each at once, live).
    column_len: usize,
}

impl Out {
    /// Offline: series values are sent by columns of [`SERIES_COLUMN`] (and the rest by
    /// [`Out::flush_series`]).
    pub(crate) fn new(rec: RecordingStream) -> Self {
        Self::with_column(rec, SERIES_COLUMN)
    }

    /// Live: every series value is sent at once, so that the viewer shows it while the
    /// session runs.
    pub(crate) fn live(rec: RecordingStream) -> Self {
        Self::with_column(rec, 1)
    }

    fn with_column(rec: RecordingStream, column_len: usize) -> Self {
        Out {
            rec,
            paths: BTreeSet::new(),
            timelines: BTreeSet::new(),
            error_count: 0,
            errors: Vec::new(),
            now: (0, 0),
            series: BTreeMap::new(),
            column_len: column_len.max(1),
        }
    }

    /// One value of the time series at `path`, at the time set last. Sent with the values
    /// before it once the series holds a column's worth.
    pub(crate) fn scalar(&mut self, path: &str, v: f64) {
        self.note(path);
        if !self.series.contains_key(path) {
            self.series
                .insert(path.to_string(), SeriesColumn::default());
        }
        let Some(col) = self.series.get_mut(path) else {
            return;
        };
        col.ticks.push(self.now.0);
        col.times_ns.push(self.now.1);
        col.values.push(v);
        if col.values.len() >= self.column_len {
            let col = std::mem::take(col);
            self.send_series(path, col);
        }
    }

    /// Sends every series value not sent yet. Call it before the stream is flushed.
    pub(crate) fn flush_series(&mut self) {
        for (path, col) in std::mem::take(&mut self.series) {
            if !col.values.is_empty() {
                self.send_series(&path, col);
            }
        }
    }

    fn send_series(&mut self, path: &str, col: SeriesColumn) {
        let indexes = [
            rerun::TimeColumn::new_sequence(TIMELINE_TICK, col.ticks),
            rerun::TimeColumn::new_duration_nanos(TIMELINE_TIME, col.times_ns),
        ];
        let r = rerun::Scalars::new(col.values)
            .columns_of_unit_batches()
            .map_err(rerun::RecordingStreamError::from)
            .and_then(|columns| self.rec.send_columns(path, indexes, columns));
        self.result(r);
    }

    fn note(&mut self, path: &str) {
        if !self.paths.contains(path) {
            self.paths.insert(path.to_string());
        }
    }

    fn result(&mut self, r: rerun::RecordingStreamResult<()>) {
        if let Err(e) = r {
            self.error_count += 1;
            if self.errors.len() < MAX_LOG_ERRORS {
                self.errors.push(e.to_string());
            }
        }
    }

    pub(crate) fn log(&mut self, path: &str, a: &impl AsComponents) {
        self.note(path);
        let r = self.rec.log(path, a);
        self.result(r);
    }

    pub(crate) fn log_static(&mut self, path: &str, a: &impl AsComponents) {
        self.note(path);
        let r = self.rec.log_static(path, a);
        self.result(r);
    }

    pub(crate) fn set_time(&mut self, tick: u64, time: f64) {
        if self.timelines.is_empty() {
            self.timelines.insert(TIMELINE_TIME.to_string());
            self.timelines.insert(TIMELINE_TICK.to_string());
        }
        // Negative before the event a comparison is aligned on.
        let t = if time.is_finite() { time } else { 0.0 };
        let ns = (t * 1e9).round().clamp(-9.0e18, 9.0e18) as i64;
        let tick = i64::try_from(tick).unwrap_or(i64::MAX);
        self.now = (tick, ns);
        self.rec
            .set_time(TIMELINE_TIME, rerun::TimeCell::from_duration_nanos(ns));
        self.rec.set_time_sequence(TIMELINE_TICK, tick);
    }
}

/// An entity-path part: anything but letters, digits, `-`, `_` and `.` becomes `_`.
pub(crate) fn sanitize(part: &str) -> String {
    let s: String = part
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "_".to_string() } else { s }
}

pub(crate) fn f3(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn finite3(p: &[f64; 3]) -> bool {
    p.iter().all(|x| x.is_finite())
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

pub(crate) fn transform_of(p: &PoseMsg) -> Option<rerun::Transform3D> {
    let q = p.orientation;
    let qn = (q.iter().map(|x| x * x).sum::<f64>()).sqrt();
    if !(finite3(&p.position) && qn.is_finite() && qn > 1e-12) {
        return None;
    }
    Some(rerun::Transform3D::from_translation_rotation(
        f3(&p.position),
        rerun::Quaternion::from_xyzw([
            (q[0] / qn) as f32,
            (q[1] / qn) as f32,
            (q[2] / qn) as f32,
            (q[3] / qn) as f32,
        ]),
    ))
}

pub(crate) fn mesh_of(m: &tandem_model::TriangleMesh, color: rerun::Color) -> rerun::Mesh3D {
    rerun::Mesh3D::new(m.vertices.iter().map(f3))
        .with_triangle_indices(m.triangles.iter().map(|t| rerun::TriangleIndices::from(*t)))
        .with_albedo_factor(color.0)
}

/// The label of a milestone kind.
fn milestone_kind_label(k: MilestoneKind) -> &'static str {
    match k {
        MilestoneKind::Geometric => "geometric",
        MilestoneKind::Border => "border",
        MilestoneKind::Goal => "goal",
    }
}

/// Colour of the object, its trail and path when a session is shown alone.
pub(crate) fn object_color() -> rerun::Color {
    rerun::Color::from_rgb(0, 190, 255)
}

pub(crate) fn ui(points: f32) -> rerun::Radius {
    rerun::Radius::new_ui_points(points)
}

/// Where one session's entities go and how it is drawn: a lone session (`world/…`,
/// `series/<group>/<name>`, `events`) or one trial of a comparison (its own entities under
/// `world/trials/<label>/`, one series per group at `series/<group>/<label>`, `events/<label>`).
#[derive(Clone, Debug)]
pub(crate) struct Paths {
    /// Root of the scene's layers: `""` or `"<root>/"` (one root per scene in a comparison
    /// of several scenes).
    pub(crate) scene: String,
    /// The trial's label in a comparison (`None`: a lone session).
    pub(crate) trial: Option<String>,
    /// This session logs the scene's static layers and its moving obstacles.
    pub(crate) owns_scene: bool,
    /// Colour of the object, its trail and path, and of its series in a comparison.
    pub(crate) color: rerun::Color,
    /// Subtracted from session time on the `time` timeline (alignment on an event), s.
    pub(crate) time_offset: f64,
}

impl Paths {
    /// A session shown alone.
    pub(crate) fn lone() -> Self {
        Paths {
            scene: String::new(),
            trial: None,
            owns_scene: true,
            color: object_color(),
            time_offset: 0.0,
        }
    }

    /// An entity of the scene.
    pub(crate) fn scene_entity(&self, rel: &str) -> String {
        format!("{}world/{rel}", self.scene)
    }

    /// The series `name` of `group`; for a trial only the group's main series has one.
    fn series(&self, group: &str, name: &str, main: bool) -> Option<String> {
        match &self.trial {
            None => Some(format!("series/{group}/{name}")),
            Some(label) => main.then(|| format!("series/{group}/{label}")),
        }
    }
}

/// A time series: where (`series/<group>/<name>`), its legend label and colour, lines or
/// points (per-plan counts are points: one value per plan, not a signal). In a comparison
/// only the `main` series of a group is logged, one per trial.
#[derive(Clone, Copy)]
struct Series<'a> {
    group: &'a str,
    name: &'a str,
    label: &'a str,
    color: Option<rerun::Color>,
    points: bool,
    main: bool,
}

impl<'a> Series<'a> {
    fn line(group: &'a str, name: &'a str, label: &'a str) -> Self {
        Series {
            group,
            name,
            label,
            color: None,
            points: false,
            main: true,
        }
    }

    fn points(group: &'a str, name: &'a str, label: &'a str) -> Self {
        Series {
            points: true,
            ..Self::line(group, name, label)
        }
    }

    fn colored(self, r: u8, g: u8, b: u8) -> Self {
        Series {
            color: Some(rerun::Color::from_rgb(r, g, b)),
            ..self
        }
    }

    fn secondary(self) -> Self {
        Series {
            main: false,
            ..self
        }
    }
}

/// State of one session in the viewer.
pub(crate) struct SessionLogger {
    paths: Paths,
    opts: ViewOptions,
    border_centres: BTreeMap<BorderId, [f64; 3]>,
    border_labels: BTreeMap<BorderId, String>,
    place_names: BTreeMap<PlaceId, String>,
    obstacle_paths: BTreeMap<ObstacleId, String>,
    goal: Option<[f64; 3]>,
    next_view_t: f64,
    next_trail_t: f64,
    trail: VecDeque<(f64, [f32; 3])>,
    path: Vec<[f32; 3]>,
    last_position: Option<[f64; 3]>,
    plan: Option<GeometricPlanMsg>,
    step: u32,
    reached: Vec<[f32; 3]>,
    series_styled: BTreeSet<String>,
    pub(crate) stats: SessionStats,
}

impl SessionLogger {
    pub(crate) fn new(paths: Paths, opts: &ViewOptions) -> Self {
        let root = paths.trial.clone().unwrap_or_default();
        SessionLogger {
            paths,
            opts: opts.clone(),
            border_centres: BTreeMap::new(),
            border_labels: BTreeMap::new(),
            place_names: BTreeMap::new(),
            obstacle_paths: BTreeMap::new(),
            goal: None,
            next_view_t: f64::NEG_INFINITY,
            next_trail_t: f64::NEG_INFINITY,
            trail: VecDeque::new(),
            path: Vec::new(),
            last_position: None,
            plan: None,
            step: 0,
            reached: Vec::new(),
            series_styled: BTreeSet::new(),
            stats: SessionStats {
                root,
                ..Default::default()
            },
        }
    }

    /// An entity of this session's own (device, plan, topological path).
    fn own(&self, rel: &str) -> String {
        match &self.paths.trial {
            None => self.paths.scene_entity(rel),
            Some(label) => format!("{}world/trials/{label}/{rel}", self.paths.scene),
        }
    }

    fn events_path(&self) -> String {
        match &self.paths.trial {
            None => "events".to_string(),
            Some(label) => format!("events/{label}"),
        }
    }

    fn border_label(&self, b: BorderId) -> String {
        self.border_labels
            .get(&b)
            .cloned()
            .unwrap_or_else(|| format!("B#{}", b.0))
    }

    fn place_name(&self, p: PlaceId) -> String {
        self.place_names
            .get(&p)
            .cloned()
            .unwrap_or_else(|| format!("P#{}", p.0))
    }

    /// Logs what the session needs of the scene model: the static layers (when this session
    /// owns the scene: the lone session, or the first trial of a scene in a comparison), the
    /// names of places and borders, and the object's mesh, start and goal.
    pub(crate) fn log_model(&mut self, out: &mut Out, model: &EnvironmentModel, object: &str) {
        self.stats.scene = model.scene.name.clone();
        if self.paths.owns_scene {
            self.obstacle_paths =
                crate::scene_layers::log_scene(out, &self.paths.scene, model, self.opts.octree);
        }
        for pl in &model.places {
            self.place_names.insert(pl.id, pl.name.clone());
        }
        for b in &model.borders {
            self.border_centres.insert(b.id, b.center);
            self.border_labels.insert(b.id, b.label.clone());
        }
        let Some(obj) = model.object(object) else {
            return;
        };
        out.log_static(
            &self.own("device/object/mesh"),
            &mesh_of(&obj.shape.render_mesh(), self.paths.color),
        );
        // A dot of constant screen size on the object: a 10 cm object in a 4 m scene is a
        // few pixels at the default zoom, the dot finds it.
        out.log_static(
            &self.own("device/object/marker"),
            &rerun::Points3D::new([[0.0f32, 0.0, 0.0]])
                .with_colors([self.paths.color])
                .with_radii([ui(6.0)])
                .with_labels([object])
                .with_show_labels(false),
        );
        let start = Pose::from_isometry(&obj.start).position;
        let goal = Pose::from_isometry(&obj.goal).position;
        self.goal = Some(goal);
        if self.paths.owns_scene {
            out.log_static(
                &self.paths.scene_entity("device/start_goal"),
                &rerun::Points3D::new([f3(&start), f3(&goal)])
                    .with_colors([
                        rerun::Color::from_rgb(250, 250, 250),
                        rerun::Color::from_rgb(255, 200, 0),
                    ])
                    .with_radii([ui(5.0)])
                    .with_labels(["start", "goal"]),
            );
        }
    }

    /// Logs one tick, offline or live alike: plans and events at their tick, per-tick data
    /// (device pose, guidance, authority, intent, obstacles) decimated to the view rate.
    pub(crate) fn log_tick(&mut self, o: &mut Out, input: Option<&TickInput>, out: &TickOutput) {
        let time = out.time;
        self.count_tick(time, input.map(|i| &i.pose.position));
        let view = self.is_view_tick(time);
        let has_discrete = out.topological_plan.is_some()
            || out.geometric_plan.is_some()
            || !out.events.is_empty();
        if !(view || has_discrete) {
            return;
        }
        o.set_time(out.tick, time - self.paths.time_offset);
        if let Some(p) = &out.topological_plan {
            self.topological(o, p);
        }
        if let Some(p) = &out.geometric_plan {
            self.geometric(o, p);
        }
        for e in &out.events {
            self.event(o, e);
        }
        if view {
            self.frame(o, time, input.map(|i| &i.pose), out);
        }
    }

    /// True when `time`, known to within 1 ns, may be due for per-tick data: every tick
    /// [`is_view_tick`](Self::is_view_tick) would take passes (the decimation clock is left as
    /// it is).
    pub(crate) fn is_view_due(&self, time: f64) -> bool {
        time.is_finite() && time + 2e-9 >= self.next_view_t
    }

    /// True when `time` is due for per-tick data (advances the decimation clock).
    pub(crate) fn is_view_tick(&mut self, time: f64) -> bool {
        if !time.is_finite() {
            return false;
        }
        if time + 1e-9 >= self.next_view_t {
            let dt = 1.0 / self.opts.view_rate_hz;
            self.next_view_t = if self.next_view_t.is_finite() && time - self.next_view_t < dt {
                self.next_view_t + dt
            } else {
                time + dt
            };
            true
        } else {
            false
        }
    }

    /// One value of a series (`s.group`/`s.name`), styled on first use.
    fn scalar(&mut self, out: &mut Out, s: Series<'_>, v: f64) {
        let Some(path) = self.paths.series(s.group, s.name, s.main) else {
            return;
        };
        if !v.is_finite() {
            return;
        }
        if !self.series_styled.contains(&path) {
            self.series_styled.insert(path.clone());
            let (name, color) = match &self.paths.trial {
                None => (s.label.to_string(), s.color),
                Some(label) => (label.clone(), Some(self.paths.color)),
            };
            if s.points {
                let mut st = rerun::SeriesPoints::new()
                    .with_names([name])
                    .with_marker_sizes([4.0f32]);
                if let Some(c) = color {
                    st = st.with_colors([c]);
                }
                out.log_static(&path, &st);
            } else {
                let mut st = rerun::SeriesLines::new().with_names([name]);
                if let Some(c) = color {
                    st = st.with_colors([c]);
                }
                out.log_static(&path, &st);
            }
        }
        out.scalar(&path, v);
    }

    /// Notes a tick (every tick, decimated or not): counters and the last device position.
    pub(crate) fn count_tick(&mut self, time: f64, position: Option<&[f64; 3]>) {
        self.stats.ticks_read += 1;
        if time.is_finite() {
            self.stats.duration_s = time;
        }
        if let Some(p) = position.filter(|p| finite3(p)) {
            self.last_position = Some(*p);
        }
    }

    /// Per-tick data of a view tick (the time must be set).
    fn frame(&mut self, out: &mut Out, time: f64, pose: Option<&PoseMsg>, tick: &TickOutput) {
        self.stats.ticks_logged += 1;
        let pos = pose.filter(|p| finite3(&p.position)).map(|p| p.position);
        if let Some(t) = pose.and_then(transform_of) {
            out.log(&self.own("device/object"), &t);
        }
        if let Some(p) = pos
            && time + 1e-9 >= self.next_trail_t
        {
            self.next_trail_t = time + 1.0 / self.opts.trail_rate_hz;
            let pf = f3(&p);
            self.trail.push_back((time, pf));
            self.path.push(pf);
            while self
                .trail
                .front()
                .is_some_and(|(t, _)| *t < time - self.opts.trail_s)
            {
                self.trail.pop_front();
            }
            if self.trail.len() >= 2 {
                let strip: Vec<[f32; 3]> = self.trail.iter().map(|(_, p)| *p).collect();
                out.log(
                    &self.own("device/trail"),
                    &rerun::LineStrips3D::new([strip])
                        .with_colors([self.paths.color])
                        .with_radii([ui(3.5)]),
                );
            }
        }
        self.guidance(out, pos, &tick.guidance);
        self.authority(out, &tick.authority);
        self.intent(out, &tick.intent);
        if self.paths.owns_scene {
            self.obstacles(out, &tick.obstacles);
        }
    }

    fn guidance(&mut self, out: &mut Out, pos: Option<[f64; 3]>, g: &GuidanceMsg) {
        if let Some(p) = pos.filter(|_| finite3(&g.force) && finite3(&g.torque)) {
            let fs = self.opts.force_scale;
            let ts = self.opts.torque_scale;
            out.log(
                &self.own("device/guidance/force"),
                &rerun::Arrows3D::from_vectors([f3(&[
                    g.force[0] * fs,
                    g.force[1] * fs,
                    g.force[2] * fs,
                ])])
                .with_origins([f3(&p)])
                .with_colors([rerun::Color::from_rgb(255, 60, 60)])
                .with_radii([ui(3.0)]),
            );
            out.log(
                &self.own("device/guidance/torque"),
                &rerun::Arrows3D::from_vectors([f3(&[
                    g.torque[0] * ts,
                    g.torque[1] * ts,
                    g.torque[2] * ts,
                ])])
                .with_origins([f3(&p)])
                .with_colors([rerun::Color::from_rgb(255, 200, 0)])
                .with_radii([ui(2.0)]),
            );
        }
        let s = Series::line("guidance", "force_norm", "guidance |F| (N)");
        self.scalar(out, s.colored(255, 60, 60), norm(&g.force));
    }

    fn authority(&mut self, out: &mut Out, a: &AuthorityMsg) {
        let alpha = Series::line("authority", "alpha", "authority α");
        self.scalar(out, alpha.colored(60, 200, 90), a.alpha);
        let d = Series::line("authority", "disagreement", "disagreement").secondary();
        self.scalar(out, d.colored(150, 150, 150), a.disagreement);
    }

    fn intent(&mut self, out: &mut Out, i: &IntentMsg) {
        for c in &i.candidates {
            let label = self.border_label(c.border);
            let rel = sanitize(&label);
            let name = format!("P(intent {label})");
            let s = Series::line("intent", &rel, &name).secondary();
            self.scalar(out, s, c.probability);
        }
    }

    fn obstacles(&mut self, out: &mut Out, o: &ObstaclesMsg) {
        for op in &o.obstacles {
            let path = match self.obstacle_paths.get(&op.id) {
                Some(p) => p.clone(),
                None => {
                    let p = self
                        .paths
                        .scene_entity(&format!("geometry/obstacles/O{}", op.id.0));
                    self.obstacle_paths.insert(op.id, p.clone());
                    p
                }
            };
            if let Some(t) = transform_of(&op.pose) {
                out.log(&path, &t);
            }
        }
    }

    /// A new topological plan (the time must be set).
    pub(crate) fn topological(&mut self, out: &mut Out, p: &TopologicalPlanMsg) {
        self.stats.plans += 1;
        let mut pts: Vec<[f32; 3]> = Vec::new();
        if let Some(x) = self.last_position {
            pts.push(f3(&x));
        }
        let mut labels = Vec::new();
        for s in &p.steps {
            labels.push(s.place_name.clone());
            match s.border {
                Some(b) => {
                    if let Some(c) = self.border_centres.get(&b) {
                        pts.push(f3(c));
                    }
                }
                None => {
                    if let Some(g) = self.goal {
                        pts.push(f3(&g));
                    }
                }
            }
        }
        let label = format!(
            "plan #{}: {} (cost {:.2})",
            p.plan,
            labels.join(" → "),
            p.cost
        );
        if pts.len() >= 2 {
            out.log(
                &self.own("topology/path"),
                &rerun::LineStrips3D::new([pts])
                    .with_colors([self.topological_color()])
                    .with_radii([ui(5.0)])
                    .with_labels([label])
                    // Named on hover and in the event log: shown, it covers the places' names.
                    .with_show_labels(false),
            );
        } else {
            out.log(&self.own("topology/path"), &rerun::Clear::flat());
        }
    }

    /// Orange for a lone session; in a comparison the trial's own colour, translucent (an
    /// orange plan read as the trail of the trial coloured orange).
    fn topological_color(&self) -> rerun::Color {
        match &self.paths.trial {
            None => rerun::Color::from_rgb(255, 140, 0),
            Some(_) => {
                let [r, g, b, _] = self.paths.color.to_array();
                rerun::Color::from_unmultiplied_rgba(r, g, b, 90)
            }
        }
    }

    /// A new geometric plan (the time must be set).
    pub(crate) fn geometric(&mut self, out: &mut Out, p: &GeometricPlanMsg) {
        let ms: Vec<_> = p
            .milestones
            .iter()
            .filter(|m| finite3(&m.pose.position))
            .collect();
        out.log(
            &self.own("plan/milestones"),
            &rerun::Points3D::new(ms.iter().map(|m| f3(&m.pose.position)))
                .with_colors(ms.iter().map(|m| {
                    if m.colliding {
                        rerun::Color::from_rgb(255, 0, 0)
                    } else {
                        match m.kind {
                            MilestoneKind::Border => rerun::Color::from_rgb(80, 140, 255),
                            MilestoneKind::Goal => rerun::Color::from_rgb(255, 215, 0),
                            MilestoneKind::Geometric => rerun::Color::from_rgb(235, 235, 235),
                        }
                    }
                }))
                .with_radii([ui(4.5)])
                .with_labels(
                    ms.iter()
                        .enumerate()
                        .map(|(i, m)| format!("m{i} {}", milestone_kind_label(m.kind))),
                )
                // Named on hover: shown, the labels of a dozen milestones cover the plan.
                .with_show_labels(false),
        );
        let strips: Vec<Vec<[f32; 3]>> = p
            .step_paths
            .iter()
            .map(|s| {
                s.iter()
                    .filter(|w| finite3(&w.position))
                    .map(|w| f3(&w.position))
                    .collect::<Vec<_>>()
            })
            .filter(|s| s.len() >= 2)
            .collect();
        if strips.is_empty() {
            out.log(&self.own("plan/step_paths"), &rerun::Clear::flat());
        } else {
            out.log(
                &self.own("plan/step_paths"),
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_rgb(255, 255, 255)])
                    .with_radii([ui(3.0)]),
            );
        }
        let s = Series::points(
            "plan",
            "random_configurations",
            "random configurations per plan",
        );
        self.scalar(
            out,
            s.colored(200, 120, 255),
            p.random_configurations as f64,
        );
        self.plan = Some(p.clone());
        self.step = 0;
        self.reached.clear();
        out.log(&self.own("plan/reached"), &rerun::Clear::flat());
        self.log_tree(out);
    }

    fn log_tree(&mut self, out: &mut Out) {
        let path = self.own("plan/rrt");
        let Some(plan) = &self.plan else {
            return;
        };
        let mut segs: Vec<[[f32; 3]; 2]> = Vec::new();
        for t in plan
            .trees
            .iter()
            .filter(|t| t.step.is_none_or(|s| s == self.step))
        {
            for e in &t.edges {
                if let (Some(a), Some(b)) =
                    (t.vertices.get(e[0] as usize), t.vertices.get(e[1] as usize))
                    && finite3(a)
                    && finite3(b)
                {
                    segs.push([f3(a), f3(b)]);
                }
            }
        }
        if segs.is_empty() {
            out.log(&path, &rerun::Clear::flat());
        } else {
            out.log(
                &path,
                &rerun::LineStrips3D::new(segs.iter().map(|s| s.to_vec()))
                    .with_colors([rerun::Color::from_unmultiplied_rgba(255, 120, 200, 200)])
                    .with_radii([ui(0.75)]),
            );
        }
    }

    fn reason_text(&self, r: &PlanReason) -> String {
        match r {
            PlanReason::Initial => "initial plan".to_string(),
            PlanReason::Intent {
                border,
                probability,
            } => format!(
                "the user heads for {} (p = {probability:.2})",
                self.border_label(*border)
            ),
            PlanReason::LeftPlannedPlace { place } => {
                format!(
                    "the user left the planned places (now in {})",
                    self.place_name(*place)
                )
            }
        }
    }

    /// An event (the time must be set).
    pub(crate) fn event(&mut self, out: &mut Out, e: &EventMsg) {
        self.stats.events += 1;
        let (level, text) = match &e.event {
            EventKind::MilestoneReached { milestone, step } => {
                if let Some(m) = self
                    .plan
                    .as_ref()
                    .and_then(|p| p.milestones.get(*milestone as usize))
                    && finite3(&m.pose.position)
                {
                    self.reached.push(f3(&m.pose.position));
                    out.log(
                        &self.own("plan/reached"),
                        &rerun::Points3D::new(self.reached.clone())
                            .with_colors([rerun::Color::from_rgb(0, 255, 120)])
                            .with_radii([ui(6.0)]),
                    );
                }
                (
                    rerun::TextLogLevel::INFO,
                    format!("milestone m{milestone} reached (step {step})"),
                )
            }
            EventKind::BorderEntered { border, step } => (
                rerun::TextLogLevel::INFO,
                format!(
                    "border {} entered (end of step {step})",
                    self.border_label(*border)
                ),
            ),
            EventKind::StepStarted { step, place } => {
                self.step = *step;
                self.log_tree(out);
                (
                    rerun::TextLogLevel::INFO,
                    format!("step {step} started in {}", self.place_name(*place)),
                )
            }
            EventKind::Replan { reason, plan } => (
                if matches!(reason, PlanReason::Initial) {
                    rerun::TextLogLevel::INFO
                } else {
                    rerun::TextLogLevel::WARN
                },
                format!("re-plan #{plan}: {}", self.reason_text(reason)),
            ),
            EventKind::PlanFailed { message } => (
                rerun::TextLogLevel::ERROR,
                format!("planning failed: {message}"),
            ),
            EventKind::GoalReached => (rerun::TextLogLevel::INFO, "goal reached".to_string()),
            EventKind::InputRejected { reason, count } => (
                rerun::TextLogLevel::WARN,
                format!(
                    "input rejected ({}; {count} so far)",
                    match reason {
                        RejectReason::NonFinite => "non-finite",
                        RejectReason::OutsideWorkspace => "outside the workspace",
                        RejectReason::TimeBackwards => "time went backwards",
                        RejectReason::TimeJump => "time jumped",
                    }
                ),
            ),
        };
        out.log(
            &self.events_path(),
            &rerun::TextLog::new(text).with_level(level),
        );
    }

    /// At the end of an offline session: the whole trajectory, static.
    pub(crate) fn finish(&mut self, out: &mut Out) {
        if self.path.len() >= 2 {
            out.log_static(
                &self.own("device/path"),
                &rerun::LineStrips3D::new([std::mem::take(&mut self.path)])
                    .with_colors([{
                        let [r, g, b, _] = self.paths.color.to_array();
                        rerun::Color::from_unmultiplied_rgba(r, g, b, 170)
                    }])
                    .with_radii([ui(2.5)]),
            );
        }
    }
}
