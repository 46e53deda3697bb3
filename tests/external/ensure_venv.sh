#!/usr/bin/env bash
# Creates (once) the Python environment holding the external readers the tests use to check
# the files cablesim writes: the Rerun CLI/SDK that reads .rrd and .mcap, and the PyPI MCAP
# reader with protobuf decoding from the schemas embedded in the file; plus the peers of the
# benchmark script (MoorDyn, scipy) and matplotlib for its chart.  Prints its bin folder.
set -euo pipefail
venv="${CABLESIM_VENV:-$HOME/.cache/cablesim-venv}"
mkdir -p "$(dirname "$venv")"
exec 9>"$venv.lock"
flock 9
# pyarrow (a dependency of rerun-sdk) reads the studies' Parquet tables in the tests.
if ! "$venv/bin/python" -c "import mcap, mcap_protobuf, rerun, moordyn, scipy, pyarrow, matplotlib, pytest" >/dev/null 2>&1 \
    || ! [ -x "$venv/bin/pymcap-cli" ] || ! [ -x "$venv/bin/maturin" ]; then
  python3 -m venv "$venv" >&2
  # The file readers for the tests; MoorDyn, scipy and matplotlib for the peer benchmark script;
  # pymcap-cli, a command-line MCAP reader with the official Go `mcap` CLI's subcommands (that
  # CLI is not in any registry this project installs from), for the archive chapter's snippets.
  "$venv/bin/pip" install --quiet --disable-pip-version-check \
    rerun-sdk==0.36.3 mcap==1.6.0 mcap-protobuf-support==0.6.0 moordyn==2.7.2 scipy==1.17.1 matplotlib==3.11.2 \
    pymcap-cli==0.34.0 >&2
  # The Python package's build backend and test runner (tests/it/python.rs builds the package
  # with the workspace's cache: `pip install --no-build-isolation ./python`).
  "$venv/bin/pip" install --quiet --disable-pip-version-check maturin==1.16.0 pytest==9.2.0 >&2
fi
"$venv/bin/rerun" analytics disable >/dev/null 2>&1 || true
echo "$venv/bin"
