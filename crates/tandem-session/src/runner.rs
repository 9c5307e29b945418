//! The session loop, once for every caller: a [`Device`] gives inputs, the [`SessionStack`]
//! ticks, every [`TickSink`] sees the tick, and the [`EndConditions`] say when it stops.
//!
//! The loop itself does no IO and reads no clock (the core's invariant): devices that talk to
//! hardware (the UDP bridge of `tandem-device`), pace at wall-clock time or write files (the
//! recorder of `tandem-recording`, the live viewer, the status line of `tandem-runner`) are
//! implementations of these traits in crates that may do IO. Here live the devices that need
//! none: the [`SimulatedOperator`] and [`RecordedInputs`].
//!
//! Each turn of the loop:
//! 1. stop if the interrupt flag is raised;
//! 2. ask the device for the next input ([`DeviceInput::Idle`]: nothing yet, ask again;
//!    [`DeviceInput::Ended`]: the device ended the session);
//! 3. tick the stack; give the output back to the device ([`Device::feedback`]: the UDP bridge
//!    sends the guidance);
//! 4. hand the tick to every sink in order (a sink may stop the session);
//! 5. stop once the goal was reached `goal_linger_s` ago, or at `max_duration_s`, or after
//!    [`MAX_REJECTED_IN_A_ROW`] inputs in a row the stack refused (session time does not
//!    advance on a refused input, so a device that sends only bad poses — a script gone
//!    non-finite — would otherwise never reach `max_duration_s`).

use crate::io::{TickInput, TickOutput};
use crate::operator::SimulatedOperator;
use crate::stack::{SessionCounters, SessionError, SessionStack};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

/// Inputs in a row the stack may refuse before the session ends with
/// [`EndReason::DeviceInvalid`] (10 s of a 1 kHz device).
pub const MAX_REJECTED_IN_A_ROW: u64 = 10_000;

/// The error a device or a sink reports (devices and sinks live in other crates).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What a device has for the loop.
#[derive(Clone, Debug, PartialEq)]
pub enum DeviceInput {
    /// The next input.
    Pose(TickInput),
    /// Nothing yet (a poll timed out, a packet was dropped): the loop asks again.
    Idle,
    /// The device ended the session, saying why.
    Ended(DeviceEnd),
    /// The participant ended the trial with the device's buttons (after the pose that
    /// carried the press, which is recorded).
    Participant(ParticipantEnd),
}

/// Why a device ended a session (its text, `device-silent` or `inputs-exhausted`, is
/// `tandem_recording::EndReason`'s).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceEnd {
    /// A live device sent nothing for too long.
    Silent,
    /// Recorded inputs ran out ([`RecordedInputs`]).
    InputsExhausted,
}

/// How a participant ends a trial from the device (`docs/device-protocol.md`, buttons).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParticipantEnd {
    /// The participant says the task is done.
    Done,
    /// The participant gives up.
    GaveUp,
}

/// A source of session inputs: the simulated operator, a UDP device, recorded inputs, or the
/// closed-loop participant model of a later issue.
pub trait Device {
    /// The device kind written to the recording (`sim`, `udp`, …).
    fn kind(&self) -> &str;

    /// The next input; `last` is the output of the previous tick (`None` before the first).
    fn next(&mut self, last: Option<&TickOutput>) -> Result<DeviceInput, BoxError>;

    /// Receives the output the stack made of `input` (a physical device is sent its guidance).
    fn feedback(&mut self, input: &TickInput, out: &TickOutput) -> Result<(), BoxError> {
        let _ = (input, out);
        Ok(())
    }

    /// Counters to store with the session (a bridge's packet counts), if the device keeps any.
    fn counters(&self) -> Option<BTreeMap<String, u64>> {
        None
    }

    /// Told once how the session ended, after its last tick (a device that speaks trial
    /// control tells the VR app). `last` is the last tick's output.
    fn session_ended(&mut self, ended_by: &EndReason, last: &TickOutput, ticks: u64) {
        let _ = (ended_by, last, ticks);
    }
}

/// Where every tick goes: the recorder, the live viewer, the status line, a metrics builder…
pub trait TickSink {
    /// Takes one tick; `Break` ends the session (after the other sinks saw the tick).
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        counters: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError>;
}

/// A closure as a sink.
pub struct FnSink<F>(pub F);

impl<F: FnMut(&TickInput, &TickOutput) -> ControlFlow<()>> TickSink for FnSink<F> {
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        Ok((self.0)(input, out))
    }
}

impl TickSink for crate::trial::SummaryBuilder {
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        self.add(input, out);
        Ok(ControlFlow::Continue(()))
    }
}

/// When a session ends (besides the device ending it or a sink stopping it).
#[derive(Clone, Copy, Debug, Default)]
pub struct EndConditions<'a> {
    /// Stop this long (session time, s) after the goal was reached; `None`: never on the goal.
    pub goal_linger_s: Option<f64>,
    /// Stop once session time reaches this, s.
    pub max_duration_s: f64,
    /// Raised (e.g. by Ctrl-C) to stop before the next tick.
    pub interrupt: Option<&'a AtomicBool>,
}

/// Why a session ended. Its recorded text (`goal`, `device-silent`, …) is that of
/// `tandem_recording::EndReason`, which converts from it variant by variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// The goal was reached (and the linger time passed).
    Goal,
    /// The maximum duration was reached.
    Duration,
    /// The interrupt flag was raised.
    Interrupted,
    /// A sink stopped the session.
    Sink,
    /// The device ended it, saying why.
    Device(DeviceEnd),
    /// The participant ended it with the device's buttons.
    Participant(ParticipantEnd),
    /// The stack refused [`MAX_REJECTED_IN_A_ROW`] inputs in a row.
    DeviceInvalid,
}

/// How a session went.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// Why it ended.
    pub ended_by: EndReason,
    /// Ticks run.
    pub ticks: u64,
    /// The last tick's output (session time, goal, …); default when no tick ran.
    pub last: TickOutput,
    /// The stack's counters at the end.
    pub counters: SessionCounters,
}

/// Runs a session on `stack` until an end condition holds. Device and sink errors end it
/// with [`SessionError::Device`] / [`SessionError::Sink`].
pub fn run_session<'s>(
    stack: &mut SessionStack,
    device: &mut dyn Device,
    sinks: &mut [&mut (dyn TickSink + 's)],
    end: &EndConditions<'_>,
) -> Result<RunOutcome, SessionError> {
    let mut out = TickOutput::default();
    let mut ticks = 0u64;
    let mut goal_at: Option<f64> = None;
    let mut refused = 0u64;
    let ended_by = loop {
        if end.interrupt.is_some_and(|s| s.load(Ordering::SeqCst)) {
            break EndReason::Interrupted;
        }
        let last = (ticks > 0).then_some(&out);
        let input = match device.next(last).map_err(SessionError::Device)? {
            DeviceInput::Pose(input) => input,
            DeviceInput::Idle => continue,
            DeviceInput::Ended(why) => break EndReason::Device(why),
            DeviceInput::Participant(p) => break EndReason::Participant(p),
        };
        stack.tick(&input, &mut out);
        ticks += 1;
        device
            .feedback(&input, &out)
            .map_err(SessionError::Device)?;
        if let Some(why) = after_tick(stack, sinks, end, &input, &out, &mut goal_at)? {
            break why;
        }
        refused = if out.accepted { 0 } else { refused + 1 };
        if refused >= MAX_REJECTED_IN_A_ROW {
            break EndReason::DeviceInvalid;
        }
    };
    device.session_ended(&ended_by, &out, ticks);
    Ok(RunOutcome {
        ended_by,
        ticks,
        last: out,
        counters: stack.counters(),
    })
}

/// Hands a tick to the sinks, then checks the end conditions.
fn after_tick(
    stack: &SessionStack,
    sinks: &mut [&mut (dyn TickSink + '_)],
    end: &EndConditions<'_>,
    input: &TickInput,
    out: &TickOutput,
    goal_at: &mut Option<f64>,
) -> Result<Option<EndReason>, SessionError> {
    let counters = stack.counters();
    let mut stop = false;
    for s in sinks.iter_mut() {
        stop |= s
            .on_tick(input, out, &counters)
            .map_err(SessionError::Sink)?
            .is_break();
    }
    if stop {
        return Ok(Some(EndReason::Sink));
    }
    if out.goal_reached && goal_at.is_none() {
        *goal_at = Some(out.time);
    }
    let lingered = match (end.goal_linger_s, *goal_at) {
        (Some(linger), Some(at)) => out.time - at >= linger,
        _ => false,
    };
    Ok(if lingered {
        Some(EndReason::Goal)
    } else if out.time >= end.max_duration_s {
        Some(EndReason::Duration)
    } else {
        None
    })
}

impl Device for SimulatedOperator {
    fn kind(&self) -> &str {
        "sim"
    }

    fn next(&mut self, last: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        Ok(DeviceInput::Pose(match last {
            None => self.first_input(),
            Some(out) => self.next_input(out),
        }))
    }
}

/// Inputs given in advance (e.g. read from a recording): the session ends with
/// `inputs-exhausted` after the last one.
pub struct RecordedInputs<I> {
    kind: String,
    inputs: I,
}

impl<I: Iterator<Item = TickInput>> RecordedInputs<I> {
    /// A device of kind `kind` feeding `inputs` in order.
    pub fn new(kind: impl Into<String>, inputs: I) -> Self {
        RecordedInputs {
            kind: kind.into(),
            inputs,
        }
    }
}

impl<I: Iterator<Item = TickInput>> Device for RecordedInputs<I> {
    fn kind(&self) -> &str {
        &self.kind
    }

    fn next(&mut self, _: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        Ok(match self.inputs.next() {
            Some(input) => DeviceInput::Pose(input),
            None => DeviceInput::Ended(DeviceEnd::InputsExhausted),
        })
    }
}
