"""External checks of the files one `cablesim run` wrote, with readers that are not ours.

usage: check_files.py RUN.summary.json RUN.mcap RUN.rrd WORKDIR

* the MCAP archive: summary and statistics present, every message of every channel decodes
  with the schema embedded in the file, per-channel counts equal the run's summary, log
  times non-decreasing per channel, the run metadata record present;
* `rerun rrd verify` accepts the recording;
* `rerun mcap convert` turns the archive into a recording that keeps the loop events
  (one TextLog row per foxglove.Log message on /events).

Prints one line per check and exits non-zero on the first failure.
"""
import collections
import json
import os
import re
import subprocess
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def main():
    summary_path, mcap_path, rrd_path, work = sys.argv[1:5]
    summary = json.load(open(summary_path))
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")

    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        s = reader.get_summary()
        if s is None or s.statistics is None:
            fail("MCAP has no summary/statistics section")
        if not s.chunk_indexes:
            fail("MCAP is not chunked/indexed")
        header = reader.get_header()
        if not header.library.startswith("cablesim/"):
            fail(f"library field is {header.library!r}")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        if "cablesim.run" not in meta or "config" not in meta["cablesim.run"]:
            fail(f"no run metadata: {list(meta)}")
        json.loads(meta["cablesim.run"]["config"])
        counts = collections.Counter()
        last = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if decoded is None:
                fail(f"{channel.topic}: message did not decode")
            counts[channel.topic] += 1
            if message.log_time < last.get(channel.topic, 0):
                fail(f"{channel.topic}: log time decreases at {message.log_time}")
            last[channel.topic] = message.log_time
        stats = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
        if dict(counts) != stats:
            fail(f"decoded counts {dict(counts)} differ from the file's statistics {stats}")
        expected = summary["archive_messages"]
        if dict(counts) != expected:
            fail(f"decoded counts {dict(counts)} differ from the run's summary {expected}")
        if counts["/diagnostics"] != summary["steps"]:
            fail(f"{counts['/diagnostics']} diagnostics for {summary['steps']} steps")
        total_iters = round(summary["inner_iterations_mean"] * summary["steps"])
        if counts["/solver/residual"] != summary["steps"] + total_iters:
            fail(f"{counts['/solver/residual']} residuals for {summary['steps']} steps + {total_iters} iterations")
        if counts["/loops/events"] != summary["loop_events"]:
            fail(f"{counts['/loops/events']} loop events vs {summary['loop_events']} in the summary")
        print(f"ok: MCAP decodes with embedded schemas: {dict(counts)}")

    r = subprocess.run([rerun, "rrd", "verify", rrd_path], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"rerun rrd verify: {r.stdout}{r.stderr}")
    print("ok: rerun rrd verify")

    converted = os.path.join(work, "converted.rrd")
    r = subprocess.run([rerun, "mcap", "convert", mcap_path, "-o", converted], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"rerun mcap convert: {r.stdout}{r.stderr}")
    r = subprocess.run([rerun, "rrd", "print", "-v", converted], capture_output=True, text=True)
    rows = sum(
        int(m.group(1))
        for m in re.finditer(r"with (\d+) rows .* - /events - data columns: \[[^\]]*TextLog:text", r.stdout)
    )
    if rows != counts["/events"]:
        fail(f"converted recording has {rows} TextLog rows on /events, archive has {counts['/events']}")
    print(f"ok: rerun mcap convert keeps the {rows} event log entries")


if __name__ == "__main__":
    main()
