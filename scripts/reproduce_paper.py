"""Reproduce the theoretical results of the seed paper, end to end, into one folder.

    python scripts/reproduce_paper.py --out DIR [--quick | --tiny] [--only STAGES [--update MD]]

Regenerates from nothing: the conversion of eqs. (29)-(32) (``conversion.json``,
``conversion.md``); the Fig. 4a-c atlases (``fig4{a,b,c}.h5``) and their maps
(``fig4?_motion.png``, ``fig4?_lyapunov.png``); Figs. 5, 7 and 8 for case (26); the Fig. 6
bifurcation sweep (``fig6.h5``, ``fig6_bifurcation.png``); Figs. 9 and 10 for case (28) with
the dimensional axes of the rig of section 7; the single-rotor runs (``cases.h5``); the checks
of sections 4 and 8 (Ueda's Duffing equations (21)-(22), the exact equations (11), a rig atlas
over T0 and e: ``sec8_rig.h5``, ``sec8_rig_motion.png``); and ``REPRODUCTION.md`` (with
``claims.json``): one row per claim of sections 4, 5 and 8 and of the figure captions, what
rotorjax produced, and whether it agrees, decided from the computed numbers.

Sizes: the default is the paper's (2000 + 2000 cycles, the 7 x 12 grids, 39 values of r; hours
on a laptop CPU); ``--quick`` coarser grids, fewer r values and cycles (minutes); ``--tiny``
a smoke test. Every stage prints its elapsed time; a stage that fails is reported in the
table and the script exits with status 1 at the end.

A partial regeneration: ``--only fig4a,fig4b,fig4c`` runs only those stages and judges only the
claims they decide; ``--update docs/REPRODUCTION.md`` then rewrites just those rows, those
stages' times and the summary of that table in place (the table must be of the same mode).
The paper's sizes:

    python scripts/reproduce_paper.py --out repro --only fig4a,fig4b,fig4c \\
        --update docs/REPRODUCTION.md
    python scripts/reproduce_paper.py --out repro && cp repro/REPRODUCTION.md docs/   # everything
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

from rotorjax._setup import setup_jax

setup_jax()  # float64, every core a device, the CLI's compilation cache (ROTORJAX_CACHE)

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the stages and checks beside it

from reproduction.atlas import stage_atlas  # noqa: E402
from reproduction.bifurcation import stage_fig6  # noqa: E402
from reproduction.cases import stage_cases  # noqa: E402
from reproduction.claims import CLAIMS as CLAIMS  # noqa: E402
from reproduction.conversion import stage_conversion  # noqa: E402
from reproduction.duffing import stage_duffing  # noqa: E402
from reproduction.layout import DATA_FILES as DATA_FILES  # noqa: E402
from reproduction.layout import FIGURES as FIGURES  # noqa: E402
from reproduction.layout import SIZES  # noqa: E402
from reproduction.report import claims_of as claims_of  # noqa: E402
from reproduction.report import esc as esc  # noqa: E402
from reproduction.report import evaluate as evaluate  # noqa: E402
from reproduction.report import jsonable, update_report, verdict_counts, write_report  # noqa: E402
from reproduction.report import parse_table as parse_table  # noqa: E402
from reproduction.report import summary_line as summary_line  # noqa: E402
from reproduction.rig import stage_rig  # noqa: E402
from reproduction.verdicts import AGREES as AGREES  # noqa: E402
from reproduction.verdicts import ERROR as ERROR  # noqa: E402
from reproduction.verdicts import UNDETERMINED as UNDETERMINED  # noqa: E402

#: The stages, in the order they run: ``(name, stage(out, size) -> results)``.
STAGES = (
    ("conversion", stage_conversion),
    ("cases", stage_cases),
    ("duffing", stage_duffing),
    ("fig4a", lambda out, size: stage_atlas("fig4a", out, size)),
    ("fig4b", lambda out, size: stage_atlas("fig4b", out, size)),
    ("fig4c", lambda out, size: stage_atlas("fig4c", out, size)),
    ("rig", stage_rig),
    ("fig6", stage_fig6),
)


def run_stages(out: Path, size: dict, t_all: float, only=None) -> tuple[dict, dict, dict]:
    """Run every stage (those named in ``only``, if given), printing the time since ``t_all``
    and its own: ``(results, errors, timings)`` by stage name. A stage that raises is
    reported (with its traceback) and the next one runs."""
    results, errors, timings = {}, {}, {}
    for name, stage in STAGES:
        if only is not None and name not in only:
            continue
        t0 = time.perf_counter()
        print(f"[{time.perf_counter() - t_all:7.1f} s] {name} ...", flush=True)
        try:
            results[name] = stage(out, size)
        except Exception as err:
            errors[name] = f"{type(err).__name__}: {err}"
            traceback.print_exc()
        timings[name] = time.perf_counter() - t0
        status = "FAILED: " + errors[name] if name in errors else "ok"
        print(f"[{time.perf_counter() - t_all:7.1f} s] {name} {status} ({timings[name]:.1f} s)")
    return results, errors, timings


def parse_args(argv=None) -> argparse.Namespace:
    """The command line: ``--out DIR [--quick | --tiny] [--only STAGES [--update MD]]``
    (``only``: the stage names as a tuple, or None)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="reduced sizes (a few minutes)")
    group.add_argument("--tiny", action="store_true", help="a smoke test (tiny sizes)")
    names = [n for n, _ in STAGES]
    parser.add_argument("--only", help=f"comma-separated stages to run, of {','.join(names)}")
    parser.add_argument(
        "--update", type=Path, help="with --only: rewrite those claims' rows in this table"
    )
    args = parser.parse_args(argv)
    if args.only is not None:
        args.only = tuple(n.strip() for n in args.only.split(",") if n.strip())
        bad = [n for n in args.only if n not in names] or ([] if args.only else ["(none)"])
        if bad:
            parser.error(f"--only: unknown stage {', '.join(bad)} (stages: {', '.join(names)})")
    if args.update is not None and args.only is None:
        parser.error("--update needs --only (a full run writes the whole table into --out)")
    if args.update is not None and not args.update.is_file():
        parser.error(f"--update: no table at {args.update}")
    return args


def main(argv=None) -> int:
    """Parse the command line (:func:`parse_args`), run the stages, write the report (and
    update a table with ``--update``); 1 if any stage failed."""
    args = parse_args(argv)
    mode = "quick" if args.quick else "tiny" if args.tiny else "full"
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    print(f"reproducing the seed paper into {out} ({mode} sizes)", flush=True)
    results, errors, timings = run_stages(out, SIZES[mode], t_all, args.only)
    rows = evaluate(results, errors, mode)
    if args.only is not None:
        ids = set(claims_of(args.only))
        rows = [r for r in rows if r["id"] in ids]
    write_report(out, rows, timings, errors, mode, only=args.only is not None)
    if args.update is not None:
        update_report(args.update, rows, timings, errors, mode)
        print(f"updated {len(rows)} rows and {len(timings)} stages of {args.update}")
    (out / "results.json").write_text(json.dumps(jsonable(results), indent=1, default=str))
    verdicts = verdict_counts(rows)
    print(f"[{time.perf_counter() - t_all:7.1f} s] wrote {out / 'REPRODUCTION.md'}: {verdicts}")
    if errors:
        print(f"failed stages: {', '.join(errors)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
