//! The per-tick table: its columns (fixed, study labels, one intent column per border) and
//! how one decoded tick becomes one row of cells, whatever the file format.
//!
//! | columns | type | content |
//! |---|---|---|
//! | `recording` | text | the recording's path (relative to the exported folder) |
//! | `status` | text | from the study manifest (`study.json`) beside the recording: `finished`, `redo`, `partial`, `device-failure` (`tandem_study::RecordingStatus`); `unlisted` for a recording the manifest does not know, "" outside a study folder |
//! | `device` | text | the recording's device (`/session/info`: `sim`, `udp`, `web`) |
//! | one per label (`participant`, `condition`…) | text | `/session/info` labels, "" when a recording has none |
//! | labels `practice`; `trial`, `repetition` | bool; int | typed: null when a recording lacks the label or its value does not parse |
//! | `tick` | int | tick index |
//! | `time` | float | session time, s |
//! | `rejected`, `reject_reason` | bool, text | the input was refused (`non_finite`, `outside_workspace`, `time_backwards`, `time_jump`) |
//! | `x y z`, `qx qy qz qw` | float | pose of the object as received, m and quaternion |
//! | `vx vy vz` | float | linear velocity, m/s: the device's, or the finite difference from the last accepted input (null on the first) |
//! | `wx wy wz` | float | angular velocity, rad/s, when the device measures it (null otherwise) |
//! | `velocity_measured` | bool | the device sent the velocity |
//! | `force_x…z`, `torque_x…z` | float | guidance sent (α · torsor), N and N·m |
//! | `alpha`, `disagreement`, `mode` | float, float, text | authority weight, filtered disagreement, `following` / `exploring` |
//! | `place`, `step`, `goal_reached` | text, int, bool | place the object is in ("" outside every place), plan step, goal reached so far |
//! | `intent_most_likely`, `intent_planned` | text | border labels ("" when none) |
//! | `events` | text | the tick's events, `;`-joined (`replan:intent;step_started`…), "" when none |
//! | `intent_<id>_<label>` per border | float | P(border) of the intent estimate, null when the border is not a candidate |

use std::collections::BTreeMap;
use tandem_model::EnvironmentModel;
use tandem_session::{EventKind, Mode, PlanReason, RejectReason};
use tandem_session::{TickInput, TickOutput};

/// The type of a column (and of its cells).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnType {
    /// 64-bit float, nullable.
    Float,
    /// 64-bit signed integer.
    Int,
    /// 64-bit signed integer, nullable.
    NullableInt,
    /// Boolean.
    Bool,
    /// Boolean, nullable.
    NullableBool,
    /// UTF-8 text ("" for none).
    Text,
}

/// One column of the table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// Its name (the CSV header, the Parquet field).
    pub name: String,
    /// Its type.
    pub ty: ColumnType,
}

/// One cell of a row, borrowed for the time it takes to write it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell<'a> {
    /// A float, `None` for null.
    Float(Option<f64>),
    /// An integer.
    Int(i64),
    /// An integer or null.
    NullableInt(Option<i64>),
    /// A boolean.
    Bool(bool),
    /// A boolean or null.
    NullableBool(Option<bool>),
    /// Text.
    Text(&'a str),
}

/// The fixed columns after the recording and its labels, in order.
pub const FIXED: [(&str, ColumnType); 33] = {
    use ColumnType::*;
    [
        ("tick", Int),
        ("time", Float),
        ("rejected", Bool),
        ("reject_reason", Text),
        ("x", Float),
        ("y", Float),
        ("z", Float),
        ("qx", Float),
        ("qy", Float),
        ("qz", Float),
        ("qw", Float),
        ("vx", Float),
        ("vy", Float),
        ("vz", Float),
        ("wx", Float),
        ("wy", Float),
        ("wz", Float),
        ("velocity_measured", Bool),
        ("force_x", Float),
        ("force_y", Float),
        ("force_z", Float),
        ("torque_x", Float),
        ("torque_y", Float),
        ("torque_z", Float),
        ("alpha", Float),
        ("disagreement", Float),
        ("mode", Text),
        ("place", Text),
        ("step", Int),
        ("goal_reached", Bool),
        ("intent_most_likely", Text),
        ("intent_planned", Text),
        ("events", Text),
    ]
};

/// The columns after `recording`, before the labels: the recording's fate in its study and
/// its device.
pub const RECORDING_COLUMNS: [&str; 2] = ["status", "device"];

/// Labels written as typed columns (the others are text).
pub const TYPED_LABELS: [(&str, ColumnType); 3] = [
    ("practice", ColumnType::NullableBool),
    ("trial", ColumnType::NullableInt),
    ("repetition", ColumnType::NullableInt),
];

/// The column type of label `key`.
pub fn label_type(key: &str) -> ColumnType {
    TYPED_LABELS
        .iter()
        .find(|(k, _)| *k == key)
        .map_or(ColumnType::Text, |(_, t)| *t)
}

/// Prefix of the per-border intent columns.
pub const INTENT_PREFIX: &str = "intent_";

/// A border column: the border's id and label in its scene.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct BorderKey {
    /// Border id.
    pub id: u32,
    /// Border label (`B1-3`).
    pub label: String,
}

impl BorderKey {
    /// The borders of a scene model, in id order.
    pub fn of(model: &EnvironmentModel) -> Vec<BorderKey> {
        model
            .borders
            .iter()
            .map(|b| BorderKey {
                id: b.id.0,
                label: b.label.clone(),
            })
            .collect()
    }
}

/// The columns of an export: the recording, its label keys, the fixed columns and one
/// intent column per border. A folder's recordings share one layout (the union of their
/// labels and borders), so that the files read as one dataset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Label keys, sorted.
    pub labels: Vec<String>,
    /// Border columns, sorted by (id, label).
    pub borders: Vec<BorderKey>,
    columns: Vec<Column>,
}

impl Layout {
    /// The layout for these label keys and borders (both deduplicated and sorted here).
    pub fn new(labels: impl IntoIterator<Item = String>, borders: Vec<BorderKey>) -> Layout {
        let mut labels: Vec<String> = labels.into_iter().collect();
        labels.sort();
        labels.dedup();
        let mut borders = borders;
        borders.sort();
        borders.dedup();
        let width = borders.last().map_or(1, |b| b.id.to_string().len());
        let mut columns = vec![col("recording", ColumnType::Text)];
        columns.extend(RECORDING_COLUMNS.iter().map(|n| col(n, ColumnType::Text)));
        for k in &labels {
            columns.push(col(&label_column(k), label_type(k)));
        }
        columns.extend(FIXED.iter().map(|(n, t)| col(n, *t)));
        for b in &borders {
            let name = format!("{INTENT_PREFIX}{:0width$}_{}", b.id, b.label);
            columns.push(col(&name, ColumnType::Float));
        }
        Layout {
            labels,
            borders,
            columns,
        }
    }

    /// Every column, in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }
}

fn col(name: &str, ty: ColumnType) -> Column {
    Column {
        name: name.to_string(),
        ty,
    }
}

/// The column name of label `key`: the key itself, or `label_<key>` when it would clash
/// with a fixed or intent column.
pub fn label_column(key: &str) -> String {
    let clash = key == "recording"
        || RECORDING_COLUMNS.contains(&key)
        || key.starts_with(INTENT_PREFIX)
        || key.starts_with("label_")
        || FIXED.iter().any(|(n, _)| *n == key);
    if clash {
        format!("label_{key}")
    } else {
        key.to_string()
    }
}

/// Receives the cells of the rows, row by row, in column order.
pub trait TableSink {
    /// The next cell of the current row.
    fn cell(&mut self, cell: Cell<'_>) -> Result<(), crate::ExportError>;
    /// Ends the current row.
    fn end_row(&mut self) -> Result<(), crate::ExportError>;
}

/// Turns the decoded ticks of one recording into rows of a [`Layout`].
pub struct RowWriter<'a> {
    recording: String,
    status: String,
    device: String,
    labels: Vec<LabelCell>,
    model: &'a EnvironmentModel,
    /// Border index in the model → position among the layout's border columns.
    slots: Vec<Option<usize>>,
    probabilities: Vec<Option<f64>>,
    events: String,
    last_accepted: Option<(f64, [f64; 3])>,
}

/// A label's value, typed as its column.
#[derive(Clone, Debug, PartialEq)]
enum LabelCell {
    Text(String),
    Int(Option<i64>),
    Bool(Option<bool>),
}

impl LabelCell {
    fn of(key: &str, value: Option<&String>) -> LabelCell {
        match label_type(key) {
            ColumnType::NullableInt => LabelCell::Int(value.and_then(|v| v.trim().parse().ok())),
            ColumnType::NullableBool => LabelCell::Bool(value.and_then(|v| v.trim().parse().ok())),
            _ => LabelCell::Text(value.cloned().unwrap_or_default()),
        }
    }

    fn cell(&self) -> Cell<'_> {
        match self {
            LabelCell::Text(t) => Cell::Text(t),
            LabelCell::Int(v) => Cell::NullableInt(*v),
            LabelCell::Bool(v) => Cell::NullableBool(*v),
        }
    }
}

/// What a row says of its recording besides the ticks.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecordingInfo {
    /// Path relative to the exported folder.
    pub name: String,
    /// Fate in its study (`finished`, `redo`…; see the module documentation).
    pub status: String,
    /// Device.
    pub device: String,
}

impl<'a> RowWriter<'a> {
    /// Rows of recording `recording` (its `labels`) in `model`, laid out as `layout`.
    pub fn new(
        layout: &Layout,
        recording: &RecordingInfo,
        labels: &BTreeMap<String, String>,
        model: &'a EnvironmentModel,
    ) -> RowWriter<'a> {
        let slots = BorderKey::of(model)
            .iter()
            .map(|k| layout.borders.binary_search(k).ok())
            .collect();
        RowWriter {
            recording: recording.name.clone(),
            status: recording.status.clone(),
            device: recording.device.clone(),
            labels: layout
                .labels
                .iter()
                .map(|k| LabelCell::of(k, labels.get(k)))
                .collect(),
            model,
            slots,
            probabilities: vec![None; layout.borders.len()],
            events: String::new(),
            last_accepted: None,
        }
    }

    /// Writes the row of one tick: its recorded `input` and decoded output `out`.
    pub fn row(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        sink: &mut dyn TableSink,
    ) -> Result<(), crate::ExportError> {
        sink.cell(Cell::Text(&self.recording))?;
        sink.cell(Cell::Text(&self.status))?;
        sink.cell(Cell::Text(&self.device))?;
        for l in &self.labels {
            sink.cell(l.cell())?;
        }
        sink.cell(Cell::Int(out.tick as i64))?;
        sink.cell(Cell::Float(Some(out.time)))?;
        sink.cell(Cell::Bool(!out.accepted))?;
        sink.cell(Cell::Text(reject_reason(out)))?;
        let p = &input.pose;
        for v in p.position.iter().chain(&p.orientation) {
            sink.cell(Cell::Float(Some(*v)))?;
        }
        self.velocity(input, out, sink)?;
        let g = &out.guidance;
        for v in g.force.iter().chain(&g.torque) {
            sink.cell(Cell::Float(Some(*v)))?;
        }
        self.authority_and_place(out, sink)?;
        self.intent_and_events(out, sink)?;
        for p in &self.probabilities {
            sink.cell(Cell::Float(*p))?;
        }
        sink.end_row()
    }

    /// `vx vy vz wx wy wz velocity_measured`.
    fn velocity(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        sink: &mut dyn TableSink,
    ) -> Result<(), crate::ExportError> {
        let position = input.pose.position;
        let cells: [Option<f64>; 6] = match input.velocity {
            Some(v) => v.map(Some),
            None => {
                let linear = self.last_accepted.and_then(|(t, q)| {
                    let dt = input.time - t;
                    (out.accepted && dt > 0.0).then(|| [0, 1, 2].map(|i| (position[i] - q[i]) / dt))
                });
                let l = linear.map_or([None; 3], |l| l.map(Some));
                [l[0], l[1], l[2], None, None, None]
            }
        };
        if out.accepted {
            self.last_accepted = Some((input.time, position));
        }
        for c in cells {
            sink.cell(Cell::Float(c))?;
        }
        sink.cell(Cell::Bool(input.velocity.is_some()))
    }

    /// `alpha disagreement mode place step goal_reached`.
    fn authority_and_place(
        &self,
        out: &TickOutput,
        sink: &mut dyn TableSink,
    ) -> Result<(), crate::ExportError> {
        let a = &out.authority;
        sink.cell(Cell::Float(Some(a.alpha)))?;
        sink.cell(Cell::Float(Some(a.disagreement)))?;
        sink.cell(Cell::Text(match a.mode {
            Mode::Following => "following",
            Mode::Exploring => "exploring",
        }))?;
        let place = out
            .place
            .and_then(|p| self.model.places.get(p.index()))
            .map_or("", |p| p.name.as_str());
        sink.cell(Cell::Text(place))?;
        sink.cell(Cell::Int(i64::from(out.step)))?;
        sink.cell(Cell::Bool(out.goal_reached))
    }

    /// `intent_most_likely intent_planned events`, and the per-border probabilities.
    fn intent_and_events(
        &mut self,
        out: &TickOutput,
        sink: &mut dyn TableSink,
    ) -> Result<(), crate::ExportError> {
        let label = |b: Option<tandem_model::BorderId>| {
            b.and_then(|b| self.model.borders.get(b.index()))
                .map_or("", |b| b.label.as_str())
        };
        sink.cell(Cell::Text(label(out.intent.most_likely)))?;
        sink.cell(Cell::Text(label(out.intent.planned)))?;
        self.events.clear();
        for e in &out.events {
            if !self.events.is_empty() {
                self.events.push(';');
            }
            self.events.push_str(event_name(&e.event));
        }
        sink.cell(Cell::Text(&self.events))?;
        self.probabilities.fill(None);
        for c in &out.intent.candidates {
            if let Some(Some(slot)) = self.slots.get(c.border.index()) {
                self.probabilities[*slot] = Some(c.probability);
            }
        }
        Ok(())
    }
}

/// The reason of the tick's `input_rejected` event, "" when the input was accepted.
fn reject_reason(out: &TickOutput) -> &'static str {
    out.events
        .iter()
        .find_map(|e| match e.event {
            EventKind::InputRejected { reason, .. } => Some(match reason {
                RejectReason::NonFinite => "non_finite",
                RejectReason::OutsideWorkspace => "outside_workspace",
                RejectReason::TimeBackwards => "time_backwards",
                RejectReason::TimeJump => "time_jump",
            }),
            _ => None,
        })
        .unwrap_or("")
}

/// An event as it is written in the `events` column: its kind, and for a re-plan its
/// reason (`replan:intent`).
pub fn event_name(e: &EventKind) -> &'static str {
    match e {
        EventKind::MilestoneReached { .. } => "milestone_reached",
        EventKind::BorderEntered { .. } => "border_entered",
        EventKind::StepStarted { .. } => "step_started",
        EventKind::Replan { reason, .. } => match reason {
            PlanReason::Initial => "replan:initial",
            PlanReason::Intent { .. } => "replan:intent",
            PlanReason::LeftPlannedPlace { .. } => "replan:left_planned_place",
        },
        EventKind::PlanFailed { .. } => "plan_failed",
        EventKind::GoalReached => "goal_reached",
        EventKind::InputRejected { .. } => "input_rejected",
    }
}
