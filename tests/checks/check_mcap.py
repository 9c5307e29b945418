#!/usr/bin/env python3
"""Check a Tandem MCAP recording with the official Python reader.

Usage: check_mcap.py FILE.mcap [FILE.mcap ...]

For every file: reads the summary (must exist), streams every message, checks that the
channel's message encoding is `json` and its schema encoding `jsonschema`, decodes the payload
as JSON, checks `log_time == publish_time` and `sequence == tick mod 2^32`, and validates the
payload against the channel's JSON Schema if the `jsonschema` package is installed. Also reads
attachments and metadata. Prints one summary line per file; exits non-zero on the first problem.

Requires: pip install mcap  (optional: pip install jsonschema; zstd/lz4 chunks need the
`zstandard`/`lz4` packages, which `mcap` pulls in).
"""
import json
import sys

from mcap.reader import make_reader

try:
    import jsonschema
except ImportError:  # validation is optional
    jsonschema = None


def check(path):
    validators = {}
    counts = {}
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
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        attachments = list(reader.iter_attachments())
        metadata = list(reader.iter_metadata())
    stats = summary.statistics
    total = sum(counts.values())
    if stats is not None and stats.message_count != total:
        raise SystemExit(f"{path}: statistics say {stats.message_count} messages, read {total}")
    print(
        f"OK {path}: profile={header.profile} messages={total} topics={len(counts)} "
        f"attachments={len(attachments)} metadata={len(metadata)} "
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
