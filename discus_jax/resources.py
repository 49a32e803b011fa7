"""What a run needs of the machine, estimated before anything is allocated.

A command whose sizes the machine cannot hold is refused with the estimate, the memory the
machine has available and the flag to change (:func:`check_memory`), instead of ending in an
allocation failure, an abort or a swapping machine. The estimates are measured per throw
(``/usr/bin/time -v`` on the commands; docs/reliability.md):

* a batch of throws (native kernel or XLA, inputs, per-throw curves and outputs): about
  :data:`THROW_BYTES` bytes per throw at float64, half at float32;
* a reverse-mode gradient through the scan loop (refine): about :data:`STEP_BYTES` bytes per
  throw and step, kept for the backward pass.
"""

from __future__ import annotations

import os

from .variables import InputError

__all__ = ["STEP_BYTES", "THROW_BYTES", "available_bytes", "check_memory", "throw_bytes"]

#: Memory per throw of a batch call at float64 [bytes] (measured: 2.95 kB native, 0.4 kB XLA, on
#: ``discus-jax robustness --mc-samples 200000``; the larger one, rounded up).
THROW_BYTES = 3_200
#: Memory per throw and step of a reverse-mode gradient through the scan loop at float64 [bytes]
#: (measured: 2.8 MB per SAA throw of ``discus-jax refine`` at 800 steps).
STEP_BYTES = 3_600
#: The share of the available memory a run may plan to use.
HEADROOM = 0.8


def available_bytes() -> int | None:
    """The memory this process can still take [bytes]: Linux's ``MemAvailable``, else the free
    physical pages; None where neither is known."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def throw_bytes(dtype="float64") -> int:
    """:data:`THROW_BYTES` scaled to ``dtype``'s width."""
    import numpy as np

    return THROW_BYTES * np.dtype(dtype).itemsize // 8


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n / 1e3:,.0f} kB"


def check_memory(needed: float, what: str, fix: str, available: int | None = None) -> None:
    """InputError when ``needed`` bytes exceed :data:`HEADROOM` of the available memory: ``what``
    needs it (the sizes, with their flags), ``fix`` says what to change."""
    avail = available_bytes() if available is None else available
    if avail is None or needed <= HEADROOM * avail:
        return
    raise InputError(f"{what} needs about {_size(needed)} of memory; this machine has {_size(avail)} available: {fix}")
