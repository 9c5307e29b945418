//! Write throughput of small JSON messages (messages/s) and per-message overhead.
//!
//! `serialize_only` is the serde_json baseline; the difference to the `record/*` cases is the
//! recording overhead per message (MCAP framing, indexing, compression, chunk closing every
//! 250 ms of session time at a 1 kHz tick).
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "synthetic ticks: any values do (issue 37)"
)]

use std::{hint::black_box, io::Cursor};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use schemars::JsonSchema;
use serde::Serialize;
use tandem_mcap::{Compression, Recorder, RecorderOptions};

#[derive(Serialize, JsonSchema)]
struct DevicePose {
    tick: u64,
    device: &'static str,
    position: [f64; 3],
    orientation: [f64; 4],
}

const N: u64 = 10_000;
const TICK_NS: u64 = 1_000_000;

fn pose(tick: u64) -> DevicePose {
    let t = tick as f64 * 1e-3;
    DevicePose {
        tick,
        device: "hmd",
        position: [t.sin(), 1.6, -t],
        orientation: [0.0, 0.0, (t * 0.5).sin(), (t * 0.5).cos()],
    }
}

fn record<W: std::io::Write + std::io::Seek + Send + 'static>(w: W, c: Option<Compression>) -> W {
    let mut rec = Recorder::new(w, RecorderOptions::new().compression(c)).unwrap();
    let topic = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    for tick in 0..N {
        rec.write(&topic, tick, tick * TICK_NS, &pose(tick))
            .unwrap();
    }
    rec.finish().unwrap()
}

fn bench(c: &mut Criterion) {
    let size = serde_json::to_vec(&pose(1234)).unwrap().len();
    println!("message payload: {size} bytes of JSON, {N} messages per iteration (10 s at 1 kHz)");
    let mut g = c.benchmark_group("write_small_json");
    g.throughput(Throughput::Elements(N));
    g.sample_size(20);
    g.bench_function("serialize_only", |b| {
        let mut buf = Vec::with_capacity(256);
        b.iter(|| {
            for tick in 0..N {
                buf.clear();
                serde_json::to_writer(&mut buf, &pose(tick)).unwrap();
                black_box(&buf);
            }
        })
    });
    for (name, comp) in [
        ("record/none/memory", None),
        ("record/zstd/memory", Some(Compression::Zstd)),
        ("record/lz4/memory", Some(Compression::Lz4)),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(record(Cursor::new(Vec::with_capacity(2 << 20)), comp)))
        });
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("bench_write.mcap");
    g.bench_function("record/zstd/file", |b| {
        b.iter(|| {
            let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
            let topic = rec
                .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
                .unwrap();
            for tick in 0..N {
                rec.write(&topic, tick, tick * TICK_NS, &pose(tick))
                    .unwrap();
            }
            black_box(rec.finish().unwrap());
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
