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

impl Pattern {
    /// Compiles `source`; the error says what is wrong.
    pub fn parse(source: &str) -> Result<Pattern, String> {
        let mut chars: Vec<char> = source.chars().collect();
        if chars.first() == Some(&'^') {
            chars.remove(0);
        }
        if chars.last() == Some(&'$') && !(chars.len() >= 2 && chars[chars.len() - 2] == '\\') {
            chars.pop();
        }
        let mut pieces = Vec::new();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            i += 1;
            let atom = match c {
                '.' => Atom::Any,
                '\\' => {
                    let e = *chars.get(i).ok_or("pattern ends with a lone '\\'")?;
                    i += 1;
                    match class_escape(e) {
                        Some(ranges) => Atom::Class {
                            negated: false,
                            ranges,
                        },
                        None => Atom::Char(e),
                    }
                }
                '[' => {
                    let negated = chars.get(i) == Some(&'^');
                    if negated {
                        i += 1;
                    }
                    let mut ranges = Vec::new();
                    let mut closed = false;
                    while i < chars.len() {
                        let mut lo = chars[i];
                        i += 1;
                        if lo == ']' && !ranges.is_empty() {
                            closed = true;
                            break;
                        }
                        if lo == '\\' {
                            let e = *chars.get(i).ok_or("pattern ends inside a class")?;
                            i += 1;
                            if let Some(r) = class_escape(e) {
                                ranges.extend(r);
                                continue;
                            }
                            lo = e;
                        }
                        if chars.get(i) == Some(&'-') && chars.get(i + 1).is_some_and(|&h| h != ']')
                        {
                            let hi = chars[i + 1];
                            i += 2;
                            if hi < lo {
                                return Err(format!("bad range {lo}-{hi} in a class"));
                            }
                            ranges.push((lo, hi));
                        } else {
                            ranges.push((lo, lo));
                        }
                    }
                    if !closed {
                        return Err("unclosed '[' in the pattern".into());
                    }
                    Atom::Class { negated, ranges }
                }
                '?' | '*' | '+' | '{' => {
                    return Err(format!("quantifier '{c}' has nothing to repeat"));
                }
                '(' | ')' | '|' => {
                    return Err(format!(
                        "'{c}': groups and alternation are not supported (use classes and quantifiers)"
                    ));
                }
                _ => Atom::Char(c),
            };
            let (min, max) = match chars.get(i) {
                Some('?') => {
                    i += 1;
                    (0, Some(1))
                }
                Some('*') => {
                    i += 1;
                    (0, None)
                }
                Some('+') => {
                    i += 1;
                    (1, None)
                }
                Some('{') => {
                    let close = chars[i..]
                        .iter()
                        .position(|&c| c == '}')
                        .ok_or("unclosed '{' in the pattern")?;
                    let body: String = chars[i + 1..i + close].iter().collect();
                    i += close + 1;
                    let num = |s: &str| {
                        s.trim()
                            .parse::<usize>()
                            .map_err(|_| format!("bad repetition count '{{{body}}}'"))
                    };
                    match body.split_once(',') {
                        None => {
                            let n = num(&body)?;
                            (n, Some(n))
                        }
                        Some((a, b)) if b.trim().is_empty() => (num(a)?, None),
                        Some((a, b)) => {
                            let (a, b) = (num(a)?, num(b)?);
                            if b < a {
                                return Err(format!("bad repetition count '{{{body}}}'"));
                            }
                            (a, Some(b))
                        }
                    }
                }
                _ => (1, Some(1)),
            };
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
        match_from(&self.pieces, &chars)
    }
}

fn match_from(pieces: &[Piece], s: &[char]) -> bool {
    let Some((p, rest)) = pieces.split_first() else {
        return s.is_empty();
    };
    // Longest run of characters the atom accepts, capped by max.
    let cap = p.max.unwrap_or(usize::MAX).min(s.len());
    let mut run = 0;
    while run < cap && p.atom.matches(s[run]) {
        run += 1;
    }
    if run < p.min {
        return false;
    }
    (p.min..=run).rev().any(|k| match_from(rest, &s[k..]))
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
    fn rejects_bad_patterns() {
        for bad in ["[0-9", "P{2", "+P", "(P|Q)", "P[9-0]", "P{3,1}"] {
            assert!(Pattern::parse(bad).is_err(), "{bad}");
        }
    }
}
