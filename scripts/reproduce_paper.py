"""Reproduce the theoretical results of the seed paper, end to end, into one folder.

    python scripts/reproduce_paper.py --out DIR [--quick | --tiny]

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
from reproduction.report import evaluate as evaluate  # noqa: E402
from reproduction.report import jsonable, verdict_counts, write_report  # noqa: E402
from reproduction.rig import stage_rig  # noqa: E402
from reproduction.verdicts import AGREES as AGREES  # noqa: E402
from reproduction.verdicts import ERROR as ERROR  # noqa: E402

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


def run_stages(out: Path, size: dict, t_all: float) -> tuple[dict, dict, dict]:
    """Run every stage, printing the time since ``t_all`` and its own: ``(results, errors,
    timings)`` by stage name. A stage that raises is reported (with its traceback) and the
    next one runs."""
    results, errors, timings = {}, {}, {}
    for name, stage in STAGES:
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


def main(argv=None) -> int:
    """Parse ``--out DIR [--quick | --tiny]``, run the stages, write the report; 1 if any
    stage failed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="reduced sizes (a few minutes)")
    group.add_argument("--tiny", action="store_true", help="a smoke test (tiny sizes)")
    args = parser.parse_args(argv)
    mode = "quick" if args.quick else "tiny" if args.tiny else "full"
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    print(f"reproducing the seed paper into {out} ({mode} sizes)", flush=True)
    results, errors, timings = run_stages(out, SIZES[mode], t_all)
    rows = evaluate(results, errors, mode)
    write_report(out, rows, timings, errors, mode)
    (out / "results.json").write_text(json.dumps(jsonable(results), indent=1, default=str))
    verdicts = verdict_counts(rows)
    print(f"[{time.perf_counter() - t_all:7.1f} s] wrote {out / 'REPRODUCTION.md'}: {verdicts}")
    if errors:
        print(f"failed stages: {', '.join(errors)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
