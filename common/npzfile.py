"""Model files as one ``.npz`` of arrays plus a JSON config and a sha256 checksum of both: no pickle, written
through a temporary file and a rename, and a truncated or altered file is refused with a clear error."""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .errors import ModelFileError
from .files import atomic_path


def _digest(cfg: str, arrays: dict) -> str:
    h = hashlib.sha256(cfg.encode())
    for k in sorted(arrays):
        h.update(k.encode())
        h.update(np.ascontiguousarray(arrays[k]).tobytes())
    return h.hexdigest()


def save_checked(path, config: dict, arrays: dict) -> None:
    """Write ``config`` (JSON) and ``arrays`` to ``path`` atomically, with a checksum.

    Parameters
    ----------
    path : path
        The ``.npz`` file; its folder is made if missing.
    config : dict
        JSON-serialisable values (stored with sorted keys).
    arrays : dict
        ``{name: array}``; names other than ``config`` and ``checksum``. No object arrays (no pickle).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_checked(Path(d) / "m.npz", {"k": 3}, {"w": np.arange(4)})
    ...     cfg, arrays = load_checked(Path(d) / "m.npz", "model", "train it again")
    >>> cfg, arrays["w"].tolist()
    ({'k': 3}, [0, 1, 2, 3])
    """
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    cfg = json.dumps(config, sort_keys=True)
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, config=np.array(cfg), checksum=np.array(_digest(cfg, arrays)), **arrays)


def stored_checksum(path) -> str | None:
    """The checksum a file written by :func:`save_checked` records (read alone, without the arrays), or None
    if it has none or cannot be read.

    Parameters
    ----------
    path : path

    Returns
    -------
    str or None
        The sha256 as 64 hexadecimal digits.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_checked(Path(d) / "m.npz", {}, {})
    ...     print(len(stored_checksum(Path(d) / "m.npz")), stored_checksum(Path(d) / "missing.npz"))
    64 None
    """
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            return str(z["checksum"])
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, zlib.error):
        return None


def load_checked(path, what: str, remedy: str) -> tuple[dict, dict]:
    """``(config, arrays)`` of a file written by :func:`save_checked`; ``what`` names the kind of file and
    ``remedy`` how to make a new one, for the error messages.

    Parameters
    ----------
    path : path
    what : str
        The kind of file (``"model"``).
    remedy : str
        How to make a new one (``"train it again"``).

    Returns
    -------
    config : dict
    arrays : dict
        ``{name: array}``, as saved.

    Raises
    ------
    ModelFileError
        If the file is missing, unreadable (truncated, not an npz) or its checksum does not match.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = Path(d) / "m.npz"
    ...     save_checked(path, {"k": 3}, {})
    ...     _ = path.write_bytes(path.read_bytes()[:100])           # truncated
    ...     try:
    ...         load_checked(path, "model", "train it again")
    ...     except ValueError as exc:
    ...         print(exc)
    /...m.npz: not a readable model file (...); it may be truncated: train it again
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            cfg_text, digest = str(z["config"]), str(z["checksum"])
            arrays = {k: z[k] for k in z.files if k not in ("config", "checksum")}
    except FileNotFoundError:
        raise ModelFileError(f"{path}: {what} file not found; {remedy}") from None
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise ModelFileError(f"{path}: not a readable {what} file ({exc}); it may be truncated: {remedy}") from None
    if _digest(cfg_text, arrays) != digest:
        raise ModelFileError(f"{path}: {what} file is corrupt (checksum mismatch); {remedy}")
    return json.loads(cfg_text), arrays
