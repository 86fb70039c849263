"""``solero compare``: two reports' metrics.json field by field (issue #17: the figures do not move).

Small synthetic metrics.json files: equal, a difference above and below the tolerance, a field on
one side only, NaN, records matched by their id, the provenance and wall times left out, and the
command's exit status and output.
"""

from __future__ import annotations

import copy
import json
import math

import pytest

from solero import FileFormatError, InputError
from solero.cli import main
from solero.compare import DEFAULT_IGNORE, compare, compare_reports, load_metrics

BASE = {
    "provenance": {"git_commit": "abc", "date_utc": "2026-12-17T07:00:00+00:00", "machine": "x86_64"},
    "claims": [
        {"id": "S3.drift", "measured": "1.2 %", "holds": True},
        {"id": "S4.online", "measured": "median 2205 µs", "holds": False, "verdict": "does not hold"},
    ],
    "experiments": {
        "odometry_full_3d": {
            "status": "ok",
            "seconds": 2.4,
            "metrics": {"rms_m": 0.0123456789, "runs": [{"seed": 0, "z": 1.0}, {"seed": 1, "z": float("nan")}]},
        },
        "traction_timing": {"seconds": 3.7, "metrics": {"median_us": 2204.6, "p95_us": 13478.2, "cycles": 314}},
        "traction_slip": {"metrics": {"cells": [{"median_solve_us": 5576.8, "mean_slip": 0.01}]}},
    },
}


def write(tmp_path, name: str, doc: dict):
    p = tmp_path / name
    p.write_text(json.dumps(doc, allow_nan=True), encoding="utf-8")
    return p


def changed(**edits):
    doc = copy.deepcopy(BASE)
    for path, value in edits.items():
        *head, last = path.split("/")
        node = doc
        for k in head:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if value is KeyError:
            del node[last]
        elif isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return doc


def test_equal_reports_have_no_difference_even_with_nan():
    assert compare(BASE, copy.deepcopy(BASE)) == []


def test_provenance_and_wall_times_are_left_out_by_default():
    other = changed(**{
        "provenance/git_commit": "def",
        "experiments/odometry_full_3d/seconds": 99.0,
        "experiments/traction_timing/metrics/median_us": 1.0,
        "experiments/traction_slip/metrics/cells/0/median_solve_us": 1.0,
        "claims/1/measured": "median 5 µs",
        "claims/1/holds": True,
    })  # fmt: skip
    assert compare(BASE, other) == []
    paths = {d.path for d in compare(BASE, other, ignore=())}
    assert paths == {
        "provenance.git_commit",
        "experiments.odometry_full_3d.seconds",
        "experiments.traction_timing.metrics.median_us",
        "experiments.traction_slip.metrics.cells[0].median_solve_us",
        "claims[S4.online].measured",
        "claims[S4.online].holds",
    }
    assert "provenance" in DEFAULT_IGNORE
    slip = changed(**{"experiments/traction_slip/metrics/cells/0/mean_slip": 0.02})
    assert [d.path for d in compare(BASE, slip)] == ["experiments.traction_slip.metrics.cells[0].mean_slip"]


def test_a_difference_above_the_tolerance_is_reported_and_one_below_is_not():
    below = changed(**{"experiments/odometry_full_3d/metrics/rms_m": 0.0123456789 * (1 + 1e-11)})
    above = changed(**{"experiments/odometry_full_3d/metrics/rms_m": 0.0123456789 * (1 + 1e-7)})
    assert compare(BASE, below, rtol=1e-9, atol=0) == []
    (d,) = compare(BASE, above, rtol=1e-9, atol=0)
    assert d.path == "experiments.odometry_full_3d.metrics.rms_m" and d.why == "value"
    assert "relative 1e-07" in str(d)
    assert compare(BASE, above, rtol=1e-6, atol=0) == []
    # the absolute tolerance carries values near zero
    tiny = changed(**{"experiments/odometry_full_3d/metrics/runs/0/z": 1.0 + 5e-10})
    assert compare(BASE, tiny, rtol=0, atol=1e-9) == []
    assert len(compare(BASE, tiny, rtol=0, atol=1e-10)) == 1


def test_a_field_on_one_side_only_is_a_difference():
    gone = changed(**{"experiments/traction_timing/metrics/cycles": KeyError})
    (d,) = compare(BASE, gone)
    assert (d.path, d.why, d.a) == ("experiments.traction_timing.metrics.cycles", "only in A", 314)
    (d,) = compare(gone, BASE)
    assert d.why == "only in B" and "only in B" in str(d)
    extra = copy.deepcopy(BASE)
    extra["experiments"]["new_one"] = {"status": "ok"}
    assert [d.path for d in compare(BASE, extra)] == ["experiments.new_one"]
    shorter = copy.deepcopy(BASE)
    shorter["experiments"]["odometry_full_3d"]["metrics"]["runs"].pop()
    assert [d.path for d in compare(BASE, shorter)] == ["experiments.odometry_full_3d.metrics.runs[1]"]


def test_nan_agrees_with_nan_only_and_infinities_with_themselves():
    nan_path = "experiments/odometry_full_3d/metrics/runs/1/z"
    assert len(compare(BASE, changed(**{nan_path: 0.0}))) == 1
    assert len(compare(changed(**{nan_path: 0.0}), BASE)) == 1
    assert compare(changed(**{nan_path: math.inf}), changed(**{nan_path: math.inf})) == []
    assert len(compare(changed(**{nan_path: math.inf}), changed(**{nan_path: -math.inf}))) == 1
    assert len(compare(changed(**{nan_path: math.inf}), changed(**{nan_path: 1e308}), rtol=1.0)) == 1


def test_records_are_matched_by_id_not_position():
    swapped = copy.deepcopy(BASE)
    swapped["claims"].reverse()
    assert compare(BASE, swapped) == []
    moved = changed(**{"claims/0/holds": False})
    assert [d.path for d in compare(BASE, moved)] == ["claims[S3.drift].holds"]


def test_types_strings_and_booleans_must_match_exactly():
    assert [d.why for d in compare({"a": 1}, {"a": "1"})] == ["type"]
    assert [d.why for d in compare({"a": True}, {"a": 1})] == ["type"]  # a boolean is not a number
    assert [d.why for d in compare({"a": None}, {"a": 0.0})] == ["type"]
    assert compare({"a": 1}, {"a": 1.0}) == []
    assert len(compare({"a": "ok"}, {"a": "ok "})) == 1


def test_bad_tolerances_and_patterns_are_refused():
    with pytest.raises(InputError, match="rtol"):
        compare(BASE, BASE, rtol=-1.0)
    with pytest.raises(InputError, match="atol"):
        compare(BASE, BASE, atol=math.nan)
    with pytest.raises(InputError, match="ignore"):
        compare(BASE, BASE, ignore=[""])


def test_files_folders_and_bad_files(tmp_path):
    a = write(tmp_path, "a.json", BASE)
    (tmp_path / "report").mkdir()
    write(tmp_path / "report", "metrics.json", BASE)
    r = compare_reports(a, tmp_path / "report")
    assert r.equal and r.compared > 10 and "provenance" in r.ignored
    (tmp_path / "bad.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(FileFormatError, match="invalid JSON"):
        load_metrics(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(FileFormatError, match="JSON object"):
        load_metrics(tmp_path / "list.json")
    with pytest.raises(FileNotFoundError):
        load_metrics(tmp_path / "absent.json")


def test_the_command_prints_every_difference_and_exits_non_zero(tmp_path, capsys):
    a = write(tmp_path, "a.json", BASE)
    same = write(tmp_path, "same.json", changed(**{"provenance/git_commit": "def"}))
    assert main(["compare", str(a), str(same), "--tol", "1e-9"]) == 0
    assert "0 field(s) differ" in capsys.readouterr().out
    b = write(
        tmp_path,
        "b.json",
        changed(**{"experiments/odometry_full_3d/metrics/rms_m": 0.02, "claims/0/holds": False}),
    )
    assert main(["compare", str(a), str(b), "--tol", "1e-9"]) == 1
    out = capsys.readouterr().out
    assert "experiments.odometry_full_3d.metrics.rms_m: A 0.0123456789, B 0.02" in out
    assert "claims[S3.drift].holds: A true, B false" in out
    assert "2 field(s) differ" in out
    assert main(["compare", str(a), str(b), "--ignore", "claims*", "experiments.*.rms_m"]) == 0
    assert main(["compare", str(a), str(same), "--no-default-ignore"]) == 1
    assert "provenance.git_commit" in capsys.readouterr().out
    assert main(["compare", str(a), str(tmp_path / "absent.json")]) == 2
    assert "no such file" in capsys.readouterr().err
