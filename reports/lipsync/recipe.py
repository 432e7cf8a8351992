"""What a sound model is trained on, beyond the corpus's own clips, so that it hears voices other than the
corpus speaker's: perturbed copies of the clips (:mod:`common.speech.perturb`: speed, a band, a room,
noise, gain) and synthetic voices (:mod:`common.speech.voices`) speaking the same transcripts, their sound
paired with the corpus speaker's tracked motion time-warped onto it.

The warp: our forced alignment (:func:`common.speech.timing.align_transcript`, speaker-independent) times the
same phones in the speaker's recording and in the voice's (one transcript, one front end: one phone
sequence); each voice frame takes the speaker's track at the matching time, linear within a phone, the
silence before the first phone and after the last shifted with it. A clip whose alignment fails is left
out (and counted). Only the split's own transcripts are spoken: the training split's for training, the
validation split's for early stopping; the test split's never.

Synthesis and alignment are cached (``CACHE/voices/``, keyed by the voice, the text and :data:`VERSION`);
perturbation is drawn from ``seed`` and the clip's index, so a recipe gives the same data every time.
:func:`extend` is what :func:`reports.model_folder.train` calls (its ``extend=``).
"""

from __future__ import annotations

import hashlib
import json
import zlib
from dataclasses import asdict, dataclass, field
from fractions import Fraction

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.files import as_cache, atomic_path
from common.speech.perturb import padded, perturbed
from common.workers import process_pool

VERSION = 1
"""Of the cached synthesis and alignment (raise it when either changes)."""
TRAIN_VOICES = ("espeak:en-us", "espeak:en-gb-x-rp", "espeak:en-us+f2", "flite:kal16", "flite:rms")
"""The synthetic voices the shipped sound models train on."""
PAD = (0.2, 0.6)
"""Seconds of a quiet room put before and after a synthetic voice's line (drawn per clip): engines start and
stop on the speech, recordings do not."""
HELD_OUT = ("flite:slt", "flite:awb", "espeak:en-us+f3", "festival:cmu_us_slt_arctic_hts")
"""Voices no shipped model trains on: what ``bench/unseen_voices.py`` measures them on."""


@dataclass(frozen=True)
class Recipe:
    """The extra training data: ``copies`` perturbed copies of every corpus clip, the ``voices`` speaking
    every transcript (each clip perturbed too with ``perturb_voices``), drawn from ``seed``; and the sound
    features' ``normalise`` (:class:`common.features.audio.AudioFeatures`: ``corpus`` or ``running``)."""

    voices: tuple = ()
    copies: int = 0
    perturb_voices: bool = False
    seed: int = 0
    normalise: str = "corpus"
    jobs: int = field(default=2, compare=False)

    @classmethod
    def from_info(cls, info: dict | None) -> "Recipe | None":
        """The recipe of an :meth:`info` (a trained system's ``system.json`` ``recipe``), or None for none."""
        if not info:
            return None
        return cls(**{**info, "voices": tuple(info.get("voices", ()))})

    def name(self) -> str:
        """A short name of the recipe for folder names: ``recipe-`` and a hash of :meth:`info`."""
        return "recipe-" + hashlib.sha256(json.dumps(self.info(), sort_keys=True).encode()).hexdigest()[:10]

    def params(self) -> dict:
        """What :func:`reports.model_folder.train` sets on the estimator (its ``params=``)."""
        return {} if self.normalise == "corpus" else {"features__normalise": self.normalise}

    def info(self) -> dict:
        d = asdict(self)
        d.pop("jobs")
        d["voices"] = list(self.voices)
        return d

    def extender(self, cache=None, log=print):
        """The ``extend`` of :func:`reports.model_folder.train` for this recipe (its ``info`` the recipe's)."""
        def ext(split, X, y):
            return extend(self, split, X, y, cache=cache, log=log)
        ext.info = self.info()
        return ext


SHIPPED_RECIPE = Recipe(voices=TRAIN_VOICES, copies=1, perturb_voices=True, normalise="running")
"""What the shipped lip-sync models train on (:mod:`reports.lipsync.build`): chosen by
``bench/sound_recipes.py`` on the held-out voices (see the lab notebook)."""


def _key(voice: str, text: str) -> str:
    return hashlib.sha256(f"{VERSION}\0{voice}\0{text}".encode()).hexdigest()[:20]


def _aligned(samples, text: str, uid: str):
    """Our alignment of ``samples`` to ``text``: ``(phones, words)`` as :func:`align_transcript` gives them,
    or None where it fails."""
    from common.speech.timing import align_transcript

    try:
        return align_transcript(samples, text, id=uid)
    except VsynthError:
        return None


def _spoken(job):
    """Worker: ``(samples, phones, words)`` of a voice saying a transcript (cached), or None."""
    voice, uid, text, root = job
    from pathlib import Path

    path = Path(root) / "voices" / voice.replace(":", "_") / f"{_key(voice, text)}.npz"
    if path.is_file():
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            return (z["samples"], meta["phones"], meta["words"]) if meta["ok"] else None
    from common.speech.voices import synthesise

    samples = synthesise(voice, text)[0]
    got = _aligned(samples, text, uid)
    meta = {"ok": got is not None, "phones": got[0] if got else [], "words": got[1] if got else []}
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, samples=samples, meta=json.dumps(meta))
    return (samples, meta["phones"], meta["words"]) if got else None


def _speaker(job):
    """Worker: the corpus speaker's own recording aligned (cached like a voice's)."""
    uid, text, samples, root = job
    from pathlib import Path

    path = Path(root) / "voices" / "corpus" / f"{_key(uid, text)}.npz"
    if path.is_file():
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            return (meta["phones"], meta["words"]) if meta["ok"] else None
    got = _aligned(samples, text, uid)
    meta = {"ok": got is not None, "phones": got[0] if got else [], "words": got[1] if got else []}
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, meta=json.dumps(meta))
    return got


def time_map(src_phones, dst_phones, src_dur: float, dst_dur: float):
    """``t_dst -> t_src``: piecewise linear through the phones' starts and ends (the same phones, in the
    same order, in both), the times before the first and after the last shifted with them; None if the
    phone sequences differ.

    Examples
    --------
    >>> src = [(0.5, 0.6, "b", None), (0.6, 0.9, "ih1", None)]
    >>> dst = [(0.2, 0.4, "b", None), (0.4, 1.0, "ih1", None)]
    >>> f = time_map(src, dst, 1.2, 1.5)
    >>> [round(float(v), 3) for v in f(np.array([0.0, 0.3, 0.7, 1.2]))]
    [0.3, 0.55, 0.75, 1.1]
    """
    s = [p for p in src_phones if p[2] != "sil"]
    d = [p for p in dst_phones if p[2] != "sil"]
    if not s or [p[2] for p in s] != [p[2] for p in d]:
        return None
    xs = np.array([v for p in d for v in (p[0], p[1])], float)
    ys = np.array([v for p in s for v in (p[0], p[1])], float)
    xs, ys = np.maximum.accumulate(xs), np.maximum.accumulate(ys)

    def f(t):
        t = np.asarray(t, float)
        out = np.interp(t, xs, ys)
        out = np.where(t < xs[0], ys[0] - (xs[0] - t), out)
        out = np.where(t > xs[-1], ys[-1] + (t - xs[-1]), out)
        return np.clip(out, 0.0, src_dur)
    return f


def resampled(track: np.ndarray, fps: float, times: np.ndarray) -> np.ndarray:
    """The track (one row per frame at ``fps``, frame ``k`` at ``(k + 0.5) / fps``) at ``times``, linearly."""
    centres = (np.arange(len(track)) + 0.5) / fps
    return np.stack([np.interp(times, centres, track[:, j]) for j in range(track.shape[1])], 1)


@dataclass
class Clip:
    """A clip the recipe makes: its sound, our alignment's phones and words (seconds), and ``to_source``, the
    map from its time to the corpus clip's (``source``, an index into the split) whose track it takes."""

    id: str
    text: str
    samples: np.ndarray
    phones: list
    words: list
    to_source: object
    source: int

    @property
    def duration(self) -> float:
        return len(self.samples) / RATE


def _sped(clip: Clip, rng, beds) -> Clip:
    """``clip`` perturbed (:func:`common.speech.perturb.perturbed`), its times and map scaled with the speed."""
    samples, factor = perturbed(clip.samples, rng, beds)
    scale, fac, g = float(Fraction(1) / factor), float(factor), clip.to_source
    return Clip(clip.id, clip.text, samples, [(a * scale, b * scale, lab, x) for a, b, lab, x in clip.phones],
                [(a * scale, b * scale, lab, x) for a, b, lab, x in clip.words], lambda t: g(t * fac), clip.source)


def clips(recipe: Recipe, split: str, X: list, cache=None, log=print) -> list[Clip]:
    """The clips the recipe adds to a corpus split's utterances ``X`` (with their recordings), in order: the
    perturbed copies of each, then each voice's (see the module docstring); the counts said to ``log``."""
    if not recipe.voices and not recipe.copies:
        return []
    root, jobs = str(as_cache(cache).root), max(1, int(recipe.jobs))
    pool = process_pool(jobs) if jobs > 1 else None

    def each(fn, items):
        return list(pool.map(fn, items, chunksize=8) if pool else map(fn, items))
    try:
        own = each(_speaker, [(u.id, u.text, u.audio, root) for u in X])
        spoken = {v: each(_spoken, [(v, u.id, u.text, root) for u in X]) for v in recipe.voices}
    finally:
        if pool is not None:
            pool.shutdown()
    beds = [u.audio for u in X[:50]]
    out, made = [], {}
    for k, (u, al) in enumerate(zip(X, own)):
        if al is None:
            continue
        dur = u.duration
        same = Clip(u.id, u.text, u.audio, al[0], al[1], lambda t, d=dur: np.clip(t, 0.0, d), k)
        for c in range(recipe.copies):
            copy = _sped(same, np.random.default_rng([recipe.seed, k, c, 0]), beds)
            out.append(Clip(f"{u.id}~{c}", copy.text, copy.samples, copy.phones, copy.words, copy.to_source, k))
    made["perturbed copies"] = len(out)
    for voice in recipe.voices:
        n = len(out)
        for k, (u, al, sp) in enumerate(zip(X, own, spoken[voice])):
            if al is None or sp is None:
                continue
            samples, ph, wd = sp
            pad = np.random.default_rng([recipe.seed, k, zlib.crc32(voice.encode()), 2])
            before, after = pad.uniform(PAD[0], PAD[1], 2)               # a room around the engine's line
            samples = padded(samples, before, after, pad, float(pad.uniform(-70, -50)))
            ph = [(a + before, b + before, lab, x) for a, b, lab, x in ph]
            wd = [(a + before, b + before, lab, x) for a, b, lab, x in wd]
            f = time_map(al[0], ph, u.duration, len(samples) / RATE)
            if f is None:
                continue
            clip = Clip(f"{u.id}@{voice}", u.text, samples, ph, wd, f, k)
            if recipe.perturb_voices:
                clip = _sped(clip, np.random.default_rng([recipe.seed, k, zlib.crc32(voice.encode()), 1]), beds)
            out.append(clip)
        made[voice] = len(out) - n
    log(f"{split}: {len(X)} clips of the corpus ({sum(a is None for a in own)} our alignment refused) and "
        + ", ".join(f"{n} {what}" for what, n in made.items()))
    return out


def extend(recipe: Recipe, split: str, X: list, y: list, cache=None, log=print) -> tuple[list, list]:
    """``X, y`` (a corpus split's utterances with their recordings, and their tracks) with the recipe's
    clips after them (:func:`clips`): each an utterance with its sound and phones, and the track of its
    corpus clip warped onto it."""
    from common.speech.timing import utterance_from_alignment

    outX, outy = list(X), list(y)
    for c in clips(recipe, split, X, cache, log):
        u = X[c.source]
        utt = utterance_from_alignment(c.phones, c.words, c.duration, u.fps, c.id, c.text).with_audio(c.samples)
        target = resampled(y[c.source], u.fps, c.to_source((np.arange(utt.n_frames) + 0.5) / u.fps))
        outX.append(utt)
        outy.append(target.astype(y[c.source].dtype))
    return outX, outy


def speaker_recordings(X: list, cache=None) -> list:
    """``(samples, phones)`` of the corpus's own recordings ``X`` (utterances with their sound), timed by our
    alignment as :func:`clips` times them (cached, ``CACHE/voices/corpus``); those it refuses left out."""
    root = str(as_cache(cache).root)
    out = []
    for u in X:
        got = _speaker((u.id, u.text, u.audio, root))
        if got is not None:
            out.append((u.audio, [(lab.rstrip("012"), a, b) for a, b, lab, _ in got[0]]))
    return out


def recordings(recipe: Recipe, split: str, X: list, cache=None, log=print) -> list:
    """``(samples, phones)`` of the recipe's clips (phones ``(label without stress, start, end)``), for the
    closure detector (:func:`common.lipsync.learning.fit_closures`)."""
    return [(c.samples, [(lab.rstrip("012"), a, b) for a, b, lab, _ in c.phones])
            for c in clips(recipe, split, X, cache, log)]
