//! Replays are bit-identical whatever the platform's libm answers (issue 37): a recording made
//! in a process whose libm answers differently replays bit-identical in one whose libm does
//! not, and the other way round.
//!
//! The other libm is an `LD_PRELOAD` shim built here with the system `cc`: each of the C
//! library's elementary functions (exp, log, sin, cos, tan, pow, hypot, atan2, log2, log10, …,
//! their `f32` versions and `sincos`) calls the real one (`dlsym(RTLD_NEXT)`) and moves its
//! answer by one ulp toward zero — a faithful libm that disagrees with glibc on every input.
//! A probe program checks that the shim does change the answers of a process; then `tandem`
//! records trials with the shim and replays them without (`--require-identical`), and records
//! them without and replays them with it. Before the core crates computed their elementary
//! functions with the `libm` crate, both ways diverged (exit 3).
//!
//! Linux only (`LD_PRELOAD`, a dynamically linked libm). Without `cc` the test says SKIPPED
//! (in CI, `CI=true`, a missing `cc` fails it instead).
#![cfg(target_os = "linux")]
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The shim: one ulp toward zero on every finite non-zero answer.
const SHIM_C: &str = r#"
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static void *real_fn(const char *name) {
    void *f = dlsym(RTLD_NEXT, name);
    if (!f) {
        fprintf(stderr, "libm shim: no %s\n", name);
        abort();
    }
    return f;
}
static double nudge(double r) { return (r != 0.0 && isfinite(r)) ? nextafter(r, 0.0) : r; }
static float nudgef(float r) { return (r != 0.0f && isfinite(r)) ? nextafterf(r, 0.0f) : r; }

#define SHIM1(name, T, nud)                                                                    \
    T name(T x) {                                                                              \
        static T (*real)(T);                                                                   \
        if (!real) real = (T(*)(T))real_fn(#name);                                             \
        return nud(real(x));                                                                   \
    }
#define SHIM2(name, T, nud)                                                                    \
    T name(T x, T y) {                                                                         \
        static T (*real)(T, T);                                                                \
        if (!real) real = (T(*)(T, T))real_fn(#name);                                          \
        return nud(real(x, y));                                                                \
    }
#define SHIMSC(name, T, nud)                                                                   \
    void name(T x, T *s, T *c) {                                                               \
        static void (*real)(T, T *, T *);                                                      \
        if (!real) real = (void (*)(T, T *, T *))real_fn(#name);                               \
        real(x, s, c);                                                                         \
        *s = nud(*s);                                                                          \
        *c = nud(*c);                                                                          \
    }
#define ALL(suffix, T, nud)                                                                    \
    SHIM1(exp##suffix, T, nud) SHIM1(exp2##suffix, T, nud) SHIM1(expm1##suffix, T, nud)        \
    SHIM1(log##suffix, T, nud) SHIM1(log2##suffix, T, nud) SHIM1(log10##suffix, T, nud)        \
    SHIM1(log1p##suffix, T, nud) SHIM1(sin##suffix, T, nud) SHIM1(cos##suffix, T, nud)         \
    SHIM1(tan##suffix, T, nud) SHIM1(asin##suffix, T, nud) SHIM1(acos##suffix, T, nud)         \
    SHIM1(atan##suffix, T, nud) SHIM1(sinh##suffix, T, nud) SHIM1(cosh##suffix, T, nud)        \
    SHIM1(tanh##suffix, T, nud) SHIM1(asinh##suffix, T, nud) SHIM1(acosh##suffix, T, nud)      \
    SHIM1(atanh##suffix, T, nud) SHIM1(cbrt##suffix, T, nud) SHIM2(pow##suffix, T, nud)        \
    SHIM2(atan2##suffix, T, nud) SHIM2(hypot##suffix, T, nud) SHIMSC(sincos##suffix, T, nud)

ALL(, double, nudge)
ALL(f, float, nudgef)
"#;

/// Prints the bits of a few answers of the C library for an input given on the command line.
const PROBE_C: &str = r#"
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv) {
    volatile double x = atof(argc > 1 ? argv[1] : "0.3");
    double s, c;
    sincos(x, &s, &c);
    printf("exp %a\nlog %a\nsin %a\ncos %a\ntan %a\npow %a\nhypot %a\natan2 %a\nlog2 %a\n"
           "log10 %a\nsincos %a %a\nexpf %a\n",
           exp(x), log(x), sin(x), cos(x), tan(x), pow(x, 1.7), hypot(x, 0.7), atan2(x, 0.7),
           log2(x), log10(x), s, c, (double)expf((float)x));
    return 0;
}
"#;

fn cc(dir: &Path, name: &str, source: &str, args: &[&str]) -> PathBuf {
    let src = dir.join(format!("{name}.c"));
    std::fs::write(&src, source).unwrap();
    let out = dir.join(name);
    let o = Command::new("cc")
        .args(["-O1", "-fno-builtin", "-Wall", "-o"])
        .arg(&out)
        .arg(&src)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cc {name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// Builds the shim and checks on the probe that it moves every answer the probe prints.
fn shim(dir: &Path) -> Option<PathBuf> {
    if !have("a C compiler (cc)", Command::new("cc").arg("--version")) {
        return None;
    }
    let so = cc(
        dir,
        "libm-shim.so",
        SHIM_C,
        &["-shared", "-fPIC", "-ldl", "-lm"],
    );
    let probe = cc(dir, "probe", PROBE_C, &["-lm"]);
    let run = |preload: bool| {
        let mut c = Command::new(&probe);
        c.arg("0.3");
        if preload {
            c.env("LD_PRELOAD", &so);
        }
        ok(&c.output().unwrap())
    };
    let (plain, shimmed) = (run(false), run(true));
    assert_eq!(plain.lines().count(), shimmed.lines().count());
    for (a, b) in plain.lines().zip(shimmed.lines()) {
        assert_ne!(a, b, "the shim left this answer alone:\n{plain}\n{shimmed}");
    }
    Some(so)
}

fn run(rec: &Path, preload: Option<&Path>, args: &[&str]) {
    let mut c = tandem();
    c.args(["run", "--quiet", "--record"]).arg(rec).args(args);
    if let Some(so) = preload {
        c.env("LD_PRELOAD", so);
    }
    ok(&c.output().unwrap());
}

fn replay_identical(rec: &Path, preload: Option<&Path>, report: &Path) {
    let mut c = tandem();
    c.args(["replay", "--require-identical", "--report"])
        .arg(report)
        .arg(rec);
    if let Some(so) = preload {
        c.env("LD_PRELOAD", so);
    }
    let out = c.output().unwrap();
    let md = std::fs::read_to_string(report).unwrap_or_default();
    assert!(
        out.status.success(),
        "{} (libm shim {}) did not replay bit-identical ({:?}):\n{}\n{md}",
        rec.display(),
        if preload.is_some() {
            "on replay"
        } else {
            "on record"
        },
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The trials: intent re-plan and authority drop (env1, Fig. 11 a: exp, ln in the controller
/// and predictor), RRT in a cluttered place (env3: random rotations, sin/cos), shape
/// semantics (shapes: fit tests, rotations from axis-angle).
const TRIALS: &[(&str, &[&str])] = &[
    (
        "env1-fig11a",
        &[
            "--scene",
            "experiments/scenes/env1.toml",
            "--object",
            "cube",
            "--script",
            "experiments/scripts/env1-fig11a-narrow-passage.toml",
            "--seed",
            "11",
            "--duration",
            "6",
        ],
    ),
    (
        "env3",
        &[
            "--scene",
            "experiments/scenes/env3.toml",
            "--object",
            "cube",
            "--seed",
            "12",
            "--duration",
            "3",
        ],
    ),
    (
        "shapes-fig15a",
        &[
            "--scene",
            "experiments/scenes/shapes.toml",
            "--object",
            "triangle",
            "--script",
            "experiments/scripts/shapes-fig15a-pentagonal-hole.toml",
            "--seed",
            "13",
            "--duration",
            "3",
        ],
    ),
];

#[test]
fn replays_are_bit_identical_whatever_the_platform_libm_answers() {
    let d = tmp("libm-independence");
    let Some(so) = shim(&d) else { return };
    for (name, args) in TRIALS {
        // Recorded with the other libm, replayed with the platform's.
        let a = d.join(format!("{name}-shim.mcap"));
        run(&a, Some(&so), args);
        replay_identical(&a, None, &d.join(format!("{name}-shim.md")));
        // Recorded with the platform's libm, replayed with the other.
        let b = d.join(format!("{name}-plain.mcap"));
        run(&b, None, args);
        replay_identical(&b, Some(&so), &d.join(format!("{name}-plain.md")));
    }
}
