//! Trial control, protocol version 2 (`docs/device-protocol.md`): what a VR app learns of the
//! trial and how a participant ends it. Version 1 devices, which never send a hello, are
//! served exactly as before.
//!
//! - **Hello** (device → Tandem), [`HELLO_LEN`] = 12 bytes: magic `TDMH`, the protocol
//!   version the device speaks (2 or later), 3 reserved bytes, CRC-32 of bytes 0..8. The
//!   device sends it (every 100 ms or so) until it gets the trial.
//! - **Trial** (Tandem → device), `TDMT`, and **end** (Tandem → device), `TDME`: magic,
//!   version 2, 3 reserved bytes, `u32` length of the JSON that follows (at most
//!   [`MAX_CONTROL_JSON`]), the JSON ([`TrialStart`], [`TrialEnd`]), CRC-32 of everything
//!   before it.
//! - **Buttons** of the pose packets of a device that said hello have a meaning
//!   ([`buttons`], [`ButtonWatch`]); a version 1 device's buttons are only recorded.

use crate::protocol::ProtocolError;
use serde::{Deserialize, Serialize};
use tandem_session::ParticipantEnd;

/// Magic of a hello.
pub const HELLO_MAGIC: [u8; 4] = *b"TDMH";
/// Magic of a trial message.
pub const TRIAL_MAGIC: [u8; 4] = *b"TDMT";
/// Magic of an end message.
pub const END_MAGIC: [u8; 4] = *b"TDME";
/// The protocol version that has trial control.
pub const CONTROL_VERSION: u8 = 2;
/// Size of a hello.
pub const HELLO_LEN: usize = 12;
/// Largest JSON body of a trial or end message, bytes (one datagram, well under any MTU
/// limit of a loopback or LAN path that fragments).
pub const MAX_CONTROL_JSON: usize = 8192;
/// Header (magic, version, reserved, length) of a trial or end message.
const CONTROL_HEAD: usize = 12;

/// The meaning of the pose packet's `buttons` bits for a device that said hello.
pub mod buttons {
    /// The participant says the task is done: the trial ends `participant-done`.
    pub const DONE: u32 = 1 << 0;
    /// The participant gives up: the trial ends `participant-gave-up`.
    pub const GIVE_UP: u32 = 1 << 1;
    /// Pause: reserved. This version does not pause (session time is the device's clock);
    /// the bit is recorded and otherwise ignored.
    pub const PAUSE: u32 = 1 << 2;
}

/// Turns the buttons of successive poses into a participant's end of the trial. A press
/// counts on a change from released to pressed: a bit already held in the trial's first
/// poses (a button still down from the trial before) does nothing until it is released.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ButtonWatch {
    armed: bool,
}

impl ButtonWatch {
    /// The end that the buttons of the next accepted pose signal, if any (give up wins when
    /// both are pressed at once).
    pub fn press(&mut self, pressed: u32) -> Option<ParticipantEnd> {
        let ends = pressed & (buttons::DONE | buttons::GIVE_UP);
        if ends == 0 {
            self.armed = true;
            return None;
        }
        if !self.armed {
            return None;
        }
        self.armed = false;
        Some(if ends & buttons::GIVE_UP != 0 {
            ParticipantEnd::GaveUp
        } else {
            ParticipantEnd::Done
        })
    }
}

/// A pose in a control message: position (m) and quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlPose {
    /// Position, m, scene frame.
    pub position: [f64; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl From<&nalgebra::Isometry3<f64>> for ControlPose {
    fn from(p: &nalgebra::Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        ControlPose {
            position: [t.x, t.y, t.z],
            orientation: [q.x, q.y, q.z, q.w],
        }
    }
}

/// The trial message (`TDMT`): what the VR app needs to set the trial up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialStart {
    /// Protocol version ([`CONTROL_VERSION`]).
    pub protocol: u8,
    /// Study id (studies only).
    pub study: Option<String>,
    /// Participant id (studies only).
    pub participant: Option<String>,
    /// Trial index in the participant's sequence, 1-based.
    pub trial: u32,
    /// Trials in the sequence (1 for `tandem run`).
    pub trials: u32,
    /// Condition name (studies only).
    pub condition: Option<String>,
    /// A practice trial.
    pub practice: bool,
    /// Instructions to show the participant (may be empty).
    pub instructions: String,
    /// Scene name.
    pub scene: String,
    /// Manipulated object.
    pub object: String,
    /// Where the object starts: the first pose should be near it.
    pub start: ControlPose,
    /// Where it should go.
    pub goal: ControlPose,
    /// Time limit, s of session time.
    pub duration_s: f64,
    /// The rate the session expects poses at, Hz.
    pub rate_hz: f64,
}

/// The end message (`TDME`), sent three times (a datagram may be lost; repeats are equal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialEnd {
    /// Protocol version ([`CONTROL_VERSION`]).
    pub protocol: u8,
    /// The trial it ends (as in its [`TrialStart`]).
    pub trial: u32,
    /// Why: `goal`, `duration`, `interrupted`, `participant-done`, `participant-gave-up`,
    /// `device-silent`, `device-invalid`.
    pub reason: String,
    /// Goal reached.
    pub goal_reached: bool,
    /// Ticks recorded.
    pub ticks: u64,
    /// Session time at the end, s.
    pub duration_s: f64,
    /// Another trial is planned after this one.
    pub more: bool,
}

/// Why a control message could not be made.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ControlError {
    /// The JSON would not fit in one message.
    #[error(
        "the trial message is {len} bytes of JSON, more than the protocol's {max} (shorten the instructions)"
    )]
    TooLong {
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Not serialisable (a non-finite number).
    #[error("the trial message does not serialise: {0}")]
    Json(String),
}

/// Decodes a hello: the version the device speaks (2 or later).
pub fn decode_hello(buf: &[u8]) -> Result<u8, ProtocolError> {
    if buf.len() != HELLO_LEN {
        return Err(ProtocolError::Length {
            got: buf.len(),
            expected: HELLO_LEN,
        });
    }
    check_magic_crc(buf, HELLO_MAGIC)?;
    match buf[4] {
        v if v >= CONTROL_VERSION => Ok(v),
        v => Err(ProtocolError::Version(v)),
    }
}

/// Encodes a hello speaking `version`.
pub fn encode_hello(version: u8) -> [u8; HELLO_LEN] {
    let mut b = [0u8; HELLO_LEN];
    b[0..4].copy_from_slice(&HELLO_MAGIC);
    b[4] = version;
    let crc = crc32fast::hash(&b[..8]);
    b[8..12].copy_from_slice(&crc.to_le_bytes());
    b
}

fn check_magic_crc(buf: &[u8], magic: [u8; 4]) -> Result<(), ProtocolError> {
    let m = [buf[0], buf[1], buf[2], buf[3]];
    if m != magic {
        return Err(ProtocolError::Magic(m));
    }
    let at = buf.len() - 4;
    let stated = u32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]]);
    let computed = crc32fast::hash(&buf[..at]);
    if stated != computed {
        return Err(ProtocolError::Crc { stated, computed });
    }
    Ok(())
}

/// Frames `body` as a control message with `magic`.
pub fn encode_control<T: Serialize>(magic: [u8; 4], body: &T) -> Result<Vec<u8>, ControlError> {
    let json = serde_json::to_vec(body).map_err(|e| ControlError::Json(e.to_string()))?;
    if json.len() > MAX_CONTROL_JSON {
        return Err(ControlError::TooLong {
            len: json.len(),
            max: MAX_CONTROL_JSON,
        });
    }
    let mut b = Vec::with_capacity(CONTROL_HEAD + json.len() + 4);
    b.extend_from_slice(&magic);
    b.extend_from_slice(&[CONTROL_VERSION, 0, 0, 0]);
    // At most MAX_CONTROL_JSON, checked above.
    b.extend_from_slice(&(json.len() as u32).to_le_bytes());
    b.extend_from_slice(&json);
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    Ok(b)
}

/// Checks the framing of a control message with `magic` and returns its JSON body.
pub fn decode_control(buf: &[u8], magic: [u8; 4]) -> Result<&[u8], ProtocolError> {
    if buf.len() < CONTROL_HEAD + 4 || buf.len() > CONTROL_HEAD + MAX_CONTROL_JSON + 4 {
        return Err(ProtocolError::Length {
            got: buf.len(),
            expected: CONTROL_HEAD + 4,
        });
    }
    check_magic_crc(buf, magic)?;
    if buf[4] < CONTROL_VERSION {
        return Err(ProtocolError::Version(buf[4]));
    }
    let len = u32::from_le_bytes([buf[8], buf[9], buf[10], buf[11]]) as usize;
    if CONTROL_HEAD + len + 4 != buf.len() {
        return Err(ProtocolError::Length {
            got: buf.len(),
            expected: CONTROL_HEAD + len + 4,
        });
    }
    Ok(&buf[CONTROL_HEAD..CONTROL_HEAD + len])
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn start() -> TrialStart {
        TrialStart {
            protocol: CONTROL_VERSION,
            study: Some("s".into()),
            participant: Some("P01".into()),
            trial: 2,
            trials: 4,
            condition: Some("firm".into()),
            practice: false,
            instructions: "Bring the cube to the green box.".into(),
            scene: "env1".into(),
            object: "cube".into(),
            start: ControlPose {
                position: [0.5, 0.5, 0.5],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            goal: ControlPose {
                position: [4.5, 0.5, 0.5],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            duration_s: 60.0,
            rate_hz: 1000.0,
        }
    }

    #[test]
    fn trial_message_round_trips() {
        let b = encode_control(TRIAL_MAGIC, &start()).unwrap();
        let body = decode_control(&b, TRIAL_MAGIC).unwrap();
        let back: TrialStart = serde_json::from_slice(body).unwrap();
        assert_eq!(back, start());
        assert!(matches!(
            decode_control(&b, END_MAGIC),
            Err(ProtocolError::Magic(_))
        ));
    }

    #[test]
    fn damaged_control_messages_are_refused() {
        let mut b = encode_control(TRIAL_MAGIC, &start()).unwrap();
        b[20] ^= 1;
        assert!(matches!(
            decode_control(&b, TRIAL_MAGIC),
            Err(ProtocolError::Crc { .. })
        ));
        assert!(decode_control(&b[..10], TRIAL_MAGIC).is_err());
    }

    #[test]
    fn long_instructions_are_an_error_naming_the_limit() {
        let mut t = start();
        t.instructions = "x".repeat(MAX_CONTROL_JSON);
        let e = encode_control(TRIAL_MAGIC, &t).unwrap_err();
        assert!(matches!(
            e,
            ControlError::TooLong {
                max: MAX_CONTROL_JSON,
                ..
            }
        ));
    }

    #[test]
    fn hello_versions() {
        assert_eq!(decode_hello(&encode_hello(2)), Ok(2));
        assert_eq!(decode_hello(&encode_hello(3)), Ok(3));
        assert_eq!(
            decode_hello(&encode_hello(1)),
            Err(ProtocolError::Version(1))
        );
        let mut h = encode_hello(2);
        h[5] = 1;
        assert!(matches!(decode_hello(&h), Err(ProtocolError::Crc { .. })));
    }

    #[test]
    fn a_press_counts_from_released_to_pressed() {
        let mut w = ButtonWatch::default();
        // Held from the trial before: nothing until released.
        assert_eq!(w.press(buttons::DONE), None);
        assert_eq!(w.press(buttons::DONE), None);
        assert_eq!(w.press(0), None);
        assert_eq!(w.press(buttons::PAUSE), None);
        assert_eq!(w.press(buttons::DONE), Some(ParticipantEnd::Done));
        let mut w = ButtonWatch::default();
        w.press(0);
        assert_eq!(
            w.press(buttons::DONE | buttons::GIVE_UP),
            Some(ParticipantEnd::GaveUp)
        );
    }
}
