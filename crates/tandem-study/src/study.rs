//! The study file: conditions, trials per condition, order, practice, participant pattern.
//!
//! See `docs/studies.md` for the format. Every problem is reported as
//! `FILE:LINE:COLUMN: message`, pointing at the offending entry.

use crate::pattern::Pattern;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use tandem_device::Coupling;
use tandem_model::Location;
use tandem_recording::{SceneFileError, load_scene, read_text};
use tandem_session::{ConfigOverride, OperatorScript, SessionConfig};
use thiserror::Error;
use toml::Spanned;

/// Why a study cannot be loaded or used.
#[derive(Debug, Error)]
pub enum StudyError {
    /// The study file is wrong at a given place.
    #[error("{location}: {message}")]
    Invalid {
        /// Where (file:line:column of the study file).
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// The study file could not be read (missing, not a regular file, too large, not UTF-8).
    #[error(transparent)]
    File(#[from] SceneFileError),
    /// A participant id is not accepted by the study.
    #[error("{0}")]
    Participant(String),
}

/// How conditions are ordered for a participant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// Everyone gets the base order.
    Fixed,
    /// Row `(n − 1) mod k` of the cyclic Latin square of the base order, `n` the number in the
    /// participant id and `k` the number of conditions (P01 gets the base order, P02 it
    /// rotated by one…).
    LatinSquare,
    /// A shuffle seeded by the participant id.
    Shuffle,
}

/// How the trials of the conditions are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Grouping {
    /// All trials of a condition in a row (A A B B).
    Blocked,
    /// Rounds of one trial per condition (A B A B).
    Interleaved,
}

/// One condition of a study.
#[derive(Clone, Debug)]
pub struct Condition {
    /// Name (letters, digits, `-`, `_`; used in file names).
    pub name: String,
    /// Description.
    pub description: String,
    /// Scene file (resolved against the study file's folder).
    pub scene: PathBuf,
    /// Scene name inside the file.
    pub scene_name: String,
    /// Manipulated object.
    pub object: String,
    /// Operator script for the simulated device (resolved), if any.
    pub script: Option<PathBuf>,
    /// Maximum session time of a trial, s.
    pub duration_s: f64,
    /// Pace the simulated operator at wall-clock time.
    pub realtime: bool,
    /// What the participant is told before each trial (shown on the operator page and at
    /// the prompt; may be empty).
    pub instructions: String,
    /// How the operator page applies the guidance (`None`: the command line's choice).
    pub coupling: Option<Coupling>,
    /// The planner / session configuration override, as TOML text (may be empty).
    pub config_toml: String,
    /// The resulting session configuration.
    pub config: SessionConfig,
    /// Where the condition is declared.
    pub location: Location,
}

/// A loaded, validated study.
#[derive(Clone, Debug)]
pub struct Study {
    /// Study id (used as the folder name of its recordings).
    pub id: String,
    /// Description.
    pub description: String,
    /// The study file as given.
    pub file: PathBuf,
    /// SHA-256 of the study file's bytes, hex.
    pub digest: String,
    /// Accepted participant ids.
    pub participants: Pattern,
    /// Trials per condition (practice excluded).
    pub trials_per_condition: u32,
    /// Order scheme.
    pub order: Order,
    /// Trial layout.
    pub grouping: Grouping,
    /// Base order of the conditions, as indices into `conditions`.
    pub base_order: Vec<usize>,
    /// Practice trials (indices into `conditions`), run first.
    pub practice: Vec<usize>,
    /// The conditions, in declaration order.
    pub conditions: Vec<Condition>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    id: Spanned<String>,
    #[serde(default)]
    description: String,
    participants: Spanned<String>,
    trials_per_condition: Spanned<i64>,
    #[serde(default)]
    order: Option<Spanned<String>>,
    #[serde(default)]
    condition_order: Option<Spanned<Vec<Spanned<String>>>>,
    #[serde(default)]
    grouping: Option<Spanned<String>>,
    #[serde(default)]
    practice: Vec<Spanned<String>>,
    #[serde(default)]
    duration: Option<Spanned<Seconds>>,
    #[serde(default)]
    conditions: Vec<Spanned<RawCondition>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCondition {
    name: Spanned<String>,
    #[serde(default)]
    description: String,
    scene: Spanned<String>,
    object: Spanned<String>,
    #[serde(default)]
    script: Option<Spanned<String>>,
    #[serde(default)]
    duration: Option<Spanned<Seconds>>,
    #[serde(default)]
    realtime: bool,
    #[serde(default)]
    instructions: String,
    #[serde(default)]
    coupling: Option<Coupling>,
    #[serde(default)]
    config: Option<Spanned<toml::Table>>,
}

/// Default maximum session time of a trial, s.
pub const DEFAULT_DURATION_S: f64 = 120.0;

/// True if `s` is usable as a file or folder name: letters, digits, `-`, `_`, `.`, not
/// starting with `.`.
pub fn is_safe_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

impl Study {
    /// Reads and validates a study file (scenes, objects and scripts included).
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = read_text(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Study::parse(&path.display().to_string(), &text, base, path)
    }

    /// Parses a study from its text; relative scene and script paths are resolved against
    /// `base` (the study file's folder); `file` is stored as [`Study::file`].
    pub fn parse(name: &str, text: &str, base: &Path, file: &Path) -> Result<Study, StudyError> {
        let at = |span: std::ops::Range<usize>| Location::from_offset(name, text, span.start);
        let invalid = |span: std::ops::Range<usize>, message: String| StudyError::Invalid {
            location: at(span),
            message,
        };
        let raw: RawStudy = toml::from_str(text).map_err(|e| StudyError::Invalid {
            location: at(e.span().unwrap_or(0..0)),
            message: e.message().trim().to_string(),
        })?;

        let id = raw.id.get_ref().clone();
        if !is_safe_name(&id) {
            return Err(invalid(
                raw.id.span(),
                format!("study id '{id}' must be a plain name (letters, digits, '-', '_', '.')"),
            ));
        }
        let participants = Pattern::parse(raw.participants.get_ref()).map_err(|e| {
            invalid(
                raw.participants.span(),
                format!("bad participant pattern: {e}"),
            )
        })?;
        let n = *raw.trials_per_condition.get_ref();
        if n <= 0 || n > 999 {
            return Err(invalid(
                raw.trials_per_condition.span(),
                format!("trials_per_condition must be between 1 and 999, got {n}"),
            ));
        }
        let order = match raw.order.as_ref().map(|o| (o.get_ref().as_str(), o.span())) {
            None | Some(("fixed", _)) => Order::Fixed,
            Some(("latin_square", _)) => Order::LatinSquare,
            Some(("shuffle", _)) => Order::Shuffle,
            Some((other, span)) => {
                return Err(invalid(
                    span,
                    format!("unknown order '{other}' (expected fixed, latin_square or shuffle)"),
                ));
            }
        };
        let grouping = match raw
            .grouping
            .as_ref()
            .map(|o| (o.get_ref().as_str(), o.span()))
        {
            None | Some(("blocked", _)) => Grouping::Blocked,
            Some(("interleaved", _)) => Grouping::Interleaved,
            Some((other, span)) => {
                return Err(invalid(
                    span,
                    format!("unknown grouping '{other}' (expected blocked or interleaved)"),
                ));
            }
        };
        let default_duration = match &raw.duration {
            Some(d) => check_duration(d, &invalid)?,
            None => DEFAULT_DURATION_S,
        };
        if raw.conditions.is_empty() {
            return Err(invalid(0..0, "the study has no [[conditions]]".into()));
        }

        let mut conditions: Vec<Condition> = Vec::new();
        for rc in &raw.conditions {
            let c = rc.get_ref();
            let cname = c.name.get_ref().clone();
            if !is_safe_name(&cname) {
                return Err(invalid(
                    c.name.span(),
                    format!(
                        "condition name '{cname}' must be a plain name (letters, digits, '-', '_', '.')"
                    ),
                ));
            }
            if conditions.iter().any(|o| o.name == cname) {
                return Err(invalid(
                    c.name.span(),
                    format!("condition '{cname}' is declared twice"),
                ));
            }
            let scene_path = base.join(c.scene.get_ref());
            let scene = load_scene(&scene_path).map_err(|e| {
                invalid(
                    c.scene.span(),
                    format!("condition '{cname}': scene '{}': {e}", c.scene.get_ref()),
                )
            })?;
            let object = c.object.get_ref().clone();
            if !scene.objects.iter().any(|o| o.name == object) {
                return Err(invalid(
                    c.object.span(),
                    format!(
                        "condition '{cname}': scene '{}' has no object '{object}' (objects: {})",
                        scene.name,
                        scene
                            .objects
                            .iter()
                            .map(|o| o.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
            let script = match &c.script {
                Some(s) => {
                    let p = base.join(s.get_ref());
                    let t = read_text(&p).map_err(|e| {
                        invalid(s.span(), format!("condition '{cname}': script: {e}"))
                    })?;
                    OperatorScript::parse(&p.display().to_string(), &t).map_err(|e| {
                        invalid(s.span(), format!("condition '{cname}': script: {e}"))
                    })?;
                    Some(p)
                }
                None => None,
            };
            let duration_s = match &c.duration {
                Some(d) => check_duration(d, &invalid)?,
                None => default_duration,
            };
            let (config_toml, config) = match &c.config {
                Some(t) => {
                    let text = toml::to_string(t.get_ref()).map_err(|e| {
                        invalid(t.span(), format!("condition '{cname}': config: {e}"))
                    })?;
                    // Located at the condition's `config` table: the text is re-serialised.
                    let over = ConfigOverride::new(format!("condition '{cname}' config"), &*text);
                    let cfg = SessionConfig::default().with_override(&over).map_err(|e| {
                        invalid(
                            t.span(),
                            format!(
                                "condition '{cname}': config: {}",
                                e.unlocated().to_string().trim().replace('\n', " ")
                            ),
                        )
                    })?;
                    (text, cfg)
                }
                None => (String::new(), SessionConfig::default()),
            };
            conditions.push(Condition {
                name: cname,
                description: c.description.clone(),
                scene: scene_path,
                scene_name: scene.name.clone(),
                object,
                script,
                duration_s,
                realtime: c.realtime,
                instructions: c.instructions.trim().to_string(),
                coupling: c.coupling,
                config_toml,
                config,
                location: at(rc.span()),
            });
        }

        let find = |s: &Spanned<String>| -> Result<usize, StudyError> {
            conditions
                .iter()
                .position(|c| c.name == *s.get_ref())
                .ok_or_else(|| {
                    invalid(
                        s.span(),
                        format!(
                            "unknown condition '{}' (conditions: {})",
                            s.get_ref(),
                            conditions
                                .iter()
                                .map(|c| c.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })
        };
        let base_order = match &raw.condition_order {
            None => (0..conditions.len()).collect(),
            Some(list) => {
                let mut v: Vec<usize> = Vec::new();
                for s in list.get_ref() {
                    let i = find(s)?;
                    if v.contains(&i) {
                        return Err(invalid(
                            s.span(),
                            format!(
                                "condition '{}' appears twice in condition_order",
                                s.get_ref()
                            ),
                        ));
                    }
                    v.push(i);
                }
                if let Some(missing) = (0..conditions.len()).find(|i| !v.contains(i)) {
                    return Err(invalid(
                        list.span(),
                        format!(
                            "condition_order must list every condition once; '{}' is missing",
                            conditions[missing].name
                        ),
                    ));
                }
                v
            }
        };
        let practice = raw
            .practice
            .iter()
            .map(find)
            .collect::<Result<Vec<_>, _>>()?;

        let digest = crate::manifest::sha256_hex(text.as_bytes());
        Ok(Study {
            id,
            description: raw.description,
            file: file.to_path_buf(),
            digest,
            participants,
            trials_per_condition: n as u32,
            order,
            grouping,
            base_order,
            practice,
            conditions,
        })
    }

    /// The condition called `name`.
    pub fn condition(&self, name: &str) -> Option<&Condition> {
        self.conditions.iter().find(|c| c.name == name)
    }

    /// Checks a participant id against the study's pattern (and that it is a plain name).
    pub fn check_participant(&self, id: &str) -> Result<(), StudyError> {
        if !self.participants.matches(id) {
            return Err(StudyError::Participant(format!(
                "participant id '{id}' does not match the study's pattern '{}' ({})",
                self.participants,
                self.file.display()
            )));
        }
        if !is_safe_name(id) {
            return Err(StudyError::Participant(format!(
                "participant id '{id}' must be a plain name (letters, digits, '-', '_', '.')"
            )));
        }
        Ok(())
    }
}

/// A number of seconds written as a TOML integer or float.
#[derive(Clone, Copy, Debug)]
struct Seconds(f64);

impl<'de> Deserialize<'de> for Seconds {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Seconds;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number of seconds")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Seconds, E> {
                Ok(Seconds(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Seconds, E> {
                Ok(Seconds(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Seconds, E> {
                Ok(Seconds(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

fn check_duration(
    d: &Spanned<Seconds>,
    invalid: &dyn Fn(std::ops::Range<usize>, String) -> StudyError,
) -> Result<f64, StudyError> {
    let v = d.get_ref().0;
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(
            d.span(),
            format!("duration must be a positive number of seconds, got {v}"),
        ));
    }
    Ok(v)
}
