"""External check of archives written by `cablesim recover`, with the PyPI MCAP reader.

usage: check_recovered.py FILE.mcap [FILE.mcap ...]

For each file: the summary and its statistics are present (the reader finds them from the
end of the file), every message decodes with the schema embedded in the file, the decoded
count equals the statistics' count, and the last entry on /events is cablesim's outcome
entry saying the archive was recovered.  Prints one line per file; exits non-zero on the
first failure.
"""
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main():
    for path in sys.argv[1:]:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            s = reader.get_summary()
            if s is None or s.statistics is None or not s.chunk_indexes:
                print(f"FAIL: {path}: no summary, statistics or chunk index")
                sys.exit(1)
            n = 0
            last_outcome = None
            for _schema, channel, _msg, decoded in reader.iter_decoded_messages():
                n += 1
                if channel.topic == "/events" and decoded.name == "cablesim":
                    last_outcome = decoded.message
            if n != s.statistics.message_count:
                print(f"FAIL: {path}: decoded {n}, statistics say {s.statistics.message_count}")
                sys.exit(1)
            if last_outcome is None or "archive recovered" not in last_outcome:
                print(f"FAIL: {path}: no recovery outcome entry (last: {last_outcome!r})")
                sys.exit(1)
            print(f"ok: {path}: {n} messages, {len(s.chunk_indexes)} chunks, outcome: {last_outcome[:80]}")


if __name__ == "__main__":
    main()
