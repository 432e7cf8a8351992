"""Where vsynth keeps what it builds, and how it writes files.

Every file vsynth writes goes through :func:`atomic_path`: it is written under a temporary name in the
same folder and renamed when complete, so a crash, a Ctrl-C or a SIGTERM never leaves half a file where a
whole one is expected; it ends with the permissions the process's umask gives a new file (0644 under the
usual 022, 0600 under 077), not the temporary's 0600.

Output folders (a model folder, a report, a study, a folder of lip-sync cues) are claimed before any work
starts (:func:`claim_output_dir`): a new or empty folder, or one that vsynth wrote before (its marker file
says so); a folder holding anything else is refused, never emptied or replaced. Into a folder of ours only
our own files are replaced (:func:`replace_files`), one rename each, the marker last; whatever else the
user put there stays.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


class Cache:
    """Where vsynth keeps what it learns or builds (corpora, AAMs, tracks, models, a report's fitted steps),
    as an object passed in, the way ``joblib.Memory`` is: every function that caches takes ``cache=`` (a
    :class:`Cache`, a path, or None for ``Cache()``).

    ``Cache()`` is the platform's user cache folder, ``$XDG_CACHE_HOME/vsynth`` or ``~/.cache/vsynth``;
    ``Cache(path)`` any folder. The ``vsynth`` command's default is ``$VSYNTH_CACHE`` where set
    (:meth:`from_env`); the library itself never reads that variable. What goes where, and the keys, are in
    docs/contributing.md ("Caches").

    Parameters
    ----------
    root : path, optional
        The folder; None for the user cache folder. Nothing is created until something is written there.

    Attributes
    ----------
    root : Path
        The folder. ``cache / "aam"`` is a path under it, and ``os.fspath(cache)`` the folder itself.

    Examples
    --------
    >>> Cache("/tmp/c") / "aam"
    PosixPath('/tmp/c/aam')
    >>> Cache("/tmp/c") == Cache("/tmp/c"), str(Cache("/tmp/c"))
    (True, '/tmp/c')
    """

    def __init__(self, root=None):
        if root is None:
            xdg = os.environ.get("XDG_CACHE_HOME")
            root = Path(xdg) / "vsynth" if xdg else Path.home() / ".cache" / "vsynth"
        self.root = Path(root)

    @classmethod
    def from_env(cls) -> "Cache":
        """The command line's cache: ``$VSYNTH_CACHE``, else :class:`Cache()`.

        Returns
        -------
        Cache
        """
        return cls(os.environ.get("VSYNTH_CACHE") or None)

    def __truediv__(self, part) -> Path:
        return self.root / part

    def __fspath__(self) -> str:
        return str(self.root)

    def __eq__(self, other) -> bool:
        return isinstance(other, Cache) and other.root == self.root

    def __hash__(self) -> int:
        return hash(self.root)

    def __repr__(self) -> str:
        return f"Cache({str(self.root)!r})"

    def __str__(self) -> str:
        return str(self.root)


def as_cache(cache) -> Cache:
    """``cache`` as a :class:`Cache`: itself, a folder path, or None for ``Cache()``.

    Parameters
    ----------
    cache : Cache, path or None

    Returns
    -------
    Cache

    Examples
    --------
    >>> as_cache("/tmp/c"), as_cache(Cache("/tmp/c")) == Cache("/tmp/c")
    (Cache('/tmp/c'), True)
    """
    return cache if isinstance(cache, Cache) else Cache(cache)


def writable(path) -> Path:
    """``path``, after checking that it can be written (its folder made if missing): call it before minutes of
    work whose result goes there.

    Parameters
    ----------
    path : path
        A file to be written.

    Returns
    -------
    Path
        ``path``, its folder now existing.

    Raises
    ------
    VsynthError
        Naming the path, if its folder cannot be made or it cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = writable(Path(d) / "new" / "model.npz")
    ...     print(out.parent.is_dir(), out.exists())
    True False
    """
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


def _umask() -> int:
    mask = os.umask(0o22)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets under this process's umask (0644 under 022).

    Returns
    -------
    int
        ``0o666`` less the umask's bits.

    Examples
    --------
    >>> oct(file_mode() & 0o700)                        # the owner may read and write, under any usual umask
    '0o600'
    """
    return 0o666 & ~_umask()


@contextmanager
def atomic_path(path, suffix: str | None = None, mode: int | None = None):
    """A temporary path beside ``path`` to write to; renamed onto ``path`` when the block ends without an
    exception (with ``mode``, by default what the umask gives a new file), removed otherwise. ``suffix``
    (default: ``path``'s own) matters to writers that choose a format by extension.

    Parameters
    ----------
    path : path
        The file to write; its folder is made if missing.
    suffix : str, optional
        The temporary's last suffix (after ``.tmp``).
    mode : int, optional
        The file's permissions once renamed.

    Yields
    ------
    Path
        The temporary file (it exists, empty) to write to.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = Path(d) / "a.txt"
    ...     with atomic_path(target) as tmp:
    ...         _ = tmp.write_text("whole")
    ...         print(target.exists())                  # not there until the block ends
    ...     print(target.read_text(), sorted(p.name for p in Path(d).iterdir()))
    False
    whole ['a.txt']
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        with signals_held():             # a Ctrl-C or SIGTERM lands after tmp is named, so it is removed
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                       suffix=".tmp" + (path.suffix if suffix is None else suffix))
            os.close(fd)
        yield Path(tmp)
        os.chmod(tmp, file_mode() if mode is None else mode)
        os.replace(tmp, path)
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


@contextmanager
def signals_held():
    """Hold SIGINT and SIGTERM back for a block that must not be cut in two (naming a temporary, a pair of
    renames): one that arrives meanwhile is handled as it would have been (its handler run, or the default
    action taken) when the block ends. Python runs signal handlers in the main thread only, so the handlers are
    swapped for one that notes the signal; in another thread, where no handler runs, the block runs as it is.

    Examples
    --------
    >>> import os, signal
    >>> with signals_held():
    ...     print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)
    False
    >>> signal.getsignal(signal.SIGINT) is signal.default_int_handler
    True
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if handler not in (signal.SIG_IGN, None):
            previous[sig] = handler
            signal.signal(sig, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            handler = previous[sig]
            if callable(handler):
                handler(sig, None)
            else:                                    # SIG_DFL: what the signal would have done
                os.kill(os.getpid(), sig)


def claim_output_dir(path, is_ours, what: str) -> Path:
    """Check, before any work, that folder ``path`` may receive ``what``: it does not exist, is empty, or
    ``is_ours(path)`` (vsynth's marker file is there). The folder is made if it does not exist.

    Parameters
    ----------
    path : path
        The output folder.
    is_ours : callable
        ``is_ours(path) -> bool``: whether vsynth wrote the folder.
    what : str
        What goes there, for the message (``"a folder of cues"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    VsynthError
        Naming the user's path, if it is a file, a folder holding files vsynth did not write (nothing of it is
        touched) or not writable.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> ours = lambda p: (p / ".vsynth").exists()
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = claim_output_dir(Path(d) / "cues", ours, "a folder of cues")
    ...     _ = (out / "notes.txt").write_text("the user's")
    ...     try:
    ...         claim_output_dir(out, ours, "a folder of cues")
    ...     except ValueError as exc:
    ...         print(exc)
    /...cues: the folder holds files vsynth did not write (notes.txt); a folder of cues goes into a new or empty
    folder, or one vsynth wrote before: choose another output path
    """
    from .errors import VsynthError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise VsynthError(f"{path}: exists and is not a folder; {what} is a folder: choose another output path")
    if path.is_dir():
        entries = sorted(e.name for e in path.iterdir())
        if entries and not is_ours(path):
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise VsynthError(f"{path}: the folder holds files vsynth did not write ({shown}); {what} goes into a "
                              f"new or empty folder, or one vsynth wrote before: choose another output path")
    writable(path / "probe")
    return path


def replace_files(staged, dest, names, last: str) -> None:
    """Move the files ``names`` (``last`` among them, moved last: the marker that makes the folder whole) from
    folder ``staged`` into ``dest``, each by one atomic rename, and remove ``staged``. Other files in ``dest``
    are left as they are.

    Parameters
    ----------
    staged, dest : paths
        The folder written (as from :func:`staging_dir`) and the folder to fill (made if missing).
    names : list of str
        The files of ``staged`` to move.
    last : str
        The one to move last.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = Path(d) / "cues"
    ...     out.mkdir()
    ...     _ = (out / "notes.txt").write_text("the user's")
    ...     with staging_dir(out) as st:
    ...         _ = (st / "a.tsv").write_text("0.00 X")
    ...         _ = (st / ".vsynth").write_text("")
    ...         replace_files(st, out, ["a.tsv", ".vsynth"], last=".vsynth")
    ...     print(sorted(p.name for p in Path(d).iterdir()), sorted(p.name for p in out.iterdir()))
    ['cues'] ['.vsynth', 'a.tsv', 'notes.txt']
    """
    staged, dest = Path(staged), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for name in [n for n in names if n != last] + [last]:
        os.replace(staged / name, dest / name)
    shutil.rmtree(staged, ignore_errors=True)


@contextmanager
def staging_dir(dest):
    """A temporary folder beside ``dest`` to write a set of files into (for :func:`replace_files`); removed
    when the block ends, whatever happened.

    Parameters
    ----------
    dest : path
        The folder the files are for; its parent is made if missing, ``dest`` itself is not.

    Yields
    ------
    Path
        The empty temporary folder, ``.{dest name}.<random>.tmp`` in ``dest``'s parent (see
        :func:`replace_files` for its use).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     dest = Path(d) / "out" / "cues"
    ...     with staging_dir(dest) as st:
    ...         _ = (st / "a.tsv").write_text("0.00 X")
    ...         print(st.parent == dest.parent, st.name.startswith(".cues."), st.suffix)
    ...     print(st.exists(), dest.exists(), dest.parent.exists())
    True True .tmp
    False False True
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        with signals_held():
            tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp"))
        yield tmp
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_text(path, text: str, mode: int | None = None) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically (``mode``: as :func:`atomic_path`).

    Parameters
    ----------
    path : path
        The file; its folder is made if missing.
    text : str
    mode : int, optional
        The file's permissions (default: what the umask gives a new file).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     atomic_write_text(Path(d) / "a" / "b.txt", "one\\ntwo\\n")
    ...     print(repr((Path(d) / "a" / "b.txt").read_bytes()))
    b'one\\ntwo\\n'
    """
    with atomic_path(path, mode=mode) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


@contextmanager
def atomic_dir(path):
    """A temporary folder beside ``path`` to fill; it replaces ``path`` (modes as the umask gives new folders
    and files) when the block ends without an exception, and is removed otherwise. Only for folders wholly
    vsynth's own (an utterance of a corpus it writes).

    Parameters
    ----------
    path : path
        The folder to write or replace; its parent is made if missing.

    Yields
    ------
    Path
        The empty temporary folder.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     for name in ("old.npy", "new.npy"):
    ...         with atomic_dir(Path(d) / "utt") as tmp:
    ...             _ = (tmp / name).write_text("...")
    ...     print(sorted(p.name for p in Path(d).iterdir()), [p.name for p in (Path(d) / "utt").iterdir()])
    ['utt'] ['new.npy']
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        with signals_held():
            tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
        yield tmp
        fmode = file_mode()
        for d, _, files in os.walk(tmp):
            os.chmod(d, 0o777 & ~_umask())
            for f in files:
                os.chmod(os.path.join(d, f), fmode)
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            if old.exists():
                shutil.rmtree(old)
            with signals_held():         # never the old folder moved away and the new one not in its place
                os.replace(path, old)
                os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
