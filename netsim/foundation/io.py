"""Result files and folders, written so that nothing half-written is ever presented as a result.

Files: :func:`write_json`, :func:`write_csv`, :func:`save_figure` and :func:`write_text` write to
a temporary name beside the target and rename it (``os.replace``).

Folders (every command that writes a folder of results, ``--out DIR``): :class:`OutputFolder`.

- :meth:`OutputFolder.check` runs BEFORE any simulation: the folder (or the first of its parents
  that exists) must be a folder netsim can create files in, and an existing folder must be empty
  or hold only files netsim wrote there (listed in its :data:`MANIFEST`); anything else is an
  :class:`~netsim.foundation.errors.InputError` (exit 2) and nothing is created.
- :meth:`OutputFolder.writing` gives a private staging folder next to ``DIR``; the command writes
  every result file there. When the block ends without an error, the manifest is written and the
  staging folder replaces ``DIR`` in one step (signals held back meanwhile), so ``DIR`` holds
  either the complete earlier results or the complete new ones, never a mixture, and no file of an
  earlier run survives (stale plots included). On an error or Ctrl-C the staging folder is removed
  and ``DIR`` is left as it was.
- File and folder modes follow the umask (as files made by ``open`` do).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from typing import Any, Iterator

from netsim.foundation.errors import InputError

#: the hidden file in every result folder that lists the files netsim wrote there
MANIFEST = ".netsim-files.json"
_STAGING = ".netsim-staging-"
_TRASH = ".netsim-old-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _follow_umask(path: str | Path, *, folder: bool = False) -> None:
    """``mkstemp``/``mkdtemp`` make private (0600/0700) entries; give them the usual mode."""
    os.chmod(path, (0o777 if folder else 0o666) & ~_umask())


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _clean(obj.item())
    return obj


@contextlib.contextmanager
def _atomic_file(path: Path, suffix: str, mode: str = "w") -> Iterator[tuple[Any, str]]:
    """(open file handle, temp name) beside ``path``; renamed onto ``path`` at the end, removed
    on any error (no ``.tmp-*`` file is left behind)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=suffix)
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})) as fh:
            yield fh, tmp
        _follow_umask(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON atomically (a temp file renamed), so no half-written summary is left."""
    with _atomic_file(Path(path), ".json") as (fh, _):
        json.dump(_clean(data), fh, indent=2, sort_keys=False)
        fh.write("\n")


def write_text(path: Path, text: str) -> None:
    """Write a text file atomically."""
    with _atomic_file(Path(path), Path(path).suffix or ".txt") as (fh, _):
        fh.write(text)


def write_csv(path: Path, frame) -> None:
    """Write a pandas DataFrame as CSV atomically."""
    with _atomic_file(Path(path), ".csv") as (fh, _):
        frame.to_csv(fh, index=False)


def write_parquet(path: Path, frame) -> None:
    """Write a pandas DataFrame as Parquet atomically."""
    with _atomic_file(Path(path), ".parquet", "wb") as (fh, _):
        frame.to_parquet(fh, index=False)


def save_figure(fig, path: Path) -> None:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt
    try:
        with _atomic_file(Path(path), ".png", "wb") as (fh, _):
            fig.savefig(fh, dpi=110, bbox_inches="tight", format="png")
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- result folders

def _first_existing(p: Path) -> Path:
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    try:
        probe = tempfile.mkdtemp(dir=folder, prefix=".netsim-probe-")
    except OSError as e:
        raise InputError(f"cannot create files in {folder} ({e.strerror or e})", where=option,
                         file=target) from None
    os.rmdir(probe)


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_dir()}


def netsim_files(folder: Path) -> set[str] | None:
    """The files a folder's manifest says netsim wrote (None: no readable manifest)."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        return set(data["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


class OutputFolder:
    """A result folder (``--out DIR``) that is checked first and replaced in one step at the end.

    ::

        out = OutputFolder.check(args.out)      # before the simulation: InputError if unusable
        ...simulate...
        with out.writing() as tmp:              # write every result file into tmp
            write_json(tmp / "summary.json", s)
        # now out.path holds exactly the new files
    """

    def __init__(self, path: Path, option: str, command: str) -> None:
        self.path = path
        self.option = option
        self.command = command

    @classmethod
    def check(cls, path: str | Path, *, option: str = "--out", command: str = "netsim") -> "OutputFolder":
        """Validate ``path`` as a result folder without creating anything (InputError if not)."""
        p = Path(path).expanduser()
        if str(path).strip() == "":
            raise InputError("is empty: expected a folder", where=option)
        p = p.absolute()
        if p.exists():
            if not p.is_dir():
                raise InputError("exists and is not a folder", where=option, file=p)
            _probe_writable(p, option, p)
            _probe_writable(p.parent, option, p)
            present = {f for f in _listing(p) if f != MANIFEST}
            ours = netsim_files(p) or set()
            foreign = sorted(present - ours)
            if foreign:
                shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
                raise InputError(f"the folder holds files netsim did not write ({shown}); give an "
                                 "empty or new folder, or an earlier netsim result folder",
                                 where=option, file=p)
        else:
            anc = _first_existing(p.parent)
            if not anc.is_dir():
                raise InputError(f"cannot be created: {anc} is a file, not a folder", where=option,
                                 file=p)
            _probe_writable(anc, option, p)
        return cls(p, option, command)

    @contextlib.contextmanager
    def writing(self) -> Iterator[Path]:
        """A staging folder for the results; it replaces :attr:`path` when the block succeeds."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=_STAGING + self.path.name + "-"))
        except OSError as e:
            raise InputError(f"cannot create the result folder ({e.strerror or e})",
                             where=self.option, file=self.path) from None
        try:
            yield tmp
            files = sorted(_listing(tmp))
            write_json(tmp / MANIFEST, {"written_by": self.command, "files": files})
            for d in [tmp, *(q for q in tmp.rglob("*") if q.is_dir())]:
                _follow_umask(d, folder=True)
            self._commit(tmp)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    def _commit(self, tmp: Path) -> None:
        """Replace the folder by ``tmp``, with SIGINT/SIGTERM held back until it is done.

        The signals are recorded by a temporary Python handler (a signal mask would not do: a
        signal sent to the process may be taken by another thread, e.g. a numba or BLAS worker,
        and Python then raises KeyboardInterrupt in the main thread anyway); a held-back signal
        is delivered to the previous handler once the folder is in place."""
        held = (signal.SIGINT, signal.SIGTERM)
        pending: list[int] = []
        main = threading.current_thread() is threading.main_thread()
        old = {}
        if main:
            for sig in held:
                old[sig] = signal.signal(sig, lambda signum, frame: pending.append(signum))
        try:
            trash = None
            if self.path.exists():
                if self.path.is_dir() and not any(self.path.iterdir()):
                    self.path.rmdir()
                else:
                    trash = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=_TRASH + self.path.name + "-"))
                    os.replace(self.path, trash / "old")
            os.replace(tmp, self.path)
            if trash is not None:
                shutil.rmtree(trash, ignore_errors=True)
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
        for sig in pending[:1]:
            handler = old.get(sig)
            if callable(handler):
                handler(sig, None)
            elif handler == signal.SIG_DFL:
                if sig == signal.SIGINT:
                    raise KeyboardInterrupt
                os.kill(os.getpid(), sig)


def prepare_out_dir(path: str | Path) -> Path:
    """The output folder, created if needed; an existing non-folder is bad input.

    For a command's results prefer :class:`OutputFolder` (checked first, replaced atomically)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError("exists and is not a directory", where="--out", file=p)
    p.mkdir(parents=True, exist_ok=True)
    return p
