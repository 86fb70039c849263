"""Hostile input (issue #17's probe): each finding answered with a clear error, never a MemoryError,
RecursionError, hang, traceback or silent acceptance.

Each test names its finding and fails on the behaviour the probe found. Cases where the old code
could allocate without bound or block forever run in a child process with a timeout, so that a
regression fails the test instead of taking the test run down.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import solero
from solero import FileFormatError, InputError, SensorLog, Trajectory
from solero._io import atomic_write, temporary_prefix
from solero.cli import main

PYTHON_DIR = str(Path(solero.__file__).resolve().parent.parent)


def child(code: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """Runs ``code`` in a fresh interpreter that imports this very solero."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([PYTHON_DIR, os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *args], capture_output=True, text=True, timeout=timeout, env=env
    )


# Loads a file in a child and prints what came of it as JSON: the exception's type and message, and
# the child's peak resident memory (kB), so a test can tell "refused before allocating".
LOAD = """
import json, resource, sys
import solero
kind, path = sys.argv[1], sys.argv[2]
reader = {"log": solero.SensorLog.load, "tum": solero.Trajectory.from_tum, "euroc": solero.Trajectory.from_euroc}[kind]
try:
    reader(path)
    out = {"error": None, "message": "loaded"}
except BaseException as exc:
    out = {"error": type(exc).__name__, "message": str(exc)}
out["maxrss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps(out))
"""


def load_in_child(path: Path, kind: str = "log") -> dict:
    r = child(LOAD, kind, str(path), timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------- hand-made .npz files
def npy(shape: tuple, descr: str = "<f8", data: bytes = b"", header: str | None = None) -> bytes:
    """A ``.npy`` member: its header declares ``shape`` whatever ``data`` holds."""
    buf = io.BytesIO()
    if header is None:
        np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    else:  # a raw header text, as a hostile writer would put it
        text = header.encode("latin1") + b"\n"
        buf.write(b"\x93NUMPY\x02\x00" + struct.pack("<I", len(text)) + text)  # 2.0: a 4-byte length
    return buf.getvalue() + data


def header_member(obj: object | bytes) -> bytes:
    raw = obj if isinstance(obj, bytes) else json.dumps(obj).encode()
    return npy((len(raw),), "|u1", raw)


def write_npz(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(f"{name}.npy", data)
    return path


def log_header(streams: dict, **extra: object) -> dict:
    return {"format": "solero.SensorLog", "schema_version": 1, "streams": streams, "meta": {}, **extra}


def small_log() -> SensorLog:
    return SensorLog({"gps": {"t": np.arange(20) * 0.1, "fix": np.zeros((20, 3))}}, meta={"source": "test"})


# ------------------------------------------------------------------- finding: 10^13 samples, 300 B
def test_npz_declaring_1e13_samples_is_refused_before_allocating(tmp_path):
    """Finding: a 300-byte .npz whose member header declares 10^13 samples raised
    ``MemoryError: Unable to allocate 72.8 TiB``. It must be a FileFormatError, and the reader must
    not have allocated anything near the declared size."""
    path = write_npz(
        tmp_path / "huge.npz",
        {"__header__": header_member(log_header({"gps": ["fix"]})), "gps/t": npy((10**13,)), "gps/fix": npy((10**13,))},
    )
    assert path.stat().st_size < 1000, "the premise: a tiny file"
    out = load_in_child(path)
    assert out["error"] == "FileFormatError", out
    assert "huge.npz" in out["message"] and "declares shape (10000000000000,)" in out["message"]
    assert out["maxrss_kb"] < 1_000_000, "refused before allocating"


def test_npz_whose_zip_directory_overstates_a_member_is_refused(tmp_path):
    """The zip's own size fields are checked against the file: a member of a few stored bytes cannot
    hold the 4 GB its directory entry declares (deflate expands at most ~1032-fold)."""
    path = write_npz(
        tmp_path / "liar.npz",
        {"__header__": header_member(log_header({"gps": ["fix"]})), "gps/t": npy((1,), data=bytes(8))},
    )
    data = bytearray(path.read_bytes())
    for sig, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):  # local and central headers
        i = data.find(sig, data.find(b"gps/t") - 60)
        data[i + offset : i + offset + 4] = struct.pack("<I", 0xFFFF0000)  # the uncompressed size
    path.write_bytes(bytes(data))
    out = load_in_child(path)
    assert out["error"] == "FileFormatError" and "cannot hold" in out["message"], out


def test_a_log_larger_than_memory_is_refused_before_reading(tmp_path, monkeypatch):
    """The sane limit: a log whose arrays exceed the machine's memory is refused, saying so, before
    any array is read (here the machine is made to look small)."""
    path = tmp_path / "run.npz"
    small_log().save(path)
    assert SensorLog.load(path) == small_log()
    monkeypatch.setattr(solero.log, "_memory_bytes", lambda: 100)
    with pytest.raises(FileFormatError, match=r"run\.npz: its arrays need .* more than this machine's"):
        SensorLog.load(path)


@pytest.mark.parametrize(
    "member",
    [
        pytest.param(header_member(b"[" * 200_000), id="json-header"),
        pytest.param(
            npy((), header="{'descr': '<f8', 'fortran_order': False, 'shape': " + "[" * 200_000), id="npy-header"
        ),
    ],
)
def test_deeply_nested_header_is_a_format_error(tmp_path, member):
    """Finding: a header of 200 000 nested ``[`` raised RecursionError; it must be FileFormatError
    (for the JSON ``__header__`` and for a member's ``.npy`` header alike)."""
    path = write_npz(tmp_path / "nested.npz", {"__header__": member})
    out = load_in_child(path)
    assert out["error"] == "FileFormatError" and "nested.npz" in out["message"], out


@pytest.mark.parametrize("version", [True, False, 1.0, "1", None])
def test_schema_version_must_be_an_integer_not_a_boolean(tmp_path, version):
    """Finding: ``"schema_version": true`` loaded as version 1 (bool is an int in Python)."""
    header = log_header({"gps": ["fix"]}, schema_version=version)
    path = write_npz(
        tmp_path / "v.npz",
        {"__header__": header_member(header), "gps/t": npy((1,), data=bytes(8)), "gps/fix": npy((1,), data=bytes(8))},
    )
    with pytest.raises(FileFormatError, match=r"v\.npz: invalid schema version"):
        SensorLog.load(path)
    header["schema_version"] = 1  # the same file with a real version loads: the version was the fault
    write_npz(
        path,
        {"__header__": header_member(header), "gps/t": npy((1,), data=bytes(8)), "gps/fix": npy((1,), data=bytes(8))},
    )
    assert SensorLog.load(path).gps.n == 1


@pytest.mark.parametrize(
    ("header", "match"),
    [
        (log_header({"gps": "fix"}), "header 'streams'"),
        (log_header([["gps", ["fix"]]]), "header 'streams'"),
        ({**log_header({}), "meta": [1, 2]}, "header 'meta'"),
        ([1, 2, 3], "not a solero SensorLog"),
    ],
)
def test_malformed_header_fields_are_format_errors(tmp_path, header, match):
    """A header of the wrong shape is a FileFormatError naming the field, not a TypeError."""
    path = write_npz(tmp_path / "h.npz", {"__header__": header_member(header)})
    with pytest.raises(FileFormatError, match=match):
        SensorLog.load(path)


def test_object_and_string_members_are_refused(tmp_path):
    header = log_header({"gps": ["fix"]})
    for descr in ("|O", "<U4", "|S0"):
        path = write_npz(
            tmp_path / "obj.npz",
            {"__header__": header_member(header), "gps/t": npy((1,), data=bytes(8)), "gps/fix": npy((1,), descr)},
        )
        with pytest.raises(FileFormatError, match="numbers and booleans only"):
            SensorLog.load(path)


def test_meta_nested_too_deeply_is_an_input_error():
    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    with pytest.raises(InputError, match="meta: nested too deeply"):
        SensorLog({"gps": {"t": [0.0], "x": [1.0]}}, meta={"deep": deep})
    with pytest.raises(InputError, match="meta: expected a mapping"):
        SensorLog({"gps": {"t": [0.0], "x": [1.0]}}, meta=[("a", 1)])


# --------------------------------------------------------------- finding: FIFO, /dev/zero, folder
def _special(tmp_path: Path, kind: str, suffix: str) -> Path:
    path = tmp_path / f"{kind}{suffix}"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "devzero":
        path.symlink_to("/dev/zero")
    else:
        path.mkdir()
    return path


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
@pytest.mark.parametrize(
    ("kind", "what"), [("fifo", "a FIFO"), ("devzero", "a character device"), ("folder", "a directory")]
)
@pytest.mark.parametrize(("reader", "suffix"), [("log", ".npz"), ("tum", ".txt"), ("euroc", ".csv")])
def test_a_path_that_is_not_a_regular_file_is_named_so(tmp_path, kind, what, reader, suffix):
    """Finding: a FIFO, or a symlink to /dev/zero, was reported as "no such file". It must be a clear
    FileFormatError saying what it is, at once: no blocking on the FIFO, no reading /dev/zero forever."""
    path = _special(tmp_path, kind, suffix)
    start = time.monotonic()
    out = load_in_child(path, reader)
    assert time.monotonic() - start < 30
    assert out["error"] == "FileFormatError", out
    assert f"{path}: not a regular file ({what}" in out["message"], out
    if kind == "devzero":
        assert "symlink to /dev/zero" in out["message"]


def test_a_missing_file_is_still_file_not_found(tmp_path):
    for reader in (SensorLog.load, Trajectory.from_tum, Trajectory.from_euroc):
        with pytest.raises(FileNotFoundError, match="no such file"):
            reader(tmp_path / "missing")


# ------------------------------------------------------------ finding: killed saves leave .tmp files
# A writer that opens an atomic write, puts some bytes in it, says so, then waits for a line on
# stdin before finishing (or is killed before it does).
SLOW_WRITER = """
import sys
from solero._io import atomic_write
with atomic_write(sys.argv[1], "wb") as fh:
    fh.write(b"from the slow writer " * 1000)
    fh.flush()
    print("writing", flush=True)
    sys.stdin.readline()
print("done", flush=True)
"""


@contextlib.contextmanager
def slow_writer(target: Path) -> Iterator[subprocess.Popen]:
    """A child mid-way through an atomic write to ``target``; killed on the way out if still running."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([PYTHON_DIR, os.environ.get("PYTHONPATH", "")]))
    with subprocess.Popen(
        [sys.executable, "-c", SLOW_WRITER, str(target)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    ) as proc:
        try:
            assert proc.stdout.readline().strip() == "writing"
            yield proc
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=30)


def _temporaries(target: Path) -> list[Path]:
    return sorted(target.parent.glob(f".{target.name}.solero-*.tmp"))


def test_a_killed_save_leaves_a_temporary_that_the_next_save_removes(tmp_path):
    """Finding: a save killed by SIGKILL kept the old file but left its .tmp behind (2.3 GB after 20
    kills, never cleaned). Its temporary file is recognisable, and the next save to the same target
    removes it."""
    target = tmp_path / "run.npz"
    small_log().save(target)
    with contextlib.ExitStack() as stack:  # three writers at once, each mid-write, then all killed
        procs = [stack.enter_context(slow_writer(target)) for _ in range(3)]
        for proc in procs:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
    assert [proc.returncode for proc in procs] == [-signal.SIGKILL] * 3
    assert len(_temporaries(target)) == 3, "the premise: three killed writers left three temporary files"
    assert SensorLog.load(target) == small_log(), "the old file is intact"
    log = SensorLog({"gps": {"t": [0.0, 1.0], "fix": np.ones((2, 3))}})
    log.save(target)
    assert _temporaries(target) == [], "the next save removed the dead writers' files"
    assert SensorLog.load(target) == log


def test_a_live_writers_temporary_is_never_removed(tmp_path):
    """Cleaning must not delete another live writer's file: a save to the same target while another
    process is mid-write leaves that write alone, and it then completes."""
    target = tmp_path / "run.npz"
    with slow_writer(target) as proc:
        mine = _temporaries(target)
        assert len(mine) == 1
        small_log().save(target)
        assert _temporaries(target) == mine, "the live writer's temporary file is still there"
        proc.stdin.write("go\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "done"
        assert proc.wait(timeout=30) == 0
    assert target.read_bytes().startswith(b"from the slow writer"), "the live writer's rename succeeded"
    assert _temporaries(target) == []


def test_cleanup_needs_a_dead_process_on_this_host_and_no_lock(tmp_path):
    """A temporary named for a live process (a writer between creating and locking its file) is kept;
    once that process is gone, the same file is removed. Files of another host, of another target,
    and files that are not solero's are never touched."""
    target = tmp_path / "out.txt"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = tmp_path / f"{temporary_prefix(target, sleeper.pid)}abcdefgh.tmp"
        live.write_text("unlocked, but its process runs")
        other_host = tmp_path / f".out.txt.solero-00000000-{sleeper.pid}-abcdefgh.tmp"
        other_target = tmp_path / f"{temporary_prefix(tmp_path / 'other.txt', 999_999_999)}abcdefgh.tmp"
        legacy = tmp_path / ".out.txt.k3j4h5g6.tmp"  # mkstemp's name before this fix: no owner to check
        for p in (other_host, other_target, legacy):
            p.write_text("not ours to remove")
        with atomic_write(target) as fh:
            fh.write("first\n")
        assert live.exists()
    finally:
        sleeper.kill()
        sleeper.wait(timeout=30)
    with atomic_write(target) as fh:
        fh.write("second\n")
    assert not live.exists(), "its process is gone and nobody holds its lock"
    assert other_host.exists() and other_target.exists() and legacy.exists()
    assert target.read_text() == "second\n"


# ---------------------------------------------------- finding: --out <an existing file> tracebacks
@pytest.mark.parametrize("command", ["reproduce", "sweep"])
@pytest.mark.parametrize("under", [False, True])
def test_cli_out_that_is_a_file_is_one_line_and_exit_2(tmp_path, capsys, command, under):
    """Finding: ``solero reproduce --out <an existing file>`` and ``solero sweep --out <an existing
    file>`` ended in a traceback (FileExistsError). One line naming --out, exit status 2; the file
    is untouched. The same for a folder under a file."""
    existing = tmp_path / "results.txt"
    existing.write_text("keep me")
    out = existing / "sub" if under else existing
    args = [command, "--out", str(out)] + (["--quick", "--no-progress"] if command == "reproduce" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("solero: error: --out: "), err
    assert "not a folder" in err
    assert existing.read_text() == "keep me"


def test_cli_out_that_is_a_file_in_a_real_process(tmp_path):
    """The same through the installed entry point: no traceback on stderr."""
    existing = tmp_path / "results.txt"
    existing.write_text("keep me")
    r = child("from solero.cli import main; raise SystemExit(main())", "reproduce", "--out", str(existing))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "--out" in r.stderr, r.stderr


def test_api_out_dir_that_is_a_file_is_an_input_error(tmp_path):
    from solero.report import reproduce
    from solero.sweep import Cell, run_sweep

    existing = tmp_path / "results.txt"
    existing.write_text("keep me")
    with pytest.raises(InputError, match=r"out_dir: .* exists and is not a folder"):
        reproduce(existing, only=["rover_contact"], progress=False)
    cell = Cell("hills", 0.8, "reactive", 0, 1.0)
    with pytest.raises(InputError, match=r"out_dir: .* exists and is not a folder"):
        run_sweep([cell], existing, runner=_never_run)
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "cells").write_text("a file where the cells folder goes")
    with pytest.raises(InputError, match=r"out_dir: .*cells exists and is not a folder"):
        run_sweep([cell], tmp_path / "sweep", runner=_never_run)
    assert existing.read_text() == "keep me"


def _never_run(cell):  # pragma: no cover - the sweep must refuse before running anything
    raise AssertionError("the sweep ran a cell")


# -------------------------------------------------------- finding: indefinite covariance accepted
def _traj_args(n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    return np.arange(n, dtype=float), np.tile([0.0, 0, 0, 1, 0, 0, 0], (n, 1))


def test_indefinite_covariance_is_refused_naming_the_argument():
    """Finding: an indefinite covariance was accepted by Trajectory (symmetric, non-negative
    diagonal, eigenvalue -1)."""
    t, poses = _traj_args()
    cov = np.tile(np.eye(6), (3, 1, 1))
    cov[1, 0, 1] = cov[1, 1, 0] = 2.0  # [[1, 2], [2, 1]] has eigenvalues 3 and -1
    assert np.all(np.diagonal(cov, axis1=1, axis2=2) >= 0), "the premise: the diagonal alone passes"
    with pytest.raises(InputError, match=r"covariance: expected positive semi-definite.*covariance\[1\]"):
        Trajectory(t, poses, cov)


def test_asymmetric_covariance_is_refused_even_beside_a_large_one():
    """The symmetry check is per matrix: a large covariance elsewhere must not hide a small
    matrix's asymmetry (the old check scaled its tolerance by the largest entry of all)."""
    t, poses = _traj_args()
    cov = np.tile(np.eye(6) * 1e-6, (3, 1, 1))
    cov[0] *= 1e9
    cov[2, 0, 1] = 5e-7  # half the variances: far from rounding
    with pytest.raises(InputError, match=r"covariance: expected symmetric.*covariance\[2\]"):
        Trajectory(t, poses, cov)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_covariance_is_refused(value):
    t, poses = _traj_args()
    cov = np.tile(np.eye(6), (3, 1, 1))
    cov[2, 3, 3] = value
    with pytest.raises(InputError, match="covariance: expected finite values"):
        Trajectory(t, poses, cov)


def test_semi_definite_and_rounded_covariances_pass():
    """What must still pass: a zero covariance (a pose known exactly), a rank-one one, and a
    covariance with rounding-level asymmetry and negative eigenvalues (J P J^T in floating point)."""
    t, poses = _traj_args()
    rng = np.random.default_rng(1)
    j = rng.normal(size=(6, 6))
    rounded = j @ np.diag([1e2, 1, 1, 1e-4, 1e-4, 0.0]) @ j.T  # rank 5: its least eigenvalue is rounding
    rounded[0, 1] += 1e-13 * np.abs(rounded).max()
    assert rounded[0, 1] != rounded[1, 0], "the premise: not exactly symmetric"
    assert abs(np.linalg.eigvalsh(rounded)[0]) < 1e-12 * np.abs(rounded).max(), "the premise: singular"
    v = rng.normal(size=6)
    cov = np.stack([np.zeros((6, 6)), np.outer(v, v), rounded])
    assert Trajectory(t, poses, cov).covariance.shape == (3, 6, 6)


# ------------------------------------------------------- finding: FilterParams accepted 1e200, 1e300
def _numeric_filter_params() -> list[str]:
    from solero import fusion

    return [k for k, v in fusion.FilterParams().to_dict().items() if not isinstance(v, bool)]


def test_filter_params_out_of_range_at_construction():
    """Finding: ``FilterParams(acceleration_sigma=1e200)`` and ``gravity=1e300`` were accepted and
    failed later (OverflowError, "innovation covariance: expected finite values"). They are refused
    at construction with an InputError naming the parameter."""
    from solero import fusion

    for name, value in (("acceleration_sigma", 1e200), ("gravity", 1e300)):
        with pytest.raises(InputError) as exc:
            fusion.FilterParams(**{name: value})
        assert str(exc.value).startswith(f"{name}: ")
        # the value in exponent form, not hundreds of digits
        assert f"got {value:g}".replace("+", "") in str(exc.value) and len(str(exc.value)) < 120


@pytest.mark.parametrize("value", [1e300, np.nan, np.inf, -np.inf])
def test_every_numeric_filter_param_refuses_absurd_values(value):
    """Every numeric parameter refuses NaN and infinities, and every one but the NIS gates (where a
    huge threshold means "no gate") refuses 1e300, naming itself."""
    from solero import fusion

    names = _numeric_filter_params()
    assert len(names) > 50, "the premise: the parameters are there to test"
    for name in names:
        if value == 1e300 and name.startswith("gate_"):
            continue
        with pytest.raises(InputError) as exc:
            fusion.FilterParams(**{name: value})
        assert name in str(exc.value).split(":")[0], (name, str(exc.value))


# ------------------------------------------------------------ finding: "commit unknown" provenance
REPO = Path(__file__).resolve().parent.parent


def git(cwd: Path, *args: str) -> str:
    env = dict(
        os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@t"
    )
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True, env=env).stdout.strip()


def make_repo(root: Path, files: dict[str, str]) -> str:
    """A git repository at ``root`` with ``files`` committed; returns the commit."""
    root.mkdir(parents=True, exist_ok=True)
    git(root, "init", "-q")
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    git(root, "add", ".")
    git(root, "commit", "-q", "-m", "c")
    return git(root, "rev-parse", "HEAD")


def is_solero_checkout(root: Path) -> bool:
    from solero._provenance import checkout_commit

    return checkout_commit(root) is not None


needs_git = pytest.mark.skipif(
    subprocess.run(["git", "--version"], capture_output=True).returncode != 0, reason="git is not installed"
)


@needs_git
def test_provenance_of_a_source_checkout_is_its_head(tmp_path):
    """A package whose own folder is python/solero of a solero checkout reports that checkout's HEAD,
    and whether tracked files were changed."""
    from solero._provenance import build_provenance, describe

    root = tmp_path / "clone"
    commit = make_repo(root, {"pyproject.toml": "", "python/solero/__init__.py": "", "README.md": "x"})
    got = build_provenance(root / "python" / "solero")
    assert got == {"commit": commit, "dirty": False, "from": "source checkout"}
    assert describe(got) == commit[:12]
    (root / "README.md").write_text("changed")
    assert build_provenance(root / "python" / "solero")["dirty"] is True
    assert describe(build_provenance(root / "python" / "solero")) == f"{commit[:12]} with uncommitted changes"


@needs_git
def test_provenance_never_reports_an_enclosing_repository(tmp_path):
    """Finding: the benches reported the commit of whatever git repository encloses the installed
    package. An installed copy inside some other repository (a venv in a project), or a
    python/solero folder deep inside a repository that is not solero's checkout, knows no commit."""
    from solero._provenance import build_provenance

    project = tmp_path / "project"
    make_repo(project, {"main.py": "print('not solero')"})
    installed = project / ".venv" / "lib" / "python3.11" / "site-packages" / "solero"
    vendored = project / "vendor" / "python" / "solero"
    for pkg in (installed, vendored):
        pkg.mkdir(parents=True)
        (pkg / "__init__.py").write_text("")
    assert git(project, "rev-parse", "--show-toplevel"), "the premise: both lie inside a repository"
    for pkg in (installed, vendored):
        assert build_provenance(pkg) == {"commit": None, "dirty": None, "from": None}


def test_provenance_of_an_install_is_its_build_record(tmp_path):
    """Finding: the report said "commit unknown" for an install from a clone. The installed package
    carries the record its build wrote; a malformed record is not believed."""
    from solero._provenance import BUILD_INFO, build_provenance, describe

    pkg = tmp_path / "site-packages" / "solero"
    pkg.mkdir(parents=True)
    assert describe(build_provenance(pkg)) == "unknown"
    commit = "0123456789abcdef0123456789abcdef01234567"
    (pkg / BUILD_INFO).write_text(
        json.dumps({"commit": commit, "dirty": False, "built_utc": "2026-12-17T00:00:00+00:00"})
    )
    assert build_provenance(pkg) == {"commit": commit, "dirty": False, "from": "build record"}
    for bad in ('{"commit": "HEAD"}', "[1]", "{", "[" * 100_000):
        (pkg / BUILD_INFO).write_text(bad)
        assert build_provenance(pkg)["commit"] is None


def test_provenance_of_a_pip_vcs_install(tmp_path, monkeypatch):
    """pip's PEP 610 record of a ``git+`` install names the commit, for this very copy only."""
    from importlib import metadata

    from solero._provenance import build_provenance

    pkg = tmp_path / "site" / "solero"
    pkg.mkdir(parents=True)
    commit = "fedcba9876543210fedcba9876543210fedcba98"

    class Dist:
        def __init__(self, where):
            self.where = where

        def locate_file(self, rel):
            return self.where / rel

        def read_text(self, name):
            return json.dumps({"url": "https://host/solero.git", "vcs_info": {"vcs": "git", "commit_id": commit}})

    monkeypatch.setattr(metadata, "distribution", lambda name: Dist(pkg.parent))
    assert build_provenance(pkg) == {"commit": commit, "dirty": None, "from": "pip's install record"}
    monkeypatch.setattr(metadata, "distribution", lambda name: Dist(tmp_path / "elsewhere"))
    assert build_provenance(pkg)["commit"] is None, "pip's record of another copy is not this one's"


@needs_git
@pytest.mark.skipif(not (REPO / ".git").exists(), reason="the tests are not in a git checkout")
def test_the_solero_under_test_knows_its_commit():
    """Run from a clone (its checkout on PYTHONPATH, an editable install, or `pip install .`, whose
    build writes the record), this solero reports the commit it came from, not "unknown"."""
    from solero._provenance import build_provenance

    got = build_provenance()
    assert got["commit"] is not None, (
        f"{solero.__file__}: no commit known; installed by `pip install .` it should carry {solero.__name__}/_build_info.json"
    )
    if got["from"] == "source checkout":
        assert got["commit"] == git(REPO, "rev-parse", "HEAD")


def test_report_records_the_commit(tmp_path, monkeypatch):
    """metrics.json, report.md and index.html carry the commit and where it was found."""
    import solero.report as report

    commit = "0123456789abcdef0123456789abcdef01234567"
    monkeypatch.setattr(report, "build_provenance", lambda: {"commit": commit, "dirty": True, "from": "build record"})
    monkeypatch.setattr(report, "registry", dict)  # no experiments: the report alone
    m = report.reproduce(tmp_path / "r", progress=False)
    p = m["provenance"]
    assert (p["git_commit"], p["git_dirty"], p["git_commit_from"]) == (commit, True, "build record")
    for name in ("report.md", "index.html"):
        assert "commit 0123456789ab with uncommitted changes" in (tmp_path / "r" / name).read_text()
    monkeypatch.setattr(report, "build_provenance", lambda: {"commit": None, "dirty": None, "from": None})
    report.reproduce(tmp_path / "u", progress=False)
    assert "(commit unknown)" in (tmp_path / "u" / "report.md").read_text()


def test_bench_records_the_commit_solero_was_built_from():
    sys.path.insert(0, str(REPO / "benches"))
    try:
        import side_by_side
    finally:
        sys.path.remove(str(REPO / "benches"))
    from solero._provenance import build_provenance, describe

    got = side_by_side.machine()["solero"]
    assert got["commit"] == describe(build_provenance()) and got["commit_from"] == build_provenance()["from"]


# ------------------------------------------------------------------------ the build backend's record
def _backend(monkeypatch, root: Path, built: dict):
    """build_backend/solero_backend.py with a stand-in for maturin that writes a small wheel and sdist
    (the real one compiles the Rust core), its ROOT at ``root``."""
    import importlib.util
    import tarfile
    import types

    fake = types.ModuleType("maturin")

    def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
        name = "solero-0.1.0-cp311-cp311-linux_x86_64.whl"
        with zipfile.ZipFile(Path(wheel_directory) / name, "w") as z:
            z.writestr("solero/__init__.py", "")
            for rel, data in built.get("wheel_extra", {}).items():
                z.writestr(rel, data)
            z.writestr(
                "solero-0.1.0.dist-info/RECORD",
                "solero/__init__.py,sha256=47DEQpj8HBSa-_TImW-5JCeuQeRkm5NMpJWZG3hSuFU,0\n",
            )
        return name

    def build_sdist(sdist_directory, config_settings=None):
        name = "solero-0.1.0.tar.gz"
        with tarfile.open(Path(sdist_directory) / name, "w:gz") as t:
            info = tarfile.TarInfo("solero-0.1.0/pyproject.toml")
            info.size = 0
            t.addfile(info, io.BytesIO(b""))
        return name

    fake.build_wheel, fake.build_sdist = build_wheel, build_sdist
    fake.prepare_metadata_for_build_wheel = lambda *a, **k: "solero-0.1.0.dist-info"
    monkeypatch.setitem(sys.modules, "maturin", fake)
    spec = importlib.util.spec_from_file_location(
        "solero_backend_under_test", REPO / "build_backend" / "solero_backend.py"
    )
    backend = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(backend)
    monkeypatch.setattr(backend, "ROOT", root)
    return backend


def _provenance_copy(root: Path) -> None:
    (root / "python" / "solero").mkdir(parents=True, exist_ok=True)
    (root / "python" / "solero" / "_provenance.py").write_text(
        (REPO / "python" / "solero" / "_provenance.py").read_text()
    )


@needs_git
def test_backend_writes_the_commit_into_wheel_and_sdist(tmp_path, monkeypatch):
    """`pip install .` from a clone builds a wheel through build_backend/solero_backend.py: the wheel
    (and an sdist) carry solero/_build_info.json with the clone's commit, listed in the RECORD with
    its hash; a wheel built from that sdist (no .git) carries the same record."""
    import base64
    import hashlib
    import tarfile

    from solero._provenance import BUILD_INFO

    root = tmp_path / "clone"
    _provenance_copy(root)
    commit = make_repo(root, {"pyproject.toml": "", "python/solero/__init__.py": ""})
    backend = _backend(monkeypatch, root, {})
    assert backend.prepare_metadata_for_build_wheel("x") == "solero-0.1.0.dist-info", "other hooks are maturin's"
    out = tmp_path / "dist"
    out.mkdir()
    wheel = out / backend.build_wheel(str(out))
    with zipfile.ZipFile(wheel) as z:
        record = json.loads(z.read(f"solero/{BUILD_INFO}"))
        data = z.read(f"solero/{BUILD_INFO}")
        lines = z.read("solero-0.1.0.dist-info/RECORD").decode().splitlines()
        assert z.namelist()[-1].endswith("RECORD")
    assert record["commit"] == commit and record["dirty"] is False
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    assert f"solero/{BUILD_INFO},sha256={digest},{len(data)}" in lines
    sdist = out / backend.build_sdist(str(out))
    with tarfile.open(sdist) as t:
        carried = t.extractfile(f"solero-0.1.0/python/solero/{BUILD_INFO}").read()
    assert json.loads(carried)["commit"] == commit

    unpacked = tmp_path / "unpacked" / "solero-0.1.0"  # the sdist as a frontend unpacks it: no .git
    _provenance_copy(unpacked)
    (unpacked / "python" / "solero" / BUILD_INFO).write_bytes(carried)
    backend = _backend(monkeypatch, unpacked, {})
    out2 = tmp_path / "dist2"
    out2.mkdir()
    with zipfile.ZipFile(out2 / backend.build_wheel(str(out2))) as z:
        assert json.loads(z.read(f"solero/{BUILD_INFO}"))["commit"] == commit
    backend = _backend(monkeypatch, unpacked, {"wheel_extra": {f"solero/{BUILD_INFO}": carried}})
    out3 = tmp_path / "dist3"
    out3.mkdir()
    with zipfile.ZipFile(out3 / backend.build_wheel(str(out3))) as z:
        assert z.namelist().count(f"solero/{BUILD_INFO}") == 1, "maturin included it already: not twice"


def test_backend_adds_nothing_where_the_commit_is_unknown(tmp_path, monkeypatch):
    from solero._provenance import BUILD_INFO

    root = tmp_path / "plain"
    _provenance_copy(root)
    backend = _backend(monkeypatch, root, {})
    with zipfile.ZipFile(tmp_path / backend.build_wheel(str(tmp_path))) as z:
        assert f"solero/{BUILD_INFO}" not in z.namelist()


def test_pyproject_builds_through_the_recording_backend():
    import tomllib

    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())
    system = pyproject["build-system"]
    assert system["build-backend"] == "solero_backend"
    (path,) = system["backend-path"]
    assert (REPO / path / "solero_backend.py").is_file()
    includes = pyproject["tool"]["maturin"]["include"]
    assert {"path": f"{path}/*.py", "format": "sdist"} in includes, "an sdist must carry its backend"


# ------------------------------------------------------------- findings: placeholder URL, model path
def test_manifests_name_no_placeholder_url():
    """Finding: the repository URL was a placeholder (``https://example.invalid/solero`` in Cargo.toml's
    workspace). solero has no public URL yet, so no manifest names one."""
    import tomllib

    manifests = ["pyproject.toml", "Cargo.toml", "rust/core/Cargo.toml", "rust/python/Cargo.toml"]
    for name in manifests:
        text = (REPO / name).read_text()
        for placeholder in ("example.invalid", "example.com", "example.org"):
            assert placeholder not in text, f"{name} names {placeholder}"
    assert "urls" not in tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert "repository" not in tomllib.loads((REPO / "Cargo.toml").read_text())["workspace"]["package"]


def test_model_header_names_no_absolute_path():
    """Finding: models/solero.xml's header named an absolute path (/work/shared/...) for MODELLING,
    a folder no user has. The source keys stay defined, by name."""
    import re

    from solero.sim.model import MODEL_PATH

    text = MODEL_PATH.read_text()
    header = text[: text.index("-->")]
    assert "MODELLING  = MODELLING.md" in header
    absolute = re.findall(r"(?:^|[\s(=\"'])(/[\w.-]+/[\w./-]*)", text)
    assert absolute == [], absolute
