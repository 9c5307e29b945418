//! Tick benchmarks (being written).
fn main() {}
