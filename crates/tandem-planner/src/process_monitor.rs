//! The *process monitoring* of §3.2.4: which milestone is next while the user progresses.
//!
//! * a geometric milestone (RRT waypoint) is reached within θ_d in position and within the
//!   angular threshold in orientation;
//! * a border milestone is reached as soon as the object's position enters the border region
//!   (even if it is not at the milestone configuration itself); the next topological step
//!   then starts (geometric milestones of the step not yet reached are skipped);
//! * the goal is reached within θ_d of the goal position.
//!
//! [`ProcessMonitor::update`] allocates nothing: it returns its events in a fixed-capacity
//! [`Events`] buffer.

use crate::config::PlannerConfig;
use crate::plan::{MilestoneKind, Plan};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use tandem_model::{BorderId, EnvironmentModel, Region};

/// Something the monitor noticed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "event")]
pub enum MonitorEvent {
    /// A geometric milestone was reached.
    MilestoneReached {
        /// Milestone index in the plan.
        milestone: usize,
        /// Its step.
        step: usize,
    },
    /// The object entered the border ending a step.
    BorderEntered {
        /// Milestone index in the plan.
        milestone: usize,
        /// The step that ended.
        step: usize,
        /// The border.
        border: BorderId,
    },
    /// A new step started.
    StepStarted {
        /// The step.
        step: usize,
    },
    /// The goal was reached.
    GoalReached {
        /// Milestone index in the plan.
        milestone: usize,
    },
}

/// Maximum number of events of one update.
pub const MAX_EVENTS: usize = 8;

/// The events of one update (fixed capacity, no allocation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Events {
    buf: [Option<MonitorEvent>; MAX_EVENTS],
    len: usize,
}

impl Events {
    const EMPTY: Events = Events {
        buf: [None; MAX_EVENTS],
        len: 0,
    };

    fn push(&mut self, e: MonitorEvent) {
        if self.len < MAX_EVENTS {
            self.buf[self.len] = Some(e);
            self.len += 1;
        }
    }

    /// Number of events.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing happened.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The events in order.
    pub fn iter(&self) -> impl Iterator<Item = MonitorEvent> + '_ {
        self.buf[..self.len].iter().flatten().copied()
    }
}

#[derive(Clone, Debug)]
struct Target {
    pose: Isometry3<f64>,
    kind: MilestoneKind,
    step: usize,
    border: Option<(BorderId, Region)>,
}

/// Monitors the progress along a plan.
#[derive(Clone, Debug)]
pub struct ProcessMonitor {
    targets: Vec<Target>,
    next: usize,
    step: usize,
    theta_d: f64,
    angular_threshold: f64,
}

impl ProcessMonitor {
    /// A monitor of `plan` (border regions are taken from `model`).
    pub fn new(plan: &Plan, model: &EnvironmentModel, cfg: &PlannerConfig) -> Self {
        let targets = plan
            .milestones
            .iter()
            .map(|m| Target {
                pose: m.pose.to_isometry().unwrap_or_else(Isometry3::identity),
                kind: m.kind,
                step: m.step,
                border: m.border.map(|b| (b, model.border(b).region)),
            })
            .collect();
        Self {
            targets,
            next: 0,
            step: 0,
            theta_d: cfg.theta_d,
            angular_threshold: cfg.angular_threshold,
        }
    }

    /// The milestone to guide toward, or `None` once the goal is reached.
    pub fn current_target(&self) -> Option<&Isometry3<f64>> {
        self.targets.get(self.next).map(|t| &t.pose)
    }

    /// Index of the next milestone.
    pub fn next_milestone(&self) -> usize {
        self.next
    }

    /// The current step.
    pub fn current_step(&self) -> usize {
        self.step
    }

    /// True once the goal is reached.
    pub fn finished(&self) -> bool {
        self.next >= self.targets.len()
    }

    fn reached(&self, t: &Target, pose: &Isometry3<f64>) -> bool {
        let p = pose.translation.vector;
        let dp = (t.pose.translation.vector - p).norm();
        match t.kind {
            MilestoneKind::Geometric => {
                dp <= self.theta_d
                    && t.pose.rotation.angle_to(&pose.rotation) <= self.angular_threshold
            }
            MilestoneKind::Border => match &t.border {
                Some((_, r)) => r.contains(&[p.x, p.y, p.z]),
                None => dp <= self.theta_d,
            },
            MilestoneKind::Goal => dp <= self.theta_d,
        }
    }

    /// Feeds the object's current pose; returns what happened. Several milestones can be
    /// passed in one update (at most [`MAX_EVENTS`] events are reported).
    pub fn update(&mut self, pose: &Isometry3<f64>) -> Events {
        let mut ev = Events::EMPTY;
        // Entering the step's border ends the step even if intermediate geometric milestones
        // were skipped (§3.2.4: the topological milestone is the border itself).
        let p = pose.translation.vector;
        let p = [p.x, p.y, p.z];
        if let Some(t) = self.targets.get(self.next) {
            let step = t.step;
            let mut k = self.next;
            while let Some(u) = self.targets.get(k) {
                if u.step != step {
                    break;
                }
                if u.kind == MilestoneKind::Border
                    && k > self.next
                    && u.border.as_ref().is_some_and(|(_, r)| r.contains(&p))
                {
                    self.next = k;
                    break;
                }
                k += 1;
            }
        }
        while let Some(t) = self.targets.get(self.next) {
            if !self.reached(t, pose) {
                break;
            }
            let (idx, step, kind, border) = (self.next, t.step, t.kind, t.border);
            self.next += 1;
            match kind {
                MilestoneKind::Geometric => ev.push(MonitorEvent::MilestoneReached {
                    milestone: idx,
                    step,
                }),
                MilestoneKind::Border => {
                    if let Some((b, _)) = border {
                        ev.push(MonitorEvent::BorderEntered {
                            milestone: idx,
                            step,
                            border: b,
                        });
                    }
                    if let Some(n) = self.targets.get(self.next) {
                        self.step = n.step;
                        ev.push(MonitorEvent::StepStarted { step: n.step });
                    }
                }
                MilestoneKind::Goal => {
                    ev.push(MonitorEvent::GoalReached { milestone: idx });
                    break;
                }
            }
        }
        ev
    }
}
