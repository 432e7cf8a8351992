"""Shared pieces of the label readers: reading text files and turning timed tiers into an Utterance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import LabelFormatError, VsynthError
from ..phones import SHORT_PAUSE, SILENCE, split_stress
from .model import Interval, Utterance, to_frames

PAUSE_LABELS = {"": SILENCE, "sil": SILENCE, "sp": SHORT_PAUSE, "spn": SILENCE, "pau": SILENCE,
                "<eps>": SILENCE, "sil_s": SILENCE, "h#": SILENCE}
"""Labels read as pauses in phone tiers (MFA writes ``""`` or ``spn``, HTS ``pau``)."""


def read_text(path) -> str:
    """The text of a label file; UTF-8 (byte-order mark or not) or UTF-16 with one (Praat writes both).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    str

    Raises
    ------
    LabelFormatError
        If the file cannot be read or is not UTF-8 / UTF-16 (naming the line of the first bad byte).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "a.lab").write_bytes("0 1 sil\\n".encode("utf-16"))
    ...     read_text(pathlib.Path(d, "a.lab"))
    '0 1 sil\\n'
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise LabelFormatError(f"cannot read file: {exc.strerror or exc}", str(path)) from None
    try:
        if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
            return raw.decode("utf-16")
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise LabelFormatError(f"not UTF-8 or UTF-16 text (byte {exc.start})", str(path), line) from None


def phone_label(label: str, where: str, line: int | None) -> tuple[str, int | None]:
    """A phone label from a file (``AH0``, ``ah``, ``sil``, ``""``) -> ``(phone, stress)``.

    Parameters
    ----------
    label : str
        Any case; pause labels by :data:`PAUSE_LABELS`.
    where, line
        The file and line, for messages.

    Returns
    -------
    (str, int or None)
        The phone (lower case, no digit) and its stress: None for pauses and consonants, 0 for a vowel
        without a digit.

    Raises
    ------
    LabelFormatError
        For an unknown phone or a stress digit on a consonant.

    Examples
    --------
    >>> [phone_label(lab, "<example>", 1) for lab in ("AH1", "ah", "", "pau")]
    [('ah', 1), ('ah', 0), ('sil', None), ('sil', None)]
    """
    key = label.strip().lower()
    if key in PAUSE_LABELS:
        return PAUSE_LABELS[key], None
    try:
        return split_stress(key)
    except VsynthError as exc:
        raise LabelFormatError(f"phone {label!r}: {exc}", where, line) from None


def utterance_from_times(id: str, fps: float, phones, words, where: str, text: str = "",
                         n_frames: int | None = None, extra_tiers: dict | None = None,
                         balanced: bool = False) -> Utterance:
    """Build an :class:`Utterance` from timed tiers in seconds.

    Parameters
    ----------
    id : str
    fps : float
        Frame rate of the utterance's grid.
    phones : list of (start, end, label, line)
        Contiguous phone intervals; pauses by :data:`PAUSE_LABELS`. A gap before the first phone or
        between phones is read as silence.
    words : list of (start, end, text, line)
        Word intervals; each must start and end on phone boundaries (within 0.1 ms). Empty and pause
        labels are skipped.
    where : str
        The file, for messages.
    text : str
        The transcript, stored on the utterance.
    n_frames : int, optional
        Force the last boundary to this frame (e.g. the video's length).
    extra_tiers : dict, optional
        ``"visemes"`` / ``"dvs"`` -> list of (start, end, label, line), covering the utterance.
    balanced : bool
        Snap the phone boundaries with :func:`~common.labels.to_frames`'s ``balanced`` rule.

    Returns
    -------
    Utterance
        Consecutive silences merged into one; syllables and phrases derived by
        :meth:`~common.labels.Utterance.from_alignment`.

    Raises
    ------
    LabelFormatError
        For overlapping or reversed intervals, unknown phones, words off the phone boundaries, or intervals
        that cannot each get a frame.

    Examples
    --------
    >>> utt = utterance_from_times("u", 100, [(0.1, 0.2, "HH", 1), (0.2, 0.35, "AY1", 2)], [(0.1, 0.35, "hi", 1)],
    ...                            "<example>")      # the gap before the first phone becomes silence
    >>> [(p.label, p.start, p.end) for p in utt.phones], [(w.label, w.start, w.end) for w in utt.words]
    ([('sil', 0, 10), ('hh', 10, 20), ('ay', 20, 35)], [('hi', 10, 35)])
    """
    if not phones:
        raise LabelFormatError("no phone intervals", where)
    filled = []
    t = 0.0
    for s, e, lab, line in phones:
        if e < s:
            raise LabelFormatError(f"interval ends ({e}) before it starts ({s})", where, line)
        if s > t + 1e-6:
            filled.append((t, s, "", line))
        elif s < t - 1e-6:
            raise LabelFormatError(f"phone {lab!r} starts at {s} s, before the previous one ends ({t} s)",
                                   where, line)
        if e - s > 1e-9:
            filled.append((s, e, lab, line))
        t = max(t, e)
    merged = []
    for s, e, lab, line in filled:
        ph, st = phone_label(lab, where, line)
        if merged and ph == SILENCE and merged[-1][2] == SILENCE:
            merged[-1] = (merged[-1][0], e, SILENCE, None, merged[-1][4])
            continue
        merged.append((s, e, ph, st, line))
    times = np.array([m[0] for m in merged] + [merged[-1][1]])
    try:
        frames = to_frames(times, fps, n_frames, what=f"{where}", balanced=balanced)
    except VsynthError as exc:
        raise LabelFormatError(str(exc).split(": ", 1)[-1], where) from None
    phone_iv = [Interval(ph, int(frames[i]), int(frames[i + 1]), st) for i, (_, _, ph, st, _) in enumerate(merged)]
    word_iv = []
    for s, e, lab, line in words:
        if not lab.strip() or lab.strip().lower() in PAUSE_LABELS:
            continue
        a, b = _boundary(times, s, where, line, lab), _boundary(times, e, where, line, lab)
        if b <= a:
            raise LabelFormatError(f"word {lab!r} spans no phone", where, line)
        word_iv.append(Interval(lab.strip(), int(frames[a]), int(frames[b])))
    tiers = {}
    for name, ivs in (extra_tiers or {}).items():
        if ivs:
            edges = np.array([iv[0] for iv in ivs] + [ivs[-1][1]])
            f = to_frames(edges, fps, phone_iv[-1].end, what=f"{where} tier {name}")
            tiers[name] = tuple(Interval(iv[2], int(f[i]), int(f[i + 1])) for i, iv in enumerate(ivs))
    try:
        return Utterance.from_alignment(id, fps, word_iv, phone_iv, text=text, **tiers)
    except LabelFormatError:
        raise
    except VsynthError as exc:
        raise LabelFormatError(str(exc), where) from None


def _boundary(times: np.ndarray, t: float, where: str, line, label) -> int:
    k = int(np.searchsorted(times, t))
    if k > 0 and (k == len(times) or abs(times[k - 1] - t) < abs(times[k] - t)):
        k -= 1
    if abs(times[k] - t) > 1e-4:
        raise LabelFormatError(f"word {label!r} boundary at {t} s is not a phone boundary", where, line)
    return k
