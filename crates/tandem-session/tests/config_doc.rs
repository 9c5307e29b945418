//! `docs/config.md` checked against the configuration and script types, so that the page
//! cannot drift from the code.
//!
//! Each key table of the page follows a `<!-- keys: ID -->` marker; its first column is a
//! dotted key path. Against the types:
//!
//! * the session keys listed are exactly the leaves of `SessionConfig::default()` serialised
//!   to TOML, and the script keys exactly those of `OperatorParams::default()` and of a
//!   fully set `IntentSpec` (a struct literal: a new field does not compile here until
//!   it is added);
//! * each documented type (number, integer, boolean, string, array) is the serialised one,
//!   and each default written as a TOML literal equals the serialised default;
//! * a number key whose range starts with an interval is refused just outside it (and NaN,
//!   infinity); when the range is the interval alone, a value at each closed bound (just
//!   inside an open one) is accepted;
//! * the choices listed for a string key are those serde accepts;
//! * the two worked examples parse, and to the values they claim.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::{BTreeMap, BTreeSet};
use tandem_session::{ConfigOverride, SessionConfig};
use tandem_session::{IntentSpec, OperatorParams, OperatorScript};

/// The page, read from the workspace.
fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
    std::fs::read_to_string(path).unwrap()
}

/// One row of a key table.
#[derive(Clone, Debug)]
struct Row {
    key: String,
    ty: String,
    range: String,
    default: String,
}

/// The key tables of the page: table id → rows, in page order.
fn key_tables(doc: &str) -> BTreeMap<String, Vec<Row>> {
    let mut tables: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_table = false;
    for line in doc.lines() {
        if let Some(id) = line
            .strip_prefix("<!-- keys: ")
            .and_then(|l| l.strip_suffix(" -->"))
        {
            assert!(!tables.contains_key(id), "table {id} appears twice");
            tables.insert(id.to_string(), Vec::new());
            current = Some(id.to_string());
            in_table = false;
            continue;
        }
        let Some(id) = current.clone() else { continue };
        if !line.starts_with('|') {
            if in_table {
                current = None;
            }
            continue;
        }
        let cells = split_row(line);
        let header = !in_table;
        in_table = true;
        if header || cells[0].starts_with("---") {
            continue;
        }
        assert_eq!(
            cells.len(),
            6,
            "table {id}: row of {} cells: {line}",
            cells.len()
        );
        tables.get_mut(&id).unwrap().push(Row {
            key: cells[0].trim_matches('`').to_string(),
            ty: cells[1].clone(),
            range: cells[3].clone(),
            default: cells[4].clone(),
        });
    }
    tables
}

/// The cells of a table row; a `|` inside backticks (`|Δp|`) is part of its cell.
fn split_row(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut code = false;
    for c in line.trim().trim_matches('|').chars() {
        match c {
            '`' => code = !code,
            '|' if !code => {
                cells.push(String::new());
                continue;
            }
            _ => {}
        }
        cells.last_mut().unwrap().push(c);
    }
    cells.iter().map(|c| c.trim().to_string()).collect()
}

/// The rows of the tables whose id is in `ids`, by key.
fn rows(tables: &BTreeMap<String, Vec<Row>>, ids: &[&str]) -> BTreeMap<String, Row> {
    let mut out = BTreeMap::new();
    for id in ids {
        for r in tables.get(*id).unwrap_or_else(|| panic!("no table {id}")) {
            assert!(
                out.insert(r.key.clone(), r.clone()).is_none(),
                "{} twice",
                r.key
            );
        }
    }
    out
}

/// The session tables of the page.
const SESSION_TABLES: [&str; 7] = [
    "session",
    "planner",
    "rrt",
    "gains",
    "authority",
    "intent",
    "trajectory",
];

/// The script tables of the page.
const SCRIPT_TABLES: [&str; 2] = ["operator", "script_intent"];

/// Every non-table value of `v`, by dotted path.
fn leaves(v: &toml::Value, prefix: &str, out: &mut BTreeMap<String, toml::Value>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(v, &path, out);
            }
        }
        v => {
            out.insert(prefix.to_string(), v.clone());
        }
    }
}

/// The session configuration's defaults, by dotted key.
fn session_defaults() -> BTreeMap<String, toml::Value> {
    let mut out = BTreeMap::new();
    leaves(
        &toml::Value::try_from(SessionConfig::default()).unwrap(),
        "",
        &mut out,
    );
    out
}

/// An intent with every field set.
fn full_intent() -> IntentSpec {
    IntentSpec {
        from_time: Some(1.0),
        in_step: Some(2),
        until_time: Some(3.0),
        head_for_border: Some("B1-2".into()),
        head_for_place: Some("P2".into()),
        ignore_guidance: false,
    }
}

/// The script's keys (`operator.*`, `intent[].*`) with their defaults (`None`: no default).
fn script_keys() -> BTreeMap<String, Option<toml::Value>> {
    let mut op = BTreeMap::new();
    leaves(
        &toml::Value::try_from(OperatorParams::default()).unwrap(),
        "operator",
        &mut op,
    );
    let mut out: BTreeMap<String, Option<toml::Value>> =
        op.into_iter().map(|(k, v)| (k, Some(v))).collect();
    let mut it = BTreeMap::new();
    leaves(
        &toml::Value::try_from(full_intent()).unwrap(),
        "intent[]",
        &mut it,
    );
    for (k, v) in it {
        let default = matches!(v, toml::Value::Boolean(_)).then_some(toml::Value::Boolean(false));
        out.insert(k, default);
    }
    out
}

/// The TOML value of a default cell written as one backticked literal, if it is one.
fn literal(cell: &str) -> Option<toml::Value> {
    let inner = cell.strip_prefix('`')?.strip_suffix('`')?;
    let t: toml::Table = toml::from_str(&format!("v = {inner}"))
        .unwrap_or_else(|e| panic!("default `{inner}` is not a TOML value: {e}"));
    t.get("v").cloned()
}

/// The page's word for the type of `v`.
fn type_word(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(_) => "number".into(),
        toml::Value::Integer(_) => "integer".into(),
        toml::Value::Boolean(_) => "boolean".into(),
        toml::Value::String(_) => "string".into(),
        toml::Value::Array(a) => format!("array of {} numbers", a.len()),
        v => format!("{v:?}"),
    }
}

/// Equal TOML values, numbers compared as numbers (`1` = `1.0`).
fn same(a: &toml::Value, b: &toml::Value) -> bool {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match (a, b) {
        (toml::Value::Array(x), toml::Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b))
        }
        _ => match (num(a), num(b)) {
            (Some(x), Some(y)) => x == y,
            _ => a == b,
        },
    }
}

#[test]
fn the_session_tables_list_exactly_the_configuration_keys() {
    let tables = key_tables(&doc());
    let documented: BTreeSet<String> = rows(&tables, &SESSION_TABLES).into_keys().collect();
    let code: BTreeSet<String> = session_defaults().into_keys().collect();
    assert_eq!(
        documented.difference(&code).collect::<Vec<_>>(),
        Vec::<&String>::new(),
        "docs/config.md lists keys the configuration does not have"
    );
    assert_eq!(
        code.difference(&documented).collect::<Vec<_>>(),
        Vec::<&String>::new(),
        "configuration keys missing from docs/config.md"
    );
    let ids: BTreeSet<&str> = tables.keys().map(String::as_str).collect();
    let known: BTreeSet<&str> = SESSION_TABLES
        .iter()
        .chain(&SCRIPT_TABLES)
        .copied()
        .collect();
    assert_eq!(ids, known, "key tables of the page");
}

#[test]
fn the_script_tables_list_exactly_the_script_keys() {
    let tables = key_tables(&doc());
    let documented: BTreeSet<String> = rows(&tables, &SCRIPT_TABLES).into_keys().collect();
    let code: BTreeSet<String> = script_keys().into_keys().collect();
    assert_eq!(
        documented, code,
        "docs/config.md script keys vs the script types"
    );
}

#[test]
fn documented_types_and_defaults_are_the_code_s() {
    let tables = key_tables(&doc());
    let mut defaults: BTreeMap<String, Option<toml::Value>> = session_defaults()
        .into_iter()
        .map(|(k, v)| (k, Some(v)))
        .collect();
    defaults.extend(script_keys());
    let all: Vec<&str> = SESSION_TABLES
        .iter()
        .chain(&SCRIPT_TABLES)
        .copied()
        .collect();
    for (key, row) in rows(&tables, &all) {
        let code = &defaults[&key];
        match (literal(&row.default), code) {
            (Some(doc), Some(code)) => {
                assert!(
                    same(&doc, code),
                    "`{key}`: the page says {doc}, the code {code}"
                );
                assert_eq!(row.ty, type_word(code), "`{key}`: documented type");
            }
            (None, None) => assert_eq!(row.default, "none", "`{key}` has no default"),
            (doc, code) => panic!("`{key}`: the page's default {doc:?}, the code's {code:?}"),
        }
    }
}

/// A number interval `(a, b]` written at the start of a range cell; `pure` when it is the
/// whole cell.
#[derive(Clone, Copy, Debug)]
struct Interval {
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
    pure: bool,
}

impl Interval {
    /// The interval a range cell starts with (`∞` as the upper bound), if any.
    fn parse(cell: &str) -> Option<Interval> {
        let lo_closed = match cell.chars().next()? {
            '[' => true,
            '(' => false,
            _ => return None,
        };
        let end = cell.find([']', ')'])?;
        let (a, b) = cell[1..end].split_once(',')?;
        let hi = match b.trim() {
            "∞" => f64::INFINITY,
            b => b.parse().ok()?,
        };
        Some(Interval {
            lo: a.trim().parse().ok()?,
            lo_closed,
            hi,
            hi_closed: cell[end..].starts_with(']'),
            pure: cell.len() == end + 1,
        })
    }

    /// The step from a bound to a value just past it.
    fn step(v: f64, integer: bool) -> f64 {
        if integer {
            1.0
        } else {
            v.abs().max(1.0) * 1e-6
        }
    }

    /// Values just outside the interval.
    fn outside(&self, integer: bool) -> Vec<f64> {
        let s = |v| Self::step(v, integer);
        let mut out = vec![if self.lo_closed {
            self.lo - s(self.lo)
        } else {
            self.lo
        }];
        if self.hi.is_finite() {
            out.push(if self.hi_closed {
                self.hi + s(self.hi)
            } else {
                self.hi
            });
        }
        if !integer {
            out.extend([f64::INFINITY, f64::NAN]);
        }
        out
    }

    /// Values at the closed bounds, just inside the open ones (finite ones only).
    fn inside(&self, integer: bool) -> Vec<f64> {
        let s = |v| Self::step(v, integer);
        let mut out = vec![if self.lo_closed {
            self.lo
        } else {
            self.lo + s(self.lo)
        }];
        if self.hi.is_finite() {
            out.push(if self.hi_closed {
                self.hi
            } else {
                self.hi - s(self.hi)
            });
        }
        out
    }
}

/// `v` as a TOML value of a key of type `ty`.
fn toml_number(v: f64, ty: &str) -> String {
    match (ty, v) {
        ("integer", v) => format!("{}", v as i64),
        (_, v) if v.is_nan() => "nan".into(),
        (_, v) if v.is_infinite() => "inf".into(),
        (_, v) => format!("{v:?}"),
    }
}

/// `key = value` as a TOML document (`a.b.c = v` → `[a.b]\nc = v`).
fn document(key: &str, value: &str) -> String {
    match key.rsplit_once('.') {
        Some((table, leaf)) => format!("[{table}]\n{leaf} = {value}\n"),
        None => format!("{key} = {value}\n"),
    }
}

/// True if the session configuration accepts `key = value` over the defaults.
fn session_accepts(key: &str, value: &str) -> bool {
    ConfigOverride::new("probe.toml", document(key, value))
        .apply(&SessionConfig::default())
        .is_ok()
}

/// True if a script accepts `key = value` (an `intent[]` key in an otherwise valid intent).
fn script_accepts(key: &str, value: &str) -> bool {
    let text = match key.strip_prefix("intent[].") {
        Some(k) => {
            let mut fields =
                BTreeMap::from([("from_time", "1.0"), ("head_for_border", "\"B1-2\"")]);
            fields.insert(k, value);
            let body: String = fields.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
            format!("[[intent]]\n{body}")
        }
        None => document(key, value),
    };
    OperatorScript::parse("probe.toml", &text).is_ok()
}

#[test]
fn documented_intervals_are_the_ones_enforced() {
    let tables = key_tables(&doc());
    let mut probes = 0;
    for (ids, accepts) in [
        (
            &SESSION_TABLES[..],
            session_accepts as fn(&str, &str) -> bool,
        ),
        (&SCRIPT_TABLES[..], script_accepts),
    ] {
        for (key, row) in rows(&tables, ids) {
            let Some(range) = Interval::parse(&row.range) else {
                continue;
            };
            let integer = row.ty == "integer";
            assert!(
                integer || row.ty == "number",
                "`{key}`: an interval for a {}",
                row.ty
            );
            for v in range.outside(integer) {
                let v = toml_number(v, &row.ty);
                assert!(
                    !accepts(&key, &v),
                    "`{key} = {v}` is accepted, outside {}",
                    row.range
                );
                probes += 1;
            }
            if range.pure {
                for v in range.inside(integer) {
                    let v = toml_number(v, &row.ty);
                    assert!(
                        accepts(&key, &v),
                        "`{key} = {v}` is refused, inside {}",
                        row.range
                    );
                    probes += 1;
                }
            }
        }
    }
    assert!(probes > 150, "only {probes} probes");
}

#[test]
fn the_choices_of_string_keys_are_the_ones_serde_accepts() {
    let tables = key_tables(&doc());
    let mut checked = 0;
    for (key, row) in rows(&tables, &SESSION_TABLES) {
        if row.ty != "string" {
            continue;
        }
        let e = ConfigOverride::new("probe.toml", document(&key, "\"zzz\""))
            .apply(&SessionConfig::default())
            .unwrap_err()
            .to_string();
        let words = |s: &str| -> BTreeSet<String> {
            s.split('`')
                .skip(1)
                .step_by(2)
                .map(str::to_string)
                .collect()
        };
        let expected = e.split_once("expected").unwrap_or_default().1;
        let accepted = words(expected.split(" in `").next().unwrap_or_default());
        assert_eq!(words(&row.range), accepted, "`{key}`: {e}");
        for choice in accepted {
            assert!(
                session_accepts(&key, &format!("\"{choice}\"")),
                "`{key} = {choice}`"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 2, "formula and rrt_only_orientation");
}

/// The `n`-th TOML block (0-based) after the heading `heading`.
fn toml_block(doc: &str, heading: &str, n: usize) -> String {
    let rest = doc.split_once(heading).unwrap().1;
    let block = rest.split("```toml\n").nth(n + 1).unwrap();
    block.split_once("```").unwrap().0.to_string()
}

#[test]
fn the_worked_variant_parses_to_what_it_says() {
    let text = toml_block(&doc(), "## Session configuration", 0);
    let cfg = ConfigOverride::new("gentle.toml", text)
        .apply(&SessionConfig::default())
        .unwrap();
    let d = SessionConfig::default();
    assert_eq!(cfg.planner.force_limit, 5.0);
    assert!(cfg.planner.fit_aware);
    assert_eq!(cfg.planner.gains.k_p, 20.0);
    assert_eq!(
        cfg.planner.gains.k_r, d.planner.gains.k_r,
        "the rest keeps its default"
    );
    assert!(cfg.planner.rrt.connect);
    assert_eq!(cfg.planner.rrt.step_size, 0.1);
    assert_eq!(
        cfg.planner.cost_model.formula,
        tandem_model::CostFormula::DistanceWeighted
    );
    assert_eq!(cfg.authority.alpha_min, 0.1);
    assert_eq!(cfg.authority.enter_exploring, 0.2);
    assert_eq!(cfg.intent.threshold, 0.6);
    assert_eq!(cfg.intent.dwell_s, 0.5);
    assert_eq!(cfg.rate_hz, d.rate_hz);
}

#[test]
fn the_worked_script_parses_to_what_it_says() {
    let text = toml_block(&doc(), "## Operator scripts", 0);
    let s = OperatorScript::parse("fig11a.toml", &text).unwrap();
    assert_eq!(s.operator.compliance, 0.9);
    assert_eq!(s.operator.reaction_delay, 0.08);
    assert_eq!(s.operator.seed, 7);
    assert_eq!(s.operator.turn_gain, OperatorParams::default().turn_gain);
    assert_eq!(s.intent.len(), 2);
    assert_eq!(s.intent[0].head_for_place.as_deref(), Some("P6"));
    assert!(s.intent[0].ignore_guidance);
    assert_eq!(s.intent[1].in_step, Some(3));
    assert_eq!(s.intent[1].head_for_border.as_deref(), Some("B3-8"));
}

#[test]
fn integers_are_accepted_for_number_keys() {
    assert!(session_accepts("rate_hz", "500"));
    assert!(session_accepts("planner.gains.k_p", "20"));
    assert!(script_accepts("operator.compliance", "1"));
}
