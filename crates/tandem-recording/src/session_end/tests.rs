use super::*;

/// A map from `(key, value)` pairs.
fn map(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// What a live run on a UDP device wrote (this version and the ones before the types).
fn live_udp() -> BTreeMap<String, String> {
    map(&[
        ("accepted", "1200"),
        ("bridge.accepted", "1200"),
        ("bridge.clock_offset_ns", "40000000000"),
        ("bridge.duplicate", "1"),
        ("bridge.end_sent", "3"),
        ("bridge.foreign_peer", "0"),
        ("bridge.hellos", "1"),
        ("bridge.lost", "2"),
        ("bridge.malformed", "4"),
        ("bridge.out_of_order", "0"),
        ("bridge.oversized", "0"),
        ("bridge.resynced", "0"),
        ("bridge.sent", "1200"),
        ("bridge.seq_gaps", "1"),
        ("bridge.stale_time", "0"),
        ("bridge.trial_sent", "1"),
        ("ended_by", "participant-done"),
        ("goal_reached", "false"),
        ("plans", "3"),
        ("rejected", "5"),
        ("ticks", "1205"),
    ])
}

#[test]
fn every_known_reason_reads_back_as_itself() {
    for r in EndReason::KNOWN {
        assert_eq!(EndReason::parse(r.as_str()), r);
    }
    let texts: std::collections::BTreeSet<&str> =
        EndReason::KNOWN.iter().map(EndReason::as_str).collect();
    assert_eq!(
        texts.len(),
        EndReason::KNOWN.len(),
        "two reasons share a text"
    );
}

#[test]
fn the_session_reasons_convert_without_text() {
    use tandem_session::EndReason as S;
    let cases = [
        (S::Goal, "goal"),
        (S::Duration, "duration"),
        (S::Interrupted, "interrupted"),
        (S::Sink, "sink"),
        (S::Device(DeviceEnd::Silent), "device-silent"),
        (S::Device(DeviceEnd::InputsExhausted), "inputs-exhausted"),
        (S::Participant(ParticipantEnd::Done), "participant-done"),
        (
            S::Participant(ParticipantEnd::GaveUp),
            "participant-gave-up",
        ),
        (S::DeviceInvalid, "device-invalid"),
    ];
    for (s, text) in cases {
        let r = EndReason::from(s);
        assert_eq!(r.as_str(), text);
        assert!(!matches!(r, EndReason::Other(_)));
    }
}

#[test]
fn an_unknown_reason_is_kept_as_other() {
    let r = EndReason::parse("device-on-fire");
    assert_eq!(r, EndReason::Other("device-on-fire".into()));
    assert_eq!(r.as_str(), "device-on-fire");
    assert!(!r.is_device_failure());
}

#[test]
fn device_failures_are_silent_and_invalid_only() {
    let failed: Vec<EndReason> = EndReason::KNOWN
        .into_iter()
        .filter(EndReason::is_device_failure)
        .collect();
    assert_eq!(failed, [EndReason::DeviceSilent, EndReason::DeviceInvalid]);
}

#[test]
fn a_reason_serializes_as_its_text() {
    let json = serde_json::to_string(&EndReason::ParticipantGaveUp).unwrap();
    assert_eq!(json, "\"participant-gave-up\"");
    let back: EndReason = serde_json::from_str("\"later-reason\"").unwrap();
    assert_eq!(back, EndReason::Other("later-reason".into()));
}

#[test]
fn a_live_record_round_trips_byte_for_byte() {
    let m = live_udp();
    let end = SessionEnd::from_metadata(&m).unwrap();
    assert_eq!(end.ended_by, Some(EndReason::ParticipantDone));
    assert_eq!(
        (end.ticks, end.accepted, end.rejected, end.plans),
        (Some(1205), Some(1200), Some(5), Some(3))
    );
    assert_eq!(end.goal_reached, Some(false));
    let b = end.bridge.as_ref().unwrap();
    assert_eq!(
        (b.accepted, b.malformed, b.lost),
        (Some(1200), Some(4), Some(2))
    );
    assert_eq!(b.clock_anchor_unix_ns, None);
    assert_eq!(b.other["hellos"], 1);
    assert!(end.other.is_empty());
    assert_eq!(end.to_metadata(), m);
}

#[test]
fn replay_and_counterfactual_records_round_trip() {
    let replay = map(&[("replay_of", "a.mcap"), ("ticks", "7")]);
    let end = SessionEnd::from_metadata(&replay).unwrap();
    assert_eq!(end.replay_of.as_deref(), Some("a.mcap"));
    assert_eq!((end.ended_by.as_ref(), end.bridge.as_ref()), (None, None));
    assert_eq!(end.to_metadata(), replay);
    let cf = map(&[
        ("counterfactual_of", "b.mcap"),
        ("ended_by", "goal"),
        ("ticks", "9"),
    ]);
    let end = SessionEnd::from_metadata(&cf).unwrap();
    assert_eq!(end.counterfactual_of.as_deref(), Some("b.mcap"));
    assert_eq!(end.to_metadata(), cf);
}

#[test]
fn a_typed_record_round_trips() {
    let end = SessionEnd {
        ended_by: Some(EndReason::DeviceSilent),
        ticks: Some(3),
        accepted: Some(2),
        rejected: Some(1),
        plans: Some(0),
        goal_reached: Some(true),
        bridge: Some(BridgeCounters::from_device(&BTreeMap::from([
            ("accepted".to_string(), 2),
            ("web_send_dropped".to_string(), 5),
        ]))),
        replay_of: None,
        counterfactual_of: None,
        other: BTreeMap::new(),
    };
    assert_eq!(SessionEnd::from_metadata(&end.to_metadata()).unwrap(), end);
    assert!(SessionEnd::default().to_metadata().is_empty());
}

#[test]
fn keys_and_reasons_of_other_versions_are_kept() {
    let m = map(&[
        ("bridge.later_counter", "8"),
        ("ended_by", "battery-flat"),
        ("operator_note", "tired"),
    ]);
    let end = SessionEnd::from_metadata(&m).unwrap();
    assert_eq!(end.ended_by, Some(EndReason::Other("battery-flat".into())));
    assert_eq!(end.other["operator_note"], "tired");
    assert_eq!(end.bridge.as_ref().unwrap().other["later_counter"], 8);
    assert_eq!(end.to_metadata(), m);
}

#[test]
fn an_old_bridge_without_the_newer_counters_reads() {
    let m = map(&[("bridge.accepted", "10"), ("bridge.malformed", "1")]);
    let b = SessionEnd::from_metadata(&m).unwrap().bridge.unwrap();
    assert_eq!((b.lost, b.resynced, b.seq_gaps), (None, None, None));
    assert_eq!(b.dropped_by_cause()["malformed"], 1);
    assert_eq!(b.dropped_by_cause()["duplicate"], 0);
}

#[test]
fn a_damaged_value_names_its_key() {
    let cases = [
        ("ticks", "12x", "an unsigned integer"),
        ("accepted", "-1", "an unsigned integer"),
        ("goal_reached", "yes", "true or false"),
        ("bridge.lost", "many", "an unsigned integer"),
    ];
    for (key, value, expected) in cases {
        let e = SessionEnd::from_metadata(&map(&[(key, value)])).unwrap_err();
        let want = SessionEndError::Value {
            key: key.to_string(),
            value: value.to_string(),
            expected,
        };
        assert_eq!(e, want);
    }
}

#[test]
fn an_empty_reason_is_an_error() {
    let e = SessionEnd::from_metadata(&map(&[("ended_by", "")])).unwrap_err();
    assert_eq!(e, SessionEndError::EmptyReason);
}

#[test]
fn bridge_counters_serialize_as_the_device_map() {
    let device: BTreeMap<String, u64> = [("accepted", 10), ("hellos", 1), ("lost", 0)]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let typed = BridgeCounters::from_device(&device);
    assert_eq!(typed.accepted, Some(10));
    assert_eq!(typed.other, BTreeMap::from([("hellos".to_string(), 1)]));
    assert_eq!(
        serde_json::to_string(&typed).unwrap(),
        serde_json::to_string(&device).unwrap()
    );
    assert_eq!(typed.all(), device);
}
