//! Participant id patterns: regular expressions (the `regex` crate: linear time in the id,
//! whatever the pattern), always matched against the *whole* id; a leading `^` and a
//! trailing `$` may be written or left out. Example: `^P[0-9]{2}$` accepts `P07`, not `P7`.

use std::fmt;

/// Largest compiled form of a pattern, bytes (a hostile `.{1000}{1000}` is refused, not built).
pub const MAX_COMPILED_BYTES: usize = 1 << 20;

/// A compiled participant id pattern.
#[derive(Clone, Debug)]
pub struct Pattern {
    source: String,
    regex: regex::Regex,
}

impl PartialEq for Pattern {
    fn eq(&self, other: &Self) -> bool {
        self.source == other.source
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)
    }
}

/// Why a participant id pattern does not compile.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PatternError {
    /// Not a regular expression (the message says where).
    #[error("not a valid pattern: {0}")]
    Syntax(String),
    /// Compiles to more than [`MAX_COMPILED_BYTES`].
    #[error("the pattern is too large once compiled (at most {MAX_COMPILED_BYTES} bytes)")]
    TooLarge,
}

impl Pattern {
    /// Compiles `source`, anchored at both ends.
    pub fn parse(source: &str) -> Result<Pattern, PatternError> {
        let body = source.strip_prefix('^').unwrap_or(source);
        let body = match body.strip_suffix('$') {
            Some(b) if !b.ends_with('\\') => b,
            _ => body,
        };
        let regex = regex::RegexBuilder::new(&format!("^(?:{body})$"))
            .size_limit(MAX_COMPILED_BYTES)
            .build()
            .map_err(|e| match e {
                regex::Error::CompiledTooBig(_) => PatternError::TooLarge,
                other => PatternError::Syntax(other.to_string()),
            })?;
        Ok(Pattern {
            source: source.to_string(),
            regex,
        })
    }

    /// The pattern as written.
    pub fn as_str(&self) -> &str {
        &self.source
    }

    /// True if the whole of `id` matches.
    pub fn matches(&self, id: &str) -> bool {
        self.regex.is_match(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_usual_ids() {
        let p = Pattern::parse("^P[0-9]{2}$").expect("valid");
        assert!(p.matches("P07"));
        assert!(!p.matches("P7"));
        assert!(!p.matches("P007"));
        assert!(!p.matches("p07"));
        let q = Pattern::parse(r"S\d+-[a-c]?").expect("valid");
        assert!(q.matches("S1-"));
        assert!(q.matches("S12-b"));
        assert!(!q.matches("S-b"));
        assert!(Pattern::parse("a.*z").expect("valid").matches("abcz"));
        assert!(Pattern::parse("[^/]+").expect("valid").matches("ok"));
        assert!(!Pattern::parse("[^/]+").expect("valid").matches("a/b"));
        // Anchored whatever the alternation: `P1|P2` must not accept `P1x`.
        let alt = Pattern::parse("P1|P2").expect("valid");
        assert!(alt.matches("P2") && !alt.matches("P1x") && !alt.matches("xP2"));
        assert!(Pattern::parse(r"P\$").expect("valid").matches("P$"));
    }

    #[test]
    fn many_stars_match_in_linear_time() {
        // Exponential for a backtracking matcher (hours); the regex crate is linear.
        let p = Pattern::parse(&".*".repeat(30)).expect("valid");
        let id = "a".repeat(60);
        assert!(p.matches(&id));
        let q = Pattern::parse(&format!("{}x", ".*".repeat(30))).expect("valid");
        assert!(!q.matches(&id));
        assert!(q.matches(&format!("{id}x")));
    }

    #[test]
    fn rejects_bad_patterns() {
        for bad in ["[0-9", "P{2", "+P", "(P", "P[9-0]", "P{3,1}", r"P\"] {
            assert!(
                matches!(Pattern::parse(bad), Err(PatternError::Syntax(_))),
                "{bad}"
            );
        }
        assert_eq!(
            Pattern::parse("(?:.{1000}){1000}"),
            Err(PatternError::TooLarge),
            "a pattern that compiles huge is refused, not built"
        );
    }
}
