"""The verdicts a check gives, and the reasons it gives for a disagreement."""

from __future__ import annotations

AGREES, PARTLY, DISAGREES, ERROR = "agrees", "partly", "disagrees", "stage failed"
#: The verdict of a claim this run's sizes cannot decide.
NOT_CHECKED = "not checked"
#: The verdict of a Fig. 6 claim whose stated motion exists at its r (random initial states
#: reach it) but not from this run's S2/S3: the paper's S2, S3 are lost from the text, so
#: which attractor they reached is not determined by what the paper gives.
UNDETERMINED = "not determined by the paper's lost initial states"
#: Every verdict, in the order the summary lists them.
VERDICTS = (AGREES, PARTLY, UNDETERMINED, DISAGREES, NOT_CHECKED, ERROR)


def reasons(ctx, *, lost_ics: bool = False, close: bool = False, no_ics: int = 0) -> str:
    """The likely reasons for a disagreement, from what the check involved (``no_ics``: the
    number of initial states tried where the text gives none)."""
    reasons = []
    if no_ics:
        reasons.append(
            f"initial state not given in the text ({no_ics} tried; the chaotic "
            "attractor may need others)"
        )
    if lost_ics:
        reasons.append("initial conditions lost from the text (S2, S3 here were found by a search)")
    if close:
        reasons.append("tolerance: the measured value is near the deciding threshold")
    if ctx["mode"] != "full":
        reasons.append(f"reduced size (--{ctx['mode']}): shorter horizons, coarser grid")
    if not reasons:
        reasons.append(
            "a real disagreement (the paper classified motions by eye from the orbits, sect. 4)"
        )
    return "; ".join(reasons)


def verdict_of(ok: bool, ctx, partial: bool = False, **why) -> tuple[str, str]:
    """``(verdict, why)``: agrees if ``ok``, else partly or disagrees with the reasons."""
    if ok:
        return AGREES, ""
    return (PARTLY if partial else DISAGREES), reasons(ctx, **why)


def fmt_counts(counts: dict) -> str:
    """Label counts, the most frequent first: ``"synchronous: 3, chaotic: 1"``."""
    return ", ".join(f"{k}: {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def is_periodic(label: str) -> bool:
    """Whether a motion label is periodic (synchronous, period-n, or after a transient)."""
    return label == "synchronous" or label.startswith("period-") or "transient" in label


def fraction(counts, *labels):
    """The share of the rotors whose label is one of ``labels`` (NaN for none)."""
    n = sum(counts.values())
    return sum(v for k, v in counts.items() if k in labels) / n if n else float("nan")
