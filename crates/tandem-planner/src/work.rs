//! Work units: how much planning one slice may do, counted without a clock.
//!
//! A plan made inside the 1 kHz haptic tick must not stall it, and a replay must give the
//! same outputs on any machine, so the bound is not wall-clock time but a count of the
//! planner's elementary operations. One **work unit** is one collision query of the fine
//! planning: a configuration test ([`CollisionChecker::valid`]) or a local-path test
//! ([`CollisionChecker::segment_free`]); an RRT's nearest-neighbour query is charged for the
//! size of its tree ([`nearest_units`]). The coarse search costs [`COARSE_UNITS`]. A
//! search (border milestone, RRT, RRT-Connect, shortcut) only starts an iteration when the
//! units that iteration may need are left, so the work of a slice never exceeds its budget;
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
}

impl Work {
    /// A budget of `budget` units, none spent.
    pub fn new(budget: u64) -> Self {
        Self { budget, spent: 0 }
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
