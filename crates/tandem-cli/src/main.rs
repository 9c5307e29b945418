//! The `tandem` command line.
//!
//! Run without arguments it runs the demo on the built-in default scene. See `tandem --help`.

mod demo;
mod plan_cmd;
mod record_tools;
mod replay_cmd;
mod run;
mod scene_check;
mod scene_io;
mod study_cmd;
mod view_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::collections::BTreeMap;
use std::net::SocketAddr;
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
        /// Scene file (default: the built-in environment 1).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Manipulated object.
        #[arg(long, default_value = "cube")]
        object: String,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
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
    },
    /// Run a session and record it to MCAP.
    Run {
        /// Scene file (default: the built-in environment 1).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Manipulated object.
        #[arg(long, default_value = "cube")]
        object: String,
        /// Device: the simulated operator or a UDP device.
        #[arg(long, value_enum, default_value = "sim")]
        device: run::Device,
        /// Operator script (simulated device).
        #[arg(long)]
        script: Option<PathBuf>,
        /// Stop after this much session time, seconds.
        #[arg(long, default_value_t = 120.0)]
        duration: f64,
        /// Seed of the session.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Tick rate, Hz (default 1000).
        #[arg(long)]
        rate: Option<f64>,
        /// Session configuration override (TOML, same shape as the recorded config).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The recording to write.
        #[arg(long)]
        record: PathBuf,
        /// Pace the simulated operator at real time.
        #[arg(long)]
        realtime: bool,
        /// UDP address to listen on (device udp).
        #[arg(long, default_value = "127.0.0.1:47800")]
        bind: SocketAddr,
        /// No live status line.
        #[arg(long)]
        quiet: bool,
        /// A label `KEY=VALUE` stored in the recording (repeatable).
        #[arg(long = "label")]
        labels: Vec<String>,
        /// Also stream the live session to Rerun: `--view` spawns a viewer, `--view URL`
        /// connects to a running one (e.g. rerun+http://127.0.0.1:9876/proxy).
        #[arg(long, num_args = 0..=1, default_missing_value = "spawn")]
        view: Option<String>,
    },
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
    Replay {
        /// A recording, or folders / several recordings for a batch.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Configuration override (TOML).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Write the replayed session to this recording (single file only).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Report: `.json` or `.md` for one recording, the summary `.csv` for a batch.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Take the K-th of N deterministic slices (`K/N`); `slurm` for the task of a whole job
        /// array; `slurm/N` for task K of `--array=1-N` (also right when re-running some tasks).
        #[arg(long)]
        shard: Option<String>,
        /// Worker threads for a batch.
        #[arg(long, default_value_t = default_threads())]
        threads: usize,
        /// Exit with status 3 unless every replay is bit-identical.
        #[arg(long)]
        require_identical: bool,
    },
    /// Show recordings in Rerun: save an .rrd, spawn a viewer, or stream to one.
    View {
        /// One recording, or several to compare on one timeline under separate roots.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Save to this .rrd file.
        #[arg(long)]
        save: Option<PathBuf>,
        /// Spawn a Rerun viewer (`rerun` on the PATH).
        #[arg(long)]
        spawn: bool,
        /// Stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
        #[arg(long)]
        connect: Option<String>,
        /// Rate of per-tick data in the viewer, Hz (the recording keeps every tick).
        #[arg(long, default_value_t = 50.0)]
        view_rate: f64,
    },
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
}

#[derive(Subcommand)]
enum StudyCommand {
    /// Run a participant's trial sequence (resumes at the first unfinished trial).
    Run {
        /// The study file (experiments/studies/*.toml).
        study: PathBuf,
        /// Participant id, e.g. P07.
        #[arg(long)]
        participant: String,
        /// Device: the simulated operator or a UDP device.
        #[arg(long, value_enum, default_value = "sim")]
        device: run::Device,
        /// Do not pause between trials.
        #[arg(long)]
        unattended: bool,
        /// Overwrite a participant that already finished.
        #[arg(long)]
        force: bool,
        /// Root folder of the recordings.
        #[arg(long, default_value = "recordings")]
        recordings: PathBuf,
    },
    /// Gather a study's recordings into tables and plots.
    Report {
        /// The study file.
        study: PathBuf,
        /// Replay every recording with this configuration variant first.
        #[arg(long)]
        replay_config: Option<PathBuf>,
        /// Root folder of the recordings.
        #[arg(long, default_value = "recordings")]
        recordings: PathBuf,
        /// Folder for the report (default: recordings/<study>/report).
        #[arg(long)]
        out: Option<PathBuf>,
    },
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

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn main() -> std::process::ExitCode {
    match run_cli(Cli::parse()) {
        Ok(code) => std::process::ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn parse_labels(labels: &[String]) -> Result<BTreeMap<String, String>> {
    labels
        .iter()
        .map(|l| {
            l.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .ok_or_else(|| anyhow::anyhow!("label '{l}' is not KEY=VALUE"))
        })
        .collect()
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
        Some(Command::Plan {
            scene,
            object,
            seed,
            planner,
            fit_aware,
            json,
        }) => {
            let kind = match planner {
                PlannerArg::Multilayer => tandem_planner::experiment::PlannerKind::Multilayer,
                PlannerArg::Rrt => tandem_planner::experiment::PlannerKind::Rrt,
            };
            print!(
                "{}",
                plan_cmd::plan_cmd(scene.as_deref(), &object, seed, kind, fit_aware, json)?
            );
            Ok(0)
        }
        Some(Command::Experiment {
            file,
            runs,
            out,
            threads,
        }) => {
            print!(
                "{}",
                plan_cmd::experiment_cmd(&file, runs, out.as_deref(), threads)?
            );
            Ok(0)
        }
        Some(Command::Run {
            scene,
            object,
            device,
            script,
            duration,
            seed,
            rate,
            config,
            record,
            realtime,
            bind,
            quiet,
            labels,
            view,
        }) => {
            let stop = Arc::new(AtomicBool::new(false));
            let s2 = Arc::clone(&stop);
            ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
                .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
            let args = run::RunArgs {
                scene,
                object,
                device,
                script,
                duration,
                seed,
                rate,
                config,
                record,
                realtime,
                bind,
                status: !quiet,
                labels: parse_labels(&labels)?,
                view,
            };
            let rep = run::run(&args, &stop)?;
            println!(
                "recorded {} ticks ({:.3} s of session time) to {}; ended by {}; goal {}; {} plans; {} inputs rejected",
                rep.ticks,
                rep.duration_s,
                rep.recording.display(),
                rep.ended_by,
                if rep.goal_reached {
                    "reached"
                } else {
                    "not reached"
                },
                rep.plans,
                rep.rejected
            );
            if let Some(b) = &rep.bridge {
                println!("device bridge: {b:?}");
            }
            Ok(0)
        }
        Some(Command::Info { file, json }) => {
            print!("{}", record_tools::info_cmd(&file, json)?);
            if json {
                println!();
            }
            Ok(0)
        }
        Some(Command::Recover { input, output }) => {
            print!("{}", record_tools::recover_cmd(&input, &output)?);
            Ok(0)
        }
        Some(Command::Replay {
            inputs,
            config,
            out,
            report,
            shard,
            threads,
            require_identical,
        }) => {
            let (text, identical) = replay_cmd::replay_cmd(&replay_cmd::ReplayArgs {
                inputs,
                config,
                out,
                report,
                shard,
                threads,
            })?;
            print!("{text}");
            Ok(if require_identical && !identical {
                3
            } else {
                0
            })
        }
        Some(Command::View {
            inputs,
            save,
            spawn,
            connect,
            view_rate,
        }) => {
            print!(
                "{}",
                view_cmd::view_cmd(&view_cmd::ViewArgs {
                    inputs,
                    save,
                    spawn,
                    connect,
                    view_rate,
                })?
            );
            Ok(0)
        }
        Some(Command::Study {
            command:
                StudyCommand::Run {
                    study,
                    participant,
                    device,
                    unattended,
                    force,
                    recordings,
                },
        }) => {
            print!(
                "{}",
                study_cmd::study_run(&study_cmd::StudyRunArgs {
                    study,
                    participant,
                    device,
                    unattended,
                    force,
                    recordings,
                })?
            );
            Ok(0)
        }
        Some(Command::Study {
            command:
                StudyCommand::Report {
                    study,
                    replay_config,
                    recordings,
                    out,
                },
        }) => {
            print!(
                "{}",
                study_cmd::study_report(&study_cmd::StudyReportArgs {
                    study,
                    replay_config,
                    recordings,
                    out,
                })?
            );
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
