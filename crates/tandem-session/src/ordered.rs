//! An ordered parallel map for the offline analyses (the participant fit's family scoring,
//! a counterfactual's seeded runs): never used by the tick.

/// `f` of every item on up to `max_threads` threads (and no more than the machine's cores),
/// in the items' order. Each result is computed alone from its item, so the results do not
/// depend on the number of threads; a panic in `f` is carried on to the caller.
pub fn ordered_map<I: Sync, T: Send>(
    items: &[I],
    max_threads: usize,
    f: &(dyn Fn(&I) -> T + Sync),
) -> Vec<T> {
    let workers = std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(max_threads)
        .min(items.len())
        .max(1);
    if workers == 1 {
        return items.iter().map(f).collect();
    }
    let mut parts = items.chunks(items.len().div_ceil(workers));
    let first = parts.next().unwrap_or_default();
    std::thread::scope(|s| {
        let handles: Vec<_> = parts
            .map(|part| s.spawn(move || part.iter().map(f).collect::<Vec<_>>()))
            .collect();
        let mut out: Vec<T> = first.iter().map(f).collect();
        for h in handles {
            out.extend(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_results_are_in_order_whatever_the_threads() {
        let items: Vec<u64> = (0..37).collect();
        let square = |x: &u64| x * x;
        let expected: Vec<u64> = items.iter().map(square).collect();
        for threads in [0, 1, 2, 3, 8, 100] {
            assert_eq!(ordered_map(&items, threads, &square), expected, "{threads}");
        }
        assert!(ordered_map(&[] as &[u64], 4, &square).is_empty());
    }

    #[test]
    fn a_panic_reaches_the_caller() {
        let items = [1, 2, 3, 4];
        let r = std::panic::catch_unwind(|| {
            ordered_map(&items, 4, &|x: &i32| {
                assert_ne!(*x, 4, "item four");
                *x
            })
        });
        assert!(r.is_err());
    }
}
