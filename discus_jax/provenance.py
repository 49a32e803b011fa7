"""Provenance of output files: the versions and the machine that produced them."""

from __future__ import annotations

import importlib.metadata as md
import os
import platform

__all__ = ["PACKAGES", "device_info", "versions"]

#: The packages whose versions every output file records.
PACKAGES = ("discus-jax", "jax", "jaxlib", "evosax", "diffrax", "optax", "numpy")


def versions() -> dict:
    """Python's and :data:`PACKAGES`' versions (None for one not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = md.version(p)
        except md.PackageNotFoundError:
            out[p] = None
    return out


def device_info() -> dict:
    """JAX's devices and the host: platform, kind, count, processes, host name, machine, cores."""
    import jax

    devs = jax.devices()
    return {
        "platform": devs[0].platform,
        "device_kind": devs[0].device_kind,
        "count": len(devs),
        "processes": jax.process_count(),
        "host": platform.node(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
