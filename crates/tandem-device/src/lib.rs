//! # tandem-device — the device bridge
//!
//! A VR engine or a haptic driver talks to a Tandem session over UDP with the small binary
//! protocol of [`PosePacket`] and [`GuidancePacket`] (documented in
//! `docs/device-protocol.md`). [`UdpBridge`] binds `127.0.0.1` by default, receives device
//! poses and sends back the guidance torsor and authority weight for each. Malformed,
//! oversized, out-of-order and duplicate packets are dropped and counted ([`BridgeStats`]);
//! nothing a peer sends can stop a session. [`UdpDevice`] is the bridge as a device of the
//! session loop (`tandem_session`'s `Device`): poses in, guidance back, `device-silent` after
//! 10 s without a packet. Trial control (protocol version 2: hello, trial and end messages,
//! the done and give-up [`buttons`]) is [`TrialStart`], [`TrialEnd`] and [`ButtonWatch`].
//!
//! # The operator station
//!
//! A person drives a trial from a browser or a WebXR headset. [`WebStation`] serves the page
//! (every file of `crates/tandem-device/web/`, embedded in the binary) and one operator
//! WebSocket on one TCP port, loopback by default. The page sends the same 84-byte pose
//! packets as a UDP device, in binary frames, and gets the same 88-byte guidance packets
//! back; control messages (the trial to run, Ready, state, round trips) are JSON text frames
//! ([`PageMsg`], [`ServerMsg`]). [`WebDevice`] is one trial of the station as a session
//! device. Wire format and setup: `docs/operator-station.md`.

mod device;
mod protocol;
mod trial_control;
mod udp;
mod web;

pub use device::{
    DeviceClock, END_REPEATS, RECEIVE_POLL, SILENCE, UdpDevice, guidance_packet, tick_input,
};
pub use protocol::{
    GUIDANCE_MAGIC, GUIDANCE_PACKET_LEN, GuidancePacket, POSE_MAGIC, POSE_PACKET_LEN,
    PROTOCOL_VERSION, PosePacket, ProtocolError,
};
pub use trial_control::{
    ButtonWatch, CONTROL_VERSION, ControlError, ControlPose, END_MAGIC, HELLO_LEN, HELLO_MAGIC,
    MAX_CONTROL_JSON, TRIAL_MAGIC, TrialEnd, TrialStart, buttons, decode_control, decode_hello,
    encode_control, encode_hello,
};
pub use udp::{
    BridgeStats, DropReason, PacketFilter, RESYNC_AFTER, Received, UdpBridge, seq_after,
};
pub use web::{
    BoundsView, Coupling, DEFAULT_COUPLING_GAIN, DEFAULT_COUPLING_GAIN_ROT, DEFAULT_INPUT_RATE_HZ,
    EVENT_QUEUE, MAX_CONNECTIONS, MAX_MESSAGE, MAX_RTT_SAMPLES, MeshView, MovingPose, OUT_QUEUE,
    ObjectView, ObstacleView, Outgoing, PageMsg, PlaceView, PoseView, RoundTrips, STATE_RATE_HZ,
    SceneView, ServerMsg, StateMsg, StationEvent, StationStats, TrialInfo, WebDevice, WebStation,
    page_asset,
};
