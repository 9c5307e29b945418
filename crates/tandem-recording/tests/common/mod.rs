//! Shared helpers for the integration tests.
#![allow(clippy::unwrap_used, dead_code, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "synthetic ticks: any values do (issue 37)"
)]

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use tandem_mcap::{Recorder, RecorderOptions};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DevicePose {
    pub tick: u64,
    pub device: String,
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlannerStatus {
    pub tick: u64,
    pub state: PlannerState,
    pub cost: f64,
    pub path: Vec<[f64; 3]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlannerState {
    Idle,
    Planning,
    Done,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrialEvent {
    pub tick: u64,
    pub kind: String,
    pub note: Option<String>,
}

/// Deterministic xorshift PRNG (no extra dependencies).
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub fn tmp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("tandem-recording")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub const TICK_NS: u64 = 1_000_000; // 1 kHz session tick

pub fn pose(tick: u64) -> DevicePose {
    let t = tick as f64 * 1e-3;
    DevicePose {
        tick,
        device: if tick.is_multiple_of(2) {
            "hmd"
        } else {
            "controller_r"
        }
        .to_string(),
        position: [t.sin(), 1.6 + 0.01 * t.cos(), -t],
        orientation: [0.0, 0.0, (t * 0.5).sin(), (t * 0.5).cos()],
    }
}

pub fn status(tick: u64) -> PlannerStatus {
    PlannerStatus {
        tick,
        state: match tick % 3 {
            0 => PlannerState::Idle,
            1 => PlannerState::Planning,
            _ => PlannerState::Done,
        },
        cost: tick as f64 * 0.25,
        path: (0..(tick % 4))
            .map(|i| [i as f64, 0.5, -(i as f64)])
            .collect(),
    }
}

pub fn event(tick: u64) -> TrialEvent {
    TrialEvent {
        tick,
        kind: "checkpoint".to_string(),
        note: tick
            .is_multiple_of(20)
            .then(|| format!("note at tick {tick}")),
    }
}

pub struct Written {
    pub poses: Vec<(u64, DevicePose)>,
    pub statuses: Vec<(u64, PlannerStatus)>,
    pub events: Vec<(u64, TrialEvent)>,
    pub attachment: Vec<u8>,
    pub meta: BTreeMap<String, String>,
}

/// Writes a standard session: poses every tick, planner status every 10 ticks, an event every
/// 100 ticks, one attachment at the start and one metadata record.
pub fn write_session(path: &Path, ticks: u64, options: RecorderOptions) -> Written {
    let mut rec = Recorder::create(path, options).unwrap();
    let pose_t = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    let status_t = rec
        .register_topic::<PlannerStatus>("/planner/status", "tandem.PlannerStatus.v1")
        .unwrap();
    let event_t = rec
        .register_topic::<TrialEvent>("/trial/events", "tandem.TrialEvent.v1")
        .unwrap();
    let attachment = br#"{"scene":"corridor","obstacles":[[1,2,3]]}"#.to_vec();
    rec.attach("scene.json", "application/json", &attachment, 0)
        .unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("participant".to_string(), "P07".to_string());
    meta.insert("condition".to_string(), "shared-control".to_string());
    rec.metadata("trial", meta.clone()).unwrap();
    let mut w = Written {
        poses: vec![],
        statuses: vec![],
        events: vec![],
        attachment,
        meta,
    };
    for tick in 0..ticks {
        let t = tick * TICK_NS;
        let p = pose(tick);
        rec.write(&pose_t, tick, t, &p).unwrap();
        w.poses.push((t, p));
        if tick.is_multiple_of(10) {
            let s = status(tick);
            rec.write(&status_t, tick, t, &s).unwrap();
            w.statuses.push((t, s));
        }
        if tick.is_multiple_of(100) {
            let e = event(tick);
            rec.write(&event_t, tick, t, &e).unwrap();
            w.events.push((t, e));
        }
        rec.advance(t).unwrap();
    }
    rec.finish().unwrap();
    w
}
