#!/usr/bin/env python3
"""Run the shell snippets of a Markdown file, as a reader would type them.

Usage: tools/run_snippets.py FILE.md [--bin CABLESIM] [--rerun RERUN] [--python PYTHON] [--keep]

Every ```sh block of FILE.md runs, in order, in one bash script (-euo pipefail) in a fresh
temporary folder holding the repository's examples/, as a new user would in the clone: `cablesim` is the built binary
(--bin, default $CARGO_TARGET_DIR/release/cablesim), `cargo run --release -- ARGS` is the same
binary, `cargo run ... --example` runs in the repository, `rerun FILE.rrd` (which would open
the viewer) becomes `rerun rrd verify FILE.rrd`.  Installing (`cargo install`, `pip install`)
and `cargo test` are left to CI's own steps, and so is a block whose first line is
`# ci: skip (why)`.  A line `# ci: short: COMMAND` runs COMMAND in place of the command after
it (a benchmark on short settings, its output in the temporary folder).  The repository's
bench/ and tools/ are there too, read-only in spirit: a short command writes its results
into the folder, never into bench/results/.  A ```python block runs whole with the external
readers' interpreter (--python, default the CI's venv), a ```js block with Node.js and the
packages in --node-modules (default $CABLESIM_NODE/node_modules).  Exit status: the script's.
"""
import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent


def blocks(text: str):
    """The file's shell and Python blocks, in order: (language, lines)."""
    out, cur, lang = [], None, None
    for line in text.splitlines():
        m = re.match(r"^```(sh|bash|console|python|js|javascript)\s*$", line.strip())
        if cur is None and m:
            cur, lang = [], {"python": "python", "js": "js", "javascript": "js"}.get(m.group(1), "sh")
        elif cur is not None and line.strip() == "```":
            out.append((lang, cur))
            cur = None
        elif cur is not None:
            cur.append(line)
    return out


def translate(line: str):
    s = line.strip()
    if not s or s.startswith("#"):
        return None
    if re.match(r"^(cargo install|pip install|npm install|cargo test)\b", s):
        return f"echo 'skipped (CI installs and tests in its own steps): {s}'"
    m = re.match(r"^cargo run --release (-p \S+ --example .*)$", s)
    if m:
        return f'(cd "$REPO" && cargo run --release --locked {m.group(1)})'
    s = re.sub(r"^cargo run --release -- ", '"$CABLESIM" ', s)
    s = re.sub(r"^cablesim ", '"$CABLESIM" ', s)
    if re.match(r"^rerun \S+\.rrd", s):
        return re.sub(r"^rerun ", '"$RERUN" rrd verify ', s)
    return re.sub(r"^rerun ", '"$RERUN" ', s)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    ap.add_argument("--bin", default=os.path.join(target, "release", "cablesim"))
    venv = os.environ.get("CABLESIM_VENV", os.path.expanduser("~/.cache/cablesim-venv"))
    ap.add_argument("--rerun", default=os.path.join(venv, "bin", "rerun"))
    ap.add_argument("--python", default=os.path.join(venv, "bin", "python"))
    node = os.environ.get("CABLESIM_NODE", os.path.expanduser("~/.cache/cablesim-node"))
    ap.add_argument("--node-modules", default=os.path.join(node, "node_modules"))
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    a = ap.parse_args()
    script, lines = "set -euo pipefail\n", []
    for lang, block in blocks(pathlib.Path(a.file).read_text()):
        first = next((l.strip() for l in block if l.strip()), "")
        if first.startswith("# ci: skip"):
            script += "echo " + "'skipped: " + first.replace("'", "") + "'\n"
            continue
        if lang == "js":
            # A JavaScript block runs whole with Node.js, its packages from --node-modules.
            script += "echo '$ node (a block of the page)'\nnode - <<'CABLESIM_JS'\n" + "\n".join(block) + "\nCABLESIM_JS\n"
            lines.append("js block")
            continue
        if lang == "python":
            # A Python block runs whole, with the external readers' interpreter.
            script += "echo '$ python (a block of the page)'\n\"$PYTHON\" - <<'CABLESIM_PY'\n" + "\n".join(block) + "\nCABLESIM_PY\n"
            lines.append("python block")
            continue
        short = None
        for line in block:
            if m := re.match(r"^\s*# ci: short: (.+)$", line):
                short = m.group(1)
                continue
            if short is not None and line.strip() and not line.strip().startswith("#"):
                line, short = short, None
            if l := translate(line):
                # The echo shows the translated line; the command itself runs unquoted.
                script += "echo " + "'$ " + l.replace("'", "'\\''") + "'\n" + l + "\n"
                lines.append(l)
    work = tempfile.mkdtemp(prefix="cablesim-snippets-")
    # A reader runs them in the clone: its example files are there (the outputs are not).
    for d in ("examples", "bench", "tools"):
        os.symlink(ROOT / d, os.path.join(work, d))
    env = dict(os.environ, CABLESIM=os.path.abspath(a.bin), RERUN=a.rerun, PYTHON=a.python, REPO=str(ROOT),
               NODE_PATH=a.node_modules,
               PATH=os.path.dirname(a.python) + os.pathsep + os.environ.get("PATH", ""))
    r = subprocess.run(["bash", "-c", script], cwd=work, env=env)
    print(f"{a.file}: {len(lines)} commands {'ran' if r.returncode == 0 else 'FAILED'} in {work}")
    if r.returncode == 0 and not a.keep:
        subprocess.run(["rm", "-rf", work])
    sys.exit(r.returncode)


if __name__ == "__main__":
    main()
