#!/usr/bin/env python3
"""Example device for Tandem's UDP bridge (protocol: docs/device-protocol.md).

It plays the part of a VR engine or haptic driver: it sends the pose of the manipulated
object with a sequence number and a session-time stamp, waits for the guidance packet that
answers it, and moves the object along the guidance force as a compliant hand would.

Adapt `next_pose` to read your tracker/haptic arm instead. Standard library only.

    python3 examples/udp_device_client.py --port 47800 --start 0.5 0.5 0.5 --ticks 5000
"""
import argparse
import socket
import struct
import sys
import zlib

POSE_FMT = "<4sB3xIQ3d4dI"      # magic, version, seq, t_ns, position, quaternion xyzw, buttons
GUIDANCE_FMT = "<4sBB2xIQ3d3dd8x"  # magic, version, flags, seq, t_ns, force, torque, authority
POSE_LEN = struct.calcsize(POSE_FMT) + 4
GUIDANCE_LEN = struct.calcsize(GUIDANCE_FMT) + 4


def encode_pose(seq, t_ns, pos, quat, buttons=0):
    body = struct.pack(POSE_FMT, b"TDMP", 1, seq, t_ns, *pos, *quat, buttons)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_guidance(data):
    if len(data) != GUIDANCE_LEN:
        raise ValueError(f"guidance packet is {len(data)} bytes, expected {GUIDANCE_LEN}")
    body, (crc,) = data[:-4], struct.unpack("<I", data[-4:])
    if zlib.crc32(body) & 0xFFFFFFFF != crc:
        raise ValueError("guidance CRC mismatch")
    magic, version, flags, seq, t_ns, fx, fy, fz, tx, ty, tz, alpha = struct.unpack(GUIDANCE_FMT, body)
    if magic != b"TDMG" or version != 1:
        raise ValueError("not a Tandem guidance packet")
    return {"seq": seq, "t_ns": t_ns, "force": (fx, fy, fz), "torque": (tx, ty, tz),
            "authority": alpha, "goal_reached": bool(flags & 1), "rejected": bool(flags & 2)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--start", type=float, nargs=3, required=True, help="start position, m")
    ap.add_argument("--rate", type=float, default=1000.0, help="ticks per second of session time")
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--gain", type=float, default=0.02, help="m/s per N of guidance (compliance)")
    ap.add_argument("--garbage-every", type=int, default=0,
                    help="also send a malformed datagram every N ticks (to exercise the bridge)")
    args = ap.parse_args()

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    dest = (args.host, args.port)
    pos = list(args.start)
    quat = (0.0, 0.0, 0.0, 1.0)
    dt = 1.0 / args.rate
    answered = 0
    for seq in range(1, args.ticks + 1):
        t_ns = int(round(seq * dt * 1e9))
        sock.sendto(encode_pose(seq, t_ns, pos, quat), dest)
        if args.garbage_every and seq % args.garbage_every == 0:
            sock.sendto(b"garbage" * 3, dest)
            sock.sendto(encode_pose(seq, t_ns, pos, quat), dest)  # duplicate
        try:
            data, _ = sock.recvfrom(2048)
        except socket.timeout:
            print(f"no guidance for seq {seq}; is the session running?", file=sys.stderr)
            return 1
        g = decode_guidance(data)
        answered += 1
        if g["goal_reached"]:
            print(f"goal reached at seq {seq} (t = {t_ns / 1e9:.3f} s)")
            return 0
        for k in range(3):
            pos[k] += args.gain * g["force"][k] * dt
    print(f"sent {args.ticks} poses, {answered} answered, goal not reached")
    return 0


if __name__ == "__main__":
    sys.exit(main())
