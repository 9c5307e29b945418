//! The operator station (the crate documentation describes it).

mod assets;
mod device;
mod http;
mod messages;
mod scene_view;
mod station;

pub use assets::page_asset;
pub use device::{RoundTrips, STATE_RATE_HZ, WebDevice};
pub use messages::{
    Coupling, DEFAULT_COUPLING_GAIN, DEFAULT_COUPLING_GAIN_ROT, DEFAULT_INPUT_RATE_HZ,
    MAX_RTT_SAMPLES, MovingPose, PageMsg, ServerMsg, StateMsg, TrialInfo,
};
pub use scene_view::{
    BoundsView, MeshView, ObjectView, ObstacleView, PlaceView, PoseView, SceneView,
};
pub use station::{
    EVENT_QUEUE, MAX_CONNECTIONS, MAX_MESSAGE, OUT_QUEUE, Outgoing, StationEvent, StationStats,
    WebStation,
};
