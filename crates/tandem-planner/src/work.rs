//! Work units: how much planning one slice may do, counted without a clock.
//!
//! A plan made inside the 1 kHz haptic tick must not stall it, and a replay must give the
//! same outputs on any machine, so the bound is not wall-clock time but a count of the
//! planner's elementary operations. One **work unit** is one collision query of the fine
//! planning: a configuration test ([`CollisionChecker::valid`]) or a local-path test
//! ([`CollisionChecker::segment_free`]), the latter charged one more unit, after it, per
//! [`SWEEP_QUERIES_PER_UNIT`] distance queries of its advancement; an RRT's nearest-neighbour
//! query is charged for the size of its tree ([`nearest_units`]) and an insertion for the
//! index rebuild it triggers ([`rebuild_units`]). The coarse search costs [`coarse_units`]. A
//! search (border milestone, RRT, RRT-Connect, shortcut) only starts an iteration when the
//! units that iteration may need are left (a local-path test's advancement only counted after
//! it), so the work of a slice never exceeds its budget by more than one such advancement;
//! the search is resumed where it stopped, with the same random generator, and so computes
//! exactly what it would have computed in one go, whatever the budget.
//!
//! [`CollisionChecker::valid`]: crate::geometric_planner::CollisionChecker::valid
//! [`CollisionChecker::segment_free`]: crate::geometric_planner::CollisionChecker::segment_free

/// Units charged for the coarse search (Dijkstra over the topological graph, with the
/// fit-test lookups of the holes on the path): about the time of that many collision
/// queries on the largest floors benchmarked.
pub const COARSE_UNITS: u64 = 8;

/// Tree configurations a nearest-neighbour query of an RRT is charged one unit for: the
/// query's worst case visits every configuration of the tree (orientations spread by the
/// sampling defeat the index's pruning), about a collision query's time per this many.
pub const NEAREST_POINTS_PER_UNIT: u64 = 64;

/// Units charged for a nearest-neighbour query in a tree of `n` configurations.
pub fn nearest_units(n: usize) -> u64 {
    n as u64 / NEAREST_POINTS_PER_UNIT
}

/// Distance queries of a local-path test's advancement ([`CollisionChecker::segment_cost`])
/// charged one unit, after the test, on top of its first unit: a long path near obstacles
/// needs over a hundred of them (each one pair of convex parts, yet measured on the cluttered
/// office floors at about the time of a whole-object query).
///
/// [`CollisionChecker::segment_cost`]: crate::geometric_planner::CollisionChecker::segment_cost
pub const SWEEP_QUERIES_PER_UNIT: u64 = 1;

/// Points of a nearest-neighbour index rebuild ([`crate::nearest_neighbour`]) charged one
/// unit, with the insertion that triggers it.
pub const REBUILD_POINTS_PER_UNIT: u64 = 16;

/// Units charged for an index rebuild of `points` points.
pub fn rebuild_units(points: usize) -> u64 {
    points as u64 / REBUILD_POINTS_PER_UNIT
}

/// Topological places and borders the coarse search is charged one unit for, when that is
/// more than [`COARSE_UNITS`]: the search took about 0.3 µs per place or border on the
/// generated office floors (300 µs on a floor of 400 places and 630 borders).
pub const COARSE_ELEMENTS_PER_UNIT: u64 = 8;

/// Units charged for the coarse search in a model of `places` places and `borders` borders.
pub fn coarse_units(places: usize, borders: usize) -> u64 {
    COARSE_UNITS.max((places + borders) as u64 / COARSE_ELEMENTS_PER_UNIT)
}

/// A budget below this could never start the coarse search. (An RRT iteration in a tree of
/// `n` configurations needs `2 + n / 64` units: a tree outgrowing the budget still grows, one
/// iteration per slice, for a slice that overruns its budget rather than a plan that never
/// ends.)
pub const MAX_ITEM_UNITS: u64 = COARSE_UNITS;

/// A work budget being spent: `budget` units, `spent` of them used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Work {
    budget: u64,
    spent: u64,
    /// The largest charge made after its work ([`Self::charge_after`]).
    after: u64,
}

impl Work {
    /// A budget of `budget` units, none spent.
    pub fn new(budget: u64) -> Self {
        Self {
            budget,
            spent: 0,
            after: 0,
        }
    }

    /// No bound: a plan made in one go.
    pub fn unbounded() -> Self {
        Self::new(u64::MAX)
    }

    /// Units used so far.
    pub fn spent(&self) -> u64 {
        self.spent
    }

    /// Units still available.
    pub fn left(&self) -> u64 {
        self.budget.saturating_sub(self.spent)
    }

    /// True when `units` more units fit in the budget.
    pub fn has(&self, units: u64) -> bool {
        self.left() >= units
    }

    /// True when an item of `units` units may run: they fit, or nothing was spent yet in
    /// this budget (an item larger than the whole budget runs alone in a slice of its own,
    /// so that a plan always progresses).
    pub fn affords(&self, units: u64) -> bool {
        self.has(units) || self.spent == 0
    }

    /// Records `units` units of work done; the caller checked [`Self::has`] or
    /// [`Self::affords`] first.
    pub fn charge(&mut self, units: u64) {
        self.spent = self.spent.saturating_add(units);
    }

    /// Records `units` units of work whose size was only known once done (the advancement
    /// of a local-path test beyond its first unit, checked for): the slice may exceed its
    /// budget by them, and starts nothing more once over.
    pub fn charge_after(&mut self, units: u64) {
        self.charge(units);
        self.after = self.after.max(units);
    }

    /// The largest [`Self::charge_after`] of this budget: what a slice may spend beyond it.
    pub fn largest_after(&self) -> u64 {
        self.after
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_is_spent_unit_by_unit() {
        let mut w = Work::new(3);
        assert!(w.has(3) && !w.has(4));
        w.charge(2);
        assert_eq!((w.spent(), w.left()), (2, 1));
        assert!(w.has(1) && !w.has(2));
        assert!(Work::unbounded().has(u64::MAX));
    }
}
