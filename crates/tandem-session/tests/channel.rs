//! The output contract: every tick's messages, encoded as the recorder writes them, decode back
//! into the very `TickOutput` the stack produced (fields not on the wire included); and the
//! session loop's devices, sinks and end conditions.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_model::EnvironmentModel;
use tandem_session::{
    BoxError, Device, DeviceInput, EndConditions, EndReason, FnSink, RecordedInputs, run_session,
};
use tandem_session::{INPUT, Multiplicity, OutputChannel, TickDecoder};
use tandem_session::{OUTPUT_TOPICS, OutputDigest};
use tandem_session::{
    OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickInput, TickOutput,
};

/// Encodes every output message of `out` as (topic, JSON).
fn encode(out: &TickOutput) -> Vec<(&'static str, Vec<u8>)> {
    out.messages()
        .map(|m| {
            let mut b = Vec::new();
            m.write_json(&mut b).unwrap();
            assert_eq!(b, serde_json::to_vec(&m).unwrap());
            (m.topic(), b)
        })
        .collect()
}

/// Checks that every tick of a session decodes back to itself; returns (ticks, plans, rejected).
fn assert_lossless(
    model: &Arc<EnvironmentModel>,
    ticks: &[(TickInput, TickOutput)],
) -> (usize, usize, usize) {
    let mut dec = TickDecoder::new(Some(Arc::clone(model)));
    let mut back = TickOutput::default();
    let (mut plans, mut rejected) = (0, 0);
    for (input, out) in ticks {
        let msgs = encode(out);
        let json: serde_json::Value = serde_json::from_slice(&msgs[0].1).unwrap();
        assert_eq!(json["tick"], input.tick, "every message carries its tick");
        dec.decode(
            input.tick,
            Some(input),
            msgs.iter().map(|(t, b)| (*t, b.as_slice())),
            &mut back,
        )
        .unwrap();
        assert_eq!(
            &back, out,
            "tick {} does not decode back to itself",
            input.tick
        );
        plans += usize::from(out.topological_plan.is_some());
        rejected += usize::from(!out.accepted);
    }
    (ticks.len(), plans, rejected)
}

fn trace(
    model: &Arc<EnvironmentModel>,
    object: &str,
    sc: &str,
    seed: u64,
    s: f64,
) -> Vec<(TickInput, TickOutput)> {
    let (_, t) = run(model, object, script(sc), seed, s);
    t.inputs.into_iter().zip(t.outputs).collect()
}

#[test]
fn outputs_decode_back_losslessly_with_replans_steps_and_goal() {
    let m = model("env1");
    let t = trace(&m, "cube", "env1-fig11a-narrow-passage.toml", 42, 30.0);
    assert!(
        t.last().unwrap().1.goal_reached,
        "the trial reaches the goal"
    );
    assert!(t.iter().any(|(_, o)| o.step > 0), "the trial changes steps");
    let (_, plans, _) = assert_lossless(&m, &t);
    assert!(plans >= 2, "an intent re-plan: {plans} plans");
    let m = model("shapes");
    let t = trace(
        &m,
        "triangle",
        "shapes-fig15a-pentagonal-hole.toml",
        13,
        6.0,
    );
    assert_lossless(&m, &t);
}

/// Corrupts some inputs of the simulated operator.
struct Corrupting(SimulatedOperator, u64);

impl Device for Corrupting {
    fn kind(&self) -> &str {
        "corrupting"
    }

    fn next(&mut self, last: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        let DeviceInput::Pose(mut input) = self.0.next(last)? else {
            unreachable!()
        };
        self.1 += 1;
        match self.1 {
            1 | 300 => input.pose.position[0] = f64::NAN,
            400 => input.time -= 0.5,
            500 => input.pose.position = [100.0, 0.0, 0.0],
            _ => {}
        }
        Ok(DeviceInput::Pose(input))
    }
}

#[test]
fn rejected_inputs_decode_back_with_the_held_outputs() {
    let m = model("env1");
    let cfg = SessionConfig::default();
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg.clone(), 3).unwrap();
    let op = SimulatedOperator::new(
        &m,
        "cube",
        &OperatorScript::default(),
        3,
        cfg.rate_hz,
        cfg.planner.force_limit,
    )
    .unwrap();
    let mut device = Corrupting(op, 0);
    let mut ticks = Vec::new();
    let mut keep = FnSink(|i: &TickInput, o: &TickOutput| {
        ticks.push((*i, o.clone()));
        ControlFlow::Continue(())
    });
    let end = EndConditions {
        goal_linger_s: Some(0.0),
        max_duration_s: 2.0,
        interrupt: None,
    };
    let outcome = run_session(&mut stack, &mut device, &mut [&mut keep], &end).unwrap();
    assert_eq!(outcome.ended_by, EndReason::Duration);
    assert_eq!(outcome.counters.rejected, 4);
    let (_, _, rejected) = assert_lossless(&m, &ticks);
    assert_eq!(rejected, 4);
}

#[test]
fn channels_are_the_digest_topics_and_the_digest_is_over_the_messages() {
    assert_eq!(INPUT.topic, "/device/pose");
    assert_eq!(INPUT.schema_id(), "tandem.DevicePose.v1");
    for (i, (ch, topic)) in OutputChannel::ALL.iter().zip(OUTPUT_TOPICS).enumerate() {
        assert_eq!(ch.index(), i);
        assert_eq!(ch.topic(), topic);
        assert_eq!(OutputChannel::from_topic(topic), Some(*ch));
        assert!(ch.spec().schema_id().starts_with("tandem."));
        assert!(ch.spec().schema_id().ends_with(".v1"));
    }
    let m = model("env1");
    let (summary, t) = run(&m, "cube", OperatorScript::default(), 1, 1.0);
    let mut d = OutputDigest::new();
    for o in &t.outputs {
        let msgs = encode(o);
        let order: Vec<usize> = msgs
            .iter()
            .map(|(t, _)| OutputChannel::from_topic(t).unwrap().index())
            .collect();
        assert!(order.is_sorted(), "messages in channel order: {order:?}");
        for m in o.messages() {
            let mut wire = Vec::new();
            m.write_wire(&mut wire).unwrap();
            if m.channel().multiplicity() == Multiplicity::EveryTick {
                // Block words: the message's tick is its first word.
                assert_eq!(wire.len() % 8, 0);
                assert_eq!(wire[..8], o.tick.to_le_bytes());
            } else {
                assert_eq!(wire, serde_json::to_vec(&m).unwrap(), "a blob is its JSON");
            }
            d.add_wire(m.channel(), &wire);
        }
    }
    assert_eq!(d.hex(), summary.digest);
}

#[test]
fn the_loop_ends_on_interrupt_and_when_recorded_inputs_run_out() {
    let m = model("env1");
    let (_, t) = run(&m, "cube", OperatorScript::default(), 1, 0.5);
    let cfg = SessionConfig::default();
    let end = EndConditions {
        goal_linger_s: Some(0.0),
        max_duration_s: 100.0,
        interrupt: None,
    };
    // Recorded inputs replayed through the loop give the same outputs.
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg.clone(), 1).unwrap();
    let mut device = RecordedInputs::new("recorded", t.inputs.clone().into_iter());
    let mut outs = Vec::new();
    let mut keep = FnSink(|_: &TickInput, o: &TickOutput| {
        outs.push(o.clone());
        ControlFlow::Continue(())
    });
    let outcome = run_session(&mut stack, &mut device, &mut [&mut keep], &end).unwrap();
    assert_eq!(
        outcome.ended_by,
        EndReason::Device(tandem_session::DeviceEnd::InputsExhausted)
    );
    assert_eq!(outcome.ticks as usize, t.inputs.len());
    assert_eq!(outs, t.outputs);
    // A raised interrupt stops before the first tick.
    let stop = AtomicBool::new(true);
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg, 1).unwrap();
    let mut device = RecordedInputs::new("recorded", t.inputs.into_iter());
    let end = EndConditions {
        interrupt: Some(&stop),
        ..end
    };
    let outcome = run_session(&mut stack, &mut device, &mut [], &end).unwrap();
    assert_eq!(
        (outcome.ended_by, outcome.ticks),
        (EndReason::Interrupted, 0)
    );
}

#[test]
fn a_device_that_sends_only_bad_poses_ends_the_session_as_invalid() {
    let m = model("env1");
    let (_, t) = run(&m, "cube", OperatorScript::default(), 1, 0.1);
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", SessionConfig::default(), 1).unwrap();
    let first = t.inputs[0];
    // One good pose, then NaN poses for ever: session time stops, so only this ends it.
    let bad = (1u64..).map(move |k| {
        let mut i = first;
        i.tick = k;
        i.time += k as f64 * 1e-3;
        i.pose.position[1] = f64::NAN;
        i
    });
    let mut device = RecordedInputs::new("nan", std::iter::once(first).chain(bad));
    let end = EndConditions {
        goal_linger_s: Some(0.0),
        max_duration_s: 60.0,
        interrupt: None,
    };
    let outcome = run_session(&mut stack, &mut device, &mut [], &end).unwrap();
    assert_eq!(outcome.ended_by, EndReason::DeviceInvalid);
    assert_eq!(outcome.ticks, 1 + tandem_session::MAX_REJECTED_IN_A_ROW);
    assert_eq!(outcome.counters.accepted, 1);
}

#[test]
fn a_clock_that_jumps_ahead_and_goes_on_is_taken_after_a_few_inputs() {
    let m = model("env1");
    let (_, t) = run(&m, "cube", OperatorScript::default(), 1, 1.0);
    let cfg = SessionConfig::default();
    let jump = 2.0 * cfg.max_time_jump_s;
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg, 1).unwrap();
    let mut out = TickOutput::default();
    let mut accepted = Vec::new();
    for (k, input) in t.inputs.iter().enumerate() {
        let mut i = *input;
        if k >= 100 {
            i.time += jump;
        }
        stack.tick(&i, &mut out);
        accepted.push(out.accepted);
    }
    assert!(accepted[..100].iter().all(|a| *a));
    let resumed = tandem_session::TIME_RESYNC_INPUTS as usize;
    assert!(
        accepted[100..99 + resumed].iter().all(|a| !*a),
        "{:?}",
        &accepted[95..115]
    );
    assert!(
        accepted[99 + resumed..].iter().all(|a| *a),
        "{:?}",
        &accepted[95..115]
    );
    // A single stray jump (one bad timestamp) is refused and changes nothing after it.
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", SessionConfig::default(), 1).unwrap();
    let mut n_refused = 0;
    for (k, input) in t.inputs.iter().enumerate() {
        let mut i = *input;
        if k % 50 == 10 {
            i.time += jump;
        }
        stack.tick(&i, &mut out);
        n_refused += usize::from(!out.accepted);
    }
    assert_eq!(
        n_refused,
        (0..t.inputs.len()).filter(|k| k % 50 == 10).count()
    );
}
