"""The ``discus-jax`` command line: ``simulate``, ``aero``, ``robustness``, ``optimize``, ``sweep``, ``refine``,
``sensitivity``, ``explore``, ``calibrate``.

Values at this edge are in Table 1 units (deg, rev/s, kg m^2, kg, mm) and m, m/s,
kg/m^3. Bad input exits with status 2 and a message naming the flag, the value and
the valid range, before anything is written (:mod:`discus_jax.cli.outputs`).

Each command is a module with ``register(subparsers)`` and ``run(args)``, listed in
:data:`COMMANDS`; the flags they share and their mapping to library objects are in
:mod:`discus_jax.cli.flags`.
"""

from __future__ import annotations

import argparse
import re
import sys

from ..variables import InputError
from . import aero, calibrate, explore, optimize, refine, robustness, sensitivity, simulate, sweep

__all__ = ["COMMANDS", "main", "build_parser", "compilation_cache"]

#: The subcommands, in the order ``--help`` lists them.
COMMANDS = (simulate, aero, robustness, optimize, sweep, refine, sensitivity, explore, calibrate)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="discus-jax",
        description="Discus flight simulation and robust optimization (Seo & Takaoka 2014) in JAX.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    return p


def compilation_cache() -> str | None:
    """Turn on JAX's persistent compilation cache for this process, so that a second run of a command
    does not compile its programs again: in ``$JAX_COMPILATION_CACHE_DIR`` when set, else in
    ``discus_jax/jax`` under the user's cache folder (``$DISCUS_JAX_CACHE``, ``$XDG_CACHE_HOME`` or
    ``~/.cache``, where the native kernel is kept too). ``DISCUS_JAX_COMPILATION_CACHE=0`` turns it off.
    Returns the folder (None: off)."""
    import os

    import jax

    if os.environ.get("DISCUS_JAX_COMPILATION_CACHE", "1").strip().lower() in ("0", "off", "no", "false"):
        return None
    from ..native.build import cache_dir

    folder = os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(cache_dir() / "jax")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return None  # an unwritable cache is no reason to fail a command
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    return folder


#: the last line of a traceback that ended in a KeyboardInterrupt (as XLA quotes a callback's)
_LAST_LINE_INTERRUPT = re.compile(r"(^|\n)KeyboardInterrupt(:[^\n]*)?\s*$")


def interrupted(e: BaseException | None) -> bool:
    """Whether ``e`` is a Ctrl-C: a :class:`KeyboardInterrupt` in its chain, or the runtime error JAX
    raises when the interrupt lands inside a host callback (the native kernel's
    :func:`jax.pure_callback` runs on the main thread, where Python delivers SIGINT; XLA reports the
    callback's ``KeyboardInterrupt`` as a ``JaxRuntimeError`` whose text ends with its traceback)."""
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, KeyboardInterrupt):
            return True
        if type(e).__name__ in ("JaxRuntimeError", "XlaRuntimeError") and _LAST_LINE_INTERRUPT.search(str(e)):
            return True
        e = e.__cause__ or e.__context__
    return False


def main(argv=None) -> int:
    """Run ``discus-jax ARGV``; returns the exit status (argparse exits with 2 on a malformed flag)."""
    argv = [str(a) for a in (sys.argv[1:] if argv is None else argv)]
    args = build_parser().parse_args(argv)
    args.argv = argv
    import jax

    from ..sharding import use_cpu_devices

    use_cpu_devices(query=False)  # one XLA CPU device per core; the backend starts later
    jax.config.update("jax_enable_x64", True)
    compilation_cache()
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"discus-jax {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"discus-jax {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `discus-jax simulate | head -1`: the reader left, nothing is wrong
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    except Exception as e:
        if not interrupted(e):
            raise
        print(f"discus-jax {args.command}: interrupted", file=sys.stderr)
        return 130
