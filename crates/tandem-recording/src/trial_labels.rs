//! The labels a study puts on each trial's recording (`/session/info` `labels`), typed:
//! written by [`TrialLabels::to_labels`] and read by [`TrialLabels::from_labels`], here only.
//!
//! | key | value |
//! |---|---|
//! | `study` | the study's id |
//! | `study_digest` | the digest of its study file |
//! | `participant` | the participant's id |
//! | `condition` | the trial's condition |
//! | `trial` | its index in the participant's sequence, decimal |
//! | `repetition` | its repetition of the condition, decimal |
//! | `practice` | `true` for a practice trial, else `false` |
//!
//! Labels are free (`tandem run --label k=v`): every key is optional, a recording made outside
//! a study may carry some of them by hand, and the labels of other names are left alone.
//! A number or flag that does not parse is a [`LabelError`] naming the key.

use std::collections::BTreeMap;

/// The study labels of a trial's recording; `None`: not recorded.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TrialLabels {
    /// `study`: the study's id.
    pub study: Option<String>,
    /// `study_digest`: the digest of its study file.
    pub study_digest: Option<String>,
    /// `participant`: the participant's id.
    pub participant: Option<String>,
    /// `condition`: the trial's condition.
    pub condition: Option<String>,
    /// `trial`: the trial's index in the participant's sequence.
    pub trial: Option<u32>,
    /// `repetition`: the trial's repetition of its condition.
    pub repetition: Option<u32>,
    /// `practice`: a practice trial.
    pub practice: Option<bool>,
}

/// A study label that does not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("label `{key}` = {value:?} is not {expected}")]
pub struct LabelError {
    /// The key.
    pub key: &'static str,
    /// Its value.
    pub value: String,
    /// What it should be.
    pub expected: &'static str,
}

/// The value of `key` parsed as a `T`, if there is one.
fn parsed<T: std::str::FromStr>(
    labels: &BTreeMap<String, String>,
    key: &'static str,
    expected: &'static str,
) -> Result<Option<T>, LabelError> {
    let Some(value) = labels.get(key) else {
        return Ok(None);
    };
    let bad = || LabelError {
        key,
        value: value.clone(),
        expected,
    };
    value.parse().map(Some).map_err(|_| bad())
}

impl TrialLabels {
    /// The labels as written, sorted by key (the unset ones absent).
    pub fn to_labels(&self) -> BTreeMap<String, String> {
        let pairs = [
            ("study", self.study.clone()),
            ("study_digest", self.study_digest.clone()),
            ("participant", self.participant.clone()),
            ("condition", self.condition.clone()),
            ("trial", self.trial.map(|n| n.to_string())),
            ("repetition", self.repetition.map(|n| n.to_string())),
            ("practice", self.practice.map(|b| b.to_string())),
        ];
        let set = pairs.into_iter();
        set.filter_map(|(k, v)| Some((k.to_string(), v?))).collect()
    }

    /// The study labels among a recording's `labels` (the others are ignored).
    pub fn from_labels(labels: &BTreeMap<String, String>) -> Result<TrialLabels, LabelError> {
        let text = |k: &str| labels.get(k).cloned();
        const INDEX: &str = "an unsigned integer";
        Ok(TrialLabels {
            study: text("study"),
            study_digest: text("study_digest"),
            participant: text("participant"),
            condition: text("condition"),
            trial: parsed(labels, "trial", INDEX)?,
            repetition: parsed(labels, "repetition", INDEX)?,
            practice: parsed(labels, "practice", "true or false")?,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The labels of a study's trial.
    fn study_trial() -> TrialLabels {
        TrialLabels {
            study: Some("pilot".into()),
            study_digest: Some("ab12".into()),
            participant: Some("P01".into()),
            condition: Some("shared".into()),
            trial: Some(3),
            repetition: Some(1),
            practice: Some(false),
        }
    }

    #[test]
    fn a_study_trial_round_trips() {
        let l = study_trial();
        assert_eq!(TrialLabels::from_labels(&l.to_labels()).unwrap(), l);
        let keys: Vec<String> = l.to_labels().into_keys().collect();
        let want = [
            "condition",
            "participant",
            "practice",
            "repetition",
            "study",
            "study_digest",
            "trial",
        ];
        assert_eq!(keys, want);
        assert_eq!(l.to_labels()["trial"], "3");
    }

    #[test]
    fn hand_labels_read_and_others_are_ignored() {
        let labels = BTreeMap::from([
            ("condition".to_string(), "solo".to_string()),
            ("operator".to_string(), "ana".to_string()),
        ]);
        let l = TrialLabels::from_labels(&labels).unwrap();
        assert_eq!(l.condition.as_deref(), Some("solo"));
        assert_eq!((l.study, l.trial), (None, None));
        assert!(TrialLabels::default().to_labels().is_empty());
    }

    #[test]
    fn a_damaged_number_names_its_key() {
        for (key, value) in [("trial", "three"), ("repetition", "-1"), ("practice", "no")] {
            let labels = BTreeMap::from([(key.to_string(), value.to_string())]);
            let e = TrialLabels::from_labels(&labels).unwrap_err();
            assert_eq!((e.key, e.value.as_str()), (key, value));
        }
    }
}
