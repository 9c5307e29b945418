// The page's packet code (crates/tandem-device/web/protocol.js) against docs/device-protocol.md:
// CRC-32 as zlib.crc32, the pose packet byte for byte as Python's struct + zlib make it
// (examples/udp_device_client.py), guidance packets checked for length, magic and CRC.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import zlib from 'node:zlib';
import { crc32, encodePose, decodePose, encodeGuidance, decodeGuidance, POSE_LEN, GUIDANCE_LEN } from '../../crates/tandem-device/web/protocol.js';

test('crc32 is zlib.crc32', () => {
  const check = new TextEncoder().encode('123456789');
  assert.equal(crc32(check), 0xcbf43926);
  const bytes = new Uint8Array(1000).map((_, i) => (i * 131 + 7) & 0xff);
  if (zlib.crc32) assert.equal(crc32(bytes), zlib.crc32(bytes));
});

test('pose packet: 84 bytes, the layout of docs/device-protocol.md', () => {
  // struct.pack('<4sB3xIQ3d4dI', b'TDMP', 1, 7, 123, 1, 2, 3, 0, 0, 0, 1, 5) + crc32
  const golden = '54444d5001000000070000007b00000000000000000000000000f03f00000000000000400000000000000840000000000000000000000000000000000000000000000000000000000000f03f050000006c38ad02';
  const p = new Uint8Array(encodePose(7, 123n, [1, 2, 3], [0, 0, 0, 1], 5));
  assert.equal(p.length, POSE_LEN);
  assert.equal(Buffer.from(p).toString('hex'), golden);
  const d = decodePose(p.buffer);
  assert.deepEqual(d, { seq: 7, tNs: 123n, position: [1, 2, 3], orientation: [0, 0, 0, 1], buttons: 5 });
  p[30] ^= 1;
  assert.equal(decodePose(p.buffer), null, 'a flipped bit fails the CRC');
});

test('guidance packet: decoded, and refused when length, magic, version or CRC is wrong', () => {
  const buf = encodeGuidance(9, 1234567890123n, [1, -2, 3.5], [0.1, 0.2, -0.3], 0.75, 1);
  assert.equal(buf.byteLength, GUIDANCE_LEN);
  const g = decodeGuidance(buf);
  assert.deepEqual(g, { seq: 9, tNs: 1234567890123n, force: [1, -2, 3.5], torque: [0.1, 0.2, -0.3], alpha: 0.75, goalReached: true, rejected: false });
  assert.ok(decodeGuidance(buf.slice(0, 87)).error);
  const bad = new Uint8Array(buf.slice(0));
  bad[0] = 0x58;
  assert.match(decodeGuidance(bad.buffer).error, /magic/);
  const v2 = new Uint8Array(buf.slice(0));
  v2[4] = 2;
  assert.match(decodeGuidance(v2.buffer).error, /version/);
  const flip = new Uint8Array(buf.slice(0));
  flip[40] ^= 0x10;
  assert.match(decodeGuidance(flip.buffer).error, /CRC/);
  assert.equal(decodeGuidance(encodeGuidance(1, 1n, [0, 0, 0], [0, 0, 0], 1, 2)).rejected, true);
  // struct.pack('<4sBB2xIQ3d3dd8x', b'TDMG', 1, 3, 42, 999, 1.5, -2.25, 4, 0.125, -0.5, 0.25, 0.6) + crc32
  const golden = Buffer.from('54444d47010300002a000000e703000000000000000000000000f83f00000000000002c00000000000001040000000000000c03f000000000000e0bf000000000000d03f333333333333e33f0000000000000000bad1f850', 'hex');
  const gg = decodeGuidance(golden.buffer.slice(golden.byteOffset, golden.byteOffset + golden.length));
  assert.deepEqual(gg, { seq: 42, tNs: 999n, force: [1.5, -2.25, 4], torque: [0.125, -0.5, 0.25], alpha: 0.6, goalReached: true, rejected: true });
});
