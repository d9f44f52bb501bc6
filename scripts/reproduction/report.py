"""The report: every claim's check run on the stages' results, ``REPRODUCTION.md`` (the table
and its summary) and ``claims.json``."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import numpy as np

import rotorjax as rj

from .claims import CLAIMS
from .verdicts import ERROR


def evaluate(results: dict, errors: dict, mode: str) -> list[dict]:
    """Run every claim's check on the stage results; a claim whose stage failed (or whose
    check raised) gets the verdict ``"stage failed"``."""
    ctx = {"mode": mode}
    rows = []
    for cid, where, text, stages, check, files in CLAIMS:
        failed = [s for s in stages if s in errors or s not in results]
        row = dict(id=cid, where=where, claim=text, files=list(files))
        if failed:
            row.update(
                produced=f"stage {', '.join(failed)} failed: {errors.get(failed[0], 'not run')}",
                verdict=ERROR,
                why="",
            )
        else:
            try:
                produced, verdict, why = check(results, ctx)
                row.update(produced=produced, verdict=verdict, why=why)
            except Exception as err:  # a broken check is reported, not fatal
                row.update(produced=f"check failed: {err!r}", verdict=ERROR, why="")
        rows.append(row)
    return rows


def verdict_counts(rows: list[dict]) -> dict[str, int]:
    """How many rows have each verdict, in the order the verdicts first occur."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    return counts


def write_report(out: Path, rows: list[dict], timings: dict, errors: dict, mode: str) -> None:
    """``REPRODUCTION.md`` (the table and its summary) and ``claims.json``."""
    counts = verdict_counts(rows)
    lines = [
        "# Reproduction of the seed paper's theoretical results",
        "",
        f"Made by `python scripts/reproduce_paper.py --out {out.name}"
        + ("" if mode == "full" else f" --{mode}")
        + f"` with rotorjax {rj.__version__}, jax {jax.__version__}, on "
        f"{jax.devices()[0].platform} ({len(jax.devices())} devices). Mode: **{mode}**"
        + ("" if mode == "full" else " (reduced sizes: disagreements are expected)")
        + ".",
        "",
        "Summary: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + f" of {len(rows)}"
        " claims.",
        "",
        "| # | where | the paper says | rotorjax produced | figure / file | verdict | why |",
        "|---|---|---|---|---|---|---|",
    ]

    def esc(s: str) -> str:
        return str(s).replace("|", "\\|").replace("\n", " ")

    for r in rows:
        files = ", ".join(f"`{f}`" for f in r["files"])
        lines.append(
            f"| {r['id']} | {esc(r['where'])} | {esc(r['claim'])} | {esc(r['produced'])} | "
            f"{files} | {r['verdict']} | {esc(r['why'])} |"
        )
    lines += ["", "## Stages", "", "| stage | seconds | result |", "|---|---|---|"]
    for name, sec in timings.items():
        lines.append(f"| {name} | {sec:.1f} | {esc(errors.get(name, 'ok'))} |")
    (out / "REPRODUCTION.md").write_text("\n".join(lines) + "\n")
    (out / "claims.json").write_text(
        json.dumps(dict(mode=mode, rows=rows, timings=timings, errors=errors), indent=2) + "\n"
    )


def jsonable(obj):
    """``obj`` without its NumPy arrays (the section points), for ``results.json``."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items() if not isinstance(v, np.ndarray)}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    return obj
