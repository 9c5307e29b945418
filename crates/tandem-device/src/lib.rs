//! # tandem-device — the device bridge
//!
//! A VR engine or a haptic driver talks to a Tandem session over UDP with the small binary
//! protocol of [`protocol`] (documented in `docs/device-protocol.md`). [`udp::UdpBridge`] binds
//! `127.0.0.1` by default, receives device poses and sends back the guidance torsor and
//! authority weight for each. Malformed, oversized, out-of-order and duplicate packets are
//! dropped and counted ([`udp::BridgeStats`]); nothing a peer sends can stop a session.
//! [`device::UdpDevice`] is the bridge as a device of the session loop
//! (`tandem_session::runner::Device`): poses in, guidance back, `device-silent` after 10 s
//! without a packet. [`web`] is the operator station: the same packets over a WebSocket from
//! a page served by the session, so a person drives a trial from a browser or a headset.

pub mod device;
pub mod protocol;
pub mod trial_control;
pub mod udp;
pub mod web;

pub use device::UdpDevice;
pub use protocol::{GuidancePacket, PosePacket, ProtocolError};
pub use trial_control::{ButtonWatch, ControlPose, TrialEnd, TrialStart};
pub use udp::{BridgeStats, UdpBridge};
