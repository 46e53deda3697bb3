#!/usr/bin/env bash
# Writes the corpus of tests/data/archives/: small archives made by earlier builds of
# cablesim, one build per archive-format epoch, read by tests/it/old_archives.rs (a change
# that can no longer read one of them fails CI).  For each commit: a worktree, a release
# build of its binary, then two runs of 100 cells, 200 steps (archive only):
#
#   COMMIT-completed.mcap   pressure-impact, the paper's scheme with Newton: completes
#   COMMIT-diverged.mcap    the same with the RK inner solver at a pinned dt* of 1e-4,
#                           50x its stability limit: diverges on step 1
#
#   tools/make_old_archives.sh [COMMIT ...]          build each commit and write its files
#   tools/make_old_archives.sh --binary BIN COMMIT   write COMMIT's files with a built BIN
#
# The default commits (each the last before a change of what an archive holds):
#   e29d1d9  the run's start time archived, no restart state in checkpoints (before 191ff3f)
#   fc6b7f1  restart checkpoints, log time = simulated time (before 63ed8f7)
#   b2543cd  log time = start + simulated time; the lagged Newton matrix in checkpoints but
#            no newton_jacobian_age key (the builds 7d3197e..b2543cd; fixed in 7655e79)
#   c632d2f  the last of format 1: the outcome only as the text of its /events entry
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out="$here/tests/data/archives"
mkdir -p "$out"

write() { # BIN COMMIT
    local bin=$1 c=$2 tmp
    tmp=$(mktemp -d)
    export SOURCE_DATE_EPOCH=1765670400   # one recording start time
    "$bin" run pressure-impact --cells 100 --steps 200 --no-rrd --quiet --out "$tmp" --name completed
    "$bin" run pressure-impact --cells 100 --steps 200 --inner rk4 --dt-star 1e-4 --no-rrd --quiet \
        --out "$tmp" --name diverged 2> /dev/null && { echo "$c: the diverging run completed" >&2; exit 1; }
    cp "$tmp/completed.mcap" "$out/$c-completed.mcap"
    cp "$tmp/diverged.mcap" "$out/$c-diverged.mcap"
    rm -rf "$tmp"
    echo "wrote $out/$c-{completed,diverged}.mcap"
}

if [ "${1:-}" = "--binary" ]; then
    write "$2" "$3"
    exit
fi
target=${CARGO_TARGET_DIR:-$HOME/.cache/cablesim-target}
for c in ${*:-e29d1d9 fc6b7f1 b2543cd c632d2f}; do
    wt=$(mktemp -d)
    git -C "$here" worktree add --detach "$wt" "$c" > /dev/null
    (cd "$wt" && CARGO_TARGET_DIR="$target" cargo build --release --bin cablesim --quiet)
    cp "$target/release/cablesim" "$wt.bin"
    git -C "$here" worktree remove --force "$wt"
    write "$wt.bin" "$c"
    rm -f "$wt.bin"
done
