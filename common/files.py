"""Where vsynth keeps what it builds, and how it writes files.

Every file vsynth writes goes through :func:`atomic_path`: it is written under a temporary name in the
same folder and renamed when complete, so a crash or a Ctrl-C never leaves half a file where a whole one is
expected, and it ends readable by everyone (0644, whatever the process's umask made of the temporary).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


def cache_dir() -> Path:
    """Where vsynth caches what it learns or builds: ``$VSYNTH_CACHE``, else ``$XDG_CACHE_HOME/vsynth``,
    else ``~/.cache/vsynth``."""
    root = os.environ.get("VSYNTH_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg) / "vsynth" if xdg else Path.home() / ".cache" / "vsynth"


def writable(path) -> Path:
    """``path``, after checking that it can be written (its folder made if missing): call it before minutes of
    work whose result goes there. Raises :class:`~common.errors.VsynthError` naming the path otherwise."""
    from .errors import VsynthError

    path = Path(path)
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VsynthError(f"{path}: cannot create its folder {parent} ({exc.strerror}); choose another output "
                          f"path") from None
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise VsynthError(f"{path}: not writable; choose another output path or fix its permissions")
    return path


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """A temporary path beside ``path`` to write to; renamed onto ``path`` (mode 0644) when the block ends
    without an exception, removed otherwise. ``suffix`` (default: ``path``'s own) matters to writers that
    choose a format by extension."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=".tmp" + (path.suffix if suffix is None else suffix))
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


@contextmanager
def atomic_dir(path):
    """A temporary folder beside ``path`` to fill; it replaces ``path`` (folders 0755, files 0644) when the
    block ends without an exception, and is removed otherwise."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        yield tmp
        for d, _, files in os.walk(tmp):
            os.chmod(d, 0o755)
            for f in files:
                os.chmod(os.path.join(d, f), 0o644)
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
