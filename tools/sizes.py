#!/usr/bin/env python3
"""The sizes ARCHITECTURE.md promises: no source file above 700 lines of code before its
tests (but the one it names), no function above 120 lines.

Usage: tools/sizes.py [--check]

Counts, for every .rs file under src/, the lines before its first `#[cfg(test)]` that are
neither blank nor comments, and for every `fn` its lines from the signature to its closing
brace (braces counted outside strings, chars and comments).  Prints the largest; with
--check, exits 1 if a limit is exceeded (CI runs it so).
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FILE_LIMIT, FN_LIMIT = 700, 120
# The one file allowed above the limit, with its reason in ARCHITECTURE.md.
EXEMPT = {"src/core/loops.rs"}
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)")


def code_only(line: str, state: dict) -> str:
    """The line with strings, chars and comments blanked (state carries block comments and
    raw strings across lines)."""
    out, i = [], 0
    while i < len(line):
        if state["block"]:
            j = line.find("*/", i)
            if j < 0:
                return "".join(out)
            state["block"], i = False, j + 2
        elif state["str"]:
            end = '"' + "#" * state["hashes"]
            j = line.find(end, i) if state["hashes"] else _end_of_string(line, i)
            if j < 0:
                return "".join(out)
            state["str"], i = False, j + len(end)
        elif line.startswith("//", i):
            break
        elif line.startswith("/*", i):
            state["block"], i = True, i + 2
        elif m := re.match(r'r(#*)"', line[i:]):
            state["str"], state["hashes"], i = True, len(m.group(1)), i + len(m.group(0))
        elif line[i] == '"':
            state["str"], state["hashes"], i = True, 0, i + 1
        elif m := re.match(r"'(\\.|[^\\'])'", line[i:]):
            i += len(m.group(0))
        else:
            out.append(line[i])
            i += 1
    return "".join(out)


def _end_of_string(line: str, i: int) -> int:
    while i < len(line):
        if line[i] == "\\":
            i += 2
        elif line[i] == '"':
            return i
        else:
            i += 1
    return -1


def measure(path: pathlib.Path):
    lines = path.read_text().splitlines()
    state = {"block": False, "str": False, "hashes": 0}
    code_lines, fns, stack, depth = 0, [], [], 0
    in_tests = False
    for n, raw in enumerate(lines, 1):
        if raw.strip().startswith("#[cfg(test)]"):
            in_tests = True
        code = code_only(raw, state)
        if not in_tests and code.strip():
            code_lines += 1
        if m := FN.match(code):
            stack.append((m.group(6), n, depth))
        for ch in code:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
                if stack and depth == stack[-1][2]:
                    name, start, _ = stack.pop()
                    fns.append((n - start + 1, name, start))
            elif ch == ";" and stack and depth == stack[-1][2]:
                stack.pop()  # a signature without a body (a trait's)
    return code_lines, fns


def main():
    problems = []
    files, all_fns = [], []
    for path in sorted((ROOT / "src").rglob("*.rs")):
        rel = str(path.relative_to(ROOT))
        code_lines, fns = measure(path)
        files.append((code_lines, rel))
        all_fns += [(length, f"{rel}:{start} {name}") for length, name, start in fns]
        if code_lines > FILE_LIMIT and rel not in EXEMPT:
            problems.append(f"{rel}: {code_lines} lines of code before its tests (limit {FILE_LIMIT})")
    for length, where in all_fns:
        if length > FN_LIMIT:
            problems.append(f"{where}: {length} lines (limit {FN_LIMIT})")
    print("largest files (lines of code before the tests):")
    for c, rel in sorted(files, reverse=True)[:5]:
        print(f"  {c:5} {rel}")
    print("longest functions:")
    for length, where in sorted(all_fns, reverse=True)[:8]:
        print(f"  {length:5} {where}")
    for p in problems:
        print("over the limit:", p)
    if "--check" in sys.argv and problems:
        sys.exit(1)


if __name__ == "__main__":
    main()
