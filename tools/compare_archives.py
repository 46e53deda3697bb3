#!/usr/bin/env python3
"""Compare two cablesim archives message by message.

Usage: compare_archives.py A.mcap B.mcap

Equal means: the same channels (topic, encoding, schema name and data), the same messages
in the same order (channel topic, log time, publish time, bytes), the same metadata records
and the same attachments.  Exit 0 when equal, 1 with the first difference otherwise.  Used to
show that a refactoring leaves the archives a run writes byte for byte unchanged (set
SOURCE_DATE_EPOCH for both runs: the recording's start time is part of the metadata).
"""
import sys

from mcap.reader import make_reader


def load(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        channels = sorted(
            (c.topic, c.message_encoding, summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].data)
            for c in summary.channels.values()
        )
        msgs = [(ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in r.iter_messages(log_time_order=False)]
    with open(path, "rb") as f:
        meta = [(m.name, sorted(m.metadata.items())) for m in make_reader(f).iter_metadata()]
    with open(path, "rb") as f:
        att = [(a.name, a.media_type, a.log_time, a.data) for a in make_reader(f).iter_attachments()]
    return channels, msgs, meta, att


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = load(sys.argv[1]), load(sys.argv[2])
    for what, x, y in zip(("channels", "messages", "metadata", "attachments"), a, b):
        if len(x) != len(y):
            print(f"{what}: {len(x)} against {len(y)}")
            sys.exit(1)
        for i, (p, q) in enumerate(zip(x, y)):
            if p != q:
                print(f"{what}[{i}] differs: {str(p)[:200]} against {str(q)[:200]}")
                sys.exit(1)
    print(f"equal: {len(a[0])} channels, {len(a[1])} messages, {len(a[2])} metadata, {len(a[3])} attachments")


if __name__ == "__main__":
    main()
