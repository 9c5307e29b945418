//! The issue 39 target table over generated floors: identified places against the ground
//! truth, paths between pairs of rooms, model build and plan times.
//!
//! ```text
//! cargo run --release -p tandem-planner --locked --example corpus_table -- \
//!     [--kind office|office_floor|rooms|floor] [--seeds 200] [--first 0] [--pairs 20] [--verbose]
//! ```
//!
//! Per floor: the truth rooms `R` and doors `D`; *room places* are the identified places
//! tagged `room`. A truth room is *recalled* when one place covers at least half of its
//! volume and no other room by half. A door is *recalled* when the model connects its two
//! rooms (places mapped to a room when it holds half of their volume; others are connectors
//! a chain may pass) and a border lies on the door (within two cells of its opening). Pairs:
//! `--pairs` ordered pairs of distinct rooms drawn at random (all pairs first when there are
//! fewer), start and goal random free points of each; the semantic planner (one per floor,
//! prepared as the session stack prepares it) plans, and every local path is re-checked
//! densely (1 cm, 0.01 rad). One thread: the times are of an otherwise idle core.
#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]
#![allow(clippy::disallowed_methods)] // wall-clock statistics, off the deterministic path

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::collections::BTreeSet;
use std::time::Instant;
use tandem_model::interpolate;
use tandem_model::scene_generator::{GeneratedKind, GeneratorConfig, GroundTruth, generate};
use tandem_model::{BuildOptions, EnvironmentModel, Region, SeededRng};
use tandem_planner::{CollisionChecker, Plan, PlanRequest, PlannerConfig, SemanticPlanner};

struct Args {
    kind: GeneratedKind,
    seeds: u64,
    first: u64,
    pairs: usize,
    verbose: bool,
    dump: bool,
}

fn args() -> Args {
    let mut a = Args {
        kind: GeneratedKind::Office,
        seeds: 200,
        first: 0,
        pairs: 20,
        verbose: false,
        dump: false,
    };
    let v: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < v.len() {
        let next = v.get(i + 1).cloned().unwrap_or_default();
        match v[i].as_str() {
            "--kind" => {
                a.kind = match next.as_str() {
                    "rooms" => GeneratedKind::Rooms,
                    "floor" => GeneratedKind::Floor,
                    "office_floor" => GeneratedKind::OfficeFloor,
                    _ => GeneratedKind::Office,
                };
                i += 1;
            }
            "--seeds" => {
                a.seeds = next.parse().unwrap();
                i += 1;
            }
            "--first" => {
                a.first = next.parse().unwrap();
                i += 1;
            }
            "--pairs" => {
                a.pairs = next.parse().unwrap();
                i += 1;
            }
            "--verbose" => a.verbose = true,
            "--dump" => a.dump = true,
            other => panic!("unknown argument {other}"),
        }
        i += 1;
    }
    a
}

fn config(kind: GeneratedKind, seed: u64) -> GeneratorConfig {
    match kind {
        GeneratedKind::Rooms => GeneratorConfig::corpus(seed),
        GeneratedKind::Floor => GeneratorConfig::floor(seed),
        GeneratedKind::Office => GeneratorConfig::office(seed),
        GeneratedKind::OfficeFloor => GeneratorConfig::office_floor(seed),
    }
}

/// What one floor gave.
#[derive(Default)]
struct Floor {
    rooms: usize,
    doors: usize,
    places: usize,
    room_places: usize,
    rooms_recalled: usize,
    doors_recalled: usize,
    pairs_tried: usize,
    pairs_ok: usize,
    build_s: f64,
    plan_us: Vec<f64>,
    problems: Vec<String>,
}

fn room_volume(t: &GroundTruth, r: usize) -> f64 {
    t.rooms[r].boxes.iter().map(Region::volume).sum()
}

/// Rooms recalled: one place covers half of the room and no other room by half.
fn rooms_recalled(m: &EnvironmentModel, t: &GroundTruth, problems: &mut Vec<String>) -> usize {
    let vols: Vec<f64> = (0..t.rooms.len()).map(|r| room_volume(t, r)).collect();
    let mut n = 0;
    for r in 0..t.rooms.len() {
        let ok = m.places.iter().any(|p| {
            t.place_volume_in_room(r, p) >= 0.5 * vols[r]
                && (0..t.rooms.len())
                    .all(|o| o == r || t.place_volume_in_room(o, p) < 0.5 * vols[o])
        });
        if ok {
            n += 1;
        } else {
            let best = m
                .places
                .iter()
                .map(|p| t.place_volume_in_room(r, p) / vols[r])
                .fold(0.0, f64::max);
            problems.push(format!(
                "room R{r} {} not recalled (best place covers {:.0} %)",
                t.rooms[r].name,
                100.0 * best
            ));
        }
    }
    n
}

/// The room holding half of each place (`None`: a connector).
fn room_of(m: &EnvironmentModel, t: &GroundTruth) -> Vec<Option<usize>> {
    m.places
        .iter()
        .map(|p| {
            let v = p.volume();
            (0..t.rooms.len()).find(|&r| t.place_volume_in_room(r, p) >= 0.5 * v)
        })
        .collect()
}

/// Room pairs the model connects through connector places.
fn connected_pairs(m: &EnvironmentModel, map: &[Option<usize>]) -> BTreeSet<(usize, usize)> {
    let n = m.places.len();
    let mut adj = vec![Vec::new(); n];
    for b in &m.borders {
        let (x, y) = (b.places.0.index(), b.places.1.index());
        adj[x].push(y);
        adj[y].push(x);
    }
    let mut out = BTreeSet::new();
    for p in 0..n {
        let Some(rp) = map[p] else { continue };
        let mut seen = vec![false; n];
        seen[p] = true;
        let mut stack = vec![p];
        while let Some(u) = stack.pop() {
            for &v in &adj[u] {
                if seen[v] {
                    continue;
                }
                seen[v] = true;
                match map[v] {
                    None => stack.push(v),
                    Some(rv) if rv != rp => {
                        out.insert((rp.min(rv), rp.max(rv)));
                    }
                    Some(_) => stack.push(v),
                }
            }
        }
    }
    out
}

fn grown(r: &Region, m: f64) -> Region {
    Region {
        min: r.min.map(|v| v - m),
        max: r.max.map(|v| v + m),
    }
}

fn doors_recalled(m: &EnvironmentModel, t: &GroundTruth, problems: &mut Vec<String>) -> usize {
    let map = room_of(m, t);
    let pairs = connected_pairs(m, &map);
    let cell = m.free_space.min_cell_size().max();
    let mut n = 0;
    for (i, d) in t.doors.iter().enumerate() {
        let near = grown(&d.region, 2.0 * cell);
        let on = m
            .borders
            .iter()
            .any(|b| b.region.intersection(&near).is_some());
        if pairs.contains(&d.rooms) && on {
            n += 1;
        } else {
            problems.push(format!(
                "door D{i} R{}-R{} not recalled (rooms joined {}, border on it {on})",
                d.rooms.0,
                d.rooms.1,
                pairs.contains(&d.rooms)
            ));
        }
    }
    n
}

/// A free pose of the object in room `r` (identity rotation), if one is found.
fn free_point(
    m: &EnvironmentModel,
    t: &GroundTruth,
    r: usize,
    shape: &tandem_model::Shape,
    rng: &mut SeededRng,
) -> Option<Isometry3<f64>> {
    let boxes = &t.rooms[r].boxes;
    let checker = CollisionChecker::new(m, shape, 0.0, &PlannerConfig::default().rrt);
    for _ in 0..400 {
        let b = boxes[rng.index(boxes.len())];
        let p: [f64; 3] = [0, 1, 2].map(|k| rng.range(b.min[k], b.max[k]));
        let iso = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::identity(),
        );
        // More than the planner's clearance from every obstacle (the path of no length from
        // the pose to itself is certified): a start or goal closer than that is not a query
        // the planner may certify a path from.
        if checker.segment_free(&iso, &iso) {
            return Some(iso);
        }
    }
    None
}

/// The first colliding configuration of a plan, by dense re-checking (1 cm, 0.01 rad).
fn first_collision(m: &EnvironmentModel, plan: &Plan, shape: &tandem_model::Shape) -> bool {
    for step in &plan.steps {
        for w in step.path.windows(2) {
            let (Some(a), Some(b)) = (w[0].to_isometry(), w[1].to_isometry()) else {
                return true;
            };
            let dp = (b.translation.vector - a.translation.vector).norm();
            let da = a.rotation.angle_to(&b.rotation);
            let n = ((dp / 0.01).max(da / 0.01).ceil() as usize).max(1);
            for k in 0..=n {
                let q = interpolate(&a, &b, k as f64 / n as f64);
                if m.collides_at(shape, &q, plan.at_time) {
                    return true;
                }
            }
        }
    }
    false
}

fn pairs(t: &GroundTruth, want: usize, rng: &mut SeededRng) -> Vec<(usize, usize)> {
    let n = t.rooms.len();
    let mut all: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (0..n).filter(move |&b| b != a).map(move |b| (a, b)))
        .collect();
    for i in (1..all.len()).rev() {
        all.swap(i, rng.index(i + 1));
    }
    let mut out: Vec<(usize, usize)> = all.iter().copied().take(want).collect();
    while out.len() < want && !all.is_empty() {
        out.push(all[rng.index(all.len())]);
    }
    out
}

fn plan_pairs(m: &EnvironmentModel, t: &GroundTruth, want: usize, f: &mut Floor, seed: u64) {
    let object = &m.scene.objects[0];
    let planner = SemanticPlanner::new(m, PlannerConfig::default()).unwrap();
    planner.prepare(object);
    let mut rng = SeededRng::new(seed ^ 0x5eed);
    for (a, b) in pairs(t, want, &mut rng) {
        f.pairs_tried += 1;
        let (Some(from), Some(goal)) = (
            free_point(m, t, a, &object.shape, &mut rng),
            free_point(m, t, b, &object.shape, &mut rng),
        ) else {
            f.problems.push(format!("pair R{a}-R{b}: no free point"));
            continue;
        };
        let req = PlanRequest {
            object,
            from,
            goal,
            through: None,
            time: 0.0,
        };
        let t0 = Instant::now();
        let plan = planner.plan(&req, &mut SeededRng::new(rng.next_u64()));
        f.plan_us.push(t0.elapsed().as_secs_f64() * 1e6);
        match plan {
            Ok(p) if p.success && !first_collision(m, &p, &object.shape) => f.pairs_ok += 1,
            Ok(p) if p.success => f.problems.push(format!("pair R{a}-R{b}: plan collides")),
            Ok(p) => f.problems.push(format!(
                "pair R{a}-R{b} ({} - {}, {:.3?} to {:.3?}): plan unsuccessful, {} steps; failed: {}",
                t.rooms[a].name,
                t.rooms[b].name,
                from.translation.vector.as_slice(),
                goal.translation.vector.as_slice(),
                p.steps.len(),
                p.steps
                    .iter()
                    .filter(|s| !s.collision_free)
                    .map(|s| format!(
                        "step {} in {} to {:?}: {}",
                        s.index, s.place_name, s.border_label, s.choice.reason
                    ))
                    .collect::<Vec<_>>()
                    .join(" | ")
            )),
            Err(e) => f.problems.push(format!("pair R{a}-R{b}: {e}")),
        }
    }
}

fn dump(m: &EnvironmentModel, t: &GroundTruth) {
    for (i, r) in t.rooms.iter().enumerate() {
        eprintln!(
            "R{i} {}: {:?}",
            r.name,
            r.boxes.iter().map(|b| (b.min, b.max)).collect::<Vec<_>>()
        );
    }
    for p in &m.places {
        eprintln!(
            "{} {:?} {:?} {:?} cluttered {}",
            p.name, p.tags, p.region.min, p.region.max, p.cluttered
        );
    }
}

fn run_floor(kind: GeneratedKind, seed: u64, want: usize, show: bool) -> Floor {
    let g = generate(&config(kind, seed));
    let scene = g.parse().unwrap();
    if show {
        std::fs::write(format!("/tmp/dump_{seed}.toml"), &g.toml).unwrap();
        let fs = tandem_model::FreeSpace::build(&scene.workspace, &scene.obstacles, scene.min_cell);
        let params =
            tandem_model::IdentificationParams::from_scene(&scene.identification, &fs, 0.5, 0.2);
        for p in tandem_model::identify_places(&fs, &params) {
            eprintln!("id room {} {:?} {:?}", p.room, p.region.min, p.region.max);
        }
    }
    let t0 = Instant::now();
    let m = match EnvironmentModel::build(scene, &BuildOptions::default()) {
        Ok(m) => m,
        Err(e) => {
            return Floor {
                rooms: g.truth.rooms.len(),
                doors: g.truth.doors.len(),
                pairs_tried: want,
                problems: vec![format!("model: {e}")],
                ..Floor::default()
            };
        }
    };
    let mut f = Floor {
        build_s: t0.elapsed().as_secs_f64(),
        rooms: g.truth.rooms.len(),
        doors: g.truth.doors.len(),
        places: m.places.len(),
        room_places: m
            .places
            .iter()
            .filter(|p| p.tags.iter().any(|t| t == "room"))
            .count(),
        ..Floor::default()
    };
    let mut problems = Vec::new();
    f.rooms_recalled = rooms_recalled(&m, &g.truth, &mut problems);
    f.doors_recalled = doors_recalled(&m, &g.truth, &mut problems);
    f.problems = problems;
    plan_pairs(&m, &g.truth, want, &mut f, seed);
    if show {
        dump(&m, &g.truth);
    }
    f
}

fn pct(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 - 1.0) * q).round() as usize]
}

fn main() {
    let a = args();
    let mut floors = Vec::new();
    for seed in a.first..a.first + a.seeds {
        let f = run_floor(a.kind, seed, a.pairs, a.dump);
        if a.verbose && !f.problems.is_empty() {
            eprintln!(
                "seed {seed}: {} rooms, {} doors, {} places ({} room places)",
                f.rooms, f.doors, f.places, f.room_places
            );
            for p in &f.problems {
                eprintln!("    {p}");
            }
        }
        floors.push(f);
    }
    let sum = |g: &dyn Fn(&Floor) -> usize| floors.iter().map(g).sum::<usize>();
    let (rooms, doors) = (sum(&|f| f.rooms), sum(&|f| f.doors));
    let n = floors.len() as f64;
    let mean = |g: &dyn Fn(&Floor) -> f64| floors.iter().map(g).sum::<f64>() / n;
    let mut builds: Vec<f64> = floors.iter().map(|f| f.build_s).collect();
    builds.sort_by(f64::total_cmp);
    let mut plans: Vec<f64> = floors
        .iter()
        .flat_map(|f| f.plan_us.iter().copied())
        .collect();
    plans.sort_by(f64::total_cmp);
    let (tried, ok) = (sum(&|f| f.pairs_tried), sum(&|f| f.pairs_ok));
    let worst = floors
        .iter()
        .map(|f| f.room_places as f64 / f.rooms as f64)
        .fold(0.0, f64::max);
    println!(
        "| {} floors ({:?}, seeds {}..{}) | value | target |",
        floors.len(),
        a.kind,
        a.first,
        a.first + a.seeds
    );
    println!("|---|---|---|");
    println!("| truth rooms / doors | {rooms} / {doors} | |");
    println!(
        "| room places per truth room (mean of floors; pooled; worst floor) | {:.3}; {:.3}; {:.2} | <= 1.2 |",
        mean(&|f| f.room_places as f64 / f.rooms as f64),
        sum(&|f| f.room_places) as f64 / rooms as f64,
        worst
    );
    println!(
        "| places per truth room or door (mean; pooled) | {:.3}; {:.3} | <= 1.3 |",
        mean(&|f| f.places as f64 / (f.rooms + f.doors) as f64),
        sum(&|f| f.places) as f64 / (rooms + doors) as f64
    );
    println!(
        "| room recall | {}/{rooms} = {:.3} | >= 0.95 |",
        sum(&|f| f.rooms_recalled),
        sum(&|f| f.rooms_recalled) as f64 / rooms as f64
    );
    println!(
        "| door recall | {}/{doors} = {:.3} | 1.0 |",
        sum(&|f| f.doors_recalled),
        sum(&|f| f.doors_recalled) as f64 / doors as f64
    );
    println!("| room pairs planned and re-checked free | {ok}/{tried} | all |");
    println!(
        "| model build s (p50; p99; max) | {:.3}; {:.3}; {:.3} | <= 0.5 (60 x 40 m) |",
        pct(&builds, 0.5),
        pct(&builds, 0.99),
        builds.last().copied().unwrap_or(f64::NAN)
    );
    println!(
        "| plan µs, prepared planner (p50; p99; max) | {:.0}; {:.0}; {:.0} | p99 <= 1000 |",
        pct(&plans, 0.5),
        pct(&plans, 0.99),
        plans.last().copied().unwrap_or(f64::NAN)
    );
    let bad: Vec<u64> = floors
        .iter()
        .enumerate()
        .filter(|(_, f)| !f.problems.is_empty())
        .map(|(i, _)| a.first + i as u64)
        .collect();
    println!("\nfloors with a problem ({}): {bad:?}", bad.len());
}
