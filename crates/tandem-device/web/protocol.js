// Tandem device packets (docs/device-protocol.md): little-endian, CRC-32 (IEEE, as zlib.crc32)
// of the bytes before it. Pose 84 bytes page → Tandem, guidance 88 bytes Tandem → page.

export const POSE_LEN = 84;
export const GUIDANCE_LEN = 88;

const CRC_TABLE = (() => {
  const t = new Uint32Array(256);
  for (let n = 0; n < 256; n++) {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    t[n] = c >>> 0;
  }
  return t;
})();

/** CRC-32 (IEEE 802.3, reflected, init and final xor 0xFFFFFFFF), like zlib.crc32. */
export function crc32(bytes, start = 0, end = bytes.length) {
  let c = 0xffffffff;
  for (let i = start; i < end; i++) c = CRC_TABLE[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

const MAGIC_POSE = [0x54, 0x44, 0x4d, 0x50]; // "TDMP"
const MAGIC_GUIDANCE = [0x54, 0x44, 0x4d, 0x47]; // "TDMG"

/**
 * Encodes a pose packet. `tNs` is a BigInt (nanoseconds of session time), `p` [x,y,z],
 * `q` [x,y,z,w]. Returns a fresh ArrayBuffer of 84 bytes.
 */
export function encodePose(seq, tNs, p, q, buttons = 0) {
  const buf = new ArrayBuffer(POSE_LEN);
  const v = new DataView(buf);
  const b = new Uint8Array(buf);
  b.set(MAGIC_POSE, 0);
  v.setUint8(4, 1);
  v.setUint32(8, seq >>> 0, true);
  v.setBigUint64(12, tNs, true);
  for (let i = 0; i < 3; i++) v.setFloat64(20 + 8 * i, p[i], true);
  for (let i = 0; i < 4; i++) v.setFloat64(44 + 8 * i, q[i], true);
  v.setUint32(76, buttons >>> 0, true);
  v.setUint32(80, crc32(b, 0, 80), true);
  return buf;
}

/** Decodes a pose packet (used by tests and tools); null when it is not a valid one. */
export function decodePose(buf) {
  const b = new Uint8Array(buf);
  if (b.length !== POSE_LEN) return null;
  const v = new DataView(b.buffer, b.byteOffset, b.byteLength);
  for (let i = 0; i < 4; i++) if (b[i] !== MAGIC_POSE[i]) return null;
  if (b[4] !== 1 || v.getUint32(80, true) !== crc32(b, 0, 80)) return null;
  const f = (o) => v.getFloat64(o, true);
  return {
    seq: v.getUint32(8, true),
    tNs: v.getBigUint64(12, true),
    position: [f(20), f(28), f(36)],
    orientation: [f(44), f(52), f(60), f(68)],
    buttons: v.getUint32(76, true),
  };
}

/**
 * Decodes a guidance packet; returns {error} when the length, magic, version or CRC is wrong.
 */
export function decodeGuidance(buf) {
  const b = new Uint8Array(buf);
  if (b.length !== GUIDANCE_LEN) return { error: `length ${b.length}, expected ${GUIDANCE_LEN}` };
  for (let i = 0; i < 4; i++) if (b[i] !== MAGIC_GUIDANCE[i]) return { error: 'bad magic' };
  const v = new DataView(b.buffer, b.byteOffset, b.byteLength);
  if (b[4] !== 1) return { error: `protocol version ${b[4]}` };
  if (v.getUint32(84, true) !== crc32(b, 0, 84)) return { error: 'bad CRC' };
  const f = (o) => v.getFloat64(o, true);
  const flags = b[5];
  return {
    seq: v.getUint32(8, true),
    tNs: v.getBigUint64(12, true),
    force: [f(20), f(28), f(36)],
    torque: [f(44), f(52), f(60)],
    alpha: f(68),
    goalReached: (flags & 1) !== 0,
    rejected: (flags & 2) !== 0,
  };
}

/** Encodes a guidance packet (for mocks and tests). */
export function encodeGuidance(seq, tNs, force, torque, alpha, flags = 0) {
  const buf = new ArrayBuffer(GUIDANCE_LEN);
  const v = new DataView(buf);
  const b = new Uint8Array(buf);
  b.set(MAGIC_GUIDANCE, 0);
  v.setUint8(4, 1);
  v.setUint8(5, flags);
  v.setUint32(8, seq >>> 0, true);
  v.setBigUint64(12, BigInt(tNs), true);
  for (let i = 0; i < 3; i++) v.setFloat64(20 + 8 * i, force[i], true);
  for (let i = 0; i < 3; i++) v.setFloat64(44 + 8 * i, torque[i], true);
  v.setFloat64(68, alpha, true);
  v.setUint32(84, crc32(b, 0, 84), true);
  return buf;
}
