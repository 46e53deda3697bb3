#!/usr/bin/env python3
"""Compare two cablesim archives message by message.

Usage: compare_archives.py A.mcap B.mcap [--format-1-against-2]

Equal means: the same channels (topic, encoding, schema name and data), the same messages
in the same order (channel topic, log time, publish time, bytes), the same metadata records
and the same attachments.  Exit 0 when equal, 1 with the first difference otherwise.  Used to
show that a refactoring leaves the archives a run writes byte for byte unchanged (set
SOURCE_DATE_EPOCH for both runs: the recording's start time is part of the metadata).
With --format-1-against-2, A is a format-1 archive and B a format-2 one: B's additions (the
run metadata's `format_version`, the `cablesim.outcome` record) are left out, everything else
must be equal.
"""
import sys

from mcap.reader import make_reader


def load(path, drop_format_2=False):
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        channels = sorted(
            (c.topic, c.message_encoding, summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].data)
            for c in summary.channels.values()
        )
        msgs = [(ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in r.iter_messages(log_time_order=False)]
    with open(path, "rb") as f:
        meta = [
            (m.name, sorted((k, v) for k, v in m.metadata.items() if not (drop_format_2 and k == "format_version")))
            for m in make_reader(f).iter_metadata()
            if not (drop_format_2 and m.name == "cablesim.outcome")
        ]
    with open(path, "rb") as f:
        att = [(a.name, a.media_type, a.log_time, a.data) for a in make_reader(f).iter_attachments()]
    return channels, msgs, meta, att


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 2 or set(sys.argv[1:]) - set(args) - {"--format-1-against-2"}:
        sys.exit(__doc__)
    a, b = load(args[0]), load(args[1], "--format-1-against-2" in sys.argv)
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
