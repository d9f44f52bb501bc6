"""What every stage shares: the classifier settings, saving a figure, and
reading one lane or the label counts back."""

from __future__ import annotations

from pathlib import Path

import jax
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402

#: The classifier's thresholds, which the checks decide against.
SETTINGS = rj.ClassifierSettings()
#: The resolution of every figure.
DPI = 100


def save(fig, out: Path, name: str) -> str:
    """Write ``fig`` as ``out / name``, close it, and return ``name``."""
    fig.savefig(out / name, dpi=DPI)
    plt.close(fig)
    return name


def count_labels(ds) -> dict[str, int]:
    """How many rotors of an atlas have each motion label."""
    labels, counts = np.unique(np.asarray(ds["motion_label"].values).ravel(), return_counts=True)
    return {str(k): int(c) for k, c in zip(labels, counts, strict=True)}


def lane(tree, i):
    """Rotor ``i`` of a batched result (scalars and unbatched leaves pass through)."""
    return jax.tree.map(lambda a: a[i] if hasattr(a, "ndim") and a.ndim > 0 else a, tree)
