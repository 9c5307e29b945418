//! Participant id patterns: a tiny, anchored subset of regular expressions.
//!
//! Supported: literal characters, `.` (any character), `\d` (a digit), `\w` (a letter, digit or
//! `_`), `\` + any other character (that character literally), classes `[A-Z0-9_]` and
//! `[^...]` with ranges, and the quantifiers `?`, `*`, `+`, `{n}`, `{n,}`, `{n,m}` after an
//! atom. No groups or alternation. The pattern always matches the *whole* id; a leading `^` and
//! a trailing `$` are accepted and ignored. Example: `^P[0-9]{2}$` accepts `P07`, not `P7`.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
enum Atom {
    Any,
    Char(char),
    Class {
        negated: bool,
        ranges: Vec<(char, char)>,
    },
}

impl Atom {
    fn matches(&self, c: char) -> bool {
        match self {
            Atom::Any => true,
            Atom::Char(x) => *x == c,
            Atom::Class { negated, ranges } => {
                ranges.iter().any(|&(lo, hi)| lo <= c && c <= hi) != *negated
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Piece {
    atom: Atom,
    min: usize,
    max: Option<usize>,
}

/// A compiled participant id pattern.
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    source: String,
    pieces: Vec<Piece>,
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)
    }
}

fn class_escape(c: char) -> Option<Vec<(char, char)>> {
    match c {
        'd' => Some(vec![('0', '9')]),
        'w' => Some(vec![('a', 'z'), ('A', 'Z'), ('0', '9'), ('_', '_')]),
        _ => None,
    }
}

/// Why a participant id pattern does not compile.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PatternError {
    /// A `\` with nothing after it.
    #[error("pattern ends with a lone '\\'")]
    LoneBackslash,
    /// A `\` at the end of a class.
    #[error("pattern ends inside a class")]
    EndsInClass,
    /// A class range whose end comes before its start.
    #[error("bad range {lo}-{hi} in a class")]
    BadRange {
        /// Start of the range.
        lo: char,
        /// End of the range.
        hi: char,
    },
    /// A `[` without its `]`.
    #[error("unclosed '[' in the pattern")]
    UnclosedClass,
    /// A quantifier at the start of the pattern or after another quantifier.
    #[error("quantifier '{0}' has nothing to repeat")]
    NothingToRepeat(char),
    /// `(`, `)` or `|`.
    #[error("'{0}': groups and alternation are not supported (use classes and quantifiers)")]
    Unsupported(char),
    /// A `{` without its `}`.
    #[error("unclosed '{{' in the pattern")]
    UnclosedCount,
    /// A repetition count that is not a number, or `{n,m}` with `m < n`.
    #[error("bad repetition count '{{{0}}}'")]
    BadCount(String),
}

/// The characters of a pattern being compiled, and the position reached.
struct Cursor {
    chars: Vec<char>,
    i: usize,
}

impl Cursor {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.i).copied()
    }

    fn next(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.i += 1;
        Some(c)
    }

    /// One atom, its first character `c` already taken.
    fn atom(&mut self, c: char) -> Result<Atom, PatternError> {
        Ok(match c {
            '.' => Atom::Any,
            '\\' => {
                let e = self.next().ok_or(PatternError::LoneBackslash)?;
                match class_escape(e) {
                    Some(ranges) => Atom::Class {
                        negated: false,
                        ranges,
                    },
                    None => Atom::Char(e),
                }
            }
            '[' => self.class()?,
            '?' | '*' | '+' | '{' => return Err(PatternError::NothingToRepeat(c)),
            '(' | ')' | '|' => return Err(PatternError::Unsupported(c)),
            _ => Atom::Char(c),
        })
    }

    /// A class, after its `[`.
    fn class(&mut self) -> Result<Atom, PatternError> {
        let negated = self.peek() == Some('^');
        if negated {
            self.i += 1;
        }
        let mut ranges = Vec::new();
        while let Some(mut lo) = self.next() {
            if lo == ']' && !ranges.is_empty() {
                return Ok(Atom::Class { negated, ranges });
            }
            if lo == '\\' {
                let e = self.next().ok_or(PatternError::EndsInClass)?;
                if let Some(r) = class_escape(e) {
                    ranges.extend(r);
                    continue;
                }
                lo = e;
            }
            let hi = match (self.peek(), self.chars.get(self.i + 1)) {
                (Some('-'), Some(&h)) if h != ']' => {
                    self.i += 2;
                    h
                }
                _ => lo,
            };
            if hi < lo {
                return Err(PatternError::BadRange { lo, hi });
            }
            ranges.push((lo, hi));
        }
        Err(PatternError::UnclosedClass)
    }

    /// The quantifier after an atom, as (min, max); (1, 1) when there is none.
    fn quantifier(&mut self) -> Result<(usize, Option<usize>), PatternError> {
        let q = match self.peek() {
            Some('?') => (0, Some(1)),
            Some('*') => (0, None),
            Some('+') => (1, None),
            Some('{') => return self.count(),
            _ => return Ok((1, Some(1))),
        };
        self.i += 1;
        Ok(q)
    }

    /// A `{n}`, `{n,}` or `{n,m}` count, at its `{`.
    fn count(&mut self) -> Result<(usize, Option<usize>), PatternError> {
        let close = self.chars[self.i..]
            .iter()
            .position(|&c| c == '}')
            .ok_or(PatternError::UnclosedCount)?;
        let body: String = self.chars[self.i + 1..self.i + close].iter().collect();
        self.i += close + 1;
        let bad = || PatternError::BadCount(body.clone());
        let num = |s: &str| s.trim().parse::<usize>().map_err(|_| bad());
        match body.split_once(',') {
            None => num(&body).map(|n| (n, Some(n))),
            Some((a, b)) if b.trim().is_empty() => Ok((num(a)?, None)),
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if b < a {
                    return Err(bad());
                }
                Ok((a, Some(b)))
            }
        }
    }
}

impl Pattern {
    /// Compiles `source`; the error says what is wrong.
    pub fn parse(source: &str) -> Result<Pattern, PatternError> {
        let mut chars: Vec<char> = source.chars().collect();
        if chars.first() == Some(&'^') {
            chars.remove(0);
        }
        if chars.last() == Some(&'$') && !(chars.len() >= 2 && chars[chars.len() - 2] == '\\') {
            chars.pop();
        }
        let mut cursor = Cursor { chars, i: 0 };
        let mut pieces = Vec::new();
        while let Some(c) = cursor.next() {
            let atom = cursor.atom(c)?;
            let (min, max) = cursor.quantifier()?;
            pieces.push(Piece { atom, min, max });
        }
        Ok(Pattern {
            source: source.to_string(),
            pieces,
        })
    }

    /// The pattern as written.
    pub fn as_str(&self) -> &str {
        &self.source
    }

    /// True if the whole of `id` matches.
    pub fn matches(&self, id: &str) -> bool {
        let chars: Vec<char> = id.chars().collect();
        match_all(&self.pieces, &chars)
    }
}

/// Whether `pieces` match the whole of `s`, by dynamic programming over (piece, position):
/// `O(pieces × len²)` whatever the pattern (a backtracking matcher is exponential on
/// `.*.*.*x`).
fn match_all(pieces: &[Piece], s: &[char]) -> bool {
    // `rest[i]`: the pieces after the current one match `s[i..]`.
    let mut rest: Vec<bool> = (0..=s.len()).map(|i| i == s.len()).collect();
    for p in pieces.iter().rev() {
        let here: Vec<bool> = (0..=s.len())
            .map(|i| {
                let cap = p.max.unwrap_or(usize::MAX).min(s.len() - i);
                let run = s[i..i + cap]
                    .iter()
                    .take_while(|&&c| p.atom.matches(c))
                    .count();
                run >= p.min && (p.min..=run).any(|k| rest[i + k])
            })
            .collect();
        rest = here;
    }
    rest[0]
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
    }

    #[test]
    fn many_stars_match_in_polynomial_time() {
        // Exponential for a backtracking matcher (hours); a few milliseconds here.
        let p = Pattern::parse(&".*".repeat(30)).expect("valid");
        let id = "a".repeat(60);
        assert!(p.matches(&id));
        let q = Pattern::parse(&format!("{}x", ".*".repeat(30))).expect("valid");
        assert!(!q.matches(&id));
        assert!(q.matches(&format!("{id}x")));
    }

    #[test]
    fn rejects_bad_patterns() {
        for bad in ["[0-9", "P{2", "+P", "(P|Q)", "P[9-0]", "P{3,1}"] {
            assert!(Pattern::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Pattern::parse("P[9-0]").map_err(|e| e.to_string()),
            Err("bad range 9-0 in a class".to_string())
        );
        assert_eq!(
            Pattern::parse("P{3,1}").map_err(|e| e.to_string()),
            Err("bad repetition count '{3,1}'".to_string())
        );
        assert_eq!(Pattern::parse(r"P\"), Err(PatternError::LoneBackslash));
        assert_eq!(Pattern::parse("P{2"), Err(PatternError::UnclosedCount));
    }
}
