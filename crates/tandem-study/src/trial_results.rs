//! `trial_results.csv`: one row per trial in the convention of experiment frameworks (UXF's
//! `trial_results.csv`), so that analysis scripts written for them read a Tandem study.
//!
//! Columns: `experiment` (the study id), `ppid` (participant), `session_num`, `block_num`,
//! `trial_num`, `trial_num_in_block`, `condition`, `start_time`, `end_time`, then
//! `repetition`, `seed`, `ended_by`, `goal_reached`, the report's metrics ([`METRICS`], the
//! values of `trials.csv`: 12 significant digits, counts as integers) and `recording` (the
//! file). The rows are the report's included trials (practice, redone, partial and
//! device-failure recordings are not among them).
//!
//! - **session_num** is 1: a participant runs a study in one session (a resumed run goes on
//!   with the same sequence and manifest).
//! - **trial_num** is the trial's place in the participant's sequence, practice included
//!   (the number in its file name and its `trial` label); **block_num** numbers the blocks of
//!   that sequence from 1: the practice trials, then with `blocked` grouping each run of one
//!   condition, with `interleaved` each round of one trial per condition;
//!   **trial_num_in_block** counts from 1 within the block. Practice trials are left out, as
//!   in the rest of the report, so a study with practice starts at block 2.
//! - **start_time**, **end_time**: wall-clock seconds since the Unix epoch at the trial's
//!   start and end (the manifest's, 1 s resolution); empty if unknown.
//!
//! Numbers are written invariant-locale (`.` decimal point, no thousands separator) by
//! [`CsvTable`].

use crate::manifest::TrialEnd;
use crate::report::{METRICS, Report, ReportError};
use crate::sequence::PlannedTrial;
use crate::study::Grouping;
use serde::Serialize;
use tandem_report::CsvTable;

/// The fixed columns of `trial_results.csv`, before the metrics.
pub const TRIAL_RESULTS_COLUMNS: [&str; 13] = [
    "experiment",
    "ppid",
    "session_num",
    "block_num",
    "trial_num",
    "trial_num_in_block",
    "condition",
    "start_time",
    "end_time",
    "repetition",
    "seed",
    "ended_by",
    "goal_reached",
];

/// Where a trial stands in its participant's sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct BlockPosition {
    /// Block, from 1.
    pub block: u32,
    /// Trial within the block, from 1.
    pub in_block: u32,
}

/// The block of every trial of a sequence, in sequence order (see the module documentation).
pub fn block_positions(sequence: &[PlannedTrial], grouping: Grouping) -> Vec<BlockPosition> {
    let key = |p: &PlannedTrial| -> (bool, String) {
        match (p.practice, grouping) {
            (true, _) => (true, String::new()),
            (false, Grouping::Blocked) => (false, p.condition.clone()),
            (false, Grouping::Interleaved) => (false, p.repetition.to_string()),
        }
    };
    let mut out = Vec::with_capacity(sequence.len());
    let mut last: Option<(bool, String)> = None;
    let (mut block, mut in_block) = (0u32, 0u32);
    for p in sequence {
        let k = key(p);
        if last.as_ref() != Some(&k) {
            block += 1;
            in_block = 0;
            last = Some(k);
        }
        in_block += 1;
        out.push(BlockPosition { block, in_block });
    }
    out
}

/// The fixed columns of one row.
#[derive(Serialize)]
struct Row<'a> {
    experiment: &'a str,
    ppid: &'a str,
    session_num: u32,
    block_num: u32,
    trial_num: u32,
    trial_num_in_block: u32,
    condition: &'a str,
    start_time: Option<u64>,
    end_time: Option<u64>,
    repetition: u32,
    seed: u64,
    ended_by: Option<&'a TrialEnd>,
    goal_reached: bool,
}

impl Report {
    /// `trial_results.csv` (see the module documentation).
    pub fn trial_results_csv(&self) -> Result<String, ReportError> {
        let header = TRIAL_RESULTS_COLUMNS
            .into_iter()
            .chain(METRICS.iter().map(|m| m.key))
            .chain(["recording"]);
        let mut table = CsvTable::new(header)?;
        for t in &self.trials {
            let row = Row {
                experiment: &self.study,
                ppid: &t.participant,
                session_num: 1,
                block_num: t.block.block,
                trial_num: t.trial,
                trial_num_in_block: t.block.in_block,
                condition: &t.condition,
                start_time: t.started_unix_s,
                end_time: t.ended_unix_s,
                repetition: t.repetition,
                seed: t.seed,
                ended_by: t.ended_by.as_ref(),
                goal_reached: t.metrics.goal_reached,
            };
            table.row(&(row, Report::trial_metrics(t), [&t.file]))?;
        }
        Ok(table.finish()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(index: u32, condition: &str, practice: bool, repetition: u32) -> PlannedTrial {
        PlannedTrial {
            index,
            condition: condition.into(),
            practice,
            repetition,
            seed: 0,
            file: String::new(),
        }
    }

    fn positions(seq: &[PlannedTrial], g: Grouping) -> Vec<(u32, u32)> {
        block_positions(seq, g)
            .iter()
            .map(|b| (b.block, b.in_block))
            .collect()
    }

    #[test]
    fn blocks_are_practice_then_condition_runs_or_rounds() {
        let blocked = [
            trial(1, "a", true, 1),
            trial(2, "a", false, 1),
            trial(3, "a", false, 2),
            trial(4, "b", false, 1),
            trial(5, "b", false, 2),
        ];
        assert_eq!(
            positions(&blocked, Grouping::Blocked),
            [(1, 1), (2, 1), (2, 2), (3, 1), (3, 2)]
        );
        let interleaved = [
            trial(1, "b", true, 1),
            trial(2, "a", false, 1),
            trial(3, "b", false, 1),
            trial(4, "b", false, 2),
            trial(5, "a", false, 2),
        ];
        assert_eq!(
            positions(&interleaved, Grouping::Interleaved),
            [(1, 1), (2, 1), (2, 2), (3, 1), (3, 2)]
        );
        assert!(block_positions(&[], Grouping::Blocked).is_empty());
    }
}
