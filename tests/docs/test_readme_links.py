"""The README is the user's door: short, the two commands first, and every relative link
of the README, CONTRIBUTING.md and docs/ pointing at a file that exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
MAX_README_LINES = 250

# [text](target) and ![alt](target); the target ends at whitespace or ")" (an optional
# "title" after it is ignored)
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~)")


def documents() -> list[Path]:
    docs = sorted((ROOT / "docs").glob("*.md"))
    return [README, ROOT / "CONTRIBUTING.md", *docs]


def prose(text: str) -> str:
    """``text`` without its fenced code blocks, whose brackets are code, not links."""
    kept, fenced = [], None
    for line in text.splitlines():
        stripped = line.lstrip()
        m = FENCE.match(stripped)
        if fenced is None and m:
            fenced = stripped[: len(stripped) - len(stripped.lstrip(stripped[0]))]
            continue
        if fenced is not None:
            if stripped.startswith(fenced) and stripped.strip(fenced[0]) == "":
                fenced = None
            continue
        kept.append(line)
    return "\n".join(kept)


def relative_links(path: Path) -> list[str]:
    """Every link target of ``path`` that names a file of the repository."""
    out = []
    for target in LINK.findall(prose(path.read_text(encoding="utf-8"))):
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):  # http:, https:, mailto:, ...
            continue
        target = target.split("#", 1)[0].split("?", 1)[0]
        if target:  # a bare "#anchor" points into the same file
            out.append(target)
    return out


def broken_links(path: Path) -> list[str]:
    return [t for t in relative_links(path) if not (path.parent / t).exists()]


@pytest.mark.parametrize("doc", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(doc: Path) -> None:
    assert doc.exists(), f"{doc} is missing"
    assert broken_links(doc) == []


def test_the_docs_link_to_each_other() -> None:
    """The scan finds links at all (a regex that matched nothing would pass the test above)."""
    assert "docs/experiment.md" in relative_links(README)
    assert "CONTRIBUTING.md" in relative_links(README)


def test_readme_is_short() -> None:
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= MAX_README_LINES, f"README.md has {len(lines)} lines"


def first_code_block(text: str) -> str:
    m = re.search(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M)
    assert m, "README.md has no fenced code block"
    return m.group(1)


def test_first_block_is_the_two_commands() -> None:
    block = first_code_block(README.read_text(encoding="utf-8"))
    assert "make demo" in block
    assert "make test" in block


def test_the_checks_can_fail(tmp_path: Path) -> None:
    """A missing file, a missing image and a second block are caught; web links are not."""
    doc = tmp_path / "x.md"
    (tmp_path / "here.md").write_text("")
    doc.write_text(
        "[ok](here.md#part) [web](https://example.org/a.md) [mail](mailto:a@b.c) [self](#top)\n"
        "[gone](nowhere.md) ![pic](images/none.png)\n"
        "```sh\n[not a link](inside-code.md)\n```\n"
    )
    assert broken_links(doc) == ["nowhere.md", "images/none.png"]
    assert "make demo" not in first_code_block("text\n```sh\nls\n```\n```sh\nmake demo\n```\n")
