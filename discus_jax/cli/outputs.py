"""A command's output files: checked before anything is computed, written all or none.

:meth:`Outputs.file` checks a target (its folder exists and is a folder, the target is
not a folder, a figure's format is known) and reserves it with a hidden temporary
file next to it, which also proves the folder writable. The command writes into the
temporary paths; :meth:`Outputs.commit` renames them onto their targets at the end.
On any error (or when the command never commits) the temporary files are removed,
so a failed command leaves the folders as they were. An output never replaces one of the
command's input files (compared as files, hard links and symbolic links included), nor
anything that is not a regular file (a device, a pipe, a socket).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import NamedTuple

from ..variables import InputError

__all__ = [
    "FIGURE_FORMATS",
    "Output",
    "Outputs",
    "check_new_folder",
    "check_not_input",
    "input_files",
    "number_or_none",
    "same_file",
]

#: Figure formats matplotlib's Agg backend writes (``--plot`` suffixes; none means ``.png``).
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


class Output(NamedTuple):
    """A reserved output: write to ``tmp``; after :meth:`Outputs.commit` the file is ``path``."""

    flag: str
    path: Path
    tmp: Path


def _why(e: OSError) -> str:
    return e.strerror or str(e)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_folder(flag: str, given: Path, folder: Path):
    if not folder.exists():
        raise InputError(f"{flag} = {given}: folder {folder} does not exist")
    if not folder.is_dir():
        raise InputError(f"{flag} = {given}: {folder} is a file, not a folder")


def check_new_folder(flag: str, path: Path) -> Path:
    """Check that ``path`` can become a new run folder (not a file; its parent writable), creating nothing.

    An existing folder is left to the caller's own rule (e.g. empty or not).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{flag} = {path}: is a file, not a folder; give a new folder for the run")
    parent = path.absolute().parent
    _check_folder(flag, path, parent)
    if not path.exists():
        try:
            probe = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=parent))
        except OSError as e:
            raise InputError(f"{flag} = {path}: cannot create a folder in {parent} ({_why(e)})") from None
        probe.rmdir()
    return path


#: Flags that name input files (the argparse destination of each), for the outputs' check.
INPUT_FLAGS = {
    "--aero-table": "aero_table",
    "--falling-table": "falling_table",
    "--from": "from_file",
    "--front": "front",
}


def input_files(args) -> list[tuple[str, Path | None]]:
    """``(flag, path)`` of every input file the command line names (:class:`~discus_jax.cli.outputs.Outputs`)."""
    return [(flag, getattr(args, dest, None)) for flag, dest in INPUT_FLAGS.items()]


def same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name one existing file (the same inode: a link, a symbolic link or another spelling)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_not_input(flag: str, given: Path, target: Path, inputs) -> None:
    """InputError when ``target`` is one of ``inputs`` (``(flag, path)`` pairs) or not a regular file."""
    for in_flag, path in inputs:
        if path is not None and same_file(target, Path(path)):
            raise InputError(
                f"{flag} = {given}: is the input {in_flag} = {path}; an output never replaces an input "
                "(give another file name)"
            )
    if target.exists() and not target.is_file():
        raise InputError(f"{flag} = {given}: is not a regular file (a device, pipe or socket); give a file name")


class Outputs:
    """The output files of one command (use as a context manager). ``inputs``: the command's input
    files as ``(flag, path)`` pairs (None paths skipped), which no output may replace."""

    def __init__(self, inputs=()):
        self._reserved: list[Output] = []
        self._inputs = [(f, Path(p)) for f, p in inputs if p is not None]

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, *exc) -> None:
        self.discard()

    def file(self, flag: str, path: Path | None, *, figure: bool = False) -> Output | None:
        """Check and reserve ``path`` (None: no output). A ``figure`` without a suffix gets ``.png``."""
        if path is None:
            return None
        given = Path(path)
        if given.is_dir():
            raise InputError(f"{flag} = {given}: is a folder; give a file name")
        target = given
        if figure:
            fmt = given.suffix[1:].lower()
            if not fmt:
                target = given.with_name(given.name + ".png")
            elif fmt not in FIGURE_FORMATS:
                raise InputError(
                    f"{flag} = {given}: unknown figure format {given.suffix!r}; valid suffixes are "
                    + ", ".join("." + f for f in FIGURE_FORMATS)
                )
            if target.is_dir():
                raise InputError(f"{flag} = {given}: {target} is a folder; give a file name")
        folder = target.absolute().parent
        _check_folder(flag, given, folder)
        check_not_input(flag, given, target, self._inputs)
        for r in self._reserved:
            if r.path.absolute() == target.absolute():
                raise InputError(f"{flag} = {given}: the same file as {r.flag}")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=folder)
        except OSError as e:
            raise InputError(f"{flag} = {given}: cannot write in folder {folder} ({_why(e)})") from None
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 -> what open() would have given
        out = Output(flag, target, Path(tmp))
        self._reserved.append(out)
        return out

    def commit(self) -> None:
        """Rename every written temporary file onto its target."""
        for r in self._reserved:
            if r.tmp.stat().st_size == 0:
                raise RuntimeError(f"{r.flag}: nothing was written to {r.tmp}")
        for r in self._reserved:
            os.replace(r.tmp, r.path)
        self._reserved = []

    def discard(self) -> None:
        """Remove the temporary files not committed."""
        for r in self._reserved:
            try:
                r.tmp.unlink()
            except FileNotFoundError:
                pass
        self._reserved = []


def number_or_none(v) -> float | None:
    """A float for JSON output: the value, or None (JSON null) where it is not finite."""
    v = float(v)
    return v if math.isfinite(v) else None
