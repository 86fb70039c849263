"""Which source this solero was built from: the git commit that reports and benchmarks record.

Answers, in order:

1. **the source checkout**: when this package's own folder is ``python/solero`` in a git work tree of
   solero's repository (an editable install, or ``PYTHONPATH=<clone>/python``), its ``HEAD`` and
   whether tracked files differ from it. The compiled extension may be older than ``HEAD``;
2. **the build record**: ``solero/_build_info.json``, written into the wheel (and the sdist) by the
   build backend (``build_backend/solero_backend.py``) from the checkout it was built in;
3. **pip's install record**: for this very installed copy, PEP 610's ``direct_url.json`` of a VCS
   install (``pip install git+...``), which names the commit pip checked out.

Otherwise the commit is unknown, and says so. A git repository that merely encloses the installed
package (a virtual environment inside some project) is never asked.

Standard library only: the build backend loads this file by path, before solero is importable.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

__all__ = ["BUILD_INFO", "build_provenance", "checkout_commit", "describe"]

#: The build record's file name inside the package.
BUILD_INFO = "_build_info.json"
_PACKAGE = Path(__file__).resolve().parent
_HEX40 = re.compile(r"^[0-9a-f]{40}$")


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def checkout_commit(root: str | Path) -> dict | None:
    """``{"commit": 40 hex digits, "dirty": bool}`` if ``root`` is the top of a git work tree of
    solero's repository (it tracks ``python/solero/__init__.py``), else None."""
    root = Path(root).resolve()
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root:
        return None  # not a work tree, or only a folder inside some other repository
    if _git(root, "ls-files", "--error-unmatch", "python/solero/__init__.py") is None:
        return None  # a repository, but not solero's
    commit = _git(root, "rev-parse", "--verify", "HEAD")
    if commit is None or not _HEX40.match(commit):
        return None  # no commit yet
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def _read_record(path: Path) -> dict | None:
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(info, dict) or not isinstance(info.get("commit"), str) or not _HEX40.match(info["commit"]):
        return None
    dirty = info.get("dirty")
    return {"commit": info["commit"], "dirty": dirty if isinstance(dirty, bool) else None}


def _pip_record(package: Path) -> dict | None:
    from importlib import metadata

    try:
        dist = metadata.distribution("solero")
        if Path(str(dist.locate_file("solero/__init__.py"))).resolve() != package / "__init__.py":
            return None  # pip's record is of another copy of solero than the one imported
        text = dist.read_text("direct_url.json")
        record = json.loads(text) if text else {}
    except (metadata.PackageNotFoundError, OSError, ValueError, RecursionError):
        return None
    vcs = record.get("vcs_info") if isinstance(record, dict) else None
    commit = vcs.get("commit_id") if isinstance(vcs, dict) and vcs.get("vcs") == "git" else None
    return {"commit": commit, "dirty": None} if isinstance(commit, str) and _HEX40.match(commit) else None


def build_provenance(package: str | Path | None = None) -> dict:
    """``{"commit": 40 hex digits or None, "dirty": bool or None, "from": where it was found or None}``
    for the package in ``package`` (default: this solero). ``dirty`` is None where it is not known."""
    package = _PACKAGE if package is None else Path(package).resolve()
    if package.name == "solero" and package.parent.name == "python":
        found = checkout_commit(package.parent.parent)
        if found:
            return {**found, "from": "source checkout"}
    found = _read_record(package / BUILD_INFO)
    if found:
        return {**found, "from": "build record"}
    found = _pip_record(package)
    if found:
        return {**found, "from": "pip's install record"}
    return {"commit": None, "dirty": None, "from": None}


def describe(provenance: dict) -> str:
    """One phrase for a report: ``"0123456789ab"``, ``"0123456789ab with uncommitted changes"`` or
    ``"unknown"``."""
    commit = provenance.get("commit")
    if not commit:
        return "unknown"
    return commit[:12] + (" with uncommitted changes" if provenance.get("dirty") else "")
