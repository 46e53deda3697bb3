"""Checks two archives of the same run written with different chunk compressions, with the
PyPI MCAP reader: each file's chunks all carry the compression asked for, and the two hold
the same messages in the same order: topic, log time after the run's start (log times are
the run's wall-clock start plus the simulated time) and, for cablesim's own messages, the
bytes (Foxglove's carry the absolute time stamp inside, so only their count is compared).

usage: check_compression.py A.mcap COMPRESSION_A B.mcap COMPRESSION_B
"""
import sys

from mcap.reader import make_reader


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def read(path, expected):
    with open(path, "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        if s is None or not s.chunk_indexes:
            fail(f"{path}: no chunk index")
        kinds = {c.compression for c in s.chunk_indexes}
        if kinds != {expected}:
            fail(f"{path}: chunk compressions {sorted(kinds)}, expected only {expected!r}")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        base = int(meta["cablesim.run"]["log_time_base_ns"])
        msgs = [
            (c.topic, m.log_time - base, bytes(m.data) if sc.name.startswith("cablesim.") else None)
            for sc, c, m in reader.iter_messages(log_time_order=False)
        ]
        print(f"ok: {path}: {len(s.chunk_indexes)} chunks, all {expected}, {len(msgs)} messages")
        return msgs


def main():
    a, ca, b, cb = sys.argv[1:5]
    ma, mb = read(a, ca), read(b, cb)
    if ma != mb:
        n = next((i for i, (x, y) in enumerate(zip(ma, mb)) if x != y), min(len(ma), len(mb)))
        fail(f"the archives differ at message {n} ({len(ma)} against {len(mb)} messages)")
    print(f"ok: same {len(ma)} messages in both")


if __name__ == "__main__":
    main()
