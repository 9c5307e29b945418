//! Several trials in one view: which scene each is drawn over, its label and colour, and its
//! time offset when the trials are aligned on an event.
//!
//! Trials of the same scene (same scene digest) share one 3D view with the scene drawn once;
//! each distinct scene gets its own root and view. A trial is labelled with its study labels
//! (`participant-condition-trial`, the ones it has) or its file name, and coloured by study
//! condition when the trials carry one, else by participant, else one colour per trial.

use crate::Align;
use crate::blueprint::SceneView;
use crate::logger::{Paths, sanitize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use tandem_recording::SessionReader;
use tandem_recording::TrialLabels;
use tandem_session::TickDecoder;
use tandem_session::TickOutput;
use tandem_session::{EventKind, PlanReason};

/// Trial colours (Tableau 10), in the order of the sorted colour keys.
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// How the sessions of one conversion are laid out.
pub(crate) struct Plan {
    /// One per input, in input order.
    pub(crate) paths: Vec<Paths>,
    /// One 3D view per distinct scene.
    pub(crate) scenes: Vec<SceneView>,
    /// What the colours stand for (`condition`, `participant` or `trial`), in a comparison.
    pub(crate) color_key: Option<String>,
}

fn stem(p: &Path, i: usize) -> String {
    p.file_stem()
        .map(|s| sanitize(&s.to_string_lossy()))
        .unwrap_or_else(|| format!("trial{}", i + 1))
}

/// The study labels of each trial; damaged ones (a `trial` that is not a number) read as
/// none, so that the trial is named by its file.
fn study_labels(readers: &[SessionReader]) -> Vec<TrialLabels> {
    let of = |r: &SessionReader| TrialLabels::from_labels(&r.info().labels).unwrap_or_default();
    readers.iter().map(of).collect()
}

/// A trial's label: its study labels that exist, joined, or its file name; unique.
fn labels(inputs: &[PathBuf], study: &[TrialLabels]) -> Vec<String> {
    let mut seen = BTreeSet::new();
    inputs
        .iter()
        .zip(study)
        .enumerate()
        .map(|(i, (p, l))| {
            let trial = l.trial.map(|n| n.to_string());
            let parts: Vec<&str> = [l.participant.as_deref(), l.condition.as_deref()]
                .into_iter()
                .chain([trial.as_deref()])
                .flatten()
                .collect();
            let base = if parts.is_empty() {
                stem(p, i)
            } else {
                sanitize(&parts.join("-"))
            };
            let mut label = base.clone();
            let mut n = 2;
            while !seen.insert(label.clone()) {
                label = format!("{base}_{n}");
                n += 1;
            }
            label
        })
        .collect()
}

/// A study label the trials may be coloured by.
type ColorBy = (&'static str, fn(&TrialLabels) -> Option<String>);

/// The colour of each trial and what it stands for.
fn colors(labels: &[String], study: &[TrialLabels]) -> (Vec<rerun::Color>, String) {
    let by: [ColorBy; 2] = [
        ("condition", |l| l.condition.clone()),
        ("participant", |l| l.participant.clone()),
    ];
    let found = by
        .into_iter()
        .find(|(_, get)| study.iter().any(|l| get(l).is_some()));
    let (key, keys): (&str, Vec<String>) = match found {
        Some((key, get)) => (
            key,
            study.iter().map(|l| get(l).unwrap_or_default()).collect(),
        ),
        None => ("trial", labels.to_vec()),
    };
    let rank: BTreeMap<&String, usize> = keys
        .iter()
        .collect::<BTreeSet<_>>()
        .into_iter()
        .enumerate()
        .map(|(i, k)| (k, i))
        .collect();
    let colors = keys
        .iter()
        .map(|k| {
            let (r, g, b) = PALETTE[rank[k] % PALETTE.len()];
            rerun::Color::from_rgb(r, g, b)
        })
        .collect();
    (colors, key.to_string())
}

/// Lays out `readers` (opened from `inputs`): a lone session as before, several as trials.
pub(crate) fn plan(inputs: &[PathBuf], readers: &[SessionReader]) -> Plan {
    let workspace = |r: &SessionReader| {
        let ws = tandem_replay::rebuild_scene(r, "").ok()?.workspace;
        Some((
            [ws.mins.x, ws.mins.y, ws.mins.z],
            [ws.maxs.x, ws.maxs.y, ws.maxs.z],
        ))
    };
    if readers.len() <= 1 {
        return Plan {
            paths: vec![Paths::lone(); readers.len()],
            scenes: readers
                .iter()
                .map(|r| SceneView {
                    root: String::new(),
                    name: r.info().scene_name.clone(),
                    workspace: workspace(r),
                })
                .collect(),
            color_key: None,
        };
    }
    let study = study_labels(readers);
    let labels = labels(inputs, &study);
    let (colors, key) = colors(&labels, &study);
    let digests: Vec<&str> = readers
        .iter()
        .map(|r| r.info().scene_digest.as_str())
        .collect();
    let distinct: BTreeSet<&str> = digests.iter().copied().collect();
    let mut scenes: Vec<SceneView> = Vec::new();
    let mut scene_of: BTreeMap<&str, usize> = BTreeMap::new();
    let mut paths = Vec::new();
    for (i, r) in readers.iter().enumerate() {
        let owns = !scene_of.contains_key(digests[i]);
        let s = *scene_of.entry(digests[i]).or_insert_with(|| {
            let name = r.info().scene_name.clone();
            let root = if distinct.len() == 1 {
                String::new()
            } else {
                format!("scene{}_{}/", scenes.len() + 1, sanitize(&name))
            };
            scenes.push(SceneView {
                root,
                name,
                workspace: workspace(r),
            });
            scenes.len() - 1
        });
        paths.push(Paths {
            scene: scenes[s].root.clone(),
            trial: Some(labels[i].clone()),
            owns_scene: owns,
            color: colors[i],
            time_offset: 0.0,
        });
    }
    Plan {
        paths,
        scenes,
        color_key: Some(key),
    }
}

/// The session time of the first event `align` names in the recording at `path` (read a
/// second time), or `None` when it has none (or cannot be read).
pub(crate) fn event_time(path: &Path, align: Align) -> Option<f64> {
    if align == Align::Start {
        return Some(0.0);
    }
    let mut reader = SessionReader::open(path).ok()?;
    let mut decoder = TickDecoder::new(None);
    let mut tick = TickOutput::default();
    while let Ok(Some(rt)) = reader.next_tick() {
        rt.decode_lenient(&mut decoder, None, &mut tick, |_| {});
        let hit = tick.events.iter().any(|e| match (&e.event, align) {
            (EventKind::Replan { reason, .. }, Align::FirstReplan) => {
                !matches!(reason, PlanReason::Initial)
            }
            (EventKind::BorderEntered { .. }, Align::FirstBorder) => true,
            _ => false,
        });
        if hit {
            return Some(tick.time);
        }
    }
    None
}

/// Sets each trial's time offset to its `align` event; returns, per input, a note for a
/// trial without one (it stays aligned on its start).
pub(crate) fn align(inputs: &[PathBuf], plan: &mut Plan, align: Align) -> Vec<Option<String>> {
    inputs
        .iter()
        .zip(&mut plan.paths)
        .map(|(p, paths)| match event_time(p, align) {
            Some(t) => {
                paths.time_offset = t;
                None
            }
            None => Some(format!(
                "no {} in this trial: it stays aligned on its start",
                align.describe()
            )),
        })
        .collect()
}
