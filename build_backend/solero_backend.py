"""solero's PEP 517 build backend: maturin's, plus a record of the git commit it builds from.

Every hook is maturin's own. ``build_wheel`` and ``build_sdist`` then add ``_build_info.json`` to
the package (``solero/_build_info.json`` in the wheel, ``python/solero/_build_info.json`` in the
sdist, so that a wheel built from the sdist carries it too): ``{"commit", "dirty", "built_utc"}``,
taken from the checkout being built (only when the source folder is the top of a git work tree of
solero's own repository) or, building from an sdist, from the record the sdist carries. Where
neither exists nothing is added and the installed solero reports its commit as unknown. The source
tree itself is never written to. ``solero._provenance`` reads the record at run time.
"""

from __future__ import annotations

import base64
import datetime
import hashlib
import importlib.util
import io
import json
import os
import tarfile
import zipfile
from pathlib import Path

import maturin

ROOT = Path(__file__).resolve().parent.parent
_RECORD_NAME = "_build_info.json"


def __getattr__(name: str):  # get_requires_for_build_*, prepare_metadata_for_build_*, build_editable
    return getattr(maturin, name)


def _provenance_module():
    """``python/solero/_provenance.py``, loaded by path (solero itself is not importable yet)."""
    spec = importlib.util.spec_from_file_location("_solero_provenance", ROOT / "python" / "solero" / "_provenance.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build_record(source: Path | None = None) -> bytes | None:
    """The record's bytes for a build in ``source`` (default: this source tree), or None when the
    commit is not known there."""
    source = ROOT if source is None else source
    prov = _provenance_module()
    info = prov.checkout_commit(source)
    if info is None:
        carried = source / "python" / "solero" / _RECORD_NAME  # building from an sdist that has one
        return carried.read_bytes() if carried.is_file() else None
    built = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return (json.dumps({**info, "built_utc": built}, indent=1) + "\n").encode()


def _zip_info(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.external_attr = 0o644 << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def add_to_wheel(wheel: Path, arcname: str, data: bytes) -> bool:
    """Adds ``arcname`` to ``wheel`` with its line in the RECORD; False if the wheel has it already."""
    tmp = wheel.with_name(wheel.name + ".part")
    with zipfile.ZipFile(wheel) as src:
        if arcname in src.namelist():
            return False
        record = next(n for n in src.namelist() if n.endswith(".dist-info/RECORD"))
        with zipfile.ZipFile(tmp, "w") as dst:
            for item in src.infolist():
                if item.filename != record:
                    dst.writestr(item, src.read(item))
            dst.writestr(_zip_info(arcname), data)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            lines = src.read(record).decode("utf-8").rstrip("\n")
            dst.writestr(src.getinfo(record), f"{lines}\n{arcname},sha256={digest},{len(data)}\n")  # RECORD last
    os.replace(tmp, wheel)
    return True


def add_to_sdist(sdist: Path, relative: str, data: bytes) -> bool:
    """Adds ``<top>/relative`` to the ``.tar.gz`` ``sdist``; False if it has it already."""
    tmp = sdist.with_name(sdist.name + ".part")
    with tarfile.open(sdist, "r:gz") as src:
        members = src.getmembers()
        top = members[0].name.split("/", 1)[0]
        name = f"{top}/{relative}"
        if any(m.name == name for m in members):
            return False
        with tarfile.open(tmp, "w:gz", format=src.format) as dst:
            for m in members:
                dst.addfile(m, src.extractfile(m) if m.isfile() else None)
            info = tarfile.TarInfo(name)
            info.size, info.mode, info.mtime = len(data), 0o644, members[0].mtime
            dst.addfile(info, io.BytesIO(data))
    os.replace(tmp, sdist)
    return True


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    name = maturin.build_wheel(wheel_directory, config_settings, metadata_directory)
    data = build_record()
    if data is not None:
        add_to_wheel(Path(wheel_directory) / name, f"solero/{_RECORD_NAME}", data)
    return name


def build_sdist(sdist_directory, config_settings=None):
    name = maturin.build_sdist(sdist_directory, config_settings)
    data = build_record()
    if data is not None:
        add_to_sdist(Path(sdist_directory) / name, f"python/solero/{_RECORD_NAME}", data)
    return name
