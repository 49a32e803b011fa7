"""``discus-jax explore``: a page in the browser to move the 14 variables and watch the throw.

Serves :mod:`discus_jax.explore` on 127.0.0.1 (``--host`` to listen elsewhere, with a
warning), compiles every computation the page needs before it says ``ready``, prints
the URL and opens the browser (``--no-browser`` not). ``--run DIR`` shows the front of
a ``discus-jax optimize --out DIR`` run. Ctrl-C stops it.
"""

from __future__ import annotations

import sys
import threading
import time

from ..variables import InputError
from . import flags as F

__all__ = ["register", "run"]


def register(sub):
    p = sub.add_parser(
        "explore",
        help="a page in the browser: sliders for the 14 variables, the throw in 3-D, F2, sensitivity, a run's front",
        description="Serve a local page to explore throws: inputs for the 14 variables (Table 1 units) and the "
        "conditions; the distance and the 3-D, top and side views of the flight as you move them; F2, the expected "
        "legal distance and the foul fraction on fresh perturbed throws; the sensitivity table; with --run, the "
        "front of an optimize run (click a member to see its throw; refine it).",
    )
    p.add_argument(
        "--run", type=F.path, default=None, metavar="DIR", help="a run folder of discus-jax optimize --out DIR"
    )
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free port)")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1, this machine only; anything else lets others on the network "
        "run computations here)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("--verbose", action="store_true", help="log every request to stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    if not (0 <= int(args.port) <= 65535):
        raise InputError(f"--port = {args.port}: valid range is [0, 65535]")
    if not args.host.strip():
        raise InputError("--host = '': an empty address would listen on every interface; give one (default 127.0.0.1)")
    from ..explore.runfolder import load_run

    folder = load_run(args.run) if args.run is not None else None  # errors before anything starts
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"discus-jax explore: warning: --host {args.host}: the page and its API are open to anyone who can reach "
            "this address; there is no login",
            file=sys.stderr,
        )
    t0 = time.perf_counter()
    from ..explore.engine import Engine
    from ..explore.server import make_server

    try:
        server = make_server(Engine(folder.conditions if folder else None), folder, host=args.host, port=args.port)
    except OSError as e:
        raise InputError(
            f"--port = {args.port}: cannot listen on {args.host}:{args.port} ({e.strerror or e}; --port 0 takes a free one)"
        ) from None
    try:
        if folder is not None:
            print(f"run {folder.path}: {len(folder.designs)} front members", flush=True)
            for note in folder.notes:
                print(f"note: {note}", flush=True)
        print("compiling (once per start) ...", flush=True)
        x0 = folder.designs[folder.sweet_index] if folder is not None and folder.sweet_index is not None else None
        server.engine.warm(x0, log=lambda s: print("  " + s, flush=True))
        print(f"ready in {time.perf_counter() - t0:.1f} s: {server.url}  (Ctrl-C stops)", flush=True)
        if not args.no_browser:
            import webbrowser

            threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
        server.quiet = not args.verbose
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        print("stopped", flush=True)
    finally:
        server.server_close()
    return 0
