"""``solero reproduce``: run the registered experiments and write the report a person opens.

Writes, into the output folder: ``index.html`` and ``report.md`` (the same content), ``metrics.json``
(every number), and ``figures/*.png``. All files are written atomically.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import platform
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from . import __version__
from ._io import atomic_write
from ._provenance import build_provenance, describe
from ._validate import output_dir
from .errors import InputError
from .experiments import PAPER_CLAIMS, ClaimResult, Context, ExperimentResult, registry

__all__ = ["reproduce"]


def _provenance(quick: bool, seed: int, only: Sequence[str] | None) -> dict:
    source = build_provenance()
    return {
        "solero_version": __version__,
        # The commit this solero was built from (solero._provenance): its checkout, or the record
        # its build wrote; None only when neither exists.
        "git_commit": source["commit"],
        "git_dirty": source["dirty"],
        "git_commit_from": source["from"],
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "quick": quick,
        "seed": seed,
        "only": list(only) if only else None,
        "command": "solero reproduce" + (" --quick" if quick else "") + (f" --seed {seed}" if seed else ""),
    }


def _source(p: dict) -> dict:
    """The provenance's commit fields as :func:`solero._provenance.describe` takes them."""
    return {"commit": p.get("git_commit"), "dirty": p.get("git_dirty")}


def _verdict(holds: bool | None) -> str:
    return {True: "holds", False: "does not hold", None: "not judged"}[holds]


def reproduce(
    out_dir: str | Path = "solero-report",
    *,
    quick: bool = False,
    only: Sequence[str] | None = None,
    seed: int = 0,
    progress: bool = True,
) -> dict:
    """Run the registered experiments (all, or those named in ``only``) and write the report.

    Args:
        out_dir: folder for the report (created if needed).
        quick: reduced lengths for a fast end-to-end check.
        only: experiment names to run (``solero reproduce --only NAME``).
        seed: base seed of every experiment.
        progress: show a progress bar.

    Returns:
        The content of ``metrics.json``.

    Raises:
        InputError: an unknown experiment name in ``only``, or an ``out_dir`` that is an existing
            file (or under one) or cannot be created.
    """
    experiments = registry()
    if only:
        unknown = [n for n in only if n not in experiments]
        if unknown:
            raise InputError(f"only: unknown experiment(s) {unknown}; registered: {sorted(experiments) or 'none yet'}")
        experiments = {n: experiments[n] for n in only}
    out = output_dir(out_dir, "out_dir")
    results: dict[str, dict] = {}
    verdicts: dict[str, ClaimResult] = {}
    bar = tqdm(experiments.values(), desc="solero reproduce", unit="exp", disable=not progress or not experiments)
    for exp in bar:
        bar.set_postfix_str(exp.name)
        start = time.perf_counter()
        try:
            res: ExperimentResult = exp.run(Context(out, quick, seed))
            status, error = "ok", None
        except Exception as exc:  # one failing experiment must not lose the others' results
            res = ExperimentResult(metrics={})
            status, error = "failed", "".join(traceback.format_exception_only(type(exc), exc)).strip()
        elapsed = time.perf_counter() - start
        results[exp.name] = {
            "section": exp.section,
            "title": exp.title,
            "status": status,
            "error": error,
            "seconds": round(elapsed, 3),
            "parameters": exp.parameters,
            "metrics": res.metrics,
            "figures": res.figures,
            "notes": res.notes,
            "claims": [c.__dict__ for c in res.claims],
        }
        for c in res.claims:
            verdicts[c.claim] = c
    claims = []
    for claim in PAPER_CLAIMS:
        v = verdicts.get(claim.id)
        registered = claim.experiment in registry()
        if v is not None:
            measured, holds, detail = v.measured, v.holds, v.detail
        elif registered and claim.experiment not in results:
            measured, holds, detail = "not run (excluded by --only)", None, ""
        elif registered:
            measured, holds, detail = "experiment failed or did not report this claim", None, ""
        else:
            measured, holds, detail = f"not measured yet: no experiment {claim.experiment!r} registered", None, ""
        claims.append(
            {
                "id": claim.id,
                "section": claim.section,
                "paper": claim.statement,
                "experiment": claim.experiment,
                "measured": measured,
                "holds": holds,
                "verdict": _verdict(holds),
                "detail": detail,
            }
        )
    metrics = {"provenance": _provenance(quick, seed, only), "claims": claims, "experiments": results}
    with atomic_write(out / "metrics.json") as fh:
        json.dump(metrics, fh, indent=2, allow_nan=False, default=float)
    md = _markdown(metrics)
    with atomic_write(out / "report.md") as fh:
        fh.write(md)
    with atomic_write(out / "index.html") as fh:
        fh.write(_html(metrics))
    return metrics


def _summary_counts(claims: list[dict]) -> str:
    n = len(claims)
    held = sum(c["holds"] is True for c in claims)
    failed = sum(c["holds"] is False for c in claims)
    open_ = n - held - failed
    return f"{n} claims: {held} hold, {failed} do not hold, {open_} not judged or not measured yet"


def _markdown(m: dict) -> str:
    p = m["provenance"]
    lines = [
        "# solero reproduction report",
        "",
        'Reproduction of P. Lamon and R. Siegwart, "3D Position Tracking in Challenging Terrain" (EPFL).',
        "",
        f"solero {p['solero_version']} (commit {describe(_source(p))}), Python {p['python']}, "
        f"{p['platform']}, {p['date_utc']}. Run: `{p['command']}`.",
        "",
        "## The paper's claims",
        "",
        _summary_counts(m["claims"]) + ".",
        "",
        "| claim | paper | solero measured | verdict |",
        "|---|---|---|---|",
    ]
    for c in m["claims"]:
        cell = c["measured"].replace("|", "\\|")
        lines.append(f"| {c['id']} ({c['section']}) | {c['paper']} | {cell} | {c['verdict']} |")
    lines += ["", "## Experiments", ""]
    if not m["experiments"]:
        lines += ["No experiments are registered yet in this version of solero.", ""]
    for name, e in m["experiments"].items():
        lines += [f"### {name}: {e['title']} ({e['section']})", ""]
        lines += [f"Status: {e['status']} in {e['seconds']:.1f} s. Parameters: `{json.dumps(e['parameters'])}`.", ""]
        lines += [f"Rerun alone: `solero reproduce --only {name}" + (" --quick" if p["quick"] else "") + "`.", ""]
        if e["error"]:
            lines += ["```", e["error"], "```", ""]
        if e["notes"]:
            lines += [e["notes"], ""]
        lines += [f"![{fig}]({fig})" for fig in e["figures"]]
        lines.append("")
    return "\n".join(lines) + "\n"


def _html(m: dict) -> str:
    p = m["provenance"]
    esc = html.escape
    rows = "\n".join(
        f"<tr class='{ {True: 'ok', False: 'bad', None: 'open'}[c['holds']] }'><td>{esc(c['id'])}<br><small>{esc(c['section'])}</small></td>"
        f"<td>{esc(c['paper'])}</td><td>{esc(c['measured'])}<br><small>{esc(c['detail'])}</small></td><td>{esc(c['verdict'])}</td></tr>"
        for c in m["claims"]
    )
    parts = []
    for name, e in m["experiments"].items():
        figs = "".join(f"<figure><img src='{esc(f)}' alt='{esc(f)}'></figure>" for f in e["figures"])
        err = f"<pre>{esc(e['error'])}</pre>" if e["error"] else ""
        parts.append(
            f"<section><h3>{esc(name)}: {esc(e['title'])} <small>({esc(e['section'])})</small></h3>"
            f"<p>Status: {esc(e['status'])} in {e['seconds']:.1f} s. Parameters: <code>{esc(json.dumps(e['parameters']))}</code>. "
            f"Rerun alone: <code>solero reproduce --only {esc(name)}</code>.</p>{err}<p>{esc(e['notes'])}</p>{figs}</section>"
        )
    experiments = "".join(parts) or "<p>No experiments are registered yet in this version of solero.</p>"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>solero reproduction report</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 70em; margin: 2em auto; padding: 0 1em; color: #222; }}
table {{ border-collapse: collapse; width: 100%; }} td, th {{ border: 1px solid #ccc; padding: .4em; vertical-align: top; }}
tr.ok td:last-child {{ background: #d8f5d0; }} tr.bad td:last-child {{ background: #f8d0d0; }} tr.open td:last-child {{ background: #eee; }}
img {{ max-width: 100%; }} small {{ color: #666; }}
</style></head><body>
<h1>solero reproduction report</h1>
<p>Reproduction of P. Lamon and R. Siegwart, &ldquo;3D Position Tracking in Challenging Terrain&rdquo; (EPFL).</p>
<p>solero {esc(p["solero_version"])} (commit {esc(describe(_source(p)))}), Python {esc(p["python"])}, {esc(p["platform"])},
{esc(p["date_utc"])}. Run: <code>{esc(p["command"])}</code>. Every number is in <a href="metrics.json">metrics.json</a>.</p>
<h2>The paper's claims</h2><p>{esc(_summary_counts(m["claims"]))}.</p>
<table><tr><th>claim</th><th>paper</th><th>solero measured</th><th>verdict</th></tr>
{rows}
</table>
<h2>Experiments</h2>
{experiments}
</body></html>
"""
