"""What the documentation generators share: write a generated chapter, or check that the
committed one is what the generator writes (`--check`, as CI runs them)."""
import pathlib
import sys


def write_or_check(out: pathlib.Path, text: str, root: pathlib.Path, script: str) -> None:
    rel = out.relative_to(root)
    if "--check" in sys.argv:
        if not out.exists() or out.read_text() != text:
            sys.exit(f"{rel} is not what {script} writes: run it and commit the result")
        print(f"{rel} is current")
        return
    out.write_text(text)
    print(f"wrote {rel}")
