#!/usr/bin/env bash
# The study workflow on a real Slurm: installs Debian's slurm-wlm and munge where missing
# (apt, as root), writes a single-node configuration for this machine into a scratch folder
# (SLURM_CONF: /etc/slurm is not touched), starts munged (unless one runs), slurmctld and
# slurmd on localhost, plans a small study (8 short runs), submits it with
# `cablesim study slurm --submit` (a job array and a merge job depending on it), waits for
# both, runs the same manifest locally with `cablesim study run`, checks that both merged
# tables are identical but for the wall-time column, and stops the daemons it started.
#
#   CABLESIM_BIN=target/release/cablesim bash tests/external/slurm_test.sh
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${CABLESIM_BIN:-${CARGO_TARGET_DIR:-$here/target}/release/cablesim}"
bin="$(readlink -f "$bin")"
test -x "$bin" || { echo "no cablesim binary at $bin (set CABLESIM_BIN)" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "needs root (apt, munged, slurmd)" >&2; exit 1; }
start=$(date +%s)
say() { echo "== [$(( $(date +%s) - start ))s] $*"; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  say "installing slurm-wlm and munge (apt)"
  DEBIAN_FRONTEND=noninteractive apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
say "$(slurmctld -V), munge $(munged --version 2>&1 | head -n1)"

work="$(mktemp -d /tmp/cablesim-slurm.XXXXXX)"
export SLURM_CONF="$work/slurm.conf"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  done
  [ ${#pids[@]} -eq 0 ] || echo "== stopped the daemons this script started (pids ${pids[*]})"
}
trap cleanup EXIT

# munge: a key, and the daemon unless one runs already.
if [ ! -s /etc/munge/munge.key ]; then mungekey -c -f; chown munge:munge /etc/munge/munge.key 2>/dev/null || true; fi
if ! pgrep -x munged >/dev/null; then
  mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null || true
  munged --force
  sleep 0.5
  pids+=("$(cat /run/munge/munged.pid)")
  say "started munged (pid ${pids[-1]})"
fi

host="$(hostname)"
cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ {print int($2 / 1024) - 512}' /proc/meminfo)"
mkdir -p "$work/state" "$work/spool" "$work/log"
cat >"$SLURM_CONF" <<EOF
ClusterName=cablesim-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MinJobAge=3600
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$work/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmctld.pid")")
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$work/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmd.pid")")
say "started slurmctld (pid ${pids[-2]}) and slurmd (pid ${pids[-1]}), config $SLURM_CONF"
for _ in $(seq 120); do
  state="$(sinfo -h -N -o '%t' 2>/dev/null | head -n1 || true)"
  [ "$state" = idle ] && break
  sleep 0.5
done
sinfo
[ "$state" = idle ] || { echo "the node did not become idle (state: $state)"; cat "$work/log/slurmctld.log"; exit 1; }

# A small study: 8 runs of 3000 steps (2 viscosities x 4 perturbed replicas).
cat >"$work/study.toml" <<'EOF'
[study]
name = "slurm-test"
scene = "pressure-impact"
set = ["numerics.steps=3000", "outputs.residuals=false", "outputs.log_every=200"]

[grid]
"cable.mu" = [2.5e-4, 1e-3]

[ensemble]
replicas = 4
seed = 11
epsilon = 1e-6
perturb = ["loads.pressure.0.magnitude"]

[qoi]
energy_at = [0.5, 1.0]

[[qoi.windows]]
name = "load"
start = 0.0
end = 0.1

[[qoi.windows]]
name = "i1"
start = 0.1
end = 1.5

[[plots]]
x = "window"
y = "loops"
EOF
"$bin" study plan "$work/study.toml" --out "$work/on-slurm"
"$bin" study plan "$work/study.toml" --out "$work/local"
cmp "$work/on-slurm/manifest.jsonl" "$work/local/manifest.jsonl"

say "submitting"
sub="$("$bin" study slurm "$work/on-slurm" --partition debug --time 00:10:00 --mem 500M --max-parallel "$cpus" --submit)"
echo "$sub"
array="$(echo "$sub" | sed -n 's/^submitted array job \([0-9]*\)$/\1/p')"
merge="$(echo "$sub" | sed -n 's/^submitted merge job \([0-9]*\) .*/\1/p')"
[ -n "$array" ] && [ -n "$merge" ] || { echo "no job ids in the output"; exit 1; }
grep -E '^#SBATCH --array' "$work/on-slurm/slurm/array.sh"
for _ in $(seq 600); do
  left="$(squeue -h -j "$array,$merge" 2>/dev/null | wc -l)"
  [ "$left" = 0 ] && break
  sleep 1
done
[ "$left" = 0 ] || { echo "jobs still queued after 600 s"; squeue; exit 1; }
say "array $array and merge $merge finished"
scontrol show job "$array" | grep -E 'JobId=|JobState=' | paste - - | sed 's/^ *//' || true
scontrol show job "$merge" | grep -E 'JobState=|Dependency=' | sed 's/^ *//' || true
bad="$(scontrol -o show job "$array" | grep -vc 'JobState=COMPLETED' || true)"
[ "$bad" = 0 ] || { echo "array tasks that did not complete: $bad"; tail -n 20 "$work"/on-slurm/slurm/logs/*; exit 1; }
scontrol -o show job "$merge" | grep -q 'JobState=COMPLETED' || { echo "the merge job did not complete"; cat "$work"/on-slurm/slurm/logs/merge_*; exit 1; }
test -s "$work/on-slurm/merged/table.parquet"
cat "$work"/on-slurm/slurm/logs/merge_*.out

say "the same manifest, locally"
"$bin" study run "$work/local" --quiet
"$bin" study merge "$work/local" | tail -n 1

python3 - "$work/on-slurm/merged/table.csv" "$work/local/merged/table.csv" <<'EOF'
import csv, sys
def rows(p):
    r = list(csv.DictReader(open(p)))
    for x in r:
        del x["wall_seconds"]
    return r
a, b = rows(sys.argv[1]), rows(sys.argv[2])
assert len(a) == 8, len(a)
assert a == b, "the Slurm and the local tables differ"
print(f"Slurm and local tables identical: {len(a)} runs x {len(a[0])} columns (wall_seconds left out)")
print("loops_i1 per run:", [x["loops_i1"] for x in a])
EOF
say "Slurm test passed"
