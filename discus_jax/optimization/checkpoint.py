"""Run-folder files: atomic writes, checkpoints (with the previous one kept), ``run.json``.

A checkpoint is one ``.npz`` holding the state pytree's leaves under their paths
(``jax.tree_util.keystr``; PRNG keys as key data), the generation, the history rows and the
wall time. Checkpoints of the earlier layout (leaves by position, the algorithms' own state
types, before :class:`~discus_jax.search.SearchState`) are read by :func:`_legacy_leaves`. Every write goes to a
temporary file, is flushed to disk and renamed over the target, so a reader sees
the old or the new file, never a part. Before a new checkpoint replaces
``checkpoint.npz`` the current one becomes ``checkpoint.prev.npz``: if the newest is
damaged anyway (a disk error, a copy cut short), the previous generation's is still
there, and the error says how to use it.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import zipfile
import zlib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ..variables import InputError

__all__ = [
    "CHECKPOINT",
    "PREVIOUS",
    "RUN_JSON",
    "CheckpointError",
    "atomic_write_bytes",
    "atomic_write_text",
    "has_checkpoint",
    "load_checkpoint",
    "prepare_out_dir",
    "read_run_config",
    "save_checkpoint",
]

CHECKPOINT = "checkpoint.npz"
PREVIOUS = "checkpoint.prev.npz"
RUN_JSON = "run.json"


class CheckpointError(InputError):
    """A checkpoint that cannot be read; the message names the file and how to recover."""


def atomic_write_bytes(path: Path, data: bytes):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str):
    atomic_write_bytes(path, text.encode())


#: The checkpoint layout: 2 = leaves by path (``leaf:<keystr>``). Files without it are layout 1.
FORMAT = 2


def _paths(tree) -> list[str]:
    return [jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_leaves_with_path(tree)]


def save_checkpoint(out: Path, state, generation: int, history: list, wall: float, n_columns: int):
    """Write ``out/checkpoint.npz`` atomically; the one it replaces becomes ``checkpoint.prev.npz``."""
    out = Path(out)
    arrays = {}
    for name, leaf in zip(_paths(state), jax.tree_util.tree_leaves(state)):
        if jnp.issubdtype(leaf.dtype, jax.dtypes.prng_key):
            arrays[f"leaf:{name}"] = np.asarray(jax.random.key_data(leaf))
            arrays[f"key:{name}"] = np.asarray(True)
        else:
            arrays[f"leaf:{name}"] = np.asarray(leaf)
    arrays["format"] = np.asarray(FORMAT)
    arrays["generation"] = np.asarray(generation)
    arrays["history"] = np.asarray(history, dtype=float).reshape(-1, n_columns)
    arrays["wall"] = np.asarray(wall)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path = out / CHECKPOINT
    tmp = out / f".{CHECKPOINT}.tmp{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    if path.exists():
        # keep the current checkpoint under its name until the new one replaces it: a hard
        # link (or a copy) becomes checkpoint.prev.npz, so a kill at any instant leaves an
        # intact checkpoint.npz (the old or the new one)
        prev_tmp = out / f".{PREVIOUS}.tmp{os.getpid()}"
        prev_tmp.unlink(missing_ok=True)
        try:
            os.link(path, prev_tmp)
        except OSError:
            shutil.copy2(path, prev_tmp)
        os.replace(prev_tmp, out / PREVIOUS)
    os.replace(tmp, path)


def _generation_of(path: Path):
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(z["generation"])
    except Exception:  # any damage: not usable
        return None


def _recovery(out: Path) -> str:
    prev = out / PREVIOUS
    g = _generation_of(prev) if prev.exists() else None
    if g is not None:
        return (
            f"the previous checkpoint {prev.name} (generation {g}) is intact: to resume from it, "
            f"replace {CHECKPOINT} by it (mv {prev} {out / CHECKPOINT}) and run --resume {out} again"
        )
    return f"no intact previous checkpoint ({prev.name}) is there: start a new run with --out"


def _reason(path: Path, e: Exception) -> str:
    if isinstance(e, EOFError) or (path.exists() and path.stat().st_size == 0):
        return "the file is empty"
    if isinstance(e, (zipfile.BadZipFile, zlib.error)):
        return "an incomplete or corrupt .npz archive, e.g. truncated"
    if isinstance(e, OSError):
        return f"cannot read it: {e.strerror or e}"
    return "not an .npz checkpoint archive"


def has_checkpoint(out: Path) -> bool:
    """Whether ``--resume out`` continues from a checkpoint (True) or starts from generation 0 (False).

    False for a folder holding ``run.json`` and nothing else of a run (the process ended
    between writing ``run.json`` and the first checkpoint). :class:`CheckpointError` for a folder
    whose ``checkpoint.npz`` is missing although the run went further (a previous checkpoint
    or outputs exist).
    """
    out = Path(out)
    if (out / CHECKPOINT).exists():
        return True
    others = [p.name for p in out.iterdir() if p.name != RUN_JSON and not p.name.startswith(".")]
    if not others:
        return False
    raise CheckpointError(f"--resume {out}: no {CHECKPOINT} in the folder (nothing to resume); " + _recovery(out))


def _legacy_leaves(arrays: dict, template, algorithm) -> dict | None:
    """Layout-1 leaves (by position, in the algorithms' earlier state types) by path of ``template``,
    or None when the count does not fit. The earlier states: NSGA-II ``(X, F, cv, rank, crowd, key,
    generation, aux)``, ARGA the same with ``(mean, std, adapted)`` before ``aux``, CMA-ES ``(es,
    archive, key)`` with an NSGA-II archive. Robustness fields added since (the expected legal
    distance) are NaN until the survivors are evaluated again."""
    n_old = int(arrays["n_leaves"]) if "n_leaves" in arrays else None
    old = [f"leaf{i}" for i in range(n_old or 0)]
    pop = template.population
    n_aux = len(jax.tree_util.tree_leaves(pop.aux))
    n_extra = len(jax.tree_util.tree_leaves(template.extra))
    aux_names = _paths(pop.aux)
    legacy_aux = 10  # Robustness had 10 fields; the later ones are appended
    name = getattr(algorithm, "name", None)
    if name == "cmaes-scalarized":
        es, arch, key = old[:n_extra], old[n_extra : n_extra + 7 + legacy_aux], old[n_extra + 7 + legacy_aux :]
        core = arch[:5] + key + arch[6:7]  # X, F, cv, rank, crowd | the state's key | generation
        extra, aux = es, arch[7:]
    elif name == "arga":
        core, extra, aux = old[:7], old[7:10], old[10:]
    else:
        core, extra, aux = old[:7], [], old[7:]
    if n_old is None or len(aux) != legacy_aux or len(extra) != n_extra or len(core) != 7 or n_aux < legacy_aux:
        return None
    paths = _paths(template)
    p_core = [p for p in paths if not p.startswith(".population.aux") and not p.startswith(".extra")]
    p_extra = [p for p in paths if p.startswith(".extra")]
    out = {}
    for p, o in zip(p_core, core[:5] + core[5:7]):
        out[p] = o
    for p, o in zip(p_extra, extra):
        out[p] = o
    for p, o in zip(aux_names[:legacy_aux], aux):
        out[".population.aux" + p] = o
    for p in aux_names[legacy_aux:]:
        out[".population.aux" + p] = None  # NaN
    return out


def load_checkpoint(out: Path, template, algorithm=None):
    """``(state, generation, history, wall)`` from ``out/checkpoint.npz`` shaped like ``template``
    (``algorithm``: the search object, to read the earlier layout).

    :class:`CheckpointError` (naming the file and how to recover) for a damaged file or one
    that does not belong to this configuration.
    """
    out = Path(out)
    path = out / CHECKPOINT
    leaves_t, treedef = jax.tree_util.tree_flatten(template)
    paths = _paths(template)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            arrays = {k: z[k] for k in files}  # reads (and CRC-checks) every member now
    except Exception as e:  # a damaged file can fail in many ways; each is the same answer to the user
        raise CheckpointError(f"--resume {out}: {path} is damaged ({_reason(path, e)}); " + _recovery(out)) from None
    mismatch = CheckpointError(
        f"--resume {out}: {path} does not match the run's configuration (it was written by another "
        "version or configuration); " + _recovery(out)
    )
    if not {"generation", "history", "wall"} <= files:
        raise mismatch
    if "format" in files:
        names = {p: f"leaf:{p}" for p in paths}
        if set(names.values()) != {k for k in files if k.startswith("leaf:")}:
            raise mismatch
        is_key = {p: f"key:{p}" in files for p in paths}
    else:
        legacy = _legacy_leaves(arrays, template, algorithm)
        if legacy is None:
            raise mismatch
        names = legacy
        is_key = {p: (legacy[p] is not None and f"{legacy[p]}_is_key" in files) for p in paths}
    leaves = []
    for p, t in zip(paths, leaves_t):
        if names[p] is None:
            leaves.append(jnp.full(t.shape, jnp.nan, t.dtype))
            continue
        a = arrays[names[p]]
        if is_key[p]:
            leaves.append(jax.random.wrap_key_data(jnp.asarray(a)))
            continue
        if tuple(a.shape) != tuple(t.shape):
            raise CheckpointError(
                f"--resume {out}: {path} does not match the configuration (leaf {p} has shape {tuple(a.shape)}, "
                f"the run needs {tuple(t.shape)}); " + _recovery(out)
            )
        leaves.append(jnp.asarray(a, dtype=t.dtype))
    state = jax.tree_util.tree_unflatten(treedef, leaves)
    gen, history, wall = _checked_contents(out, path, state, arrays)
    return state, gen, history, wall


def _checked_contents(out: Path, path: Path, state, arrays: dict):
    """``(generation, history, wall)`` of a checkpoint whose contents make sense: a whole generation
    >= 0 that the state and the history agree on, finite designs, objectives that are numbers (a
    failed evaluation is stored sanitized, never as NaN). :class:`CheckpointError` otherwise."""

    def bad(what: str):
        return CheckpointError(f"--resume {out}: {path} holds {what}; " + _recovery(out))

    g = np.asarray(arrays["generation"])
    if g.shape != () or not np.issubdtype(g.dtype, np.integer) or int(g) < 0:
        raise bad(f"generation {g.tolist()!r} (expected a whole number >= 0)")
    gen = int(g)
    history = np.asarray(arrays["history"], dtype=float)
    if history.ndim != 2 or len(history) != gen + 1 or not np.isfinite(history[:, [0, 5]]).all():
        raise bad(f"a history of {len(history)} rows for generation {gen}")
    wall = float(np.asarray(arrays["wall"]))
    pop = getattr(state, "population", None)
    if pop is not None:
        if int(np.asarray(state.generation)) != gen:
            raise bad(f"a state of generation {int(np.asarray(state.generation))} under generation {gen}")
        if not np.isfinite(np.asarray(pop.X)).all():
            raise bad("designs that are not finite numbers")
        if np.isnan(np.asarray(pop.F)).any() or np.isnan(np.asarray(pop.cv)).any():
            raise bad("objectives or constraint violations that are NaN")
    return gen, [list(r) for r in history], wall


def prepare_out_dir(out: Path) -> Path:
    """Create the new run folder ``out`` (an existing empty folder is used); InputError otherwise."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out = {out}: is a file, not a folder; choose a new folder")
    if out.exists() and any(out.iterdir()):
        raise InputError(
            f"--out = {out}: exists and is not empty; choose a new folder or continue it with --resume {out}"
        )
    if not out.parent.exists():
        raise InputError(f"--out = {out}: parent folder {out.parent} does not exist")
    out.mkdir(exist_ok=True)
    return out


def read_run_config(out: Path):
    """The :class:`~discus_jax.optimization.config.OptimizeConfig` stored in ``out/run.json``."""
    from .config import OptimizeConfig

    path = Path(out) / RUN_JSON
    try:
        d = json.loads(path.read_text())
        cfg = d["config"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as e:
        why = "nested too deeply" if isinstance(e, RecursionError) else f"{type(e).__name__}: {e}"
        raise InputError(f"--resume {out}: not a discus-jax run folder (cannot read {path}: {why})") from None
    try:
        return OptimizeConfig.from_json(cfg).validate()
    except (ValueError, TypeError) as e:
        raise InputError(f"--resume {out}: {path} holds a configuration that cannot run: {e}") from None
