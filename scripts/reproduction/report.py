"""The report: every claim's check run on the stages' results, ``REPRODUCTION.md`` (the table
and its summary) and ``claims.json``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import jax
import numpy as np

import rotorjax as rj

from .claims import CLAIMS
from .verdicts import ERROR, VERDICTS

#: The table's columns, after the claim's id.
COLUMNS = ("where", "claim", "produced", "files", "verdict", "why")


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


def claims_of(stages) -> list[str]:
    """The ids of the claims decided by ``stages`` alone (those a run of only these stages
    re-evaluates; a claim that needs no stage is not among them)."""
    return [c.id for c in CLAIMS if c.stages and set(c.stages) <= set(stages)]


def verdict_counts(rows: list[dict]) -> dict[str, int]:
    """How many rows have each verdict, in the order of :data:`~.verdicts.VERDICTS` (any
    other after them, in the order it first occurs)."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    order = [v for v in VERDICTS if v in counts] + [v for v in counts if v not in VERDICTS]
    return {v: counts[v] for v in order}


def summary_line(rows: list[dict]) -> str:
    """The table's summary: ``"Summary: 43 agrees, 4 partly, ... of 50 claims."``."""
    counts = verdict_counts(rows)
    return (
        "Summary: "
        + ", ".join(f"{v} {k}" for k, v in counts.items())
        + (f" of {len(rows)} claims.")
    )


def esc(s) -> str:
    """A table cell's text: ``|`` escaped, on one line."""
    return str(s).replace("|", "\\|").replace("\n", " ")


def format_row(r: dict) -> str:
    """One claim's row of the table."""
    files = ", ".join(f"`{f}`" for f in r["files"])
    return (
        f"| {r['id']} | {esc(r['where'])} | {esc(r['claim'])} | {esc(r['produced'])} | "
        f"{files} | {r['verdict']} | {esc(r['why'])} |"
    )


def parse_table(text: str) -> dict[str, dict]:
    """The claims' rows of a ``REPRODUCTION.md``, by id: each cell of :data:`COLUMNS` as the
    table shows it, unescaped (``files`` as written, with its backquotes)."""
    rows = {}
    for line in text.splitlines():
        if not line.startswith("| ") or line.startswith("| # ") or line.startswith("| stage "):
            continue
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 1 + len(COLUMNS):
            rows[cells[0]] = dict(zip(COLUMNS, cells[1:], strict=True))
    return rows


def stage_row(name: str, seconds: float, errors: dict) -> str:
    """One stage's row of the table of stages."""
    return f"| {name} | {seconds:.1f} | {esc(errors.get(name, 'ok'))} |"


def write_report(
    out: Path, rows: list[dict], timings: dict, errors: dict, mode: str, only: bool = False
) -> None:
    """``REPRODUCTION.md`` (the table and its summary) and ``claims.json`` (``only``: the run
    had only the stages of ``timings``)."""
    lines = [
        "# Reproduction of the seed paper's theoretical results",
        "",
        f"Made by `python scripts/reproduce_paper.py --out {out.name}"
        + ("" if mode == "full" else f" --{mode}")
        + (f" --only {','.join(timings)}" if only else "")
        + f"` with rotorjax {rj.__version__}, jax {jax.__version__}, on "
        f"{jax.devices()[0].platform} ({len(jax.devices())} devices). Mode: **{mode}**"
        + ("" if mode == "full" else " (reduced sizes: disagreements are expected)")
        + ".",
        "",
        summary_line(rows),
        "",
        "| # | where | the paper says | rotorjax produced | figure / file | verdict | why |",
        "|---|---|---|---|---|---|---|",
    ]

    lines += [format_row(r) for r in rows]
    lines += ["", "## Stages", "", "| stage | seconds | result |", "|---|---|---|"]
    lines += [stage_row(name, sec, errors) for name, sec in timings.items()]
    (out / "REPRODUCTION.md").write_text("\n".join(lines) + "\n")
    (out / "claims.json").write_text(
        json.dumps(dict(mode=mode, rows=rows, timings=timings, errors=errors), indent=2) + "\n"
    )


def update_report(path: Path, rows: list[dict], timings: dict, errors: dict, mode: str) -> None:
    """Rewrite, in the ``REPRODUCTION.md`` at ``path``, the rows of ``rows`` (by claim id) and
    the stages of ``timings``, and its summary from all its rows: a partial regeneration.

    **Raises:**

    - ``ValueError``: ``path`` was made in another mode than ``mode``, or lacks a row of
      ``rows`` or a stage of ``timings`` (regenerate it whole).
    """
    text = Path(path).read_text()
    if f"Mode: **{mode}**" not in text:
        raise ValueError(f"{path}: not made in the {mode} mode; update it with a {mode} run")
    new = {r["id"]: format_row(r) for r in rows}
    new.update({f"stage:{n}": stage_row(n, s, errors) for n, s in timings.items()})
    lines, seen = [], set()
    for line in text.splitlines():
        cell = line.split("|")[1].strip() if line.startswith("| ") else None
        key = cell if cell in new else f"stage:{cell}" if f"stage:{cell}" in new else None
        if key is not None and key not in seen:
            line = new[key]
            seen.add(key)
        lines.append(line)
    if set(new) - seen:
        missing = ", ".join(sorted(k.removeprefix("stage:") for k in set(new) - seen))
        raise ValueError(f"{path}: no row for {missing}; regenerate the whole table")
    parsed = parse_table("\n".join(lines))
    summary = summary_line([dict(verdict=r["verdict"]) for r in parsed.values()])
    lines = [summary if line.startswith("Summary: ") else line for line in lines]
    Path(path).write_text("\n".join(lines) + "\n")


def jsonable(obj):
    """``obj`` without its NumPy arrays (the section points), for ``results.json``."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items() if not isinstance(v, np.ndarray)}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    return obj
