"""The Utterance data model: aligned tiers of phones, syllables, words and phrases on a frame grid.

Every tier is a tuple of :class:`Interval` with integer frame boundaries ``[start, end)`` at the
utterance's ``fps``. The phone tier covers the whole utterance, frame 0 to ``n_frames``, with pauses
(``sil``, ``sp``) as phones. Syllables, words and phrases cover only speech: each syllable is a run of
non-pause phones, each word a run of syllables, each phrase a run of words; pauses lie between words and
belong to none. A phrase ends at a pause or at the end of speech; its label says what ends it,
``"minor"`` (a short pause ``sp``, a comma) or ``"major"`` (silence ``sil``, a sentence end).
Optional tiers ``visemes`` (static) and ``dvs`` (dynamic visemes) cover the whole utterance, with
boundaries of their own.

Times in files are seconds (TextGrid), 100 ns units (HTK, HTS) or GRID units; :func:`to_frames` snaps
them onto the frame grid, keeping every interval at least one frame long.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..errors import VsynthError
from ..phones import PAUSES, SHORT_PAUSE, SILENCE, check_phone, is_vowel
from ..syllables import syllabify


@dataclass(frozen=True)
class Interval:
    """A labelled span of frames ``[start, end)``; ``stress`` is set on vowel phones and syllables.

    Parameters
    ----------
    label : str
        A phone, a word's text, ``"minor"``/``"major"`` for a phrase, a viseme name; empty for syllables.
    start, end : int
        Frames, ``end`` exclusive.
    stress : int, optional
        CMUdict stress 0/1/2 of a vowel or syllable; None elsewhere.

    Attributes
    ----------
    n_frames : int
        ``end - start``.

    Examples
    --------
    >>> Interval("ay", 2, 5, 1).n_frames
    3
    """

    label: str
    start: int
    end: int
    stress: int | None = None

    @property
    def n_frames(self) -> int:
        return self.end - self.start


def to_frames(times, fps: float, n_frames: int | None = None, what: str = "interval",
              balanced: bool = False) -> np.ndarray:
    """Snap increasing boundary times (seconds) to frames, keeping each interval at least one frame.

    Parameters
    ----------
    times : array-like of float, (n_intervals + 1,)
        Boundaries, the first usually 0.
    fps : float
        Frame rate.
    n_frames : int, optional
        If given, the last boundary is set to it (the label must fit the frames it describes).
    balanced : bool
        Where rounding leaves intervals without a frame, the default pushes the following boundaries later
        (and, at the end, earlier): a run of short intervals can then drift several frames from its times.
        ``balanced`` instead moves boundaries both ways so that the largest distance of any boundary from
        its time is the smallest possible (then each boundary as near its rounded time as that allows).
        Both give the rounded times when those are already valid. Labels of the corpora are snapped the
        default way (their caches were built so); the audio paths (alignment, recognition, espeak-ng's
        events) use ``balanced``.

    Returns
    -------
    ndarray of int, (n_intervals + 1,)
        Strictly increasing frame boundaries.

    Raises
    ------
    VsynthError
        For fewer than two boundaries, times that are not finite or decrease, or more intervals than frames.

    Examples
    --------
    >>> t = [0, 0.03, 0.03, 0.03, 0.03, 0.1]                  # three empty intervals at 100 fps
    >>> to_frames(t, 100).tolist(), to_frames(t, 100, balanced=True).tolist(), to_frames(t[:2], 100, 5).tolist()
    ([0, 3, 4, 5, 6, 10], [0, 2, 3, 4, 5, 10], [0, 5])
    """
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise VsynthError(f"{what}: need at least two boundaries")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise VsynthError(f"{what}: boundaries must be finite and non-decreasing")
    f = np.rint(t * fps).astype(np.int64)
    if n_frames is not None:
        f[-1] = n_frames
    n = len(f) - 1
    if f[-1] - f[0] < n:
        raise VsynthError(f"{what}: {n} intervals cannot each get a frame in {f[-1] - f[0]} frames at "
                          f"{fps:g} fps")
    if np.all(np.diff(f) >= 1):
        return f
    rounded = f.copy()
    # forward pass: at least one frame each (the end stays where n_frames puts it); backward pass: do not
    # run past the end
    for i in range(1, n + 1 if n_frames is None else n):
        f[i] = max(f[i], f[i - 1] + 1)
    for i in range(n - 1, -1, -1):
        f[i] = min(f[i], f[i + 1] - 1)
    return _balanced_frames(t * fps, rounded, f) if balanced else f


def _balanced_frames(x: np.ndarray, rounded: np.ndarray, pushed: np.ndarray) -> np.ndarray:
    """Strictly increasing integer boundaries, with the ends of ``pushed`` (the default rule's result), that
    minimise the largest ``|f_i - x_i|`` of the inner ones: bisection on that distance D (for a D the
    feasible values of each boundary are ``[x_i - D, x_i + D]`` narrowed by one frame per interval from both
    ends; ``pushed`` is feasible at its own largest error), then, within those bounds, each boundary as near
    its ``rounded`` time as the one before it allows."""
    n = len(x) - 1
    first, last = int(pushed[0]), int(pushed[-1])  # the default rule may have moved the end

    def bounds(D):
        lo = np.ceil(x - D - 1e-9).astype(np.int64)
        hi = np.floor(x + D + 1e-9).astype(np.int64)
        lo[0] = hi[0] = first
        lo[-1] = hi[-1] = last
        for i in range(1, n + 1):
            lo[i] = max(lo[i], lo[i - 1] + 1)
        for i in range(n - 1, -1, -1):
            hi[i] = min(hi[i], hi[i + 1] - 1)
        return lo, hi, bool(np.all(lo <= hi))

    inner = np.abs(pushed - x)[1:-1]
    a, b = 0.0, float(inner.max()) + 1e-6 if n > 1 else 0.0
    while b - a > 1e-3:
        mid = (a + b) / 2
        a, b = (a, mid) if bounds(mid)[2] else (mid, b)
    lo, hi, ok = bounds(b)
    assert ok
    f = np.empty(n + 1, np.int64)
    f[0] = first
    for i in range(1, n + 1):
        f[i] = min(max(int(rounded[i]), lo[i], f[i - 1] + 1), hi[i])
    return f


@dataclass(frozen=True)
class Utterance:
    """One utterance: tiers on a frame grid (see the module docstring).

    Parameters
    ----------
    id : str
    fps : float
    phones, syllables, words, phrases : tuple of Interval
    text : str
        The transcript, as given.
    visemes, dvs : tuple of Interval, optional
    reference : float array ``(n_frames, n_dims)``, optional
        The AAM track the utterance's dynamic visemes are read from: for a corpus utterance, its real
        video's (the paper's reference DVs); in a predicted-DV system, the track its first stage
        synthesised. Not a label: not compared, not written to label files.
    audio : int16 array ``(n_samples,)``, optional
        The utterance's recording, mono at 16 kHz, for the systems that map sound to motion
        (:class:`common.features.audio.AudioFeatures`). Not a label either.

    Attributes
    ----------
    n_frames : int
        The end of the last phone.
    duration : float
        ``n_frames / fps``, seconds.
    parents : dict of str to int array ``(n_phones,)``
        Per phone, the index of its ``"syllable"``, ``"word"`` and ``"phrase"`` (-1 for pauses).
    phone_at_frame : int array ``(n_frames,)``
        Per frame, the index of its phone.

    Raises
    ------
    VsynthError
        If the tiers do not nest as the module docstring says, or ``fps``, ``reference`` do not fit.

    Examples
    --------
    >>> utt = Utterance.from_alignment("u", 100, [Interval("hi", 1, 3), Interval("yo", 4, 6)],
    ...     [Interval("sil", 0, 1), Interval("hh", 1, 2), Interval("ay", 2, 3, 1), Interval("sp", 3, 4),
    ...      Interval("y", 4, 5), Interval("ow", 5, 6, 2), Interval("sil", 6, 7)])
    >>> utt.n_frames, utt.duration, [(p.label, p.start, p.end) for p in utt.phrases]
    (7, 0.07, [('minor', 1, 3), ('major', 4, 6)])
    >>> utt.parents["word"].tolist(), utt.frame_index("words").tolist(), [p.label for p in utt.word_phones(1)]
    ([-1, 0, 0, -1, 1, 1, -1], [-1, 0, 0, -1, 1, 1, -1], ['y', 'ow'])
    >>> utt.with_tier("visemes", [Interval("V_sil", 0, 7)]).visemes[0].label
    'V_sil'
    """

    id: str
    fps: float
    phones: tuple[Interval, ...]
    syllables: tuple[Interval, ...]
    words: tuple[Interval, ...]
    phrases: tuple[Interval, ...]
    text: str = ""
    visemes: tuple[Interval, ...] | None = None
    dvs: tuple[Interval, ...] | None = None
    reference: np.ndarray | None = field(default=None, compare=False, repr=False)
    audio: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        for name in ("phones", "syllables", "words", "phrases", "visemes", "dvs"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, tuple):
                object.__setattr__(self, name, tuple(value))
        if not self.fps or not np.isfinite(self.fps) or self.fps <= 0:
            raise VsynthError(f"utterance {self.id}: fps must be positive, got {self.fps}")
        self._validate()
        if self.reference is not None:
            ref = np.asarray(self.reference, dtype=np.float32)
            if ref.ndim != 2 or len(ref) != self.n_frames:
                self._fail(f"its reference track has shape {ref.shape}, expected ({self.n_frames}, n_dims)")
            object.__setattr__(self, "reference", ref)

    # --- validation -------------------------------------------------------------------------------
    def _fail(self, msg: str):
        raise VsynthError(f"utterance {self.id}: {msg}")

    def _validate(self):
        ph = self.phones
        if not ph:
            self._fail("has no phones")
        if ph[0].start != 0:
            self._fail(f"phones start at frame {ph[0].start}, expected 0")
        for a, b in zip(ph, ph[1:]):
            if a.end != b.start:
                self._fail(f"phones {a.label!r} and {b.label!r} are not contiguous "
                           f"(frame {a.end} vs {b.start})")
        for p in ph:
            if p.end <= p.start:
                self._fail(f"phone {p.label!r} at frame {p.start} is empty")
            try:
                check_phone(p.label)
            except VsynthError as exc:
                self._fail(f"frame {p.start}: {exc}")
        self._check_cover(self.syllables, "syllables", [p for p in ph if p.label not in PAUSES])
        self._check_cover(self.words, "words", self.syllables)
        self._check_cover(self.phrases, "phrases", self.words)
        for p in self.phrases:
            if p.label not in ("minor", "major"):
                self._fail(f"phrase label {p.label!r} at frame {p.start}: expected 'minor' or 'major'")
        for name in ("visemes", "dvs"):
            tier = getattr(self, name)
            if tier is not None:
                if not tier or tier[0].start != 0 or tier[-1].end != self.n_frames or any(
                        a.end != b.start or a.end <= a.start for a, b in zip(tier, tier[1:])):
                    self._fail(f"{name} tier must cover frames 0-{self.n_frames} contiguously")

    def _check_cover(self, tier, name, parts):
        """Each interval of ``tier`` must be a contiguous run of whole ``parts``, and cover them all."""
        starts = {p.start: i for i, p in enumerate(parts)}
        ends = {p.end: i for i, p in enumerate(parts)}
        nxt = 0
        for iv in tier:
            if iv.start not in starts or iv.end not in ends:
                self._fail(f"{name[:-1]} {iv.label!r} at frames {iv.start}-{iv.end} does not start and "
                           f"end on the boundaries of its parts")
            i, j = starts[iv.start], ends[iv.end]
            if i != nxt or j < i:
                self._fail(f"{name} do not cover their parts in order at frame {iv.start}")
            if any(parts[k].end != parts[k + 1].start for k in range(i, j)):
                self._fail(f"{name[:-1]} {iv.label!r} at frame {iv.start} spans a pause")
            nxt = j + 1
        if nxt != len(parts):
            self._fail(f"{name} cover {nxt} of {len(parts)} parts")

    # --- derived structure ------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.phones[-1].end

    @property
    def duration(self) -> float:
        return self.n_frames / self.fps

    @cached_property
    def parents(self) -> dict[str, np.ndarray]:
        """Per phone, the index of its syllable, word and phrase (-1 for pauses)."""
        starts = np.array([p.start for p in self.phones])
        out = {}
        for name, tier in (("syllable", self.syllables), ("word", self.words), ("phrase", self.phrases)):
            out[name] = _containing(tier, starts)
        return out

    @cached_property
    def phone_at_frame(self) -> np.ndarray:
        """For each frame, the index of its phone, (n_frames,)."""
        return self.frame_index("phones")

    def frame_index(self, tier: str = "phones") -> np.ndarray:
        """For each frame, the index of the interval of ``tier`` that holds it, (n_frames,).

        Parameters
        ----------
        tier : str
            ``"phones"``, ``"syllables"``, ``"words"``, ``"phrases"``, ``"visemes"`` or ``"dvs"``.

        Returns
        -------
        int array ``(n_frames,)``
            -1 on frames no interval holds (pauses, for syllables, words and phrases).
        """
        ivs = getattr(self, tier)
        if ivs is None:
            raise VsynthError(f"utterance {self.id} has no {tier} tier")
        out = np.full(self.n_frames, -1, dtype=np.int64)
        for k, iv in enumerate(ivs):
            out[iv.start:iv.end] = k
        return out

    def with_tier(self, name: str, intervals) -> "Utterance":
        """A copy with tier ``name`` (``"visemes"`` or ``"dvs"``) replaced.

        Parameters
        ----------
        name : str
        intervals : iterable of Interval
            Covering the utterance contiguously (checked).

        Returns
        -------
        Utterance
        """
        if name not in ("visemes", "dvs"):
            raise VsynthError(f"tier {name!r} cannot be replaced; build a new Utterance instead")
        return replace(self, **{name: tuple(intervals)})

    def with_reference(self, track) -> "Utterance":
        """A copy whose ``reference`` track is ``track`` ``(n_frames, n_dims)`` (None removes it).

        Parameters
        ----------
        track : array ``(n_frames, n_dims)`` or None
            Stored as float32.

        Returns
        -------
        Utterance
        """
        return replace(self, reference=track)

    def with_audio(self, samples) -> "Utterance":
        """A copy carrying its recording ``samples`` (mono int16 at 16 kHz; None removes it).

        Parameters
        ----------
        samples : int16 array ``(n_samples,)`` or None

        Returns
        -------
        Utterance
        """
        if samples is not None:
            samples = np.asarray(samples)
            if samples.ndim != 1 or samples.dtype != np.int16:
                self._fail(f"its audio must be mono int16 samples at 16 kHz, got {samples.dtype} {samples.shape}")
        return replace(self, audio=samples)

    def word_phones(self, k: int) -> list[Interval]:
        """The phones of word ``k``.

        Parameters
        ----------
        k : int
            Index into ``words``.

        Returns
        -------
        list of Interval
        """
        idx = np.flatnonzero(self.parents["word"] == k)
        return [self.phones[i] for i in idx]

    # --- construction -----------------------------------------------------------------------------
    @classmethod
    def from_alignment(cls, id: str, fps: float, words, phones, text: str = "",
                       visemes=None, dvs=None) -> "Utterance":
        """Build an utterance from word and phone tiers, deriving syllables and phrases.

        Parameters
        ----------
        id : str
        fps : float
        words : list of Interval
            Word intervals (frames); pauses between them are not listed.
        phones : list of Interval
            All phones, covering the utterance, pauses included, vowels with stress (``None`` -> 0).
        text : str
        visemes, dvs : tuple of Interval, optional

        Returns
        -------
        Utterance

        Notes
        -----
        Syllables come from :func:`~common.syllables.syllabify` within each word; a syllable's stress is
        its vowel's. Phrases end at each pause between words: at ``sp`` a minor phrase, at ``sil`` a
        major one; the last phrase is major.
        """
        phones = tuple(Interval(p.label, p.start, p.end,
                                (p.stress if p.stress is not None else 0) if is_vowel(p.label) else None)
                       for p in phones)
        syllables: list[Interval] = []
        phone_word = _containing(words, np.array([p.start for p in phones]))
        members: dict[int, list[Interval]] = {}
        for p, k in zip(phones, phone_word):
            members.setdefault(int(k), []).append(p)
        for k, w in enumerate(words):
            inner = members.get(k, [])
            if not inner or inner[0].start != w.start or inner[-1].end != w.end:
                raise VsynthError(f"utterance {id}: word {w.label!r} at frames {w.start}-{w.end} does not "
                                  f"start and end on phone boundaries")
            if any(p.label in PAUSES for p in inner):
                raise VsynthError(f"utterance {id}: word {w.label!r} at frame {w.start} contains a pause")
            for a, b in syllabify([p.label for p in inner]):
                stress = max((p.stress for p in inner[a:b] if p.stress is not None), default=0)
                syllables.append(Interval("", inner[a].start, inner[b - 1].end, stress))
        phrases: list[Interval] = []
        phone_at = {p.start: i for i, p in enumerate(phones)}
        start = None
        for k, w in enumerate(words):
            if start is None:
                start = w.start
            if k + 1 == len(words):
                phrases.append(Interval("major", start, w.end))
            elif words[k + 1].start != w.end:
                i, gap = phone_at[w.end], []
                while phones[i].start < words[k + 1].start:
                    gap.append(phones[i].label)
                    i += 1
                phrases.append(Interval("major" if SILENCE in gap or SHORT_PAUSE not in gap else "minor",
                                        start, w.end))
                start = None
        return cls(id=id, fps=fps, phones=phones, syllables=tuple(syllables), words=tuple(words),
                   phrases=tuple(phrases), text=text, visemes=visemes, dvs=dvs)


def _containing(tier, starts: np.ndarray) -> np.ndarray:
    """For each frame in ``starts``, the index of the interval of ``tier`` holding it, or -1."""
    if not tier:
        return np.full(len(starts), -1, dtype=np.int64)
    t0 = np.array([iv.start for iv in tier])
    t1 = np.array([iv.end for iv in tier])
    k = np.searchsorted(t0, starts, side="right") - 1
    inside = (k >= 0) & (starts < t1[np.maximum(k, 0)])
    return np.where(inside, k, -1).astype(np.int64)
