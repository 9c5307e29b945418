//! `tandem scene generate`: a generated scene with ground truth (see
//! `tandem_model::scene_generator`).

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tandem_model::scene_generator::{GeneratedKind, GeneratorConfig, generate};

/// Layout kind on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KindArg {
    /// Rooms on a 4–20 m floor (grids, splits, corridors, L-shaped rooms).
    Rooms,
    /// The large variant: a 60 × 40 × 3 m building floor with thousands of wall boxes.
    Floor,
    /// Rooms as a scan of a used office: open-plan and L-shaped rooms, clutter, enclosures
    /// (a pierced lid and a slot), ragged walls, bumps, speckle, missing wall pieces.
    Office,
    /// The large floor as a cluttered, scanned office.
    #[value(name = "office_floor")]
    OfficeFloor,
}

/// Arguments of `tandem scene generate`.
#[derive(Clone, Debug, clap::Args)]
pub struct GenerateArgs {
    /// Layout kind.
    #[arg(long, value_enum, default_value = "rooms")]
    pub kind: KindArg,
    /// Seed: the same seed gives the same bytes on every machine.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Storeys, joined by one hatch per slab.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub floors: u32,
    /// Write the scene here (its mesh files go next to it); default: standard output (mesh
    /// files, if any, then go to the current folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the ground truth (rooms, doors, object) as JSON.
    #[arg(long)]
    pub truth: Option<PathBuf>,
}

/// Runs `tandem scene generate`; returns what to print on standard output.
pub fn generate_cmd(args: &GenerateArgs) -> Result<String> {
    let kind = match args.kind {
        KindArg::Rooms => GeneratedKind::Rooms,
        KindArg::Floor => GeneratedKind::Floor,
        KindArg::Office => GeneratedKind::Office,
        KindArg::OfficeFloor => GeneratedKind::OfficeFloor,
    };
    let g = generate(&GeneratorConfig {
        kind,
        seed: args.seed,
        floors: args.floors,
    });
    let dir = match &args.out {
        Some(out) => out.parent().unwrap_or(Path::new("")).to_path_buf(),
        None => PathBuf::new(),
    };
    for (name, bytes) in &g.meshes {
        let path = dir.join(name);
        write(&path, bytes)?;
        eprintln!("wrote mesh {}", path.display());
    }
    if let Some(path) = &args.truth {
        let json = serde_json::to_string_pretty(&g.truth)? + "\n";
        write(path, json.as_bytes())?;
        eprintln!("wrote ground truth {}", path.display());
    }
    match &args.out {
        Some(out) => {
            write(out, g.toml.as_bytes())?;
            Ok(format!(
                "wrote {} ({} rooms, {} doors)\n",
                out.display(),
                g.truth.rooms.len(),
                g.truth.doors.len()
            ))
        }
        None => Ok(g.toml),
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create folder {}", dir.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}
