"""The explorer's HTTP server: the page, its static files and a small JSON API (standard library only).

Routes (every answer of ``/api/`` is JSON, errors included: ``{"error": ..., "field": ...}``):

==========================  =====================================================================
``GET /``                   the page (``static/index.html``); ``/static/...`` its files
``GET /api/meta``           the variables, conditions, labels, defaults and the run's front
``POST /api/throw``         one throw: outputs (eqs 17, 19-20) and trajectory
``POST /api/robustness``    F2, mean and expected legal distance, foul fraction on fresh throws
``POST /api/sensitivity``   the sensitivity table of the design
``POST /api/refine``        start refining the design: ``{"job": id}`` (409 while one runs)
``GET /api/refine/ID``      the refinement's progress, then its result (before and after)
==========================  =====================================================================

A malformed request answers 400, a value out of range 422 with the library's message,
an unknown path 404, a wrong method 405, an unexpected failure 500 with a one-line
message (the traceback goes to the server's stderr, never to the page); the server
keeps serving after each. Requests run in threads; the computations of one kind
(sensitivity, refinement) run one at a time.
"""

from __future__ import annotations

import http.server
import itertools
import json
import math
import mimetypes
import socket
import sys
import threading
import time
import traceback
from importlib import resources
from urllib.parse import urlsplit

from . import api
from .engine import Engine
from .labels import CONDITIONS, OUTPUT_LABELS
from .runfolder import RunFolder

__all__ = ["ExploreServer", "make_server"]

_STATIC = resources.files("discus_jax.explore") / "static"
_TYPES = {".js": "text/javascript", ".css": "text/css", ".html": "text/html", ".svg": "image/svg+xml"}


def _clean(obj):
    """JSON-safe: non-finite floats become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


_KEEP_JOBS = 20


class _Refinements:
    """The refine jobs: one runs at a time; each keeps its progress and then its result or error."""

    def __init__(self):
        self._jobs: dict[str, dict] = {}
        self._lock = threading.Lock()
        self._ids = itertools.count(1)

    def start(self, engine: Engine, x, cond, fixed) -> str:
        with self._lock:
            running = [j for j in self._jobs.values() if j["state"] == "running"]
            if running:
                age = time.time() - running[0]["started"]
                raise api.ApiError(409, f"a refinement is running (started {age:.0f} s ago); wait for it to finish")
            job_id = str(next(self._ids))
            job = {"job": job_id, "state": "running", "started": time.time(), "progress": {"phase": "starting"}}
            self._jobs[job_id] = job
            for old in list(self._jobs)[:-_KEEP_JOBS]:  # the results of the last few are kept
                del self._jobs[old]

        def progress(info):
            job["progress"] = info

        def work():
            try:
                job["result"] = engine.refine(x, cond, fixed, progress=progress)
                job["state"] = "done"
            except api.InputError as e:
                job["error"], job["field"], job["state"] = str(e), api.field_of(str(e)), "failed"
            except Exception as e:  # noqa: BLE001  (reported to the page, logged here)
                traceback.print_exc(file=sys.stderr)
                job["error"], job["state"] = f"the refinement failed: {type(e).__name__}: {e}", "failed"

        threading.Thread(target=work, name=f"refine-{job_id}", daemon=True).start()
        return job_id

    def status(self, job_id: str) -> dict:
        job = self._jobs.get(job_id)
        if job is None:
            raise api.ApiError(404, f"no refinement {job_id!r}")
        out = {k: v for k, v in job.items() if k != "started"}
        out["elapsed_s"] = time.time() - job["started"]
        return out


class ExploreServer(http.server.ThreadingHTTPServer):
    """The HTTP server, holding the engine, the run folder and the refine jobs."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address, engine: Engine, run: RunFolder | None = None, *, quiet: bool = True):
        if ":" in str(address[0]):
            self.address_family = socket.AF_INET6
        super().__init__(address, _Handler)
        self.engine, self.run, self.quiet = engine, run, quiet
        self.refinements = _Refinements()
        self.base_conditions = run.conditions if run is not None and run.conditions is not None else engine.conditions
        self.locks = {"sensitivity": threading.Lock(), "robustness": threading.Lock()}

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://[{host}]:{port}/" if ":" in str(host) else f"http://{host}:{port}/"

    def meta(self) -> dict:
        e, run = self.engine, self.run
        design = e.as_dict(run.designs[run.sweet_index]) if run is not None and run.sweet_index is not None else None
        return {
            "variables": e.variables(),
            "conditions": [{"id": s["id"], "label": s["label"], "step": s["step"]} for s in CONDITIONS],
            "defaults": {
                "design": {v["name"]: v["default"] for v in e.variables()},
                "conditions": api.conditions_json(self.base_conditions),
                "run_design": design,
            },
            "sector_deg": float(self.base_conditions.sector_deg),
            "labels": OUTPUT_LABELS,
            "n_robust": e.n_robust,
            "refine": {"steps": e.refine_steps, "mc_samples": e.refine_samples},
            "run": None
            if run is None
            else {"path": str(run.path), "members": run.members(), "sweet_index": run.sweet_index, "notes": run.notes},
        }


class _Handler(http.server.BaseHTTPRequestHandler):
    server: ExploreServer  # pyright: ignore[reportIncompatibleVariableOverride]
    server_version = "discus-jax-explore"
    protocol_version = "HTTP/1.1"

    # ----------------------------------------------------------------- responses

    def log_message(self, format, *args):  # noqa: A002  (the base class's name)
        if not self.server.quiet:
            super().log_message(format, *args)

    def _send(self, status: int, body: bytes, ctype: str):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj):
        self._send(status, json.dumps(_clean(obj), allow_nan=False).encode(), "application/json")

    def send_error(self, code, message=None, explain=None):
        """Every error as JSON (also those of the request line, answered by the base class)."""
        self.close_connection = True
        if getattr(self, "request_version", "HTTP/0.9") == "HTTP/0.9":
            self.request_version = "HTTP/1.0"  # a status line and headers even for a garbled request line
        text = message or http.server.BaseHTTPRequestHandler.responses.get(code, ("error",))[0]
        try:
            self._json(code, {"error": text, "field": None})
        except OSError:
            pass

    # ----------------------------------------------------------------- dispatch

    def _guarded(self, fn):
        try:
            fn()
        except api.ApiError as e:
            self._json(e.status, e.body())
        except api.InputError as e:
            self._json(422, {"error": str(e), "field": api.field_of(str(e))})
        except (BrokenPipeError, ConnectionResetError):
            pass
        except Exception as e:  # noqa: BLE001  (a one-line JSON answer; the traceback to stderr)
            traceback.print_exc(file=sys.stderr)
            self._json(500, {"error": f"internal error: {type(e).__name__}: {e}", "field": None})

    def do_GET(self):
        self._guarded(self._get)

    def do_HEAD(self):
        self._guarded(self._get)

    def do_POST(self):
        self._guarded(self._post)

    def _not_allowed(self):
        self._json(405, {"error": f"{self.command} is not allowed here (GET or POST)", "field": None})

    do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _not_allowed

    def _get(self):
        path = urlsplit(self.path).path
        if path in ("/", "/index.html"):
            return self._static("index.html")
        if path.startswith("/static/"):
            return self._static(path[len("/static/") :])
        if path == "/api/meta":
            return self._json(200, self.server.meta())
        if path.startswith("/api/refine/"):
            return self._json(200, self.server.refinements.status(path.rsplit("/", 1)[1]))
        if path.startswith("/api/"):
            raise api.ApiError(
                405 if path in _POSTS else 404, f"{'use POST for' if path in _POSTS else 'no such API'} {path}"
            )
        raise api.ApiError(404, f"no page {path}")

    def _static(self, name: str):
        parts = name.split("/")
        if not name or any(p in ("", ".", "..") or p.startswith(".") for p in parts):
            raise api.ApiError(404, f"no file {name!r}")
        f = _STATIC.joinpath(*parts)
        if not f.is_file():
            raise api.ApiError(404, f"no file {name!r}")
        suffix = "." + name.rsplit(".", 1)[-1] if "." in name else ""
        ctype = _TYPES.get(suffix) or mimetypes.guess_type(name)[0] or "application/octet-stream"
        if ctype.startswith("text/"):
            ctype += "; charset=utf-8"
        self._send(200, f.read_bytes(), ctype)

    def _body(self) -> bytes:
        length = self.headers.get("Content-Length")
        if length is None:
            self.close_connection = True
            raise api.ApiError(411, "the request needs a Content-Length")
        try:
            n = int(length)
        except ValueError:
            self.close_connection = True
            raise api.ApiError(400, f"Content-Length {length!r} is not a number") from None
        if n < 0 or n > api.MAX_BODY:
            self.close_connection = True
            raise api.ApiError(413, f"the request body is {n} bytes; at most {api.MAX_BODY}")
        return self.rfile.read(n)

    def _post(self):
        path = urlsplit(self.path).path
        raw = self._body()  # read first, so that the connection stays in step whatever the answer
        if path not in _POSTS:
            if path.startswith("/api/refine/") or path == "/api/meta":
                raise api.ApiError(405, f"use GET for {path}")
            raise api.ApiError(404, f"no such API {path}")
        req = api.parse_body(raw)
        s = self.server
        x = api.design_from(req, s.engine)
        cond = api.conditions_from(req, s.engine, s.base_conditions)
        if path == "/api/throw":
            return self._json(200, s.engine.throw(x, cond))
        if path == "/api/robustness":
            with s.locks["robustness"]:
                return self._json(200, s.engine.robustness(x, cond))
        if path == "/api/sensitivity":
            with s.locks["sensitivity"]:
                return self._json(200, s.engine.sensitivity(x, cond))
        fixed = api.fixed_from(req)
        return self._json(202, {"job": s.refinements.start(s.engine, x, cond, fixed)})


_POSTS = ("/api/throw", "/api/robustness", "/api/sensitivity", "/api/refine")


def make_server(engine: Engine, run: RunFolder | None = None, *, host: str = "127.0.0.1", port: int = 0, quiet=True):
    """An :class:`ExploreServer` bound to ``host:port`` (0: a free port); call ``serve_forever()``."""
    return ExploreServer((host, int(port)), engine, run, quiet=quiet)
