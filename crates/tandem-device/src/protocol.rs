//! The wire format (little-endian, fixed size, CRC-32 protected).
//!
//! **Pose packet** (device → Tandem), [`POSE_PACKET_LEN`] = 84 bytes:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `TDMP` |
//! | 4 | 1 | protocol version (1) |
//! | 5 | 3 | reserved, zero |
//! | 8 | 4 | sequence number `u32` (strictly increasing) |
//! | 12 | 8 | timestamp `u64`, nanoseconds of the device's clock, any origin (strictly increasing) |
//! | 20 | 24 | position `[f64; 3]`, metres |
//! | 44 | 32 | orientation quaternion `[x, y, z, w]` as `[f64; 4]` |
//! | 76 | 4 | buttons `u32` bit mask (meaning: [`crate::trial_control::buttons`]) |
//! | 80 | 4 | CRC-32 (IEEE) of bytes 0..80 |
//!
//! **Guidance packet** (Tandem → device), [`GUIDANCE_PACKET_LEN`] = 88 bytes:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `TDMG` |
//! | 4 | 1 | protocol version (1) |
//! | 5 | 1 | flags: bit 0 goal reached, bit 1 input rejected |
//! | 6 | 2 | reserved, zero |
//! | 8 | 4 | sequence number of the pose packet it answers |
//! | 12 | 8 | timestamp `u64` of that pose packet |
//! | 20 | 24 | force `[f64; 3]`, newtons (already scaled by the authority weight) |
//! | 44 | 24 | torque `[f64; 3]`, newton-metres (already scaled) |
//! | 68 | 8 | authority weight `f64` in `[α_min, 1]` |
//! | 76 | 8 | reserved, zero |
//! | 84 | 4 | CRC-32 (IEEE) of bytes 0..84 |

use thiserror::Error;

/// Magic of a pose packet.
pub const POSE_MAGIC: [u8; 4] = *b"TDMP";
/// Magic of a guidance packet.
pub const GUIDANCE_MAGIC: [u8; 4] = *b"TDMG";
/// Protocol version.
pub const PROTOCOL_VERSION: u8 = 1;
/// Size of a pose packet.
pub const POSE_PACKET_LEN: usize = 84;
/// Size of a guidance packet.
pub const GUIDANCE_PACKET_LEN: usize = 88;

/// Why a packet was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProtocolError {
    /// Wrong length.
    #[error("packet is {got} bytes, expected {expected}")]
    Length {
        /// Received length.
        got: usize,
        /// Expected length.
        expected: usize,
    },
    /// Wrong magic.
    #[error("bad magic {0:02x?}")]
    Magic([u8; 4]),
    /// Unsupported version.
    #[error("unsupported protocol version {0} (this Tandem speaks {PROTOCOL_VERSION})")]
    Version(u8),
    /// Checksum mismatch.
    #[error("CRC mismatch: packet says {stated:08x}, contents give {computed:08x}")]
    Crc {
        /// CRC in the packet.
        stated: u32,
        /// CRC of the contents.
        computed: u32,
    },
    /// A value is NaN or infinite, or the quaternion is zero.
    #[error("non-finite or degenerate pose value")]
    NonFinite,
}

/// A device pose as sent by the device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PosePacket {
    /// Sequence number.
    pub seq: u32,
    /// The device's clock, nanoseconds (any origin; session time starts at the first
    /// accepted pose).
    pub timestamp_ns: u64,
    /// Position, metres.
    pub position: [f64; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Buttons.
    pub buttons: u32,
}

/// The guidance sent back for one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidancePacket {
    /// Sequence number of the pose answered.
    pub seq: u32,
    /// Timestamp of the pose answered.
    pub timestamp_ns: u64,
    /// Force, N.
    pub force: [f64; 3],
    /// Torque, N·m.
    pub torque: [f64; 3],
    /// Authority weight.
    pub authority: f64,
    /// Goal reached.
    pub goal_reached: bool,
    /// The pose was rejected by the session (NaN, out of workspace, time jump…).
    pub input_rejected: bool,
}

fn put_f64s(buf: &mut [u8], at: usize, v: &[f64]) {
    for (i, x) in v.iter().enumerate() {
        buf[at + 8 * i..at + 8 * i + 8].copy_from_slice(&x.to_le_bytes());
    }
}

fn get_f64(buf: &[u8], at: usize) -> f64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&buf[at..at + 8]);
    f64::from_le_bytes(b)
}

fn get_u32(buf: &[u8], at: usize) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&buf[at..at + 4]);
    u32::from_le_bytes(b)
}

fn get_u64(buf: &[u8], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&buf[at..at + 8]);
    u64::from_le_bytes(b)
}

fn check_frame(buf: &[u8], len: usize, magic: [u8; 4]) -> Result<(), ProtocolError> {
    if buf.len() != len {
        return Err(ProtocolError::Length {
            got: buf.len(),
            expected: len,
        });
    }
    let m = [buf[0], buf[1], buf[2], buf[3]];
    if m != magic {
        return Err(ProtocolError::Magic(m));
    }
    if buf[4] != PROTOCOL_VERSION {
        return Err(ProtocolError::Version(buf[4]));
    }
    let stated = get_u32(buf, len - 4);
    let computed = crc32fast::hash(&buf[..len - 4]);
    if stated != computed {
        return Err(ProtocolError::Crc { stated, computed });
    }
    Ok(())
}

impl PosePacket {
    /// Encodes into exactly [`POSE_PACKET_LEN`] bytes.
    pub fn encode(&self) -> [u8; POSE_PACKET_LEN] {
        let mut b = [0u8; POSE_PACKET_LEN];
        b[0..4].copy_from_slice(&POSE_MAGIC);
        b[4] = PROTOCOL_VERSION;
        b[8..12].copy_from_slice(&self.seq.to_le_bytes());
        b[12..20].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        put_f64s(&mut b, 20, &self.position);
        put_f64s(&mut b, 44, &self.orientation);
        b[76..80].copy_from_slice(&self.buttons.to_le_bytes());
        let crc = crc32fast::hash(&b[..80]);
        b[80..84].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decodes and validates a datagram.
    pub fn decode(buf: &[u8]) -> Result<Self, ProtocolError> {
        check_frame(buf, POSE_PACKET_LEN, POSE_MAGIC)?;
        let position = [get_f64(buf, 20), get_f64(buf, 28), get_f64(buf, 36)];
        let orientation = [
            get_f64(buf, 44),
            get_f64(buf, 52),
            get_f64(buf, 60),
            get_f64(buf, 68),
        ];
        if position
            .iter()
            .chain(orientation.iter())
            .any(|v| !v.is_finite())
            || orientation.iter().map(|v| v * v).sum::<f64>() < 1e-12
        {
            return Err(ProtocolError::NonFinite);
        }
        Ok(PosePacket {
            seq: get_u32(buf, 8),
            timestamp_ns: get_u64(buf, 12),
            position,
            orientation,
            buttons: get_u32(buf, 76),
        })
    }
}

impl GuidancePacket {
    /// Encodes into exactly [`GUIDANCE_PACKET_LEN`] bytes.
    pub fn encode(&self) -> [u8; GUIDANCE_PACKET_LEN] {
        let mut b = [0u8; GUIDANCE_PACKET_LEN];
        b[0..4].copy_from_slice(&GUIDANCE_MAGIC);
        b[4] = PROTOCOL_VERSION;
        b[5] = u8::from(self.goal_reached) | (u8::from(self.input_rejected) << 1);
        b[8..12].copy_from_slice(&self.seq.to_le_bytes());
        b[12..20].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        put_f64s(&mut b, 20, &self.force);
        put_f64s(&mut b, 44, &self.torque);
        put_f64s(&mut b, 68, &[self.authority]);
        let crc = crc32fast::hash(&b[..84]);
        b[84..88].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decodes and validates a datagram.
    pub fn decode(buf: &[u8]) -> Result<Self, ProtocolError> {
        check_frame(buf, GUIDANCE_PACKET_LEN, GUIDANCE_MAGIC)?;
        Ok(GuidancePacket {
            seq: get_u32(buf, 8),
            timestamp_ns: get_u64(buf, 12),
            force: [get_f64(buf, 20), get_f64(buf, 28), get_f64(buf, 36)],
            torque: [get_f64(buf, 44), get_f64(buf, 52), get_f64(buf, 60)],
            authority: get_f64(buf, 68),
            goal_reached: buf[5] & 1 != 0,
            input_rejected: buf[5] & 2 != 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> PosePacket {
        PosePacket {
            seq: 7,
            timestamp_ns: 1_000_000,
            position: [0.1, 0.2, 0.3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: 3,
        }
    }

    #[test]
    fn round_trips() {
        let p = sample();
        assert_eq!(PosePacket::decode(&p.encode()), Ok(p));
        let g = GuidancePacket {
            seq: 7,
            timestamp_ns: 5,
            force: [1.0, -2.0, 3.0],
            torque: [0.1, 0.0, -0.1],
            authority: 0.75,
            goal_reached: true,
            input_rejected: false,
        };
        assert_eq!(GuidancePacket::decode(&g.encode()), Ok(g));
    }

    #[test]
    fn every_single_bit_flip_is_rejected() {
        let bytes = sample().encode();
        for i in 0..bytes.len() * 8 {
            let mut b = bytes;
            b[i / 8] ^= 1 << (i % 8);
            assert!(PosePacket::decode(&b).is_err(), "flip of bit {i} accepted");
        }
    }

    #[test]
    fn wrong_sizes_magic_and_nan_are_rejected() {
        let bytes = sample().encode();
        assert!(matches!(
            PosePacket::decode(&bytes[..83]),
            Err(ProtocolError::Length { got: 83, .. })
        ));
        let mut long = bytes.to_vec();
        long.push(0);
        assert!(matches!(
            PosePacket::decode(&long),
            Err(ProtocolError::Length { .. })
        ));
        assert!(matches!(
            PosePacket::decode(&[]),
            Err(ProtocolError::Length { .. })
        ));
        let mut nan = sample();
        nan.position[0] = f64::NAN;
        assert_eq!(
            PosePacket::decode(&nan.encode()),
            Err(ProtocolError::NonFinite)
        );
        let mut zero_q = sample();
        zero_q.orientation = [0.0; 4];
        assert_eq!(
            PosePacket::decode(&zero_q.encode()),
            Err(ProtocolError::NonFinite)
        );
        let g = GuidancePacket::decode(&bytes[..]).expect_err("a pose is no guidance packet");
        assert!(matches!(g, ProtocolError::Length { .. }));
    }
}
