//! The operator station: a person drives a trial from a browser or a WebXR headset.
//!
//! [`WebStation`] serves the page (every file of `crates/tandem-device/web/`, embedded in the
//! binary) and one operator WebSocket on one TCP port, loopback by default. The page sends the
//! same 84-byte pose packets as a UDP device, in binary frames, and gets the same 88-byte
//! guidance packets back; control messages (the trial to run, Ready, state, round trips) are
//! JSON text frames ([`messages`]). [`WebDevice`] is one trial of the station as a session
//! device. Wire format and setup: `docs/operator-station.md`.

mod assets;
mod device;
mod http;
mod messages;
mod scene_view;
mod station;

pub use assets::asset;
pub use device::{RoundTrips, STATE_RATE_HZ, WebDevice};
pub use messages::{
    Coupling, DEFAULT_COUPLING_GAIN, DEFAULT_COUPLING_GAIN_ROT, DEFAULT_INPUT_RATE_HZ,
    MAX_RTT_SAMPLES, MovingPose, PageMsg, ServerMsg, StateMsg, TrialInfo,
};
pub use scene_view::{
    BoundsView, MeshView, ObjectView, ObstacleView, PlaceView, PoseView, SceneView,
};
pub use station::{
    EVENT_QUEUE, Event, MAX_CONNECTIONS, MAX_MESSAGE, OUT_QUEUE, Outgoing, StationStats, WebStation,
};
