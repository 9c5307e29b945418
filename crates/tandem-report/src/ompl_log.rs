//! A planning experiment's runs as OMPL benchmark logs (`tandem experiment --ompl-log`): the
//! text format `ompl::tools::Benchmark::saveResultsToStream` writes and OMPL's
//! `ompl_benchmark_statistics` turns into the SQLite database Planner Arena opens (the grammar
//! is "The benchmark logfile format" in OMPL's benchmarking documentation).
//!
//! OMPL's parser reads one experiment (one problem) per file, so a Tandem experiment gives one
//! log per case (scene and object), each holding every planner the case ran:
//! `geometric_multilayer`, `geometric_rrt` (OMPL's tools strip the `geometric_` prefix for
//! display). Per run: `random configurations INTEGER`, `seed INTEGER`,
//! `solution length REAL` (metres, successful runs only, as OMPL leaves it empty without a
//! solution), `solved BOOLEAN` (1 / 0) and `time REAL` (seconds, empty when untimed), in
//! OMPL's sorted order.
//!
//! The header fields OMPL requires but Tandem does not have are fixed, so that a log depends
//! only on the experiment and its results (the per-run times and their total are the only
//! wall-clock figures): `Running on UNKNOWN` (what OMPL writes without a host name),
//! `Starting at 1970-01-01T00:00:00`, `0 seconds per run` and `0 MB per run` (no time or
//! memory limit: the planners stop at their sample caps). The setup text says so.

use tandem_planner::experiment::{CaseResult, RunResult};

/// The host name every log gives (OMPL's own placeholder).
pub const HOST: &str = "UNKNOWN";
/// The start date every log gives (fixed: the log does not depend on when it was made).
pub const DATE: &str = "1970-01-01T00:00:00";
/// The run properties, name and OMPL type, in the order of the values of a run's line.
pub const RUN_PROPERTIES: [&str; 5] = [
    "random configurations INTEGER",
    "seed INTEGER",
    "solution length REAL",
    "solved BOOLEAN",
    "time REAL",
];

/// What the logs say about the experiment besides its runs.
#[derive(Clone, Copy, Debug)]
pub struct OmplExperiment<'a> {
    /// The experiment's name (its file's `name`, e.g. `fig10`).
    pub name: &'a str,
    /// Its title (in the setup text).
    pub title: &'a str,
    /// The seed of run 0 (run `i` uses `base_seed + i`): the log's random seed.
    pub base_seed: u64,
    /// The planner configuration as sorted `name = value` pairs: every planner's common
    /// properties (OMPL's planner settings).
    pub settings: &'a [(String, String)],
}

/// One case's log.
#[derive(Clone, Debug, PartialEq)]
pub struct OmplLog {
    /// The case's label as a file-name and OMPL token: characters other than ASCII letters,
    /// digits, `-`, `_` and `.` become `_`.
    pub slug: String,
    /// The log's text.
    pub text: String,
}

/// One log per case of `results` (cases in order of first appearance, keyed by label, scene
/// and object; in each, the planners in the order of `results`).
pub fn ompl_logs(exp: &OmplExperiment<'_>, results: &[CaseResult]) -> Vec<OmplLog> {
    cases(results)
        .into_iter()
        .map(|planners| {
            let slug = slug(&planners[0].label);
            let text = case_log(exp, &slug, &planners);
            OmplLog { slug, text }
        })
        .collect()
}

/// `results` grouped by case, in order of first appearance.
fn cases(results: &[CaseResult]) -> Vec<Vec<&CaseResult>> {
    let mut groups: Vec<Vec<&CaseResult>> = Vec::new();
    for r in results {
        let same = |g: &&mut Vec<&CaseResult>| {
            let f = g[0];
            (&f.label, &f.scene, &f.object) == (&r.label, &r.scene, &r.object)
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => g.push(r),
            None => groups.push(vec![r]),
        }
    }
    groups
}

/// A label as one token of letters, digits, `-`, `_` and `.` (never empty).
pub fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "_".into() } else { s }
}

/// The text of one case's log.
fn case_log(exp: &OmplExperiment<'_>, slug_: &str, planners: &[&CaseResult]) -> String {
    let mut lines = preamble(exp, slug_, planners);
    lines.push(format!("{} planners", planners.len()));
    for p in planners {
        planner_block(&mut lines, exp.settings, p);
    }
    let mut text = lines.join("\n");
    text.push('\n');
    text
}

/// Everything up to the planner count: version, experiment, host, date, setup, seed, limits,
/// run count (when every planner ran as many runs), total time.
fn preamble(exp: &OmplExperiment<'_>, slug_: &str, planners: &[&CaseResult]) -> Vec<String> {
    let mut lines = vec![
        format!("Tandem version {}", env!("CARGO_PKG_VERSION")),
        format!("Experiment {}-{slug_}", slug(exp.name)),
        format!("Running on {HOST}"),
        format!("Starting at {DATE}"),
        "<<<|".into(),
    ];
    lines.extend(setup(exp, planners));
    lines.push("|>>>".into());
    lines.push(format!("{} is the random seed", exp.base_seed));
    lines.push("0 seconds per run".into());
    lines.push("0 MB per run".into());
    let n = planners[0].per_run.len();
    if planners.iter().all(|p| p.per_run.len() == n) {
        lines.push(format!("{n} runs per planner"));
    }
    let total_s: f64 = planners
        .iter()
        .flat_map(|p| p.times_ms())
        .fold(0.0, |sum, ms| sum + ms / 1e3); // not `sum()`: that gives -0 for no runs
    lines.push(format!("{total_s} seconds spent to collect the data"));
    lines
}

/// The setup text: what the experiment was, and what the fixed header fields mean.
fn setup(exp: &OmplExperiment<'_>, planners: &[&CaseResult]) -> Vec<String> {
    let c = planners[0];
    let runs: Vec<String> = planners
        .iter()
        .map(|p| format!("{} ({} runs)", p.kind.name(), p.per_run.len()))
        .collect();
    [
        format!("Tandem experiment {}: {}", exp.name, exp.title),
        format!("case {}: scene {}, object {}", c.label, c.scene, c.object),
        format!("planners: {}", runs.join(", ")),
        format!("run i uses seed {} + i", exp.base_seed),
        "no time or memory limit (written as 0): the planners stop at their sample caps".into(),
        format!("host and date are fixed ({HOST}, {DATE}); time is the only wall-clock figure"),
    ]
    .into_iter()
    .map(|l| one_line(&l))
    .collect()
}

/// One planner's block: name, common properties, run properties, runs, `.`.
fn planner_block(lines: &mut Vec<String>, settings: &[(String, String)], p: &CaseResult) {
    lines.push(format!("geometric_{}", p.kind.name()));
    lines.push(format!("{} common properties", settings.len()));
    for (k, v) in settings {
        lines.push(format!("{} = {}", one_line(k), one_line(v)));
    }
    lines.push(format!("{} properties for each run", RUN_PROPERTIES.len()));
    lines.extend(RUN_PROPERTIES.iter().map(|s| s.to_string()));
    lines.push(format!("{} runs", p.per_run.len()));
    lines.extend(p.per_run.iter().map(run_line));
    lines.push(".".into());
}

/// A run's values in [`RUN_PROPERTIES`] order, each followed by `; ` (OMPL's separator).
fn run_line(r: &RunResult) -> String {
    let length = r.success.then_some(r.path_length);
    let values = [
        r.random_configurations.to_string(),
        r.seed.to_string(),
        real(length),
        u8::from(r.success).to_string(),
        real(r.time_ms.map(|ms| ms / 1e3)),
    ];
    values.iter().map(|v| format!("{v}; ")).collect()
}

/// A real value in its shortest round-trip form, `.` decimal, never an exponent; empty when
/// absent or not finite (OMPL's parser reads an empty value as NULL).
fn real(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => x.to_string(),
        _ => String::new(),
    }
}

/// `s` with line breaks as spaces (a header or setup line must stay one line, and a setup
/// line must not close the setup text).
fn one_line(s: &str) -> String {
    let s = s.replace(['\r', '\n'], " ");
    match s.strip_prefix("|>>>") {
        Some(rest) => format!(" |>>>{rest}"),
        None => s,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use tandem_planner::experiment::PlannerKind;

    fn run(run: u32, success: bool, time_ms: Option<f64>) -> RunResult {
        RunResult {
            run,
            seed: 3 + u64::from(run),
            success,
            random_configurations: 10 * u64::from(run + 1),
            path_length: 1.5 + f64::from(run),
            time_ms,
        }
    }

    fn case(label: &str, kind: PlannerKind, per_run: Vec<RunResult>) -> CaseResult {
        CaseResult {
            label: label.into(),
            scene: format!("scene {label}"),
            object: "cube".into(),
            kind,
            runs: per_run.len() as u32,
            success_rate: 0.0,
            per_run,
        }
    }

    fn exp(settings: &[(String, String)]) -> OmplExperiment<'_> {
        OmplExperiment {
            name: "small test",
            title: "a\ntitle",
            base_seed: 3,
            settings,
        }
    }

    #[test]
    fn one_log_per_case_with_every_planner_in_order() {
        let results = [
            case(
                "env 1",
                PlannerKind::Multilayer,
                vec![run(0, true, Some(2.0))],
            ),
            case("env3", PlannerKind::Multilayer, vec![run(0, true, None)]),
            case("env 1", PlannerKind::Rrt, vec![run(0, false, Some(500.0))]),
        ];
        let settings = [("rrt.step_size".to_string(), "0.25".to_string())];
        let logs = ompl_logs(&exp(&settings), &results);
        assert_eq!(logs.len(), 2);
        assert_eq!(
            (logs[0].slug.as_str(), logs[1].slug.as_str()),
            ("env_1", "env3")
        );
        let t = &logs[0].text;
        assert!(t.starts_with("Tandem version "), "{t}");
        assert!(
            t.contains("\nExperiment small_test-env_1\nRunning on UNKNOWN\n"),
            "{t}"
        );
        assert!(
            t.contains("\nStarting at 1970-01-01T00:00:00\n<<<|\n"),
            "{t}"
        );
        assert!(t.contains("Tandem experiment small test: a title\n"), "{t}");
        assert!(
            t.contains("\n|>>>\n3 is the random seed\n0 seconds per run\n"),
            "{t}"
        );
        assert!(
            t.contains("\n1 runs per planner\n0.502 seconds spent"),
            "{t}"
        );
        let ml = "geometric_multilayer\n1 common properties\nrrt.step_size = 0.25\n\
                  5 properties for each run\nrandom configurations INTEGER\nseed INTEGER\n\
                  solution length REAL\nsolved BOOLEAN\ntime REAL\n1 runs\n\
                  10; 3; 1.5; 1; 0.002; \n.\n";
        assert!(
            t.contains(&format!("\n2 planners\n{ml}geometric_rrt\n")),
            "{t}"
        );
        // A failed run has no solution length; an untimed run no time.
        assert!(t.ends_with("\n1 runs\n10; 3; ; 0; 0.5; \n.\n"), "{t}");
        assert!(
            logs[1].text.contains("\n10; 3; 1.5; 1; ; \n.\n"),
            "{}",
            logs[1].text
        );
    }

    #[test]
    fn run_count_is_left_out_when_planners_ran_different_numbers_of_runs() {
        let results = [
            case(
                "a",
                PlannerKind::Multilayer,
                vec![run(0, true, None), run(1, true, None)],
            ),
            case("a", PlannerKind::Rrt, vec![run(0, true, None)]),
        ];
        let logs = ompl_logs(&exp(&[]), &results);
        assert_eq!(logs.len(), 1);
        assert!(
            !logs[0].text.contains("runs per planner"),
            "{}",
            logs[0].text
        );
        assert!(
            logs[0]
                .text
                .contains("\n0 seconds spent to collect the data\n2 planners\n")
        );
        assert!(
            logs[0]
                .text
                .contains("geometric_multilayer\n0 common properties\n5 prop")
        );
    }

    #[test]
    fn slugs_are_single_tokens() {
        assert_eq!(slug("fig10"), "fig10");
        assert_eq!(slug("a b/c\u{e9}.d-e_f"), "a_b_c_.d-e_f");
        assert_eq!(slug(""), "_");
        assert_eq!(one_line("|>>>x\ny"), " |>>>x y");
    }
}
