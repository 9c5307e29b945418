//! `tandem fit`: the participant model of a recording ([`tandem_session::fit_participant`]),
//! read from the recorded poses and guidance in the recording's own scene.

use crate::replay::{ReplayError, rebuild_scene, replay_config};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::SessionReader;
use tandem_session::TickOutput;
use tandem_session::{ConfigOverride, SessionConfig, TickInput};
use tandem_session::{OutputChannel, TickDecoder};

/// The channels a fit decodes.
const FIT_CHANNELS: [OutputChannel; 3] = [
    OutputChannel::Guidance,
    OutputChannel::Events,
    OutputChannel::TopologicalPlan,
];
use tandem_session::{
    FitOptions, FitSample, FittedTarget, IntentEnd, ParticipantFit, fit_participant,
};

/// A recording's fitted participant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// The recording.
    pub recording: String,
    /// Its scene.
    pub scene: String,
    /// Its object.
    pub object: String,
    /// Ticks read.
    pub ticks: usize,
    /// Session time they span, s.
    pub duration_s: f64,
    /// Where the recording is damaged, when the fit used what came before.
    pub damage: Option<String>,
    /// The fit.
    pub fit: ParticipantFit,
}

/// A recording opened for a fit: its reader, info, model and recorded configuration.
pub(crate) struct Opened {
    pub reader: SessionReader,
    pub info: tandem_recording::SessionInfo,
    pub model: Arc<EnvironmentModel>,
    pub config: SessionConfig,
}

/// Opens the recording at `path` and rebuilds its model and configuration (`over` applied).
pub(crate) fn open(
    path: &Path,
    pstr: &str,
    over: Option<&ConfigOverride>,
) -> Result<Opened, ReplayError> {
    let reader = SessionReader::open(path)?;
    let info = reader.info().clone();
    let scene = rebuild_scene(&reader, pstr)?;
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).map_err(|source| {
        ReplayError::Scene {
            path: pstr.to_string(),
            source,
        }
    })?;
    let config = replay_config(&info, over, pstr)?;
    Ok(Opened {
        reader,
        info,
        model: Arc::new(model),
        config,
    })
}

/// Reads every tick of `reader` (stopping at damage, which is returned), decoding the
/// channels `only` names (all when `None`), and hands each to `tick`; returns the fit samples
/// (the accepted inputs with the guidance answering them).
pub(crate) fn read_ticks(
    reader: &mut SessionReader,
    pstr: &str,
    only: Option<&[OutputChannel]>,
    tick: &mut dyn FnMut(&TickInput, &TickOutput),
) -> Result<(Vec<FitSample>, Option<String>), ReplayError> {
    let mut decoder = TickDecoder::new(None);
    let mut out = TickOutput::default();
    let mut samples = Vec::new();
    loop {
        let rt = match reader.next_tick() {
            Ok(Some(rt)) => rt,
            Ok(None) => return Ok((samples, None)),
            Err(e) => return Ok((samples, Some(e.to_string()))),
        };
        rt.decode_only(&mut decoder, only, &mut out)
            .map_err(|e| ReplayError::decode(pstr, e))?;
        let Some(input) = rt.input else {
            continue;
        };
        tick(&input, &out);
        // Only accepted inputs moved the session (a refused pose has no guidance answer).
        if out.accepted {
            samples.push(FitSample {
                time: input.time,
                pose: input.pose,
                force: out.guidance.force,
                torque: out.guidance.torque,
                plan: out.topological_plan.is_some(),
            });
        }
    }
}

/// Fits `samples` read from `o`'s recording into a report.
pub(crate) fn fit_samples(
    o: &Opened,
    pstr: &str,
    samples: &[FitSample],
    damage: Option<String>,
) -> Result<FitReport, ReplayError> {
    let opts = FitOptions {
        force_limit: o.config.planner.force_limit,
        ..FitOptions::default()
    };
    let fit = fit_participant(&o.model, samples, &opts).map_err(|source| ReplayError::Fit {
        path: pstr.to_string(),
        source,
    })?;
    let duration_s = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => b.time - a.time,
        _ => 0.0,
    };
    Ok(FitReport {
        recording: pstr.to_string(),
        scene: o.info.scene_name.clone(),
        object: o.info.object.clone(),
        ticks: samples.len(),
        duration_s,
        damage,
        fit,
    })
}

/// Fits the participant of the recording at `path`. A damaged tail is cut off (the fit uses
/// the ticks before it and says so).
pub fn fit_file(path: &Path) -> Result<FitReport, ReplayError> {
    let pstr = path.display().to_string();
    let mut o = open(path, &pstr, None)?;
    // Only what the fit reads: the guidance, the events (whether the input was accepted) and
    // the plans; the other channels are the bulk of a tick's bytes.
    let (samples, damage) = read_ticks(&mut o.reader, &pstr, Some(&FIT_CHANNELS), &mut |_, _| {})?;
    fit_samples(&o, &pstr, &samples, damage)
}

impl FitReport {
    /// The report as text for a terminal.
    pub fn to_text(&self) -> String {
        let f = &self.fit;
        let p = &f.params;
        let q = &f.quality;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Participant fit of {} ({} / {}): {} ticks, {:.2} s",
            self.recording, self.scene, self.object, self.ticks, self.duration_s
        );
        if let Some(d) = &self.damage {
            let _ = writeln!(s, "  damaged after the ticks used: {d}");
        }
        let _ = writeln!(
            s,
            "  compliance {:.3}  reaction delay {:.3} s  speed {:.3} m/s  noise {:.4} m/s  turn gain {:.3} rad/s/(N·m)  (gain {:.3} m/s)",
            p.compliance, p.reaction_delay, p.speed, p.noise, p.turn_gain, f.gain
        );
        let _ = writeln!(
            s,
            "  fit quality: R² of velocity {:.3}, residual RMS {:.4} m/s per axis, {} samples",
            q.r2_velocity, q.residual_rms, q.samples
        );
        if let Some(line) = bootstrap_line(&q.bootstrap) {
            let _ = writeln!(s, "  {line}");
        }
        let _ = writeln!(s, "  route: {}", f.route.join(" -> "));
        for i in &f.intents {
            let target = match &i.target {
                FittedTarget::Border(b) => format!("border {b}"),
                FittedTarget::Place(p) => format!("place {p}"),
            };
            let _ = writeln!(
                s,
                "  own intent {:.3}–{:.3} s ({}): heads for {target} at {:.3} m/s{}",
                i.from_time,
                i.last_time,
                match i.ended {
                    IntentEnd::Reached => "until it reached it",
                    IntentEnd::Replanned => "until the session re-planned",
                    IntentEnd::GaveUp => "then gave it up",
                    IntentEnd::RecordingEnd => "until the recording ends",
                },
                i.speed,
                if i.ignore_guidance {
                    ", ignoring the guidance"
                } else {
                    ""
                }
            );
        }
        for w in &q.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
        s
    }
}

/// The fit's bootstrap intervals as one sentence (`None` without draws).
pub(crate) fn bootstrap_line(b: &tandem_session::hand_fit::Bootstrap) -> Option<String> {
    if b.draws == 0 {
        return None;
    }
    let edge = if b.at_edge > 0 {
        format!(
            " ({} draws at the edge of the delays searched: the delay interval is at least this wide)",
            b.at_edge
        )
    } else {
        String::new()
    };
    let speed = b.speed.map_or(String::new(), |s| {
        format!(", speed {:.3}–{:.3} m/s over the own intents", s.lo, s.hi)
    });
    Some(format!(
        "95 % bootstrap intervals ({} draws over {} blocks of time): reaction delay {:.3}–{:.3} s, gain {:.3}–{:.3} m/s{speed}{edge}.",
        b.draws, b.blocks, b.delay_s.lo, b.delay_s.hi, b.gain.lo, b.gain.hi
    ))
}
