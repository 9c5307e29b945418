//! Operator scripts that would make a hand go non-finite (and so a session that never
//! advances: issue 15) are refused at the line and column of the value at fault; every
//! shipped script still parses.
#![allow(clippy::unwrap_used, missing_docs)]

use tandem_session::OperatorScript;

/// The error of `text`, as `line:column: message`.
fn refused(text: &str) -> String {
    let e = OperatorScript::parse("s.toml", text).unwrap_err();
    assert_eq!(e.file, "s.toml");
    format!("{}:{}: {}", e.line, e.column, e.message)
}

#[test]
fn out_of_range_and_non_finite_hand_parameters_are_refused_at_the_value() {
    let cases = [
        (
            "[operator]\nspeed = 1e308\n",
            "2:9: operator.speed must be in [0, 10] m/s",
        ),
        (
            "[operator]\nnoise = 0.1\nturn_gain = nan\n",
            "3:13: operator.turn_gain must be in",
        ),
        (
            "[operator]\ncompliance = -0.5\n",
            "2:14: operator.compliance must be in [0, 1]",
        ),
        (
            "[operator]\nspeed = 0.0\n",
            "2:9: operator.speed must be positive",
        ),
        (
            "[operator]\nreaction_delay = inf\n",
            "2:18: operator.reaction_delay must be in",
        ),
        (
            "[[intent]]\nfrom_time = 1.0\nuntil_time = -2.0\nhead_for_place = \"P1\"\n",
            "3:14: intent 1: until_time must be in [0, 86400] s, got -2",
        ),
        (
            "[[intent]]\nfrom_time = 5.0\nuntil_time = 2.0\nhead_for_place = \"P1\"\n",
            "3:14: intent 1: until_time 2 is before from_time 5",
        ),
        (
            "[[intent]]\nin_step = 1\nhead_for_place = \"P1\"\n\n[[intent]]\nhead_for_place = \"P2\"\n",
            "6:18: intent 2: needs `from_time` or `in_step`",
        ),
        (
            "[[intent]]\nin_step = 0\nhead_for_place = \"P1\"\n",
            "2:11: intent 1: in_step is 1-based",
        ),
    ];
    for (text, want) in cases {
        let got = refused(text);
        assert!(
            got.starts_with(want),
            "script {text:?}\n got: {got}\nwant: {want}"
        );
    }
}

#[test]
fn every_shipped_script_is_within_the_limits() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scripts");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            OperatorScript::parse(&path.display().to_string(), &text)
                .unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n > 0);
}
