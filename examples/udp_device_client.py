#!/usr/bin/env python3
"""Example device for Tandem's UDP bridge (protocol: docs/device-protocol.md).

It plays the part of a VR engine or haptic driver. It says hello (trial control, protocol
version 2) and waits for the trial: study, participant, condition, instructions, the
object's start and goal. Then it sends the pose of the manipulated object with a sequence
number and a timestamp, waits for the guidance packet that answers it, and moves the object
along the guidance force as a compliant hand would, until Tandem sends the end of the trial.
In a study it then says hello again for the next trial (`--trials`). `--done-after` and
`--give-up-after` press the participant's buttons; `--v1` skips trial control (a version 1
device: `--start` is then needed).

Adapt the movement to read your tracker/haptic arm instead. Standard library only.

    python3 examples/udp_device_client.py --port 47800
    python3 examples/udp_device_client.py --port 47800 --v1 --start 0.5 0.5 0.5 --ticks 5000
"""
import json
import time
import argparse
import socket
import struct
import sys
import zlib

POSE_FMT = "<4sB3xIQ3d4dI"      # magic, version, seq, t_ns, position, quaternion xyzw, buttons
GUIDANCE_FMT = "<4sBB2xIQ3d3dd8x"  # magic, version, flags, seq, t_ns, force, torque, authority
POSE_LEN = struct.calcsize(POSE_FMT) + 4
GUIDANCE_LEN = struct.calcsize(GUIDANCE_FMT) + 4
BUTTON_DONE, BUTTON_GIVE_UP = 1, 2


def encode_hello(version=2):
    body = struct.pack("<4sB3x", b"TDMH", version)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode_control(data):
    """A trial (TDMT) or end (TDME) message: (magic, dict), or None if it is not one."""
    if len(data) < 16 or data[:4] not in (b"TDMT", b"TDME"):
        return None
    (length,) = struct.unpack("<I", data[8:12])
    (crc,) = struct.unpack("<I", data[-4:])
    if 12 + length + 4 != len(data) or zlib.crc32(data[:-4]) & 0xFFFFFFFF != crc:
        raise ValueError("damaged trial-control message")
    return data[:4], json.loads(data[12:12 + length])


def wait_for_trial(sock, dest, timeout_s=600.0):
    """Says hello every 100 ms until the session sends the trial; returns it."""
    sock.settimeout(0.1)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sock.sendto(encode_hello(), dest)
        try:
            data, _ = sock.recvfrom(65536)
        except (socket.timeout, ConnectionRefusedError):
            time.sleep(0.1)  # nobody listens yet (the experimenter has not started the trial)
            continue
        msg = decode_control(data)
        if msg and msg[0] == b"TDMT":
            return msg[1]
    raise TimeoutError("no trial from the session; is it running?")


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


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--start", type=float, nargs=3, help="start position, m (default: the trial's)")
    ap.add_argument("--rate", type=float, help="poses per second (default: the trial's, or 1000)")
    ap.add_argument("--ticks", type=int, default=200000, help="most poses per trial")
    ap.add_argument("--gain", type=float, default=0.02, help="m/s per N of guidance (compliance)")
    ap.add_argument("--trials", type=int, default=1, help="trials to take part in (a study)")
    ap.add_argument("--done-after", type=float, help="press Done after this many seconds")
    ap.add_argument("--give-up-after", type=float, help="press Give up after this many seconds")
    ap.add_argument("--clock-origin-s", type=float, default=0.0,
                    help="the device clock's reading at the first pose, s (any origin works)")
    ap.add_argument("--v1", action="store_true", help="protocol version 1: no trial control")
    ap.add_argument("--garbage-every", type=int, default=0,
                    help="also send a malformed datagram every N ticks (to exercise the bridge)")
    return ap.parse_args()


def buttons_at(args, t):
    if args.give_up_after is not None and t >= args.give_up_after:
        return BUTTON_GIVE_UP
    if args.done_after is not None and t >= args.done_after:
        return BUTTON_DONE
    return 0


def run_trial(sock, dest, args, trial, seq0):
    """Drives one trial; returns (the end message, or "silent" when the session stopped
    answering, or None when --ticks poses were sent; the last sequence number)."""
    pos = list(args.start if args.start else trial["start"]["position"])
    quat = tuple(trial["start"]["orientation"]) if trial else (0.0, 0.0, 0.0, 1.0)
    rate = args.rate or (trial["rate_hz"] if trial else 1000.0)
    dt = 1.0 / rate
    sock.settimeout(2.0)
    seq = seq0
    for k in range(args.ticks):
        seq += 1
        t = k * dt
        t_ns = int(round((args.clock_origin_s + t) * 1e9))
        pose = encode_pose(seq, t_ns, pos, quat, buttons_at(args, t))
        sock.sendto(pose, dest)
        if args.garbage_every and seq % args.garbage_every == 0:
            sock.sendto(b"garbage" * 3, dest)
            sock.sendto(pose, dest)  # duplicate
        while True:
            try:
                data, _ = sock.recvfrom(65536)
            except socket.timeout:
                print(f"no answer for seq {seq}; is the session running?", file=sys.stderr)
                return "silent", seq
            msg = decode_control(data)
            if msg and msg[0] == b"TDME":
                return msg[1], seq
            if msg is None:
                break
        g = decode_guidance(data)
        if args.v1 and g["goal_reached"]:
            print(f"goal reached at seq {seq} (t = {t:.3f} s)")
            return {}, seq
        for i in range(3):
            pos[i] += args.gain * g["force"][i] * dt
    return None, seq


def main():
    args = parse_args()
    if args.v1 and not args.start:
        sys.exit("--v1 needs --start")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dest = (args.host, args.port)
    seq = 0
    for _ in range(args.trials):
        trial = None if args.v1 else wait_for_trial(sock, dest)
        if trial:
            print(f"trial {trial['trial']} of {trial['trials']}: condition "
                  f"{trial['condition']}; instructions: {trial['instructions'] or '(none)'}",
                  flush=True)
        end, seq = run_trial(sock, dest, args, trial, seq)
        if end == "silent":
            return 1
        if end is None:
            print(f"sent {args.ticks} poses, goal not reached")
            return 0
        if end == {}:
            return 0  # version 1: the goal flag ends it
        if end:
            print(f"trial {end['trial']} ended: {end['reason']} after {end['ticks']} ticks "
                  f"({end['duration_s']:.3f} s), goal {'reached' if end['goal_reached'] else 'not reached'}",
                  flush=True)
            if not end["more"]:
                break
    return 0


if __name__ == "__main__":
    sys.exit(main())
