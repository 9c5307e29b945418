#!/usr/bin/env python3
"""Check a Tandem MCAP recording with the official Python reader.

Usage: check_mcap.py FILE.mcap [FILE.mcap ...]

For every file: reads the summary (must exist), streams every message, checks that the
channel's message encoding is `json` and its schema encoding `jsonschema`, decodes the payload
as JSON, checks `log_time == publish_time` and `sequence == tick mod 2^32`, and validates the
payload against the channel's JSON Schema if the `jsonschema` package is installed. Also reads
attachments and metadata. Prints one summary line per file; exits non-zero on the first problem.

`/session/ticks` (schema v2) is decoded here from its documented layout
(`tandem_session::tick_block`), independently of Tandem's decoder: every block must decode
exactly, its rows' ticks must increase, and every `/device/pose` mirror message must hold the
very bits of its tick's row.

Requires: pip install mcap  (optional: pip install jsonschema; zstd/lz4 chunks need the
`zstandard`/`lz4` packages, which `mcap` pulls in).
"""
import base64
import json
import struct
import sys

from mcap.reader import make_reader

try:
    import jsonschema
except ImportError:  # validation is optional
    jsonschema = None


MASK = (1 << 64) - 1


def block_rows(path, payload):
    """The rows of a `/session/ticks` block (lists of 64-bit words), and its blobs."""
    b = base64.b64decode(payload["data"], validate=True)
    fmt, n, width = struct.unpack_from("<III", b, 0)
    at = 12
    if fmt != 1:
        raise SystemExit(f"{path}: /session/ticks block format {fmt}")
    if n != payload["ticks"]:
        raise SystemExit(f"{path}: block says {payload['ticks']} ticks, holds {n}")
    rows = [[0] * width for _ in range(n)] if width else []
    if width:
        for col in range(width):
            prev = 0
            deltas = [0] * n
            for k in range(8):
                plane = b[at : at + n]
                at += n
                for t in range(n):
                    deltas[t] |= plane[t] << (8 * (7 - k))
            for t in range(n):
                prev = (prev + deltas[t]) & MASK
                rows[t][col] = prev
    else:
        for _ in range(n):
            (length,) = struct.unpack_from("<I", b, at)
            at += 4
            rows.append(list(struct.unpack_from(f"<{length}Q", b, at)))
            at += 8 * length
    (blobs,) = struct.unpack_from("<I", b, at)
    at += 4
    for _ in range(blobs):
        row, channel, length = struct.unpack_from("<IBI", b, at)
        at += 9
        json.loads(b[at : at + length])
        at += length
        if row >= n or channel >= 7:
            raise SystemExit(f"{path}: block blob for row {row}, channel {channel}")
    if at != len(b):
        raise SystemExit(f"{path}: {len(b) - at} bytes after a block's last blob")
    if rows and rows[0][1] != payload["first_tick"]:
        raise SystemExit(f"{path}: block first_tick {payload['first_tick']}, row tick {rows[0][1]}")
    return rows


def f64(word):
    return struct.unpack("<d", struct.pack("<Q", word))[0]


def same_float(word, value):
    """A float word against its JSON value (non-finite values are strings in Tandem JSON)."""
    return not isinstance(value, (int, float)) or struct.pack("<d", float(value)) == struct.pack("<Q", word)


def check_mirror(path, rows_by_tick, pose):
    row = rows_by_tick.get(pose["tick"])
    if row is None:
        raise SystemExit(f"{path}: /device/pose tick {pose['tick']} is in no /session/ticks block")
    values = [pose["time"], *pose["pose"]["position"], *pose["pose"]["orientation"]]
    if not all(same_float(w, v) for w, v in zip(row[2:10], values)):
        raise SystemExit(f"{path}: /device/pose tick {pose['tick']} differs from its block row")


def check(path):
    validators = {}
    counts = {}
    rows_by_tick = {}
    poses = []
    last_tick = -1
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None:
            raise SystemExit(f"{path}: no summary section (file not closed cleanly?)")
        for schema_obj, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding != "json":
                raise SystemExit(f"{path}: channel {channel.topic} encoding {channel.message_encoding!r}")
            if schema_obj is None or schema_obj.encoding != "jsonschema":
                raise SystemExit(f"{path}: channel {channel.topic} has no jsonschema schema")
            payload = json.loads(message.data)
            if message.log_time != message.publish_time:
                raise SystemExit(f"{path}: {channel.topic}: log_time != publish_time")
            tick = payload.get("tick")
            if tick is not None and message.sequence != tick % (1 << 32):
                raise SystemExit(f"{path}: {channel.topic}: sequence {message.sequence} != tick {tick}")
            if jsonschema is not None:
                v = validators.get(schema_obj.id)
                if v is None:
                    schema = json.loads(schema_obj.data)
                    cls = jsonschema.validators.validator_for(schema)
                    cls.check_schema(schema)
                    v = validators[schema_obj.id] = cls(schema)
                try:
                    v.validate(payload)
                except jsonschema.ValidationError as e:
                    raise SystemExit(
                        f"{path}: {channel.topic} at {message.log_time} ns fails schema {schema_obj.name}: {e.message}"
                    )
            if channel.topic == "/session/ticks":
                for row in block_rows(path, payload):
                    if row[1] <= last_tick:
                        raise SystemExit(f"{path}: block tick {row[1]} after tick {last_tick}")
                    last_tick = row[1]
                    rows_by_tick[row[1]] = row
            elif channel.topic == "/device/pose":
                poses.append(payload)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if rows_by_tick:
            for pose in poses:
                check_mirror(path, rows_by_tick, pose)
        attachments = list(reader.iter_attachments())
        metadata = list(reader.iter_metadata())
    stats = summary.statistics
    total = sum(counts.values())
    if stats is not None and stats.message_count != total:
        raise SystemExit(f"{path}: statistics say {stats.message_count} messages, read {total}")
    print(
        f"OK {path}: profile={header.profile} messages={total} topics={len(counts)} "
        f"attachments={len(attachments)} metadata={len(metadata)} block_ticks={len(rows_by_tick)} "
        f"schema_validation={'on' if jsonschema else 'off (pip install jsonschema)'}"
    )
    for topic in sorted(counts):
        print(f"  {topic}: {counts[topic]}")


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    for path in argv[1:]:
        check(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
