//! The `tandem` command line.
//!
//! Run without arguments it builds the model of the built-in default scene and prints its
//! summary (later: the full demo). See `tandem --help`.

mod scene_check;
mod scene_io;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "tandem", version, about = "Run, record, replay and view human-in-the-loop path-planning trials")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Scene files.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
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

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => {
            let scene = scene_io::default_scene()?;
            let model = scene_io::build_model(scene)?;
            print!("{}", scene_check::render_text(&model));
            Ok(())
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
            Ok(())
        }
    }
}
