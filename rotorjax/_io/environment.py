"""What every file rotorjax writes records about the software and device that wrote it."""

from __future__ import annotations


def environment_attrs() -> dict[str, str]:
    """Versions and device, stored with every file rotorjax writes (diffrax's version from
    its package metadata: the fused engine runs without importing it)."""
    from importlib.metadata import PackageNotFoundError, version

    import jax

    try:
        diffrax_version = version("diffrax")
    except PackageNotFoundError:  # pragma: no cover - a dependency of rotorjax
        diffrax_version = "unknown"

    from .. import __version__

    return {
        "rotorjax_version": __version__,
        "jax_version": jax.__version__,
        "diffrax_version": diffrax_version,
        "device": str(jax.devices()[0].device_kind),
        "num_devices": str(jax.device_count()),
    }
