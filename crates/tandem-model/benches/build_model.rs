//! Benchmark of building each paper scene's model (being written).
fn main() {}
