#!/usr/bin/env bash
# Do two builds of cablesim write the same files?  Runs the main job (both schemes), a
# replay, a resume of a cut archive and a small study with each binary into its own folder
# (checkpoints and flushes by step count only: --flush-every 3600, since a flush on the
# clock adds a checkpoint whenever a run is slower), then compares: archives message by
# message (tools/compare_archives.py), recordings with `rerun rrd compare`, summaries and
# study tables with wall time left out.
#
#   tools/compare_builds.sh OLD_BIN NEW_BIN [OUT]
#
# Set ARCHIVES_1_AGAINST_2=1 when OLD writes format-1 archives and NEW format 2: the
# format-2 additions are then left out of the archive comparison (compare_archives.py).
#
# Needs the CI's venv (tests/external/ensure_venv.sh): CABLESIM_VENV, default
# ~/.cache/cablesim-venv.  Exit 0 when every pair is equal.
set -euo pipefail
old=$(realpath "$1"); new=$(realpath "$2"); out=${3:-$(mktemp -d)}
venv=${CABLESIM_VENV:-$HOME/.cache/cablesim-venv}
here=$(cd "$(dirname "$0")/.." && pwd)
export SOURCE_DATE_EPOCH=1765670400   # one recording start time for every run
for side in old new; do
    # Each side in its own folder, under the same relative names (the resumed archive
    # records the path it was resumed from).
    bin=${!side}; mkdir -p "$out/$side"
    (
        cd "$out/$side"
        "$bin" run pressure-impact --out . --name paper --flush-every 3600 --quiet
        "$bin" run pressure-impact --scheme leapfrog --out . --name leapfrog --flush-every 3600 --quiet
        "$bin" replay paper.mcap > /dev/null
        # A cut archive (the first 60 % of a finished 20,000-step run) resumed to its end.
        "$bin" run pressure-impact --steps 20000 --checkpoint-every 1000 --flush-every 3600 --out . --name cut --quiet
        head -c $(( $(stat -c %s cut.mcap) * 6 / 10 )) cut.mcap > cut.mcap.part
        mv cut.mcap.part cut.mcap; rm -f cut.summary.json
        "$bin" resume cut.mcap --flush-every 3600 --quiet 2> /dev/null
        "$bin" study plan "$here/examples/studies/looping-short.toml" --out study > /dev/null
        "$bin" study run study --quiet > /dev/null
        "$bin" study merge study > /dev/null
    )
done
strip_wall() { "$venv/bin/python" - "$1" <<'PY'
import json, sys
def drop(v):
    if isinstance(v, dict):
        return {k: drop(x) for k, x in v.items() if k not in ("wall_seconds", "steps_per_second")}
    if isinstance(v, list):
        return [drop(x) for x in v]
    return v
print(json.dumps(drop(json.load(open(sys.argv[1]))), sort_keys=True))
PY
}
fail=0
flag=${ARCHIVES_1_AGAINST_2:+--format-1-against-2}
for name in paper leapfrog cut; do
    echo "== $name"
    "$venv/bin/python" "$here/tools/compare_archives.py" "$out/old/$name.mcap" "$out/new/$name.mcap" $flag || fail=1
    "$venv/bin/rerun" rrd compare --unordered "$out/old/$name.rrd" "$out/new/$name.rrd" > /dev/null && echo "recordings equal" || fail=1
    if [ "$(strip_wall "$out/old/$name.summary.json")" = "$(strip_wall "$out/new/$name.summary.json")" ]; then
        echo "summaries equal but wall time"; else echo "summaries differ"; fail=1; fi
done
echo "== replay"
"$venv/bin/rerun" rrd compare --unordered "$out/old/paper.replay.rrd" "$out/new/paper.replay.rrd" > /dev/null && echo "replays equal" || fail=1
echo "== study"
n=0
for f in "$out"/old/study/runs/*/*.mcap; do
    rel=${f#"$out/old/"}
    "$venv/bin/python" "$here/tools/compare_archives.py" "$f" "$out/new/$rel" $flag > /dev/null || { echo "$rel differs"; fail=1; }
    n=$((n + 1))
done
echo "$n study archives compared"
"$venv/bin/python" - "$out/old/study/merged/table.parquet" "$out/new/study/merged/table.parquet" <<'PY' || fail=1
import sys, pyarrow as pa, pyarrow.parquet as pq
a, b = (pq.read_table(p).drop_columns([c for c in pq.read_table(p).column_names if "wall" in c]) for p in sys.argv[1:])
# A build from before the counts became integer columns writes them as floats: the values,
# not the column types, are compared there.
for n in a.column_names:
    if n in b.column_names and a.schema.field(n).type != b.schema.field(n).type:
        a = a.set_column(a.column_names.index(n), n, a[n].cast(pa.float64()))
        b = b.set_column(b.column_names.index(n), n, b[n].cast(pa.float64()))
assert a.equals(b), "study tables differ"
print(f"study tables equal ({a.num_rows} rows, {a.num_columns} columns, wall time left out)")
PY
exit $fail
