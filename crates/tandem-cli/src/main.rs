//! The `tandem` command line.
//!
//! Run without arguments it runs the demo on the built-in default scene. See `tandem --help`.

mod args;
mod demo;
mod doctor_cmd;
mod exit;
mod export_cmd;
mod plan_cmd;
mod progress;
mod prompt;
mod record_tools;
mod replay_cmd;
mod run;
mod scene_check;
mod scene_generate;
mod scene_io;
mod study_cmd;
mod view_cmd;

use anyhow::Result;
use args::{SetupArgs, default_threads};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "tandem",
    version,
    about = "Run, record, replay and view human-in-the-loop path-planning trials",
    long_about = "Run without a command to run the demo: a simulated trial in the paper's \
environment 1, recorded to MCAP, replayed bit-identical, and converted to a Rerun file."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The demo: simulate, record, replay, convert (what `tandem` alone runs).
    Demo {
        /// Folder for the files it writes.
        #[arg(long, default_value = "tandem-demo")]
        out: PathBuf,
    },
    /// Scene files.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
    /// Plan once and print the plan.
    Plan {
        #[command(flatten)]
        setup: SetupArgs,
        /// Planner.
        #[arg(long, value_enum, default_value = "multilayer")]
        planner: PlannerArg,
        /// Fit-aware shape semantics (geometric compatibility of holes).
        #[arg(long)]
        fit_aware: bool,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// Run a planning experiment (e.g. experiments/fig10.toml) and write its tables and chart.
    Experiment {
        /// The experiment file.
        file: PathBuf,
        /// Override the number of runs per case.
        #[arg(long)]
        runs: Option<u32>,
        /// Output folder (default: the file's `output`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (runs are seeded and independent: results do not depend on it).
        #[arg(long, default_value_t = default_threads())]
        threads: usize,
        /// Also write the runs as OMPL benchmark logs (for `ompl_benchmark_statistics` and
        /// Planner Arena). OMPL holds one problem per log: one log per case, this file when
        /// the experiment has one case, else OUT-<label>.<ext> beside it per case. Host and
        /// date are fixed (UNKNOWN, 1970-01-01T00:00:00): the times are the only figures
        /// that change from one run of the experiment to the next.
        #[arg(long, value_name = "OUT.log")]
        ompl_log: Option<PathBuf>,
    },
    /// Run a session and record it to MCAP.
    Run(run::RunCmd),
    /// Summarise a recording (like `ros2 bag info`).
    Info {
        /// The recording.
        file: PathBuf,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// Rebuild a valid, indexed MCAP file from a damaged one.
    Recover {
        /// The damaged recording.
        input: PathBuf,
        /// The recovered file to write.
        output: PathBuf,
    },
    /// Re-run the planner stack against recordings and compare.
    Replay(replay_cmd::ReplayArgs),
    /// Fit a participant model to a recording: compliance, reaction delay, speed, noise, turn
    /// gain, own intents and route, with the fit's quality.
    Fit {
        /// The recording.
        file: PathBuf,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// The health of a trial's loop: tick rate, jitter, gaps, refused inputs, dropped packets,
    /// against thresholds (exit code 7 when one is violated).
    Doctor(doctor_cmd::DoctorArgs),
    /// Per-tick tables of recordings as CSV or Parquet (a folder: one dataset, study labels
    /// as columns).
    Export(export_cmd::ExportArgs),
    /// Show recordings in Rerun: save an .rrd, spawn a viewer, or stream to one.
    View(view_cmd::ViewArgs),
    /// Studies: trial sequences per participant, and their reports.
    Study {
        #[command(subcommand)]
        command: StudyCommand,
    },
    /// Reports.
    Report {
        #[command(subcommand)]
        command: ReportCommand,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum PlannerArg {
    /// Semantic + topological + geometric (the paper's planner).
    Multilayer,
    /// RRT over the whole workspace (the baseline).
    Rrt,
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Validate a scene and print its model (places, borders, graph edges, octree).
    Check {
        /// The scene file (TOML).
        file: PathBuf,
        /// Print one JSON object with keys places, borders, edges, octree.
        #[arg(long)]
        json: bool,
    },
    /// Generate a scene with its ground truth (rooms, doors) for testing place identification.
    Generate(scene_generate::GenerateArgs),
}

#[derive(Subcommand)]
enum StudyCommand {
    /// Run a participant's trial sequence (resumes at the first unfinished trial).
    Run(study_cmd::StudyRunArgs),
    /// Gather a study's recordings into tables and plots.
    Report(study_cmd::StudyReportArgs),
}

#[derive(Subcommand)]
enum ReportCommand {
    /// Join shard reports into the summary a single machine would have written.
    Merge {
        /// Folder holding `*.shard-K-of-N.json` files.
        dir: PathBuf,
        /// Write the merged CSV here (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() -> std::process::ExitCode {
    match run_cli(Cli::parse()) {
        Ok(code) => std::process::ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {}", exit::message(&e));
            std::process::ExitCode::from(exit::ERROR)
        }
    }
}

fn run_cli(cli: Cli) -> Result<u8> {
    match cli.command {
        None => {
            demo::demo(&PathBuf::from("tandem-demo"))?;
            Ok(0)
        }
        Some(Command::Demo { out }) => {
            demo::demo(&out)?;
            Ok(0)
        }
        Some(Command::Scene {
            command: SceneCommand::Check { file, json },
        }) => {
            let model = scene_io::build_model(scene_io::load_scene(&file)?)?;
            if json {
                println!("{}", scene_check::render_json(&model)?);
            } else {
                print!("{}", scene_check::render_text(&model));
            }
            Ok(0)
        }
        Some(Command::Scene {
            command: SceneCommand::Generate(args),
        }) => {
            print!("{}", scene_generate::generate_cmd(&args)?);
            Ok(0)
        }
        Some(Command::Plan {
            setup:
                SetupArgs {
                    scene,
                    object,
                    seed,
                },
            planner,
            fit_aware,
            json,
        }) => {
            let kind = match planner {
                PlannerArg::Multilayer => tandem_planner::experiment::PlannerKind::Multilayer,
                PlannerArg::Rrt => tandem_planner::experiment::PlannerKind::Rrt,
            };
            let (text, success) =
                plan_cmd::plan_cmd(scene.as_deref(), &object, seed, kind, fit_aware, json)?;
            print!("{text}");
            Ok(if success { exit::OK } else { exit::NO_PATH })
        }
        Some(Command::Experiment {
            file,
            runs,
            out,
            threads,
            ompl_log,
        }) => {
            let outputs = plan_cmd::ExperimentOutputs {
                out: out.as_deref(),
                ompl_log: ompl_log.as_deref(),
            };
            print!(
                "{}",
                plan_cmd::experiment_cmd(&file, runs, outputs, threads)?
            );
            Ok(0)
        }
        Some(Command::Run(c)) => {
            let stop = Arc::new(AtomicBool::new(false));
            let s2 = Arc::clone(&stop);
            ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
                .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
            let report = run::run_cmd(&c, &stop)?;
            print!("{}", run::report_text(&report));
            Ok(exit::for_session_end(&report.ended_by))
        }
        Some(Command::Info { file, json }) => {
            print!("{}", record_tools::info_cmd(&file, json)?);
            if json {
                println!();
            }
            Ok(0)
        }
        Some(Command::Recover { input, output }) => {
            let (text, kept) = record_tools::recover_cmd(&input, &output)?;
            print!("{text}");
            Ok(if kept > 0 {
                exit::OK
            } else {
                exit::NOTHING_RECOVERED
            })
        }
        Some(Command::Replay(a)) => {
            let (text, identical) = replay_cmd::replay_cmd(&a)?;
            print!("{text}");
            Ok(if a.require_reliable && a.closed_loop && !identical {
                exit::UNRELIABLE
            } else if a.require_identical && !identical {
                exit::DIVERGED
            } else {
                exit::OK
            })
        }
        Some(Command::Fit { file, json }) => {
            println!("{}", replay_cmd::fit_cmd(&file, json)?);
            Ok(exit::OK)
        }
        Some(Command::Doctor(a)) => {
            let (text, healthy) = doctor_cmd::doctor_cmd(&a)?;
            print!("{text}");
            Ok(if healthy { exit::OK } else { exit::UNHEALTHY })
        }
        Some(Command::Export(a)) => {
            print!("{}", export_cmd::export_cmd(&a)?);
            Ok(exit::OK)
        }
        Some(Command::View(a)) => {
            print!("{}", view_cmd::view_cmd(&a)?);
            Ok(0)
        }
        Some(Command::Study {
            command: StudyCommand::Run(a),
        }) => {
            let outcome = study_cmd::study_run(&a)?;
            print!("{}", outcome.text);
            Ok(if outcome.interrupted {
                exit::INTERRUPTED
            } else {
                exit::OK
            })
        }
        Some(Command::Study {
            command: StudyCommand::Report(a),
        }) => {
            print!("{}", study_cmd::study_report(&a)?);
            Ok(0)
        }
        Some(Command::Report {
            command: ReportCommand::Merge { dir, out },
        }) => {
            print!("{}", replay_cmd::merge_cmd(&dir, out.as_deref())?);
            Ok(0)
        }
    }
}
