//! Planning benchmarks (being written).
fn main() {}
