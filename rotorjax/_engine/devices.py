"""Local devices for the lane batch: a one-axis mesh and the per-device split of a chunk.

The engine's lanes are independent, so a chunk of lanes is split evenly over the local
devices (:func:`rotorjax._engine.map_chunks`): every device's share is dispatched from its
own host thread, so the devices run their adaptive loops concurrently, with no collective
and no cross-device lockstep. On the CPU every share runs on the first device
(:func:`share_targets`): XLA's CPU client runs calls from several host threads at once on
all cores, and one device means one compiled program (a program is compiled for the device
it runs on, so N host devices would compile it N times). (A ``jax.shard_map`` over
XLA host devices, :func:`shard_lanes`, runs its shards one after the other on the CPU: it
is kept for tracing a whole chunk at once, e.g. for XLA's memory analysis.) A whole chunk
to a device gives the bits of one device (the same program); a chunk split over devices
runs narrower shares, bitwise the same for the models :mod:`rotorjax._engine.step` names.

On the CPU the cores become XLA host devices only when the entry point asks for them before
the backend starts, ``jax.config.update("jax_num_cpu_devices", N)`` (the command line and the
scripts do; library code never flips that switch).
"""

from __future__ import annotations

import functools

import jax
import numpy as np
from jax.sharding import Mesh, PartitionSpec

#: Name of the mesh axis the lanes are split over.
LANES = "lanes"


def to_device(x) -> jax.Array:
    """to_device(x) -> jax.Array

    A JAX array holding a copy of the host array ``x`` (same dtype, same bits), as the
    result pytrees give back what was computed on the host. Not ``jnp.asarray``: outside a
    trace that compiles an identity program for every new shape and dtype (about 20 ms
    each, a dozen a chunk); ``jax.device_put`` compiles nothing, and the copy keeps the
    array immutable (on the CPU ``device_put`` may alias a NumPy buffer).
    """
    return jax.device_put(np.array(x, copy=True))


def local_devices(count: int | None = None) -> list:
    """local_devices(count=None)

    The first ``count`` local devices of the default backend (``None``: all of them).
    Raises ``ValueError`` when ``count`` is not a positive integer or more than there are.
    """
    devices = jax.local_devices()
    if count is None:
        return list(devices)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"devices must be a positive integer or None, got {count!r}")
    if count > len(devices):
        raise ValueError(
            f"devices={count} but only {len(devices)} local device(s) exist; on the CPU set "
            "jax.config.update('jax_num_cpu_devices', N) before JAX starts"
        )
    return list(devices[:count])


@functools.cache
def _mesh(ids: tuple[int, ...]) -> Mesh:
    by_id = {d.id: d for d in jax.local_devices()}
    return Mesh([by_id[i] for i in ids], (LANES,))


def lane_mesh(count: int | None = None, lanes: int | None = None) -> Mesh | None:
    """lane_mesh(count=None, lanes=None)

    A one-axis :class:`jax.sharding.Mesh` (axis ``"lanes"``) over ``local_devices(count)``,
    or ``None`` when that is a single device or the batch has a single lane (no sharding
    needed). Meshes are cached, so the same settings give the same (hashable) mesh and the
    engine compiles once.
    """
    devices = local_devices(count)
    if len(devices) == 1 or lanes == 1:
        return None
    return _mesh(tuple(d.id for d in devices))


def mesh_size(mesh: Mesh | None) -> int:
    """Number of devices of ``mesh`` (1 for ``None``)."""
    return 1 if mesh is None else int(mesh.devices.size)


def mesh_devices(mesh: Mesh | None) -> list | None:
    """The devices of ``mesh`` as a list (``None`` for ``None``)."""
    return None if mesh is None else list(mesh.devices.flat)


def share_targets(devices: list) -> list:
    """share_targets(devices)

    Where each of the concurrent shares split over ``devices`` runs: on the CPU the first
    device for all of them (its host threads run at once on every core, and all share one
    compiled program; on N host devices each would compile its own copy), elsewhere (a GPU)
    one device each.
    """
    devices = list(devices)
    if devices and all(getattr(d, "platform", None) == "cpu" for d in devices):
        return [devices[0]] * len(devices)
    return devices


def shard_lanes(fn, mesh: Mesh | None):
    """shard_lanes(fn, mesh)

    ``fn`` applied to the leading (lane) axis of every input and output split evenly over
    ``mesh`` (identity when ``mesh`` is ``None``). Call it inside a jitted function; the lane
    count must be a multiple of the number of devices.
    """
    if mesh is None:
        return fn
    spec = PartitionSpec(LANES)
    return jax.shard_map(fn, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
