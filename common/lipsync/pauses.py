"""The pauses of a recording from its energy, for lip-sync without a transcript: offline over the whole
recording (:func:`pauses_from_energy`) and, its causal twin, as a stream arrives (:class:`PauseStream`, for
live lip-sync, deciding each video frame from what has been heard so far and a bounded lookahead).

Both measure the energy of 10 ms frames (dB of the mean square, +1), smooth it over 30 ms, and call a frame
quiet below :func:`pause_threshold` of the energies' 5th and 95th percentiles (offline: the recording's;
live: the last :data:`HISTORY` seconds'). A pause long enough (:data:`common.lipsync.shapes.REST_PAUSE`)
rests the mouth (X)."""

from __future__ import annotations

import numpy as np

from common.audio import RATE
from common.errors import NoSpeech
from common.lipsync.shapes import REST_PAUSE, _runs
from common.speech.recognise import utterance_from_phones

HOP = 160
"""Samples in a 10 ms energy frame."""

PAUSE_RANGE_DB, PAUSE_BELOW_DB = 20.0, 15.0
"""A recording whose quiet and loud frames are less than ``PAUSE_RANGE_DB`` apart has no pauses (speech all
through, e.g. a line trimmed to its words); a silent frame is always at least ``PAUSE_BELOW_DB`` below the loud."""
PAUSE_SHARE = 0.5
"""A 10 ms frame is silence below this share of the way from the recording's quiet frames (5th percentile of
its energy in dB, the noise floor) to its loud ones (95th), or with an RMS under 10 (of 32767). On GRID s1
the floor is about 42-46 dB and speech about 70: the threshold sits near 60, above 90% of the pause frames."""


def pause_threshold(low: float, high: float) -> float:
    """The energy (dB) under which a 10 ms frame is quiet, for a recording whose quiet and loud frames are at
    ``low`` and ``high`` (its 5th and 95th percentiles): :data:`PAUSE_SHARE` of the way up, at least
    :data:`PAUSE_BELOW_DB` under the loud frames, and never under 20 dB (an RMS of 10 of 32767)."""
    return max(min(low + PAUSE_SHARE * (high - low), high - PAUSE_BELOW_DB), 20.0)


PAUSE_PEAK_DB = 3.0
"""A run of loud 10 ms frames is speech only if it peaks at least this far above the pause threshold: a
breath, a lip smack or a click in a pause rises just over it (on GRID s1's training clips, the loud runs
that hold no speech peak a median 1.7 dB above it, those that hold speech 16 dB). Chosen on the training
clips: 3 dB put 95.9% of the frames of pauses of 0.2 s or more in a pause (91.3% without the rule) and
13.2% of the speech frames (11.2%: mostly stop closures and quiet fricatives); 6 dB 97.6% and 14.8%."""


def pause_segments(samples, where: str) -> list[tuple[str, float, float]]:
    """The pauses of a recording from its energy, as contiguous ``(label, start s, end s)`` segments: runs of
    10 ms frames :data:`PAUSE_SHARE` quiet (with the loud runs between them that never rise
    :data:`PAUSE_PEAK_DB` above the threshold), lasting at least :data:`common.lipsync.shapes.REST_PAUSE`, are
    ``sil``, the rest one speech span each (labelled ``ah``: no phones); :class:`common.errors.NoSpeech` if all
    of it is pause. Its causal twin, for a stream, is :class:`PauseStream`."""
    x = np.asarray(samples)
    hop = HOP
    n = max(1, len(x) // hop)
    energy = np.empty(n)
    step = hop * 4096                                    # 4096 frames at a time: memory flat in the length
    for a in range(0, n * hop, step):
        block = x[a:min(a + step, n * hop)].astype(np.float64)
        energy[a // hop:(a + len(block)) // hop] = np.add.reduceat(block ** 2, np.arange(0, len(block), hop))
    energy = 10 * np.log10(energy / hop + 1.0)
    energy = np.convolve(energy, np.ones(3) / 3, mode="same")          # 30 ms: no flicker at a threshold
    low, high = np.percentile(energy, [5, 95])
    if high - low < PAUSE_RANGE_DB and high > 20.0:
        quiet = np.zeros(n, bool)        # no floor well below the speech (a line trimmed to its speech): no pauses
    else:
        threshold = pause_threshold(low, high)
        quiet = energy < threshold
        for loud, a, b in _runs(list(~quiet)):      # a loud run that stays faint is no speech (PAUSE_PEAK_DB)
            if loud and energy[a:b].max() < threshold + PAUSE_PEAK_DB:
                quiet[a:b] = True
    segs = []
    for is_quiet, k, j in _runs(list(quiet)):
        label = "sil" if is_quiet and (j - k) * hop / RATE >= REST_PAUSE else "ah"
        if segs and segs[-1][0] == label:
            segs[-1] = (label, segs[-1][1], j * hop / RATE)
        else:
            segs.append((label, k * hop / RATE, j * hop / RATE))
    segs[-1] = (segs[-1][0], segs[-1][1], len(x) / RATE)
    if all(lab == "sil" for lab, _, _ in segs):
        raise NoSpeech(f"{where}: no speech found in the recording")
    return segs


def pauses_from_energy(samples, fps: float, where: str, id: str = "audio"):
    """An utterance at ``fps`` that only places the pauses of a recording (:func:`pause_segments`): for the
    systems on the sound itself, whose features are the recording, not the labels."""
    return utterance_from_phones(pause_segments(samples, where), fps, id=id)


HISTORY = 20.0
"""Seconds of energy the live pause threshold is taken from."""
THRESHOLD_EVERY = 5
"""The live threshold is taken again every this many 10 ms frames (and at each of the first)."""


class PauseStream:
    """The causal twin of :func:`pauses_from_energy`: each video frame quiet or not, as samples arrive.

    A 10 ms frame is quiet below a threshold taken from the last :data:`HISTORY` seconds of energy (the offline
    rule's percentiles; every :data:`THRESHOLD_EVERY` 10 ms frames); while that history spans less than
    :data:`PAUSE_RANGE_DB` (only silence, or only speech, so far) a frame is quiet when it is less than that
    above the quietest 5%. (The offline rule's faint loud runs, :data:`PAUSE_PEAK_DB`, need the whole run: not
    used here.) A video frame is quiet when most of its 10 ms frames are; :meth:`frame` says, in order, whether
    each is in a pause and whether the pause, as far as the lookahead shows, lasts
    :data:`common.lipsync.shapes.REST_PAUSE`.

    Parameters
    ----------
    fps : float, the video frame rate

    Attributes
    ----------
    n_final : int, video frames whose quiet flag is final
    """

    def __init__(self, fps: float):
        self.fps = fps
        self.min_pause = int(np.ceil(REST_PAUSE * fps - 1e-9))
        self._tail = np.zeros(0, np.int16)    # samples from the next 10 ms frame to measure on
        self._n = 0                           # samples received
        self._energy: dict[int, float] = {}   # dB of 10 ms frames not yet smoothed
        self._hop_next = 0                    # next 10 ms frame to measure
        self._smooth_next = 0                 # next 10 ms frame to smooth and classify
        self._db = np.zeros(int(HISTORY * RATE / HOP))   # the smoothed energies of the history, a ring
        self._low = self._high = 0.0
        self._hop_flags: dict[int, list] = {}  # video frame -> quiet flags of its 10 ms frames
        self._quiet: dict[int, bool] = {}
        self._quiet_at: dict[int, int] = {}
        self.n_final = 0
        self._run_before = 0                  # quiet frames just before the next one asked for

    def push(self, samples: np.ndarray, n_frames: int | None = None) -> None:
        """Take the next samples (int16); ``n_frames`` given: the stream has ended and has that many frames."""
        self._tail = np.concatenate([self._tail, samples])
        self._n += len(samples)
        end = n_frames is not None
        while (self._hop_next + 1) * HOP <= self._n or (end and self._hop_next == 0):
            h = self._hop_next            # (a stream shorter than 10 ms: one frame of what there is, as offline)
            x = self._tail[:min(HOP, self._n - h * HOP)].astype(np.float64)
            self._energy[h] = 10 * np.log10(float(np.dot(x, x)) / HOP + 1.0)
            self._tail = self._tail[HOP:]
            self._hop_next += 1
        # each 10 ms frame smoothed over 30 ms (centred, zeros beyond the ends: the offline rule's np.convolve)
        while self._smooth_next + 1 < self._hop_next or (end and self._smooth_next < self._hop_next):
            h = self._smooth_next
            value = (self._energy.get(h - 1, 0.0) + self._energy[h] + self._energy.get(h + 1, 0.0)) / 3
            self._db[h % len(self._db)] = value
            if h % THRESHOLD_EVERY == 0 or h < THRESHOLD_EVERY:
                self._low, self._high = np.percentile(self._db[:min(h + 1, len(self._db))], [5, 95])
            low, high = self._low, self._high
            if high - low < PAUSE_RANGE_DB:
                quiet = value < low + PAUSE_RANGE_DB
            else:
                quiet = value < pause_threshold(low, high)
            self._energy.pop(h - 1, None)
            self._smooth_next += 1
            j = int(np.floor((h + 0.5) * HOP / RATE * self.fps))
            if end:
                j = min(j, n_frames - 1)
            at = min((h + 2) * HOP, self._n)
            self._hop_flags.setdefault(j, []).append(quiet)
            if not end and int(np.floor((h + 1.5) * HOP / RATE * self.fps)) > j:    # frame j's last 10 ms frame
                self._set_quiet(j, self._hop_flags.pop(j), at)
        if end:
            for k in sorted(self._hop_flags):
                self._set_quiet(k, self._hop_flags.pop(k), self._n)
            for k in range(self.n_final, n_frames):     # frames after the last 10 ms frame: as the last
                self._set_quiet(k, [self._quiet.get(k - 1, True)], self._n)

    def _set_quiet(self, k: int, flags: list, at: int):
        for gap in range(self.n_final, k):               # a frame with no 10 ms frame centred in it
            self._quiet[gap], self._quiet_at[gap] = flags[0], at
        self._quiet[k] = 2 * sum(flags) > len(flags)
        self._quiet_at[k] = at
        self.n_final = max(self.n_final, k + 1)

    def measured_from(self) -> int:
        """The first sample the stream still needs (the next 10 ms frame's)."""
        return self._hop_next * HOP

    def ready_at(self, k: int) -> int:
        """The sample count at which frame ``k``'s quiet flag became final (the stream's length if not yet)."""
        return self._quiet_at.get(k, self._n)

    def frame(self, k: int, lookahead: int) -> tuple[bool, bool]:
        """``(in a pause at all, in one of REST_PAUSE as far as the lookahead shows)`` of frame ``k``, asked for
        each frame in turn once ``k + lookahead`` is final (or the stream has ended); what no later frame
        reads is forgotten."""
        for d in (self._quiet_at, self._quiet):
            d.pop(k - 2, None)
        if not self._quiet[k]:
            self._run_before = 0
            return False, False
        run, j = self._run_before + 1, k + 1
        while j <= k + lookahead and j in self._quiet and self._quiet[j] and run < self.min_pause:
            run += 1
            j += 1
        self._run_before += 1
        return True, run >= self.min_pause
