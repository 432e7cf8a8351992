"""The project's exception and warning hierarchy.

Every error that bad input can cause is a :class:`VsynthError` (a ``ValueError``), so a caller can catch the
whole family in one place and still tell the kinds apart.
"""

from __future__ import annotations


class VsynthError(ValueError):
    """Root of every error vsynth raises about its input.

    Parameters
    ----------
    message : str
        What was expected, what came in, where, and how to fix it.

    Examples
    --------
    >>> try:
    ...     raise VsynthError("utterance u1: its track must be (n_frames, n_dims), got shape (3,)")
    ... except ValueError as exc:                       # a VsynthError is a ValueError
    ...     print(exc)
    utterance u1: its track must be (n_frames, n_dims), got shape (3,)
    """


class FrontendError(VsynthError):
    """Text that the front end cannot turn into speech (empty, nothing speakable, ...).

    Its message as :class:`VsynthError`'s.

    Examples
    --------
    >>> issubclass(FrontendError, VsynthError)
    True
    """


class LabelFormatError(VsynthError):
    """A label file that does not follow its format.

    Parameters
    ----------
    message : str
        What was expected and what came in.
    path : str, optional
        The file (or a description of the source, such as ``"<string>"``).
    line : int, optional
        1-based line number where the problem was seen.

    Attributes
    ----------
    path, line
        As given; the message starts with ``path:line:`` (or ``path:``) where they are.

    Examples
    --------
    >>> str(LabelFormatError("expected 3 fields, got 2", "a.lab", 4))
    'a.lab:4: expected 3 fields, got 2'
    >>> LabelFormatError("empty file", "<string>").line is None
    True
    """

    def __init__(self, message: str, path: str | None = None, line: int | None = None):
        self.path = path
        self.line = line
        where = ""
        if path is not None:
            where = f"{path}:{line}: " if line is not None else f"{path}: "
        super().__init__(where + message)


class MediaError(VsynthError):
    """A video or audio file that cannot be read or written.

    Examples
    --------
    >>> from common.video import read_video
    >>> read_video("/nonexistent/x.mp4")
    Traceback (most recent call last):
    ...
    common.errors.MediaError: /nonexistent/x.mp4: video file not found
    """


class NoSpeech(VsynthError):
    """A recording with no speech in it (silence, or nothing recognised as speech).

    Examples
    --------
    >>> issubclass(NoSpeech, VsynthError)
    True
    """


class LipSyncError(VsynthError):
    """Input the lip-sync outputs cannot use (an unknown shape, a layout without lips).

    Its message as :class:`VsynthError`'s.

    Examples
    --------
    >>> issubclass(LipSyncError, ValueError)
    True
    """


class AAMError(VsynthError):
    """Input the AAM cannot use (bad landmarks, frames of the wrong size, a model of another corpus).

    Its message as :class:`VsynthError`'s.

    Examples
    --------
    >>> issubclass(AAMError, VsynthError)
    True
    """


class ModelFileError(VsynthError):
    """A saved model that is missing, truncated or from an incompatible version.

    Its message as :class:`VsynthError`'s.

    Examples
    --------
    >>> issubclass(ModelFileError, VsynthError)
    True
    """


class VsynthWarning(UserWarning):
    """Root of vsynth's warnings (a ``UserWarning``), issued with ``warnings.warn``.

    Parameters
    ----------
    message : str
        What vsynth changed or dropped, and where.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warnings.warn("spelled out: 'XJ9'", FrontendWarning)
    >>> [issubclass(w.category, VsynthWarning) for w in caught]
    [True]
    """


class FrontendWarning(VsynthWarning):
    """Text the front end changed or dropped to go on (unknown characters, spelled-out words, ...).

    Its message as :class:`VsynthWarning`'s.

    Examples
    --------
    >>> issubclass(FrontendWarning, VsynthWarning)
    True
    """


EXTRAS = {"sklearn": "train", "torch": "train", "pandas": "train", "hmmlearn": "train", "matplotlib": "train",
          "PIL": "train", "flask": "study", "waitress": "study", "sounddevice": "live", "websockets": "live",
          "mediapipe": "track", "espeakng_loader": "speech", "dask": "cluster"}
"""The packages of vsynth's optional extras (``pyproject.toml``), by the name they are imported as."""


def missing_extra(exc: ImportError) -> str | None:
    """What to install for a package an optional extra brings that is not installed (None: not one of them).

    Examples
    --------
    >>> missing_extra(ModuleNotFoundError("No module named 'torch'", name="torch"))
    "this needs torch, which vsynth's base install leaves out: pip install 'vsynth[train]'"
    >>> missing_extra(ModuleNotFoundError("No module named 'numpy'", name="numpy")) is None
    True
    """
    top = (getattr(exc, "name", None) or "").split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return None
    return f"this needs {top}, which vsynth's base install leaves out: pip install 'vsynth[{extra}]'"
