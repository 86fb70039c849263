"""ARCHITECTURE.md matches the code: every path it names exists, and every function or type it names
beside a file (``path (`name`, ...)``) is defined in that file. A page that points a newcomer to a
file that moved, or to a name that was renamed, fails here."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "ARCHITECTURE.md"
# relative paths on the page are relative to one of these (the page says `fusion/eif30.rs` after
# naming `rust/core/src/fusion/...` once)
BASES = ("", "rust/core/src/", "python/solero/", "rust/python/src/")
PATH = re.compile(r"`([A-Za-z0-9_./-]+/[A-Za-z0-9_.-]*)`")
NAMED = re.compile(r"`([A-Za-z0-9_./-]+\.(?:rs|py))` \(([^)]*)\)")
DEFINES = r"\b(?:fn|struct|enum|trait|mod|type|const|class|def)\s+{}\b"


def _resolve(path: str) -> Path | None:
    for base in BASES:
        p = ROOT / base / path
        if p.exists():
            return p
    return None


def _page() -> str:
    return PAGE.read_text(encoding="utf-8")


def test_every_path_on_the_page_exists():
    paths = sorted(set(PATH.findall(_page())))
    assert len(paths) > 30, "the page names the files of every room"
    missing = [p for p in paths if _resolve(p.rstrip("/")) is None]
    assert not missing, f"ARCHITECTURE.md names paths that do not exist: {missing}"


def test_every_name_beside_a_file_is_defined_there():
    pairs = NAMED.findall(_page())
    assert len(pairs) > 20, "the paper's index names a function or type for each entry"
    wrong = []
    for path, inside in pairs:
        file = _resolve(path)
        if file is None:
            wrong.append(f"{path}: no such file")
            continue
        text = file.read_text(encoding="utf-8")
        for name in re.findall(r"`([A-Za-z_][A-Za-z0-9_:]*)`", inside):
            last = name.split("::")[-1]
            if not re.search(DEFINES.format(re.escape(last)), text):
                wrong.append(f"{path}: {name}")
    assert not wrong, f"ARCHITECTURE.md names what is not defined where it says: {wrong}"


@pytest.mark.parametrize("section", ["Sect. 2", "Sect. 3", "Sect. 4, Eq. 1", "Eq. 2", "Eq. 3", "Sect. 5"])
def test_the_index_covers_every_section_and_equation(section):
    assert f"| {section}" in _page() or f", {section}" in _page(), section
