//! Configuration overrides: a TOML file of the [`SessionConfig`]'s shape (any subset of its
//! fields) applied on top of a configuration (the default, or the one a recording was made
//! with). Every error names the override file and the line and column of the offending key
//! or value, not the recording or the table the value sits in.
//!
//! How a value is located: shape errors (unknown key, wrong type, an array of tables
//! `[[planner]]` where a table `[planner]` is meant) come with the span of the parser; a
//! value the shape accepts but the validation refuses (a negative gain) is found by
//! applying each overridden value alone: the one that alone brings the same refusal (the same
//! error for the same key and value, compared as errors, not as text) is the
//! culprit. A refusal that needs several values together names the file only.

use crate::config::{ConfigError, SessionConfig, merge};
use std::ops::Range;
use tandem_model::Location;
use toml::de::{DeTable, DeValue};

/// An override as read: the name it is reported under (its path) and its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigOverride {
    /// The file (or `study.toml, condition 'x'`) named in errors.
    pub file: String,
    /// The TOML text.
    pub text: String,
}

/// One overridden value: its key path and where it is written.
struct Leaf<'a> {
    path: Vec<&'a str>,
    value: &'a DeValue<'a>,
    span: Range<usize>,
}

impl ConfigOverride {
    /// An override named `file` with TOML `text`.
    pub fn new(file: impl Into<String>, text: impl Into<String>) -> Self {
        ConfigOverride {
            file: file.into(),
            text: text.into(),
        }
    }

    fn at(&self, span: Option<Range<usize>>, error: ConfigError) -> ConfigError {
        let location = match span {
            Some(s) => Location::from_offset(&self.file, &self.text, s.start),
            None => Location {
                file: self.file.clone(),
                line: 0,
                column: 0,
            },
        };
        ConfigError::At {
            location: location_text(&location),
            error: Box::new(error),
        }
    }

    fn toml_error(&self, e: toml::de::Error) -> ConfigError {
        let span = e.span();
        self.at(span, ConfigError::Shape(e.message().trim().to_string()))
    }

    /// A shape error of the override, with the key path of the value it is about (the
    /// location alone does not say it when the text was generated, as for study conditions).
    fn shape_error(&self, e: toml::de::Error, leaves: &[Leaf<'_>]) -> ConfigError {
        let span = e.span();
        let key = span.as_ref().and_then(|s| {
            leaves
                .iter()
                .find(|l| l.span.start <= s.start && s.end <= l.span.end)
        });
        let mut message = e.message().trim().to_string();
        if let Some(leaf) = key {
            message.push_str(&format!(" in `{}`", leaf.path.join(".")));
        }
        self.at(span, ConfigError::Shape(message))
    }

    /// `base` with this override applied, validated; errors located in the override.
    pub fn apply(&self, base: &SessionConfig) -> Result<SessionConfig, ConfigError> {
        let doc = DeTable::parse(&self.text).map_err(|e| self.toml_error(e))?;
        let base_value = toml::Value::try_from(base)?;
        let mut leaves = Vec::new();
        collect_leaves(doc.get_ref(), &mut Vec::new(), &mut leaves);
        self.check_tables(&base_value, &leaves)?;
        // The override alone must be of the configuration's shape (every part has defaults):
        // unknown keys and wrong types are reported here, with the parser's span.
        toml::from_str::<SessionConfig>(&self.text).map_err(|e| self.shape_error(e, &leaves))?;
        let over: toml::Value = toml::from_str(&self.text).map_err(|e| self.toml_error(e))?;
        let cfg: SessionConfig = merge(base_value.clone(), over.clone()).try_into()?;
        match cfg.validate() {
            Ok(()) => Ok(cfg),
            Err(e) => Err(self.at(culprit(&base_value, &over, &leaves, &e), e)),
        }
    }

    /// A key the configuration has as a table, given as an array (`[[planner]]`) or a value.
    fn check_tables(&self, base: &toml::Value, leaves: &[Leaf<'_>]) -> Result<(), ConfigError> {
        for leaf in leaves {
            let mut node = base;
            for (i, key) in leaf.path.iter().enumerate() {
                let Some(next) = node.get(*key) else { break };
                let is_last = i + 1 == leaf.path.len();
                if is_last && next.is_table() {
                    let name = leaf.path.join(".");
                    let how = if leaf.value.is_array() {
                        format!("write [{name}], not [[{name}]] (an array of tables)")
                    } else {
                        format!("write its fields under [{name}]")
                    };
                    return Err(self.at(
                        Some(leaf.span.clone()),
                        ConfigError::Shape(format!("`{name}` is a table of settings: {how}")),
                    ));
                }
                node = next;
            }
        }
        Ok(())
    }
}

fn location_text(l: &Location) -> String {
    if l.line == 0 {
        l.file.clone()
    } else {
        format!("{}:{}:{}", l.file, l.line, l.column)
    }
}

/// Every non-table value of `table`, depth first, with its key path.
fn collect_leaves<'a>(table: &'a DeTable<'a>, path: &mut Vec<&'a str>, out: &mut Vec<Leaf<'a>>) {
    for (key, value) in table {
        path.push(key.get_ref().as_ref());
        match value.get_ref() {
            DeValue::Table(t) => collect_leaves(t, path, out),
            v => out.push(Leaf {
                path: path.clone(),
                value: v,
                span: value.span(),
            }),
        }
        path.pop();
    }
}

/// The span of the one overridden value that alone brings the refusal `error`, if any.
fn culprit(
    base: &toml::Value,
    over: &toml::Value,
    leaves: &[Leaf<'_>],
    error: &ConfigError,
) -> Option<Range<usize>> {
    leaves.iter().find_map(|leaf| {
        let value = leaf.path.iter().try_fold(over, |v, k| v.get(*k))?.clone();
        let single = leaf.path.iter().rev().fold(value, |inner, key| {
            toml::Value::Table(toml::map::Map::from_iter([(key.to_string(), inner)]))
        });
        let cfg: SessionConfig = merge(base.clone(), single).try_into().ok()?;
        match cfg.validate() {
            Err(e) if same_refusal(&e, error) => Some(leaf.span.clone()),
            _ => None,
        }
    })
}

/// True if `a` and `b` refuse the same value of the same key for the same reason (a NaN
/// value is the same as itself).
fn same_refusal(a: &ConfigError, b: &ConfigError) -> bool {
    use ConfigError as E;
    match (a.unlocated(), b.unlocated()) {
        (
            E::Value {
                field: f, value: x, ..
            },
            E::Value {
                field: g, value: y, ..
            },
        ) => f == g && x.to_bits() == y.to_bits(),
        (E::Planner(a), E::Planner(b)) => a == b,
        (E::Authority(a), E::Authority(b))
        | (E::Intent(a), E::Intent(b))
        | (E::Trajectory(a), E::Trajectory(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn refused(text: &str) -> String {
        ConfigOverride::new("v.toml", text)
            .apply(&SessionConfig::default())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_partial_override_applies() {
        let cfg = ConfigOverride::new(
            "v.toml",
            "rate_hz = 500.0\n[planner.rrt]\nstep_size = 0.02\n",
        )
        .apply(&SessionConfig::default())
        .unwrap();
        assert_eq!(cfg.rate_hz, 500.0);
        assert_eq!(cfg.planner.rrt.step_size, 0.02);
        assert_eq!(cfg.intent, SessionConfig::default().intent);
    }

    #[test]
    fn an_array_of_tables_for_a_table_is_named_as_such() {
        let e = refused("# variant\n[[planner]]\nfoo = 1\n");
        assert!(e.starts_with("v.toml:2:"), "{e}");
        assert!(e.contains("write [planner], not [[planner]]"), "{e}");
        assert!(!e.contains("formula"), "lists another table's fields: {e}");
    }

    #[test]
    fn unknown_keys_and_wrong_types_point_at_the_key_or_value() {
        let e = refused("[planner]\ntheta_d = 0.1\nfoo = 1\n");
        assert!(e.starts_with("v.toml:3:1:"), "{e}");
        assert!(e.contains("unknown field `foo`"), "{e}");
        let e = refused("\n[trajectory]\nsession_capacity = \"x\"\n");
        assert!(e.starts_with("v.toml:3:20:"), "{e}");
        assert!(e.ends_with("in `trajectory.session_capacity`"), "{e}");
    }

    #[test]
    fn a_value_refused_by_validation_points_at_that_value() {
        let e = refused("rate_hz = 500.0\n[planner.gains]\nk_p = 10.0\nd_p = -1.0\n");
        assert!(e.starts_with("v.toml:4:7:"), "{e}");
        assert!(e.contains("gains.d_p"), "{e}");
        // Issue 15's hang: a tick every 1e300 s never ends a `--duration` run.
        let e = refused("rate_hz = 1e-300\n");
        assert!(
            e.starts_with("v.toml:1:11: rate_hz must be in [1, 100000]"),
            "{e}"
        );
        let e = refused("[trajectory]\nsession_capacity = 4611686018427387904\n");
        assert!(e.starts_with("v.toml:2:"), "{e}");
    }

    #[test]
    fn a_nan_refused_by_validation_is_located_too() {
        let e = ConfigOverride::new("v.toml", "max_time_jump_s = 0.5\nrate_hz = nan\n")
            .apply(&SessionConfig::default())
            .unwrap_err();
        let ConfigError::At { location, error } = &e else {
            panic!("not located: {e:?}");
        };
        assert_eq!(location, "v.toml:2:11");
        assert!(matches!(
            **error,
            ConfigError::Value {
                field: "rate_hz",
                ..
            }
        ));
    }

    #[test]
    fn refusals_are_compared_by_key_and_value() {
        let v = |field, value| ConfigError::Value {
            field,
            expected: "positive",
            value,
        };
        assert!(same_refusal(
            &v("rate_hz", f64::NAN),
            &v("rate_hz", f64::NAN)
        ));
        assert!(!same_refusal(&v("rate_hz", 0.0), &v("rate_hz", -1.0)));
        assert!(!same_refusal(
            &v("rate_hz", 0.0),
            &v("max_time_jump_s", 0.0)
        ));
    }
}
