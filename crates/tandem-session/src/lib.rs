//! # tandem-session — the deterministic session stack
//!
//! [`SessionStack`] joins the planners of `tandem-planner` and the control-sharing classes of
//! `tandem-control` into one state machine: `tick(input) -> output`, inputs are session time
//! and the device pose, outputs are the guidance torsor, the authority weight, the intent
//! estimate, plan updates and events ([`io`]; which message goes on which recorded channel,
//! and back: [`channel`]). [`SimulatedOperator`] is a device source that
//! follows the guidance (with scripted intents, [`script`]); [`trial`] runs a whole simulated
//! trial and [`digest`] fingerprints an output stream. [`runner`] is the session loop every
//! caller shares (device → stack → sinks, until an end condition).
//!
//! **Determinism.** Same scene, config, seed and inputs → bit-identical outputs: no clock, no
//! IO, no hash-map iteration, no threads in the stack, one seeded generator. (The offline
//! participant fit spreads independent computations over threads with [`ordered_map`],
//! whose results do not depend on them.)

pub mod channel;
pub mod config;
pub mod config_override;
pub mod digest;
pub mod hand_fit;
pub mod io;
pub mod lossless;
pub mod operator;
pub mod participant;
pub mod runner;
pub mod script;
pub mod stack;
pub mod tick_block;
pub mod trial;

pub use config::{ConfigError, SessionConfig};
pub use config_override::ConfigOverride;
pub use io::{TickInput, TickOutput};
pub use operator::SimulatedOperator;
pub use script::OperatorScript;
pub use stack::{SessionCounters, SessionError, SessionStack};

mod ordered;
pub use ordered::ordered_map;
