//! Exports of simulated trials recorded through the library runner: the column set, one row
//! per recorded input, the values against the decoded recording, rejected inputs, a damaged
//! recording, a folder as one dataset; then pandas + pyarrow read the files back
//! (`check_export.py`, SKIPPED without them unless `CI=true`).
#![allow(clippy::unwrap_used, missing_docs)]

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type, Int64Type};
use arrow::record_batch::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_export::{ExportError, Format, export_dir, export_file};
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::{BuildStamp, SessionReader, SessionRecorder};
use tandem_runner::{DeviceSpec, RunSpec};
use tandem_session::TickDecoder;
use tandem_session::{EndConditions, RecordedInputs, TickSink, run_session};
use tandem_session::{OperatorScript, SessionConfig, SessionStack, TickInput, TickOutput};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("export")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn env1() -> (Scene, Arc<EnvironmentModel>) {
    let path = repo().join("experiments/scenes/env1.toml");
    let scene = Scene::parse_str("env1.toml", &std::fs::read_to_string(path).unwrap()).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    (scene, model)
}

/// A simulated fig. 11 a trial (the operator heads for the narrow passage, so the intent
/// predictor re-plans) of `duration_s` at 1 kHz, with study labels.
fn record(path: &Path, duration_s: f64, labels: &[(&str, &str)]) -> u64 {
    let (scene, model) = env1();
    let script_path = repo().join("experiments/scripts/env1-fig11a-narrow-passage.toml");
    let script = OperatorScript::parse(
        &script_path.display().to_string(),
        &std::fs::read_to_string(&script_path).unwrap(),
    )
    .unwrap();
    let spec = RunSpec {
        scene,
        model,
        object: "cube".into(),
        seed: 7,
        config: SessionConfig::default(),
        device: DeviceSpec::Sim {
            script,
            realtime: false,
        },
        duration_s,
        record: path.to_path_buf(),
        labels: labels
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        build: BuildStamp {
            tandem_version: "test".into(),
            git_revision: "test".into(),
        },
        status: false,
    };
    tandem_runner::run(spec, &AtomicBool::new(false))
        .unwrap()
        .ticks
}

/// The recording's inputs and decoded outputs.
fn decoded(path: &Path) -> Vec<(TickInput, TickOutput)> {
    let mut r = SessionReader::open(path).unwrap();
    let (_, model) = env1();
    let mut dec = TickDecoder::new(Some(model));
    let mut out = Vec::new();
    while let Some(rt) = r.next_tick().unwrap() {
        let mut o = TickOutput::default();
        rt.decode(&mut dec, &mut o).unwrap();
        out.push((rt.input.unwrap(), o));
    }
    out
}

fn read_parquet(path: &Path) -> (RecordBatch, BTreeMap<String, String>) {
    let file = std::fs::File::open(path).unwrap();
    let b = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let meta: BTreeMap<String, String> = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema = b.schema().clone();
    let batches: Vec<RecordBatch> = b.build().unwrap().map(Result::unwrap).collect();
    (
        arrow::compute::concat_batches(&schema, &batches).unwrap(),
        meta,
    )
}

fn f64s(b: &RecordBatch, name: &str) -> Vec<Option<f64>> {
    let a = b
        .column_by_name(name)
        .unwrap()
        .as_primitive::<Float64Type>();
    (0..a.len())
        .map(|i| a.is_valid(i).then(|| a.value(i)))
        .collect()
}

fn texts(b: &RecordBatch, name: &str) -> Vec<String> {
    let a = b.column_by_name(name).unwrap().as_string::<i32>();
    (0..a.len()).map(|i| a.value(i).to_string()).collect()
}

/// The intent column of border `b` of `model` (ids zero-padded to the widest).
fn intent_column(model: &EnvironmentModel, b: &tandem_model::Border) -> String {
    let width = (model.borders.len() - 1).to_string().len();
    format!("intent_{:0width$}_{}", b.id.0, b.label)
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

const LABELS: [(&str, &str); 3] = [
    ("condition", "guided"),
    ("participant", "P01"),
    ("trial", "2"),
];

#[test]
fn a_trial_exports_one_row_per_tick_with_every_column() {
    let d = tmp("one");
    let rec = d.join("trial.mcap");
    let ticks = record(&rec, 2.5, &LABELS);
    let (_, model) = env1();
    let pq = export_file(&rec, &d, Format::Parquet).unwrap();
    let csv = export_file(&rec, &d, Format::Csv).unwrap();
    assert_eq!((pq.out.clone(), pq.rows), (d.join("trial.parquet"), ticks));
    assert_eq!((csv.out.clone(), csv.rows), (d.join("trial.csv"), ticks));

    let (batch, meta) = read_parquet(&pq.out);
    assert_eq!(batch.num_rows() as u64, ticks);
    assert_eq!(meta["tandem.rows"], ticks.to_string());
    assert!(!meta.contains_key("tandem.damage"));
    let names: Vec<String> = batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    let (header, rows) = csv_rows(&csv.out);
    assert_eq!(header, names, "CSV and Parquet have the same columns");
    assert_eq!(rows.len() as u64, ticks);
    // recording, the labels (sorted), the fixed columns, one intent column per border.
    let mut want = vec![
        "recording",
        "status",
        "device",
        "condition",
        "participant",
        "trial",
    ];
    want.extend(tandem_export::FIXED.iter().map(|(n, _)| *n));
    let want: Vec<String> = want
        .into_iter()
        .map(String::from)
        .chain(model.borders.iter().map(|b| intent_column(&model, b)))
        .collect();
    assert_eq!(names, want);
    assert!(model.borders.len() >= 10, "env1 has many borders");
    let schema = batch.schema();
    let ty = |n: &str| schema.field_with_name(n).unwrap().data_type().clone();
    assert_eq!(ty("tick"), DataType::Int64);
    assert_eq!(ty("time"), DataType::Float64);
    assert_eq!(ty("rejected"), DataType::Boolean);
    assert_eq!(ty("place"), DataType::Utf8);
    assert_eq!(ty("participant"), DataType::Utf8);
    assert_eq!(ty("trial"), DataType::Int64, "typed label");
    assert_eq!(ty("status"), DataType::Utf8);
    let trial = batch
        .column_by_name("trial")
        .unwrap()
        .as_primitive::<Int64Type>();
    assert!((0..trial.len()).all(|i| trial.value(i) == 2));
    assert!(texts(&batch, "device").iter().all(|d| d == "sim"));
    assert!(
        texts(&batch, "status").iter().all(String::is_empty),
        "no study manifest beside it"
    );

    // Values against the decoded recording, tick by tick.
    let ticks_read = decoded(&rec);
    let tick_col = batch
        .column_by_name("tick")
        .unwrap()
        .as_primitive::<Int64Type>();
    let (x, alpha, fx) = (
        f64s(&batch, "x"),
        f64s(&batch, "alpha"),
        f64s(&batch, "force_x"),
    );
    let (place, events, part) = (
        texts(&batch, "place"),
        texts(&batch, "events"),
        texts(&batch, "participant"),
    );
    for (i, (input, out)) in ticks_read.iter().enumerate() {
        assert_eq!(tick_col.value(i), out.tick as i64);
        assert_eq!(x[i], Some(input.pose.position[0]));
        assert_eq!(alpha[i], Some(out.authority.alpha));
        assert_eq!(fx[i], Some(out.guidance.force[0]));
        let want_place = out
            .place
            .map_or("", |p| model.places[p.index()].name.as_str());
        assert_eq!(place[i], want_place);
        assert_eq!(part[i], "P01");
        assert_eq!(events[i].is_empty(), out.events.is_empty());
        for c in &out.intent.candidates {
            let b = &model.borders[c.border.index()];
            let col = intent_column(&model, b);
            assert_eq!(f64s(&batch, &col)[i], Some(c.probability), "tick {i} {col}");
        }
        // CSV: the same numbers, shortest round-trip text.
        let csv_x: f64 = rows[i][header.iter().position(|h| h == "x").unwrap()]
            .parse()
            .unwrap();
        assert_eq!(csv_x, input.pose.position[0]);
    }
    assert!(events[0].contains("replan:initial"), "{}", events[0]);
    assert!(
        events.iter().any(|e| e.contains("replan:intent")),
        "the fig. 11 a operator makes the intent predictor re-plan"
    );
    // No velocity from the simulated device: finite differences (null on the first row).
    let vx = f64s(&batch, "vx");
    assert_eq!(vx[0], None);
    let (t1, t2) = (&ticks_read[1].0, &ticks_read[2].0);
    let want = (t2.pose.position[0] - t1.pose.position[0]) / (t2.time - t1.time);
    assert!((vx[2].unwrap() - want).abs() < 1e-12);
    assert!(f64s(&batch, "wx").iter().all(Option::is_none));
}

/// Re-runs a recording's inputs with a few made non-finite, into a new recording.
fn with_rejected(src: &Path, dst: &Path, bad: &[u64]) {
    let (_, model) = env1();
    let reader = SessionReader::open(src).unwrap();
    let info = reader.info().clone();
    let atts = tandem_replay::attachments(&reader);
    let inputs: Vec<TickInput> = decoded(src)
        .into_iter()
        .map(|(mut i, _)| {
            if bad.contains(&i.tick) {
                i.pose.position[1] = f64::NAN;
            }
            i
        })
        .collect();
    let config: SessionConfig = serde_json::from_value(info.config.clone()).unwrap();
    let mut stack = SessionStack::new(model, &info.object, config, info.seed).unwrap();
    let mut rec = SessionRecorder::create(dst, RecorderOptions::new(), &info, &atts).unwrap();
    let mut device = RecordedInputs::new("sim", inputs.into_iter());
    let end = EndConditions {
        max_duration_s: f64::INFINITY,
        ..Default::default()
    };
    let sinks: &mut [&mut dyn TickSink] = &mut [&mut rec];
    run_session(&mut stack, &mut device, sinks, &end).unwrap();
    rec.finish(&Default::default()).unwrap();
}

#[test]
fn rejected_inputs_are_marked() {
    let d = tmp("rejected");
    let rec = d.join("clean.mcap");
    let ticks = record(&rec, 0.5, &LABELS);
    let bad = d.join("bad.mcap");
    with_rejected(&rec, &bad, &[100, 101, 300]);
    let e = export_file(&bad, &d, Format::Parquet).unwrap();
    assert_eq!(e.rows, ticks);
    let (batch, _) = read_parquet(&e.out);
    let rejected = batch.column_by_name("rejected").unwrap().as_boolean();
    let marked: Vec<i64> = (0..batch.num_rows())
        .filter(|&i| rejected.value(i))
        .map(|i| {
            batch
                .column_by_name("tick")
                .unwrap()
                .as_primitive::<Int64Type>()
                .value(i)
        })
        .collect();
    assert_eq!(marked, [100, 101, 300]);
    let reasons = texts(&batch, "reject_reason");
    let events = texts(&batch, "events");
    for i in 0..batch.num_rows() {
        let r = rejected.value(i);
        assert_eq!(reasons[i], if r { "non_finite" } else { "" });
        assert_eq!(events[i].contains("input_rejected"), r);
    }
    assert!(
        f64s(&batch, "y")[100].unwrap().is_nan(),
        "the pose as received"
    );
}

#[test]
fn a_damaged_recording_exports_what_was_readable() {
    let d = tmp("damaged");
    let rec = d.join("full.mcap");
    let ticks = record(&rec, 2.0, &LABELS);
    let bytes = std::fs::read(&rec).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    for format in [Format::Parquet, Format::Csv] {
        let err = export_file(&cut, &d, format).unwrap_err();
        let ExportError::Damaged { rows, out, .. } = &err else {
            panic!("{err}")
        };
        assert!(*rows > 0 && *rows < ticks, "{rows} of {ticks}");
        let msg = err.to_string();
        assert!(
            msg.contains("cut.mcap: damaged after") && msg.contains(&format!("{rows} rows")),
            "{msg}"
        );
        match format {
            Format::Parquet => {
                let (batch, meta) = read_parquet(out);
                assert_eq!(batch.num_rows() as u64, *rows);
                assert_eq!(meta["tandem.rows"], rows.to_string());
                assert!(!meta["tandem.damage"].is_empty());
            }
            Format::Csv => assert_eq!(csv_rows(out).1.len() as u64, *rows),
        }
    }
    // Not a recording at all: an error naming the file, nothing written.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let err = export_file(&junk, &d, Format::Csv).unwrap_err();
    assert!(err.to_string().contains("junk.mcap"), "{err}");
    assert!(!d.join("junk.csv").exists());
}

#[test]
fn a_folder_is_one_dataset_with_study_labels() {
    let d = tmp("folder");
    let src = d.join("study");
    let a = record(
        &src.join("P01/01-guided.mcap"),
        0.4,
        &[("participant", "P01"), ("condition", "guided")],
    );
    let b = record(
        &src.join("P02/01-unguided.mcap"),
        0.3,
        &[
            ("participant", "P02"),
            ("condition", "unguided"),
            ("block", "1"),
        ],
    );
    // P01's folder is a study participant's: its trial and a redone attempt of it.
    let redo = record(
        &src.join("P01/01-guided.redo-1.mcap"),
        0.2,
        &[
            ("participant", "P01"),
            ("condition", "guided"),
            ("practice", "false"),
            ("trial", "1"),
            ("repetition", "1"),
        ],
    );
    write_manifest(&src.join("P01"));
    let out = d.join("out");
    let r = export_dir(&src, &out, Format::Parquet).unwrap();
    assert!(r.failed.is_empty(), "{:?}", r.failed);
    let files: Vec<(PathBuf, u64)> = r.files.iter().map(|e| (e.out.clone(), e.rows)).collect();
    assert_eq!(
        files,
        [
            (out.join("P01/01-guided.parquet"), a),
            (out.join("P01/01-guided.redo-1.parquet"), redo),
            (out.join("P02/01-unguided.parquet"), b)
        ]
    );
    let (pa, _) = read_parquet(&files[0].0);
    let (pr, _) = read_parquet(&files[1].0);
    let (pb, _) = read_parquet(&files[2].0);
    assert_eq!(texts(&pa, "status")[0], "finished");
    assert_eq!(
        texts(&pr, "status")[0],
        "redo",
        "the redone attempt is told apart"
    );
    assert_eq!(texts(&pb, "status")[0], "", "no manifest in P02's folder");
    let schema = pr.schema();
    assert_eq!(
        schema.field_with_name("practice").unwrap().data_type(),
        &DataType::Boolean
    );
    assert_eq!(
        schema.field_with_name("repetition").unwrap().data_type(),
        &DataType::Int64
    );
    let practice = pr.column_by_name("practice").unwrap().as_boolean();
    assert!(!practice.value(0) && practice.is_valid(0));
    let pa_practice = pa.column_by_name("practice").unwrap();
    assert!(
        pa_practice.is_null(0),
        "a recording without the label: null"
    );
    assert_eq!(
        pa.schema().fields(),
        pb.schema().fields(),
        "one schema for the dataset"
    );
    assert_eq!(texts(&pa, "recording")[0], "P01/01-guided.mcap");
    assert_eq!(
        texts(&pa, "block")[0],
        "",
        "a label the recording lacks is empty"
    );
    assert_eq!(texts(&pb, "block")[0], "1");
    assert_eq!(texts(&pb, "condition")[0], "unguided");
    // An empty folder is an error naming it.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = export_dir(&empty, &out, Format::Csv).unwrap_err();
    assert!(err.to_string().contains("no recording"), "{err}");
    check_with_pandas(&d, &src, &out, a + redo + b);
}

/// A participant manifest listing `01-guided.mcap` as finished and
/// `01-guided.redo-1.mcap` as set aside by a redo.
fn write_manifest(dir: &Path) {
    let record = |file: &str| {
        serde_json::json!({
            "index": 1, "file": file, "seed": 7, "condition": "guided", "practice": false,
            "status": "finished", "ended_by": "duration", "started_unix_s": 1
        })
    };
    let m = serde_json::json!({
        "format": "tandem-study-manifest/1", "study": "s", "study_file": "s.toml",
        "study_digest": "0", "participant": "P01", "device": "sim",
        "sequence": [{ "index": 1, "condition": "guided", "practice": false, "repetition": 1,
                       "seed": 7, "file": "01-guided.mcap" }],
        "trials": [record("01-guided.mcap")],
        "discarded": [{ "index": 1, "file": "01-guided.redo-1.mcap", "reason": "redo: test",
                        "record": record("01-guided.mcap") }],
        "complete": true, "created_unix_s": 1, "updated_unix_s": 1
    });
    std::fs::write(dir.join("study.json"), m.to_string()).unwrap();
}

/// True if pandas and pyarrow are importable; in CI a missing one fails.
fn have_pandas() -> bool {
    let found = Command::new("python3")
        .args(["-c", "import pandas, pyarrow"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("pandas/pyarrow are not installed but CI=true: .ci/run must install them");
        }
        println!("SKIPPED: pandas/pyarrow are not installed (pip install -r .ci/requirements.txt)");
    }
    found
}

/// pandas reads the CSV and the Parquet of one recording and the folder as one dataset,
/// with the right dtypes and as many rows as the recordings have ticks.
fn check_with_pandas(d: &Path, src: &Path, dataset: &Path, dataset_rows: u64) {
    let rec = src.join("P01/01-guided.mcap");
    let single = d.join("single");
    let pq = export_file(&rec, &single, Format::Parquet).unwrap();
    let csv = export_file(&rec, &single, Format::Csv).unwrap();
    if !have_pandas() {
        return;
    }
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/check_export.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(&csv.out)
        .arg(&pq.out)
        .arg(pq.rows.to_string())
        .arg(dataset)
        .arg(dataset_rows.to_string())
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    println!("{so}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "check_export.py failed");
    assert!(so.contains("export check: OK"), "{so}");
}
