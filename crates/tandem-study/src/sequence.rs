//! A participant's trial sequence: practice first, then the counterbalanced trials.

use crate::study::{Grouping, Order, Study, StudyError};
use serde::{Deserialize, Serialize};
use tandem_model::SeededRng;

/// One planned trial of a participant.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlannedTrial {
    /// 1-based position in the participant's sequence (practice included).
    pub index: u32,
    /// Condition name.
    pub condition: String,
    /// A practice trial (recorded, excluded from the report).
    pub practice: bool,
    /// 1-based repetition of this condition (counted separately for practice trials).
    pub repetition: u32,
    /// Seed of the session (planner and simulated operator).
    pub seed: u64,
    /// File name of the recording in the participant's folder, `<nn>-<condition>.mcap`.
    pub file: String,
}

/// 64-bit FNV-1a of `bytes` (stable across platforms and Rust versions).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The seed of trial `index` of `participant` in `study`: FNV-1a of
/// `"<study>\u{1f}<participant>\u{1f}<index>"`, mixed through [`SeededRng`].
pub fn trial_seed(study: &str, participant: &str, index: u32) -> u64 {
    let key = format!("{study}\u{1f}{participant}\u{1f}{index}");
    SeededRng::new(fnv1a64(key.as_bytes())).next_u64()
}

/// The number in a participant id: its last run of ASCII digits (`P07` → 7).
pub fn participant_number(id: &str) -> Option<u64> {
    let digits: String = id
        .chars()
        .rev()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(char::is_ascii_digit)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    if digits.is_empty() {
        None
    } else {
        digits.parse().ok()
    }
}

fn shuffle<T>(v: &mut [T], rng: &mut SeededRng) {
    for i in (1..v.len()).rev() {
        let j = rng.index(i + 1);
        v.swap(i, j);
    }
}

impl Study {
    /// The condition order (indices) of `participant`'s counterbalanced trials, before
    /// grouping: the base order for `fixed`, the participant's Latin-square row, or one
    /// seeded shuffle.
    pub fn condition_order(&self, participant: &str) -> Result<Vec<usize>, StudyError> {
        let k = self.base_order.len();
        Ok(match self.order {
            Order::Fixed => self.base_order.clone(),
            Order::LatinSquare => {
                let n = participant_number(participant).ok_or_else(|| {
                    StudyError::Participant(format!(
                        "participant id '{participant}' has no number, which the Latin square needs"
                    ))
                })?;
                let row = ((n % k as u64) + k as u64 - 1) % k as u64;
                (0..k)
                    .map(|i| self.base_order[(i + row as usize) % k])
                    .collect()
            }
            Order::Shuffle => {
                let mut v = self.base_order.clone();
                shuffle(&mut v, &mut self.participant_rng(participant));
                v
            }
        })
    }

    fn participant_rng(&self, participant: &str) -> SeededRng {
        SeededRng::new(fnv1a64(
            format!("{}\u{1f}{participant}", self.id).as_bytes(),
        ))
    }

    /// The full, deterministic trial sequence of `participant` (pattern checked).
    ///
    /// Practice trials come first, in the order written. Then, with `blocked` grouping, all
    /// trials of each condition in the participant's condition order; with `interleaved`,
    /// rounds of one trial per condition in that order — except that for `shuffle` each
    /// round is shuffled afresh (still from the participant's seed).
    pub fn sequence(&self, participant: &str) -> Result<Vec<PlannedTrial>, StudyError> {
        self.check_participant(participant)?;
        let order = self.condition_order(participant)?;
        let mut conds: Vec<(usize, bool)> = self.practice.iter().map(|&c| (c, true)).collect();
        let reps = self.trials_per_condition;
        match self.grouping {
            Grouping::Blocked => {
                for &c in &order {
                    conds.extend((0..reps).map(|_| (c, false)));
                }
            }
            Grouping::Interleaved => {
                for r in 0..reps {
                    let mut round = order.clone();
                    if self.order == Order::Shuffle && r > 0 {
                        let key = format!("{}\u{1f}{participant}\u{1f}round {r}", self.id);
                        shuffle(&mut round, &mut SeededRng::new(fnv1a64(key.as_bytes())));
                    }
                    conds.extend(round.into_iter().map(|c| (c, false)));
                }
            }
        }
        let total = conds.len();
        let width = total.to_string().len().max(2);
        let mut counts = vec![[0u32; 2]; self.conditions.len()];
        Ok(conds
            .into_iter()
            .enumerate()
            .map(|(i, (c, practice))| {
                let index = i as u32 + 1;
                let n = &mut counts[c][usize::from(!practice)];
                *n += 1;
                let name = &self.conditions[c].name;
                PlannedTrial {
                    index,
                    condition: name.clone(),
                    practice,
                    repetition: *n,
                    seed: trial_seed(&self.id, participant, index),
                    file: format!("{index:0width$}-{name}.mcap"),
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_and_numbers_are_stable() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(participant_number("P07"), Some(7));
        assert_eq!(participant_number("S3-12"), Some(12));
        assert_eq!(participant_number("pilot"), None);
        assert_ne!(trial_seed("s", "P01", 1), trial_seed("s", "P01", 2));
        assert_eq!(trial_seed("s", "P01", 1), trial_seed("s", "P01", 1));
    }
}
