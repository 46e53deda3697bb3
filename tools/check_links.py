#!/usr/bin/env python3
"""Check the documentation's relative links.

Usage: tools/check_links.py [FILE.md ...]   (default: README.md, ARCHITECTURE.md, docs/*.md,
bench/results/README.md and HISTORY.md)
       tools/check_links.py --html BOOK        (the built book: every relative src and href)

Every relative link or image `[text](target)` must name a file or folder of the repository,
and an anchor (`file.md#heading`, `#heading`) a heading of that file (GitHub's and mdBook's
slug: lower case, punctuation dropped, spaces to hyphens).  The README and the book must not
name a path outside the repository (`shared/`, `../shared`).  Exit 1 with every problem
listed; 0 otherwise.

With --html, the pages mdBook built: every relative `src` and `href` must name a file, as a
reader of the book opens it (mdBook turns links to .md files into .html; a link to a file
outside docs/ resolves only where the book's folder sits beside it, which `book/` at the
repository's top does).
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~)")


def slug(heading: str) -> str:
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip()).lower()
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def prose(path: pathlib.Path):
    """The file's lines outside code fences, with their numbers."""
    inside = False
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if FENCE.match(line.strip()):
            inside = not inside
            continue
        if not inside:
            yield n, line


def anchors(path: pathlib.Path) -> set:
    return {slug(l.lstrip("#")) for _, l in prose(path) if re.match(r"^#{1,6} ", l)}


def check(path: pathlib.Path) -> list:
    problems = []
    rel = path.relative_to(ROOT)
    for n, line in prose(path):
        if "shared/" in line:
            problems.append(f"{rel}:{n}: names shared/, which is outside the repository")
        for m in LINK.finditer(re.sub(r"`[^`]*`", "", line)):
            target = m.group(1)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):
                continue
            file, _, anchor = target.partition("#")
            dest = (path.parent / file).resolve() if file else path
            if not dest.exists():
                problems.append(f"{rel}:{n}: {target}: no such file")
                continue
            try:
                dest.relative_to(ROOT)
            except ValueError:
                problems.append(f"{rel}:{n}: {target}: outside the repository")
                continue
            if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                problems.append(f"{rel}:{n}: {target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    return problems


def check_html(book: pathlib.Path) -> list:
    problems = []
    for page in sorted(book.rglob("*.html")):
        for target in re.findall(r'(?:src|href)="([^"#?]+)[^"]*"', page.read_text(errors="replace")):
            if re.match(r"^[a-z][a-z0-9+.-]*:|^/", target):
                continue
            if not (page.parent / target).exists():
                problems.append(f"{page.relative_to(book)}: {target}: no such file")
    return sorted(set(problems))


def main():
    if sys.argv[1:2] == ["--html"]:
        problems = check_html(pathlib.Path(sys.argv[2]).resolve())
        for p in problems:
            print(p)
        print(f"{sys.argv[2]}: {len(problems)} broken links in the built book")
        sys.exit(1 if problems else 0)
    files = [pathlib.Path(a).resolve() for a in sys.argv[1:]] or [
        ROOT / "README.md",
        ROOT / "ARCHITECTURE.md",
        ROOT / "bench/results/README.md",
        ROOT / "bench/results/HISTORY.md",
        *sorted((ROOT / "docs").glob("*.md")),
    ]
    problems = [p for f in files for p in check(f)]
    for p in problems:
        print(p)
    print(f"{len(files)} files, {len(problems)} broken links")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
