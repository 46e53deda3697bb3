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


def around(out: pathlib.Path, begin: str, end: str, root: pathlib.Path) -> tuple:
    """The chapter's text before its generated block's `begin` marker and after its `end`
    marker (exits naming the chapter if it lacks them)."""
    text = out.read_text()
    if begin not in text or end not in text:
        sys.exit(f"{out.relative_to(root)} lacks the generated block's markers")
    head, rest = text.split(begin, 1)
    return head, rest.split(end, 1)[1]

