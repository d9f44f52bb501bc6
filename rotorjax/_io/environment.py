"""What every file rotorjax writes records about the software and device that wrote it."""

from __future__ import annotations


def environment_attrs() -> dict[str, str]:
    """Versions and device, stored with every file rotorjax writes."""
    import diffrax
    import jax

    from .. import __version__

    return {
        "rotorjax_version": __version__,
        "jax_version": jax.__version__,
        "diffrax_version": diffrax.__version__,
        "device": str(jax.devices()[0].device_kind),
        "num_devices": str(jax.device_count()),
    }
