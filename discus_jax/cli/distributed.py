"""The multi-host flags (``--coordinator``, ``--num-processes``, ``--process-id``) and ``jax.distributed``'s start."""

from __future__ import annotations

import argparse

from ..variables import InputError
from .flags import whole

__all__ = ["add_distributed_flags", "start_distributed"]


def add_distributed_flags(p: argparse.ArgumentParser):
    g = p.add_argument_group("multi-host (jax.distributed); run the same command in every process")
    g.add_argument(
        "--coordinator",
        default=None,
        metavar="HOST:PORT",
        help="address of process 0's coordinator; with --num-processes and --process-id",
    )
    g.add_argument("--num-processes", type=whole, default=None, metavar="N")
    g.add_argument("--process-id", type=whole, default=None, metavar="I", help="0 .. N-1; process 0 writes the outputs")


def start_distributed(args) -> None:
    """``jax.distributed.initialize`` from the multi-host flags (before the backend starts)."""
    multi = (args.coordinator, args.num_processes, args.process_id)
    if all(v is None for v in multi):
        return
    if any(v is None for v in multi):
        raise InputError("--coordinator, --num-processes and --process-id go together")
    if args.num_processes < 1:
        raise InputError(f"--num-processes = {args.num_processes}: valid range is [1, inf)")
    if not (0 <= args.process_id < args.num_processes):
        raise InputError(f"--process-id = {args.process_id}: valid range is [0, {args.num_processes - 1}]")
    from ..sharding import init_distributed

    init_distributed(coordinator_address=args.coordinator, num_processes=args.num_processes, process_id=args.process_id)
