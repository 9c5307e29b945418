//! Planning benchmarks: coarse planning alone (target < 20 µs) and full planning, coarse + fine
//! (target p99 < 1 ms), on the paper scenes and the four-room office (identified places, issue 17's
//! comparison with OMPL). Criterion reports the median; the p99 is measured here over 2000 runs
//! with `Instant` (printed before criterion's output). "Full" reuses one planner, so its fit-test
//! cache is warm; "cold" builds a new planner for each of 200 plans, so the fit tests of the holes
//! crossed are included.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;
use tandem_model::{BuildOptions, EnvironmentModel, Scene, SeededRng, SemanticInterpreter};
use tandem_planner::work::Work;
use tandem_planner::{
    PlanRequest, PlannerConfig, Progress, SemanticPlanner, TopologicalPlanner, TopologicalQuery,
};

/// The session's default planning work per tick (`tandem_session::PLAN_WORK_PER_TICK`;
/// the session crate is not a dependency of the planner's benches).
const BUDGET: u64 = 200;

/// Times of the slices of one plan made in slices of `BUDGET` units (each the least of
/// `REPEAT` identical runs, so that another process's preemption is not counted), and the
/// plan's total units.
fn slices(sp: &SemanticPlanner<'_>, req: &PlanRequest<'_>, seed: u64) -> (Vec<f64>, u64) {
    const REPEAT: usize = 3;
    let mut best: Vec<f64> = Vec::new();
    let mut units = 0;
    for _ in 0..REPEAT {
        let mut rng = SeededRng::new(seed);
        let mut job = sp.start(req);
        let mut k = 0;
        loop {
            let mut work = Work::new(BUDGET);
            let t = Instant::now();
            let p = job.advance(sp, req.object, &mut work, &mut rng);
            let us = t.elapsed().as_secs_f64() * 1e6;
            match best.get_mut(k) {
                Some(b) => *b = b.min(us),
                None => best.push(us),
            }
            k += 1;
            if let Progress::Ready(_) = p {
                break;
            }
        }
        units = job.spent();
    }
    (best, units)
}

/// Per-slice and per-plan figures of many plans: slice times (µs), units and slice counts.
#[derive(Default)]
struct Sliced {
    slice_us: Vec<f64>,
    units: Vec<f64>,
    count: Vec<f64>,
}

impl Sliced {
    fn add(&mut self, (times, units): (Vec<f64>, u64)) {
        self.count.push(times.len() as f64);
        self.slice_us.extend(times);
        self.units.push(units as f64);
    }

    fn row(&self) -> String {
        format!(
            "{:>9.0} {:>9.0} {:>7.0} {:>9.1} {:>9.1} {:>9.1}",
            percentile(self.units.clone(), 0.5),
            percentile(self.units.clone(), 1.0),
            percentile(self.count.clone(), 1.0),
            percentile(self.slice_us.clone(), 0.5),
            percentile(self.slice_us.clone(), 0.99),
            percentile(self.slice_us.clone(), 1.0),
        )
    }
}

const SLICED_HEADER: &str = "units p50 units max slices slice p50 slice p99 slice max";

/// The model of scene `name`: a paper scene of `experiments/scenes/`, or the four-room office
/// of the model's tests (no declared places: they are identified).
fn load(name: &str) -> EnvironmentModel {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = if name == "four_rooms" {
        root.join("crates/tandem-model/tests/scenes")
    } else {
        root.join("experiments/scenes")
    };
    let path = dir.join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut resolve = |m: &str| std::fs::read(dir.join(m)).map_err(|e| e.to_string());
    let scene = Scene::parse(&path.display().to_string(), &text, &mut resolve).unwrap();
    EnvironmentModel::build(scene, &BuildOptions::default()).unwrap()
}

const CASES: [(&str, &str); 6] = [
    ("env1", "cube"),
    ("env2", "cube"),
    ("env3", "cube"),
    ("env4", "cube"),
    ("shapes", "triangle"),
    ("four_rooms", "cube"),
];

fn p(iso: &nalgebra::Isometry3<f64>) -> [f64; 3] {
    let v = iso.translation.vector;
    [v.x, v.y, v.z]
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

fn bench(c: &mut Criterion) {
    let models: Vec<(&str, &str, EnvironmentModel)> =
        CASES.iter().map(|(s, o)| (*s, *o, load(s))).collect();
    println!(
        "{:<10} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14} {:>10}",
        "scene",
        "coarse p50 µs",
        "coarse p99 µs",
        "full p50 µs",
        "full p99 µs",
        "cold p50 µs",
        "cold p99 µs",
        "succ"
    );
    for (scene, obj, m) in &models {
        let o = m.object(obj).unwrap();
        let tp = TopologicalPlanner::new(m, SemanticInterpreter::default());
        let q = TopologicalQuery::new(p(&o.start), p(&o.goal), o.shape_tag.as_deref());
        let sp = SemanticPlanner::new(m, PlannerConfig::default()).unwrap();
        let req = PlanRequest::new(o);
        let mut coarse = Vec::with_capacity(2000);
        let mut full = Vec::with_capacity(2000);
        let mut ok = 0;
        for i in 0..2000u64 {
            let t = Instant::now();
            black_box(tp.plan(black_box(&q)).unwrap());
            coarse.push(t.elapsed().as_secs_f64() * 1e6);
            let mut rng = SeededRng::new(i);
            let t = Instant::now();
            let plan = sp.plan(black_box(&req), &mut rng).unwrap();
            full.push(t.elapsed().as_secs_f64() * 1e6);
            ok += usize::from(plan.success);
        }
        // A cold planner each time: the fit tests of the holes crossed are included.
        let mut cold = Vec::with_capacity(200);
        for i in 0..200u64 {
            let mut rng = SeededRng::new(i);
            let t = Instant::now();
            let sp = SemanticPlanner::new(m, PlannerConfig::default()).unwrap();
            black_box(sp.plan(black_box(&req), &mut rng).unwrap());
            cold.push(t.elapsed().as_secs_f64() * 1e6);
        }
        println!(
            "{scene:<10} {:>14.2} {:>14.2} {:>14.1} {:>14.1} {:>14.1} {:>14.1} {:>9.1}%",
            percentile(coarse.clone(), 0.5),
            percentile(coarse, 0.99),
            percentile(full.clone(), 0.5),
            percentile(full, 0.99),
            percentile(cold.clone(), 0.5),
            percentile(cold, 0.99),
            100.0 * ok as f64 / 2000.0
        );
    }
    println!(
        "\nplans in slices of {BUDGET} work units (what a 1 kHz tick waits for; each slice the least of 3 runs; 200 seeds)"
    );
    println!("{:<10} {SLICED_HEADER}", "scene");
    for (scene, obj, m) in &models {
        let o = m.object(obj).unwrap();
        let sp = SemanticPlanner::new(m, PlannerConfig::default()).unwrap();
        sp.prepare(o);
        let req = PlanRequest::new(o);
        let mut sl = Sliced::default();
        for i in 0..200u64 {
            sl.add(slices(&sp, &req, i));
        }
        println!("{scene:<10} {}", sl.row());
    }
    generated_floors();
    for (scene, obj, m) in &models {
        let o = m.object(obj).unwrap();
        let tp = TopologicalPlanner::new(m, SemanticInterpreter::default());
        let q = TopologicalQuery::new(p(&o.start), p(&o.goal), o.shape_tag.as_deref());
        c.bench_function(&format!("coarse/{scene}"), |b| {
            b.iter(|| tp.plan(black_box(&q)).unwrap())
        });
        let sp = SemanticPlanner::new(m, PlannerConfig::default()).unwrap();
        let req = PlanRequest::new(o);
        let mut seed = 0u64;
        c.bench_function(&format!("full/{scene}"), |b| {
            b.iter(|| {
                seed += 1;
                sp.plan(black_box(&req), &mut SeededRng::new(seed)).unwrap()
            })
        });
    }
}

/// The generated office floors (issue 39): the object's own query on office corpus seeds
/// 0..10 and the cluttered 60 x 40 m office floor 0, 200 warm plans (one prepared planner, as
/// the session stack holds it) and 20 cold ones (a new planner each time) per floor.
fn generated_floors() {
    use tandem_model::scene_generator::{GeneratorConfig, generate};
    let mut cfgs: Vec<GeneratorConfig> = (0..10).map(GeneratorConfig::office).collect();
    cfgs.extend((0..3).map(GeneratorConfig::office_floor));
    let mut sliced_rows = Vec::new();
    println!(
        "{:<26} {:>12} {:>12} {:>12} {:>12} {:>8}",
        "generated floor", "full p50 µs", "full p99 µs", "cold p50 µs", "cold p99 µs", "succ"
    );
    for cfg in cfgs {
        let g = generate(&cfg);
        let Ok(m) = EnvironmentModel::build(g.parse().unwrap(), &BuildOptions::default()) else {
            println!("{:<26} model build failed", g.name);
            continue;
        };
        let o = &m.scene.objects[0];
        let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
        sp.prepare(o);
        let req = PlanRequest::new(o);
        let (mut full, mut cold, mut ok) = (Vec::new(), Vec::new(), 0);
        for i in 0..200u64 {
            let t = Instant::now();
            let plan = sp.plan(black_box(&req), &mut SeededRng::new(i));
            full.push(t.elapsed().as_secs_f64() * 1e6);
            ok += usize::from(plan.is_ok_and(|p| p.success));
        }
        for i in 0..20u64 {
            let t = Instant::now();
            let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
            black_box(sp.plan(black_box(&req), &mut SeededRng::new(i)).ok());
            cold.push(t.elapsed().as_secs_f64() * 1e6);
        }
        println!(
            "{:<26} {:>12.1} {:>12.1} {:>12.1} {:>12.1} {:>7.1}%",
            g.name,
            percentile(full.clone(), 0.5),
            percentile(full, 0.99),
            percentile(cold.clone(), 0.5),
            percentile(cold, 0.99),
            100.0 * ok as f64 / 200.0
        );
        let mut own = Sliced::default();
        for i in 0..50u64 {
            own.add(slices(&sp, &req, i));
        }
        let mut pairs = Sliced::default();
        let mut rng = SeededRng::new(39);
        for i in 0..20u64 {
            if let Some(req) = random_query(&m, o, &mut rng) {
                pairs.add(slices(&sp, &req, i));
            }
        }
        sliced_rows.push(format!("{:<26} {}", g.name, own.row()));
        sliced_rows.push(format!("{:<26} {}", "  20 place pairs", pairs.row()));
    }
    println!(
        "\ngenerated floors in slices of {BUDGET} work units: the object's query (50 seeds), then 20 \
         queries between random free points of two random places (re-plans across the floor)"
    );
    println!("{:<26} {SLICED_HEADER}", "generated floor");
    for r in sliced_rows {
        println!("{r}");
    }
}

/// A query between free points of two random places of `m` (identity orientation), if
/// found in 200 draws each.
fn random_query<'a>(
    m: &EnvironmentModel,
    o: &'a tandem_model::ManipulatedObject,
    rng: &mut SeededRng,
) -> Option<PlanRequest<'a>> {
    use tandem_planner::CollisionChecker;
    let cfg = PlannerConfig::default();
    let checker = CollisionChecker::new(m, &o.shape, 0.0, &cfg.rrt);
    let free_point = |rng: &mut SeededRng| {
        let place = &m.places[rng.index(m.places.len())];
        let r = &place.region;
        (0..200).find_map(|_| {
            let p = nalgebra::Vector3::new(
                rng.range(r.min[0], r.max[0]),
                rng.range(r.min[1], r.max[1]),
                rng.range(r.min[2], r.max[2]),
            );
            let q = nalgebra::Isometry3::from_parts(p.into(), o.start.rotation);
            checker.valid(&q).then_some(q)
        })
    };
    let from = free_point(rng)?;
    let goal = free_point(rng)?;
    Some(PlanRequest {
        object: o,
        from,
        goal,
        through: None,
        time: 0.0,
    })
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
