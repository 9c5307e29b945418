//! Certified local paths, pair by pair: the conservative advancement of
//! [`CollisionChecker::segment_free`] once its first, whole-object step could not certify the
//! path.
//!
//! Each pair (object part, obstacle part), and the workspace bounds, advance along the path on
//! their own, so a pair that stays far, or that the object moves parallel to, is certified in
//! one distance query however close another pair is. A pair's step comes from a separating
//! plane: GJK's closest direction `n` (from the object part to the obstacle part) and the
//! slab gap `g` between the two parts along it, `g = min_B x·n − max_A x·n` (computed from the
//! two support points, so it holds whatever the accuracy of `n`). No point of the object
//! moves along `n` by more than `Δp·n + r·|Δθ|` per unit of the path parameter (linear
//! translation, spherical rotation about the object's origin, `r` its bounding radius), so
//! the part stays on its side of the plane shifted by `g − ε/2` for a step of
//! `(g − ε/2) / (Δp·n + r·|Δθ|)`; the isotropic step `(d − ε/2) / (|Δp| + r·|Δθ|)` on the
//! distance `d` also holds, and the larger is taken. A pair stops the path, as the
//! whole-object test did, when a checked configuration is `ε` or nearer.
//!
//! Both tests certify that every configuration of the path keeps every pair more than `ε/2`
//! apart, and both reject a path on which some configuration is `ε` or nearer to an
//! obstacle, so they can only disagree on paths whose clearance dips into `(0, ε]`.

use super::{CollisionChecker, convex_distance_below, gjk_start};
use nalgebra::{Isometry3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::gjk::{self, CSOPoint, GJKResult};
use std::cell::Cell;
use tandem_model::Obstacle;
use tandem_model::aabb_gap;
use tandem_model::interpolate;
use tandem_model::{ConvexPart, PlacedPart, axis_aligned};

/// A local path `a → b` and its motion bounds.
pub(super) struct Sweep {
    a: Isometry3<f64>,
    b: Isometry3<f64>,
    /// Translation `b − a`.
    dp: Vector3<f64>,
    /// `r·|Δθ|`: how far the turn moves a point of the object, at most.
    turn: f64,
    /// `|Δp| + r·|Δθ|`: how far a point of the object moves, at most.
    pub(super) len: f64,
}

/// Where one pair stands at one configuration of a path.
enum Separation {
    /// Proven farther apart than the reach asked for.
    Beyond,
    /// Their distance, and when known a separating plane: the slab gap along a world unit
    /// normal pointing from the object's part to the obstacle's.
    Near {
        distance: f64,
        slab: Option<(f64, Vector3<f64>)>,
    },
}

impl Sweep {
    /// The path `a → b` of an object of bounding radius `radius`.
    pub(super) fn new(a: &Isometry3<f64>, b: &Isometry3<f64>, radius: f64) -> Self {
        let dp = b.translation.vector - a.translation.vector;
        let turn = radius * a.rotation.angle_to(&b.rotation);
        Self {
            a: *a,
            b: *b,
            dp,
            turn,
            len: dp.norm() + turn,
        }
    }

    /// The configuration at path parameter `s` (the ends exactly).
    pub(super) fn at(&self, s: f64) -> Isometry3<f64> {
        if s == 0.0 {
            self.a
        } else if s >= 1.0 {
            self.b
        } else {
            interpolate(&self.a, &self.b, s)
        }
    }

    /// The largest certified step of the path parameter from a configuration `distance` away
    /// from a pair (and `slab` when a separating plane is known) that keeps the pair more
    /// than `epsilon / 2` apart.
    fn step(&self, distance: f64, slab: Option<(f64, Vector3<f64>)>, epsilon: f64) -> f64 {
        let isotropic = (distance - 0.5 * epsilon) / self.len;
        let Some((gap, n)) = slab else {
            return isotropic;
        };
        let approach = self.dp.dot(&n) + self.turn;
        if approach <= 0.0 {
            return f64::INFINITY;
        }
        isotropic.max((gap - 0.5 * epsilon) / approach)
    }

    /// Bounds holding every placement along the path of what `aabb` holds at `a`.
    fn swept(&self, aabb: &Aabb) -> Aabb {
        let mut out = *aabb;
        for k in 0..3 {
            out.mins[k] = aabb.mins[k].min(aabb.mins[k] + self.dp[k]) - self.turn;
            out.maxs[k] = aabb.maxs[k].max(aabb.maxs[k] + self.dp[k]) + self.turn;
        }
        out
    }
}

/// GJK between the object's part `a` placed at `ia` and the obstacle's part `b` placed at
/// `ib`, stopped once they are proven more than `reach` apart.
fn separation(
    ia: &Isometry3<f64>,
    a: &ConvexPart,
    ib: &Isometry3<f64>,
    b: &ConvexPart,
    reach: f64,
) -> Separation {
    let (Some(sa), Some(sb)) = (a.shape.as_support_map(), b.shape.as_support_map()) else {
        let distance = convex_distance_below(ia, a, ib, b, f64::INFINITY);
        return Separation::Near {
            distance,
            slab: None,
        };
    };
    let pos12 = ia.inv_mul(ib);
    let mut simplex = gjk_start(&pos12, sa, sb);
    match gjk::closest_points(&pos12, sa, sb, reach, true, &mut simplex) {
        GJKResult::Intersection => Separation::Near {
            distance: 0.0,
            slab: None,
        },
        GJKResult::ClosestPoints(p1, p2, n) => {
            // The support points along `n` bound the two parts on either side of the slab.
            let gap = -n.dot(&CSOPoint::from_shapes(&pos12, sa, sb, &n).point.coords);
            Separation::Near {
                distance: nalgebra::distance(&p1, &p2),
                slab: Some((gap, ia.rotation * n.into_inner())),
            }
        }
        GJKResult::NoIntersection(d) if d != Vector3::x_axis() => Separation::Beyond,
        // GJK gave up (or the unlikely x axis): the exact query, as the whole-object test.
        _ => Separation::Near {
            distance: convex_distance_below(ia, a, ib, b, f64::INFINITY),
            slab: None,
        },
    }
}

/// [`separation`] of two parts that fill their bounds `a` and `b`: the distance between the
/// boxes, and the plane across the gap between them.
fn box_separation(a: &Aabb, b: &Aabb, reach: f64) -> Separation {
    let gap = Vector3::from_fn(|k, _| {
        if b.mins[k] > a.maxs[k] {
            b.mins[k] - a.maxs[k]
        } else if a.mins[k] > b.maxs[k] {
            a.mins[k] - b.maxs[k]
        } else {
            0.0
        }
    });
    let distance = gap.norm();
    if distance > reach {
        return Separation::Beyond;
    }
    if distance == 0.0 {
        return Separation::Near {
            distance,
            slab: None,
        };
    }
    // From `a` toward `b` on each separated axis: along it the slab is `distance` wide.
    let n = Vector3::from_fn(|k, _| {
        if b.mins[k] > a.maxs[k] {
            gap[k]
        } else {
            -gap[k]
        }
    }) / distance;
    Separation::Near {
        distance,
        slab: Some((distance, n)),
    }
}

impl CollisionChecker<'_> {
    /// True when every pair, and the workspace bounds, certify the whole path on their own.
    /// `queries` counts the distance queries of the pairs' advancement.
    pub(super) fn pairs_free(&self, sweep: &Sweep, queries: &Cell<u64>) -> bool {
        if !self.workspace_free(sweep) {
            return false;
        }
        let obstacles = &self.model.scene.obstacles;
        self.shape.parts.iter().all(|pa| {
            let reach = sweep.swept(&pa.shape.compute_aabb(&(sweep.a * pa.offset)));
            let clear = self
                .model
                .obstacle_index
                .nearest_first(&reach, self.epsilon, |i, eps| {
                    if self.part_clear_of(sweep, pa, &reach, &obstacles[i], queries) {
                        eps
                    } else {
                        0.0
                    }
                });
            clear > 0.0
        })
    }

    /// True when the object's part `pa`, which stays inside `reach` along the path, keeps
    /// clear of obstacle `o`.
    fn part_clear_of(
        &self,
        sweep: &Sweep,
        pa: &ConvexPart,
        reach: &Aabb,
        o: &Obstacle,
        queries: &Cell<u64>,
    ) -> bool {
        let eps = self.epsilon;
        let op = o.pose_at(self.time);
        if aabb_gap(reach, &o.aabb_at_pose(&op)) >= eps {
            return true;
        }
        let free = match o.fixed_parts() {
            Some((parts, tree)) => {
                let clear = tree.nearest_first(reach, eps, |i, best| {
                    let pb = &o.shape.parts[i];
                    let ok = aabb_gap(reach, &parts[i].aabb) >= eps
                        || self.pair_free(sweep, pa, pb, &parts[i], queries);
                    if ok { best } else { 0.0 }
                });
                clear > 0.0
            }
            None => o.parts_at_pose(op).all(|(pb, b)| {
                aabb_gap(reach, &b.aabb) >= eps || self.pair_free(sweep, pa, pb, &b, queries)
            }),
        };
        free && o.shape.surface.as_ref().is_none_or(|s| {
            self.advance(sweep, queries, |q, _| {
                let ia = q * pa.offset;
                let distance =
                    parry3d_f64::query::distance(&ia, &*pa.shape, &op, &*s.shape).unwrap_or(0.0);
                Separation::Near {
                    distance,
                    slab: None,
                }
            })
        })
    }

    /// True when the object's part `pa` keeps clear of the obstacle part `pb` placed at `b`.
    fn pair_free(
        &self,
        sweep: &Sweep,
        pa: &ConvexPart,
        pb: &ConvexPart,
        b: &PlacedPart,
        queries: &Cell<u64>,
    ) -> bool {
        self.advance(sweep, queries, |q, reach| {
            let ia = q * pa.offset;
            if b.fills_aabb && pa.box_like && axis_aligned(&ia.rotation) {
                box_separation(&pa.shape.compute_aabb(&ia), &b.aabb, reach)
            } else {
                separation(&ia, pa, &b.iso, pb, reach)
            }
        })
    }

    /// Conservative advancement of one pair along the path: `measure(q, reach)` says where
    /// the pair stands at configuration `q`, or that it is more than `reach` apart.
    fn advance(
        &self,
        sweep: &Sweep,
        queries: &Cell<u64>,
        mut measure: impl FnMut(&Isometry3<f64>, f64) -> Separation,
    ) -> bool {
        let eps = self.epsilon;
        let mut s = 0.0_f64;
        loop {
            let reach = sweep.len * (1.0 - s) + eps;
            queries.set(queries.get() + 1);
            let Separation::Near { distance, slab } = measure(&sweep.at(s), reach) else {
                return true;
            };
            if distance <= eps {
                return false;
            }
            let step = sweep.step(distance, slab, eps);
            if s >= 1.0 || step > 1.0 - s {
                return true;
            }
            s = (s + step).min(1.0);
        }
    }

    /// True when the object's bounds keep more than `epsilon / 2` inside the workspace along
    /// the path (each face of the workspace is a pair with a known plane).
    fn workspace_free(&self, sweep: &Sweep) -> bool {
        let w = &self.model.scene.workspace;
        let eps = self.epsilon;
        let mut s = 0.0_f64;
        loop {
            let ob = self.world_aabb(&sweep.at(s));
            let mut step = f64::INFINITY;
            for k in 0..3 {
                let e = Vector3::ith(k, 1.0);
                for (gap, n) in [(w.maxs[k] - ob.maxs[k], e), (ob.mins[k] - w.mins[k], -e)] {
                    if gap <= eps {
                        return false;
                    }
                    step = step.min(sweep.step(gap, Some((gap, n)), eps));
                }
            }
            if s >= 1.0 || step > 1.0 - s {
                return true;
            }
            s = (s + step).min(1.0);
        }
    }
}
