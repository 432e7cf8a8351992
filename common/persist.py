"""One way to save and load every vsynth estimator, and scikit-learn Pipelines of them: a single checked
``.npz`` (:func:`common.npzfile.save_checked`: JSON plus arrays, a sha256 of both, no pickle).

The JSON describes the estimator as a tree::

    {"$estimator": {"class": "dnn.estimators:DNNRegressor", "params": {...}, "state": {...} | null}}

``params`` are the constructor's arguments (``get_params(deep=False)``); ``state`` is what ``fit`` learnt
(null for an unfitted estimator), as the class's ``_get_state()`` gives it. In both, values are JSON, or one
of these tagged forms: ``{"$array": key}`` (an array of the npz), ``{"$tuple": [...]}``, ``{"$estimator":
...}`` (a nested estimator, fitted or not), ``{"$pipeline": [[name, step], ...]}`` and ``{"$object": class,
"value": ...}`` (a small value object of vsynth's with ``_to_json`` / ``_from_json``, such as a viseme
map). Classes are only ever
imported from the packages of vsynth's own distribution (read from its installed metadata; in a source tree
that is not installed, the packages beside this one) or be scikit-learn's Pipeline, and must be
:class:`Persistent`, so loading a file runs no code of the file's choosing.

Classes that moved keep loading: a file names a class by the module it lived in when the file was written,
and :data:`MOVED` maps each module path that no longer exists to where its classes live now (the shipped
models and every cached model were written before the house moved in session 12).

A class takes part by subclassing :class:`Persistent` and implementing ``_get_state() -> dict`` and
``_set_state(state: dict)``; its ``save(path)`` and ``load(path)`` are this module's.
"""

from __future__ import annotations

import importlib
from functools import cache
from pathlib import Path

import numpy as np

from .errors import ModelFileError, VsynthError
from .npzfile import load_checked, save_checked

FORMAT = "vsynth-estimator"
FORMAT_VERSION = 1
MOVED = {
    "common.features": "common.features.linguistic",
    "common.audio_features": "common.features.audio",
    "common.visemes": "common.visemes.dynamic",
    "common.dvlabels": "common.visemes.labelling",
}
"""Old module path -> the module its classes are in now (see the module docstring)."""


def current_name(name: str) -> str:
    """A class name as files write it, ``module:qualname``, with its module moved where :data:`MOVED` says.

    Parameters
    ----------
    name : str

    Returns
    -------
    str

    Examples
    --------
    >>> current_name("common.features:LinguisticFeatures"), current_name("dnn.estimators:DNNRegressor")
    ('common.features.linguistic:LinguisticFeatures', 'dnn.estimators:DNNRegressor')
    """
    module, sep, qual = name.partition(":")
    return f"{MOVED.get(module, module)}{sep}{qual}"


@cache
def own_packages() -> tuple[str, ...]:
    """Module prefixes (``"pkg."``) of vsynth's distribution: the only modules a file may name.

    Returns
    -------
    tuple of str
        Sorted, each ending in ``"."``; computed once per process.

    Examples
    --------
    >>> "common." in own_packages(), all(p.endswith(".") for p in own_packages())
    (True, True)
    """
    from importlib import metadata

    try:
        top = metadata.distribution("vsynth").read_text("top_level.txt") or ""
    except metadata.PackageNotFoundError:
        top = ""
    names = top.split()
    root = Path(__file__).resolve().parents[1]
    if not names and 'name = "vsynth"' in ((root / "pyproject.toml").read_text(encoding="utf-8")
                                         if (root / "pyproject.toml").is_file() else ""):
        # a source tree that is not installed: the packages beside this one (never a site-packages folder,
        # which holds no vsynth pyproject.toml)
        names = [p.name for p in root.iterdir() if (p / "__init__.py").is_file()]
    return tuple(sorted(f"{n}." for n in names)) or (__name__.split(".")[0] + ".",)


class Persistent:
    """Mixin for estimators that :func:`save` writes (see the module docstring).

    A subclass implements ``_get_state() -> dict`` (what ``fit`` learnt, in the values the module docstring
    lists) and ``_set_state(state)`` (its inverse); it has no parameters or attributes of its own.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from common.framewise import FramewiseRidge               # a Persistent estimator
    >>> X = [np.eye(6, 3, dtype=np.float32)]
    >>> model = FramewiseRidge(alpha=0.5).fit(X, [X[0] @ np.ones((3, 5))])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     model.save(Path(d) / "ridge.npz")
    ...     back = FramewiseRidge.load(Path(d) / "ridge.npz")
    >>> back.alpha, bool(np.allclose(back.predict(X)[0], model.predict(X)[0]))
    (0.5, True)
    """

    def _get_state(self) -> dict:
        raise NotImplementedError

    def _set_state(self, state: dict) -> None:
        raise NotImplementedError

    def save(self, path) -> None:
        """Write the estimator (fitted or not) to one checked ``.npz``.

        Parameters
        ----------
        path : path
            The file (its folder is made if missing).
        """
        save(self, path)

    @classmethod
    def load(cls, path):
        """An estimator written by :meth:`save`; it must be a ``cls``.

        Parameters
        ----------
        path : path

        Returns
        -------
        cls
            The estimator, fitted if it was when saved.

        Raises
        ------
        ModelFileError
            If the file is missing, damaged, or holds another class.
        """
        return cls._as_own(load(path), path)

    @classmethod
    def _as_own(cls, est, path):
        if not isinstance(est, cls):
            raise ModelFileError(f"{path}: holds a {type(est).__name__}, not a {cls.__name__}")
        return est


def _is_fitted(est) -> bool:
    from sklearn.exceptions import NotFittedError
    from sklearn.utils.validation import check_is_fitted

    try:
        check_is_fitted(est)
        return True
    except NotFittedError:
        return False


class _Encoder:
    def __init__(self):
        self.arrays: dict[str, np.ndarray] = {}

    def value(self, v):
        from sklearn.pipeline import Pipeline

        if isinstance(v, Pipeline):
            return {"$pipeline": [[name, self.value(step)] for name, step in v.steps]}
        if isinstance(v, Persistent):
            return {"$estimator": self.estimator(v)}
        if hasattr(v, "fit") and hasattr(v, "get_params"):
            raise VsynthError(f"{type(v).__name__} cannot be saved: only vsynth's estimators and Pipelines of them")
        if hasattr(v, "_to_json") and type(v).__module__.startswith(own_packages()):
            cls = type(v)
            return {"$object": f"{cls.__module__}:{cls.__qualname__}", "value": self.value(v._to_json())}
        if isinstance(v, np.ndarray):
            key = f"a{len(self.arrays)}"
            self.arrays[key] = v
            return {"$array": key}
        if isinstance(v, tuple):
            return {"$tuple": [self.value(x) for x in v]}
        if isinstance(v, list):
            return [self.value(x) for x in v]
        if isinstance(v, dict):
            if not all(isinstance(k, str) for k in v):
                raise VsynthError(f"cannot save a dict with keys {sorted(map(repr, v))[:3]}: keys must be strings")
            return {k: self.value(x) for k, x in v.items()}
        if isinstance(v, (np.integer, np.floating, np.bool_)):
            return v.item()
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        raise VsynthError(f"cannot save a value of type {type(v).__name__}")

    def estimator(self, est) -> dict:
        cls = type(est)
        state = self.value(est._get_state()) if _is_fitted(est) else None
        return {"class": f"{cls.__module__}:{cls.__qualname__}",
                "params": self.value(est.get_params(deep=False)), "state": state}


def _class(name: str, where, values: bool = False):
    from sklearn.pipeline import Pipeline

    module, _, qual = current_name(name).partition(":")
    if not module.startswith(own_packages()):
        raise ModelFileError(f"{where}: names class {name!r}, which is not one of vsynth's")
    try:
        cls = getattr(importlib.import_module(module), qual)
    except (ImportError, AttributeError):
        raise ModelFileError(f"{where}: class {name!r} does not exist in this vsynth; the file is from another "
                             f"version, train it again") from None
    if values:
        if not (isinstance(cls, type) and hasattr(cls, "_from_json")):
            raise ModelFileError(f"{where}: {name!r} is not a vsynth value class")
        return cls
    if not (isinstance(cls, type) and (issubclass(cls, Persistent) or issubclass(cls, Pipeline))):
        raise ModelFileError(f"{where}: {name!r} is not a vsynth estimator")
    return cls


class _Decoder:
    def __init__(self, arrays: dict, where):
        self.arrays, self.where = arrays, where

    def value(self, v):
        if isinstance(v, list):
            return [self.value(x) for x in v]
        if not isinstance(v, dict):
            return v
        if "$array" in v:
            try:
                return self.arrays[v["$array"]]
            except KeyError:
                raise ModelFileError(f"{self.where}: array {v['$array']!r} is missing; the file is damaged") from None
        if "$tuple" in v:
            return tuple(self.value(x) for x in v["$tuple"])
        if "$pipeline" in v:
            from sklearn.pipeline import Pipeline

            return Pipeline([(name, self.value(step)) for name, step in v["$pipeline"]])
        if "$estimator" in v:
            return self.estimator(v["$estimator"])
        if "$object" in v:
            cls = _class(v["$object"], self.where, values=True)
            return cls._from_json(self.value(v["value"]))
        return {k: self.value(x) for k, x in v.items()}

    def estimator(self, d: dict):
        cls = _class(d.get("class", ""), self.where)
        try:
            est = cls(**self.value(d["params"]))
        except TypeError as exc:
            raise ModelFileError(f"{self.where}: the parameters of {d['class']} do not fit this vsynth ({exc}); "
                                 f"train the model again") from None
        if d.get("state") is not None:
            try:
                est._set_state(self.value(d["state"]))
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                if isinstance(exc, VsynthError):
                    raise
                raise ModelFileError(f"{self.where}: the fitted state of {d['class']} is incomplete ({exc!r}); "
                                     f"train the model again") from None
        return est


def save(est, path) -> None:
    """Write an estimator (or a Pipeline of them), fitted or not, to one checked ``.npz`` at ``path``.

    Parameters
    ----------
    est : Persistent or sklearn Pipeline of them
    path : path
        The file (its folder is made if missing).

    Raises
    ------
    VsynthError
        If ``est`` holds an estimator that is not vsynth's, or a value that cannot be saved.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from common.framewise import FramewiseRidge
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(FramewiseRidge(alpha=2.0), Path(d) / "m.npz")          # unfitted: parameters only
    ...     back = load(Path(d) / "m.npz")
    >>> back, hasattr(back, "n_dims_")
    (FramewiseRidge(alpha=2.0), False)
    """
    enc = _Encoder()
    tree = enc.value(est)
    save_checked(path, {"format": FORMAT, "format_version": FORMAT_VERSION, "estimator": tree}, enc.arrays)


def load(path):
    """The estimator saved at ``path`` by :func:`save`.

    Parameters
    ----------
    path : path

    Returns
    -------
    estimator or sklearn Pipeline
        As saved, fitted or not.

    Raises
    ------
    ModelFileError
        If the file is missing, damaged, of another format, or names a class that is not vsynth's.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from sklearn.pipeline import Pipeline
    >>> from common.framewise import FramewiseRidge
    >>> X = [np.eye(6, 3, dtype=np.float32)]
    >>> model = Pipeline([("model", FramewiseRidge(alpha=0.5).fit(X, [X[0] @ np.ones((3, 5))]))])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(model, Path(d) / "p.npz")
    ...     back = load(Path(d) / "p.npz")
    ...     try:
    ...         load(Path(d) / "missing.npz")
    ...     except ValueError as exc:                            # a ModelFileError
    ...         print(str(exc).split(": ", 1)[1])
    model file not found; train or build it again
    >>> back.named_steps["model"].alpha, bool(np.allclose(back.predict(X)[0], model.predict(X)[0]))
    (0.5, True)
    """
    path = Path(path)
    cfg, arrays = load_checked(path, "model", "train or build it again")
    return loaded(cfg, arrays, path)


def loaded(cfg: dict, arrays: dict, path):
    """The estimator of a checked file already read (``npzfile.load_checked``'s ``(config, arrays)``).

    Parameters
    ----------
    cfg : dict
        The file's JSON, with ``format``, ``format_version`` and ``estimator``.
    arrays : dict
        The file's arrays.
    path : path or str
        What the error messages name.

    Returns
    -------
    estimator or sklearn Pipeline

    Examples
    --------
    >>> try:
    ...     loaded({"format": "other"}, {}, "m.npz")
    ... except ValueError as exc:
    ...     print(exc)
    m.npz: not a vsynth model file of format vsynth-estimator v1 (found 'other' vNone); train or build it again
    """
    if cfg.get("format") != FORMAT or cfg.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"{path}: not a vsynth model file of format {FORMAT} v{FORMAT_VERSION} (found "
                             f"{cfg.get('format')!r} v{cfg.get('format_version')}); train or build it again")
    return _Decoder(arrays, path).value(cfg["estimator"])
