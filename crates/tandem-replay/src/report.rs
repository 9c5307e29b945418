//! The replay report: JSON for scripts, Markdown for people.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use tandem_session::TrialSummary;

/// Comparison of one output channel.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChannelDiff {
    /// Topic.
    pub topic: String,
    /// Messages in the recording.
    pub recorded: u64,
    /// Messages produced by the replay.
    pub replayed: u64,
    /// Messages that differ (position by position within each tick; a missing one counts).
    pub differing: u64,
    /// First differing tick.
    pub first_divergence_tick: Option<u64>,
    /// Session time of that tick, s.
    pub first_divergence_time_s: Option<f64>,
    /// Largest difference (force norm, N, for the torsor; |Δα| for the authority weight).
    pub max_difference: Option<f64>,
    /// Root-mean-square difference over all compared ticks.
    pub rms_difference: Option<f64>,
}

/// The whole report of one replay.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// Recording replayed.
    pub recording: String,
    /// Scene name.
    pub scene: String,
    /// Object.
    pub object: String,
    /// Seed.
    pub seed: u64,
    /// Tandem version that recorded it.
    pub recorded_with: String,
    /// Tandem version replaying it.
    pub replayed_with: String,
    /// True when a configuration override was applied.
    pub config_overridden: bool,
    /// Ticks replayed.
    pub ticks: u64,
    /// Every output channel identical byte for byte.
    pub bit_identical: bool,
    /// Digest of the recorded output stream.
    pub recorded_digest: String,
    /// Digest of the replayed output stream.
    pub replayed_digest: String,
    /// Per channel, sorted by topic.
    pub channels: Vec<ChannelDiff>,
    /// Trial metrics of the recording.
    pub recorded_metrics: TrialSummary,
    /// Trial metrics of the replay.
    pub replayed_metrics: TrialSummary,
    /// Damage met while reading (the report covers what was readable).
    pub damage: Option<String>,
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |x| format!("{x:.6}"))
}

impl ReplayReport {
    /// The first divergence over all channels: (tick, time, topic).
    pub fn first_divergence(&self) -> Option<(u64, f64, &str)> {
        self.channels
            .iter()
            .filter_map(|c| {
                c.first_divergence_tick.map(|t| {
                    (
                        t,
                        c.first_divergence_time_s.unwrap_or(0.0),
                        c.topic.as_str(),
                    )
                })
            })
            .min_by(|a, b| a.0.cmp(&b.0).then(a.2.cmp(b.2)))
    }

    /// Markdown rendering.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Replay of `{}`\n", self.recording);
        let _ = writeln!(
            s,
            "Scene `{}`, object `{}`, seed {}; recorded with Tandem {}, replayed with {}{}.\n",
            self.scene,
            self.object,
            self.seed,
            self.recorded_with,
            self.replayed_with,
            if self.config_overridden {
                " and a configuration override"
            } else {
                ""
            }
        );
        if self.bit_identical {
            let _ = writeln!(
                s,
                "**Bit-identical**: {} ticks, output digest `{}`.\n",
                self.ticks, self.replayed_digest
            );
        } else {
            let _ = writeln!(s, "**Diverges** over {} ticks.", self.ticks);
            if let Some((t, time, topic)) = self.first_divergence() {
                let _ = writeln!(
                    s,
                    "First divergence: tick {t} (t = {time:.3} s) on `{topic}`.\n"
                );
            }
            let _ = writeln!(
                s,
                "Digests: recorded `{}`, replayed `{}`.\n",
                self.recorded_digest, self.replayed_digest
            );
        }
        if let Some(d) = &self.damage {
            let _ = writeln!(
                s,
                "**Damaged recording**: {d} (the report covers what was readable).\n"
            );
        }
        let _ = writeln!(
            s,
            "| channel | recorded | replayed | differing | first divergence (tick, s) | max diff | RMS diff |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---|---:|---:|");
        for c in &self.channels {
            let first = match (c.first_divergence_tick, c.first_divergence_time_s) {
                (Some(t), Some(x)) => format!("{t} ({x:.3})"),
                _ => "–".to_string(),
            };
            let _ = writeln!(
                s,
                "| `{}` | {} | {} | {} | {} | {} | {} |",
                c.topic,
                c.recorded,
                c.replayed,
                c.differing,
                first,
                opt(c.max_difference),
                opt(c.rms_difference)
            );
        }
        let (a, b) = (&self.recorded_metrics, &self.replayed_metrics);
        let paths = |m: &TrialSummary| {
            m.topological_paths
                .iter()
                .map(|p| p.join("→"))
                .collect::<Vec<_>>()
                .join("; ")
        };
        let _ = writeln!(s, "\n| metric | recorded | replayed |\n|---|---|---|");
        let _ = writeln!(s, "| topological paths | {} | {} |", paths(a), paths(b));
        let _ = writeln!(s, "| re-plans | {} | {} |", a.replans, b.replans);
        let _ = writeln!(
            s,
            "| random configurations | {} | {} |",
            a.random_configurations, b.random_configurations
        );
        let t = |m: &TrialSummary| {
            m.time_to_goal_s
                .map_or("not reached".into(), |x| format!("{x:.3} s"))
        };
        let _ = writeln!(s, "| time to goal | {} | {} |", t(a), t(b));
        let _ = writeln!(
            s,
            "| path length | {:.3} m | {:.3} m |",
            a.path_length_m, b.path_length_m
        );
        let _ = writeln!(
            s,
            "| mean authority | {:.3} | {:.3} |",
            a.mean_alpha, b.mean_alpha
        );
        let _ = writeln!(
            s,
            "| time exploring | {:.3} s | {:.3} s |",
            a.time_exploring_s, b.time_exploring_s
        );
        s
    }
}
