"""Live lip-sync: a stream of 16 kHz samples in, one mouth frame out as soon as it is final, never revised.

:class:`LiveLipSync` runs a system on the sound itself (AUDIO_DNN and its shorter-lookahead variants, see
:data:`reports.systems.SYSTEMS`) incrementally: :meth:`LiveLipSync.push` takes samples in chunks of any size
and returns the frames that became final; :meth:`LiveLipSync.finish` ends the stream and returns the rest.
Frames come out in order, each exactly once, and depend only on the samples, not on how they were chunked:
every step works on a fixed-size piece (one 25 ms mel window, one row of the mapper), so the same samples
give the same numbers bit for bit. For the same model the track equals the offline one
(``system.for_animation(system.predict(...))``, what the offline exports show) frame for frame, to float
rounding.

When a frame is final. Video frame ``j`` (at the model's ``fps``) has its log-mel features once the last
10 ms mel window centred inside it has been computed (its 25 ms of samples arrived); the mapper's row ``i``
reads features ``i - left`` to ``i + right``, and output frame ``k`` averages the rows ``k - L//2`` to
``k + L//2`` (L the mapper's output frames). So frame ``k`` waits for the features of frame
``k + lookahead``, ``lookahead = right + L // 2`` video frames (:attr:`LiveLipSync.lookahead_s`); at the end of
the stream the edges are repeated, as offline.

What each frame carries (:meth:`LiveLipSync.push`'s dicts): ``frame``, ``time`` (its start on the audio
clock, seconds from the first sample), ``shape`` (Rhubarb's A-H or X), ``weights`` (the ARKit blendshapes of
:data:`common.lipsync.blendshapes.BLENDSHAPES`, the offline exports' calibration), ``lips`` (the outer and inner lip
points, in units of the rest mouth's width from its centre, x right, y down: for drawing) and ``ready``
(the audio clock, seconds, at which the frame became final: ``ready - time`` is the latency the stream
adds, before computing).

Causal versions of the offline rules (the offline ones look at the whole recording):

- Pauses: a 10 ms frame is quiet below a threshold taken from the last :data:`HISTORY` seconds of energy
  (:func:`reports.lipsync.pauses_from_energy`'s rule, its 5th and 95th percentiles; every
  :data:`THRESHOLD_EVERY` 10 ms frames); while that history spans
  less than :data:`reports.lipsync.PAUSE_RANGE_DB` (only silence, or only speech, so far) a frame is quiet
  when it is less than that above the quietest 5%. A video frame is quiet when most of its 10 ms frames are; it is at rest (X) when
  its run of quiet frames, as far as the lookahead shows, lasts :data:`common.lipsync.shapes.REST_PAUSE`. With a
  lookahead shorter than that, a pause's first frames show after it has lasted long enough.
- Shapes: a shape, once shown, is held :data:`MIN_HOLD` seconds before another replaces it, except a
  closure (A, G), which always shows (Rhubarb's hold rule needs the next shapes; this one does not).
- Rest pose (blendshapes weigh 0 at rest): the system's own (:func:`reports.lipsync.rest_pose`) until the
  stream has had :data:`REST_FIRST` frames at rest, then the median predicted shape over the last
  :data:`REST_KEEP` of them (the offline exports take the recording's pauses), updated every
  :data:`REST_FRAMES` frames at rest.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from common.errors import VsynthError

RATE = 16000
HOP, WIN = 160, 400
"""The log-mel analysis: a 25 ms window every 10 ms (:func:`common.features.audio.log_mel`)."""
HISTORY = 20.0
"""Seconds of energy the live pause threshold is taken from."""
THRESHOLD_EVERY = 5
"""The threshold is taken again every this many 10 ms frames (and at each of the first)."""
MIN_HOLD = 0.06
REST_FIRST, REST_FRAMES, REST_KEEP = 5, 25, 250


def offline_frames(n_samples: int, fps: float) -> int:
    """The number of video frames the offline path gives a recording of ``n_samples`` (its utterance from
    :func:`reports.lipsync.pauses_from_energy`, which ends where the recording does)."""
    return max(1, int(np.ceil(n_samples / RATE * fps)))


def _live_parts(system):
    """``(AudioFeatures, DNNRegressor)`` of a system that can run live, or a clear error."""
    from dnn import DNNRegressor

    steps = getattr(system.model, "steps", None) or []
    feats, mapper = (steps[0][1], steps[-1][1]) if len(steps) == 2 else (None, None)
    if not (system.needs_audio and not system.needs_phones) or not isinstance(mapper, DNNRegressor):
        where = f" ({system.path})" if getattr(system, "path", None) else ""
        raise VsynthError(f"{system.name}{where} cannot run live: live lip-sync needs a system on the sound "
                          f"itself with a feedforward mapper (AUDIO_DNN or AUDIO_DNN_LA0-4), not one on "
                          f"phones, which would need a transcript or recognition")
    return feats, mapper


class LiveLipSync:
    """Incremental lip-sync of a sample stream (see the module docstring).

    Parameters
    ----------
    system : reports.model_folder.TrainedSystem
        A system on the sound itself (:attr:`~reports.model_folder.TrainedSystem.needs_audio`) whose mapper is a
        :class:`dnn.DNNRegressor`.
    shapes : str
        The extended shapes the rig has (Rhubarb's ``--extendedShapes``); the others take Rhubarb's fallbacks.
    lips : bool
        Whether frames carry their lip points (``lips``).
    aam : bool
        Whether frames carry the predicted AAM vector (``aam``: what :meth:`common.aam.AAM.inverse_transform`
        and the renderer take).
    """

    def __init__(self, system, shapes: str = "GHX", lips: bool = True, aam: bool = False):
        from common.features.audio import mel_filterbank
        from common.lipsync.blendshapes import blendshapes
        from common.lipsync.geometry import geometry
        from common.lipsync.shapes import REST_PAUSE, check_shapes, rig_shape, shape_of

        from .lipsync import modelled_groups, rest_pose

        self.system = system
        self.feats, self.mapper = _live_parts(system)
        self.fps = system.fps
        self.left, self.right = int(self.feats.left), int(self.feats.right)
        self.L = int(self.mapper.n_output_frames)
        self.lookahead = self.right + self.L // 2
        self.lookahead_s = self.lookahead / self.fps
        self.shapes, self.lips, self.aam = check_shapes(shapes), lips, aam
        self._filters = mel_filterbank(self.feats.n_mels, 512, RATE, self.feats.fmin, self.feats.fmax).T.astype(np.float32)
        self._groups = modelled_groups(system.aam)
        self._rest = rest_pose(system)
        self._rest_seen: deque = deque(maxlen=REST_KEEP)
        self._rest_new = 0
        self._min_pause = int(np.ceil(REST_PAUSE * self.fps - 1e-9))
        self._min_hold = max(1, int(np.ceil(MIN_HOLD * self.fps - 1e-9)))
        # the stream so far
        self._buf = np.zeros(0, np.int16)     # samples from absolute index self._base on
        self._base = 0
        self._n = 0                           # samples received
        self._mel_next = 0                    # next 25 ms window
        self._acc = None                      # [video frame, sum, count] being filled
        self._last_mel = None
        self._feat: dict[int, np.ndarray] = {}  # standardised features of complete video frames
        self._feat_at: dict[int, int] = {}    # ... and the sample count each needed
        self._n_feat = 0
        self._rows: dict[int, np.ndarray] = {}  # mapper outputs (L, D) by input frame
        self._n_rows = 0
        self._energy: dict[int, float] = {}   # dB of 10 ms frames not yet smoothed
        self._hop_next = 0                    # next 10 ms frame to measure
        self._smooth_next = 0                 # next 10 ms frame to smooth and classify
        self._db = np.zeros(int(HISTORY * RATE / HOP))   # the smoothed energies of the history, a ring
        self._low = self._high = 0.0
        self._hop_flags: dict[int, list] = {}  # video frame -> quiet flags of its 10 ms frames
        self._quiet: dict[int, bool] = {}
        self._quiet_at: dict[int, int] = {}
        self._n_quiet = 0
        self._run_before = 0                  # quiet frames just before the next one out
        self._emitted = 0
        self._shape, self._held = None, 0
        self._done = False

    # --- the stream -----------------------------------------------------------------------------------------
    def push(self, samples) -> list[dict]:
        """Append 16 kHz mono int16 samples; returns the frames that became final, in order."""
        if self._done:
            raise VsynthError("the stream has ended (finish() was called); start a new LiveLipSync")
        x = np.asarray(samples)
        if x.dtype != np.int16:
            raise VsynthError(f"live lip-sync takes 16-bit samples (int16), got {x.dtype}")
        self._buf = np.concatenate([self._buf, x.reshape(-1)])
        self._n += x.size
        self._advance()
        return self._emit()

    def finish(self) -> list[dict]:
        """End the stream: the remaining frames (edges repeated, as offline), up to the recording's length."""
        if self._done:
            return []
        self._done = True
        if self._n == 0:                                 # nothing was heard: no frames
            return []
        n_frames = offline_frames(self._n, self.fps)
        if self._mel_next == 0 and self._n < WIN:       # offline pads a recording shorter than one window
            self._buf = np.concatenate([self._buf, np.zeros(WIN - self._n, np.int16)])
        self._advance(n_frames)
        return self._emit(n_frames)

    @property
    def audio_seconds(self) -> float:
        """The audio clock: seconds of samples received."""
        return self._n / RATE

    def _advance(self, n_frames: int | None = None):
        """Everything the samples so far make final (``n_frames`` given: the stream has ended there)."""
        self._windows(n_frames)
        self._pauses(n_frames)
        keep_from = min(self._mel_next * HOP, self._hop_next * HOP)
        if keep_from > self._base:
            self._buf = self._buf[keep_from - self._base:]
            self._base = keep_from
        self._rows_ready(n_frames)

    # --- features --------------------------------------------------------------------------------------------
    def _complete(self, j: int, value: np.ndarray, at: int):
        self._feat[j] = ((value.astype(np.float32) - self.feats.mean_) / self.feats.std_).astype(np.float32)
        self._feat_at[j] = at
        self._n_feat = j + 1

    def _windows(self, n_frames: int | None):
        from common.features.audio import log_mel

        end = n_frames is not None
        while self._mel_next * HOP + WIN <= self._base + len(self._buf):
            i = self._mel_next
            a = i * HOP - self._base
            mel = log_mel(self._buf[a:a + WIN], self.feats.n_mels, self.feats.fmin, self.feats.fmax,
                          filters=self._filters)[0][0].astype(np.float64)
            at = min(i * HOP + WIN, self._n)
            v = int(np.floor((i * HOP + WIN / 2) / RATE * self.fps))
            if end:
                v = min(v, n_frames - 1)
            if self._acc is not None and v != self._acc[0]:
                j, total, count = self._acc
                self._complete(j, (total / count).astype(np.float32), at)
                self._acc = None
            for gap in range(self._n_feat, v):      # a frame no window is centred in: the nearest, the next one
                self._complete(gap, mel.astype(np.float32), at)
            if self._acc is None:
                self._acc = [v, np.zeros_like(mel), 0]
            self._acc[1] += mel
            self._acc[2] += 1
            self._last_mel = mel
            self._mel_next += 1
        if end:
            if self._acc is not None:
                j, total, count = self._acc
                self._complete(j, (total / count).astype(np.float32), self._n)
                self._acc = None
            for j in range(self._n_feat, n_frames):      # frames after the last window: the last window
                self._complete(j, self._last_mel.astype(np.float32), self._n)

    # --- pauses -------------------------------------------------------------------------------------------------
    def _pauses(self, n_frames: int | None):
        from .lipsync import PAUSE_RANGE_DB, pause_threshold

        end = n_frames is not None
        while (self._hop_next + 1) * HOP <= self._n or (end and self._hop_next == 0):
            h = self._hop_next            # (a stream shorter than 10 ms: one frame of what there is, as offline)
            x = self._buf[h * HOP - self._base:min((h + 1) * HOP, self._n) - self._base].astype(np.float64)
            self._energy[h] = 10 * np.log10(float(np.dot(x, x)) / HOP + 1.0)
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
            for k in range(self._n_quiet, n_frames):     # frames after the last 10 ms frame: as the last
                self._set_quiet(k, [self._quiet.get(k - 1, True)], self._n)

    def _set_quiet(self, k: int, flags: list, at: int):
        for gap in range(self._n_quiet, k):               # a frame with no 10 ms frame centred in it
            self._quiet[gap], self._quiet_at[gap] = flags[0], at
        self._quiet[k] = 2 * sum(flags) > len(flags)
        self._quiet_at[k] = at
        self._n_quiet = max(self._n_quiet, k + 1)

    # --- the mapper -----------------------------------------------------------------------------------------------
    def _rows_ready(self, n_frames: int | None):
        from common.features.linguistic import FeatureSequence

        while True:
            i = self._n_rows
            if n_frames is not None:
                if i >= n_frames:
                    break
                last = n_frames - 1
            else:
                last = None
                if i + self.right >= self._n_feat:
                    break
            idx = [max(i + d, 0) if last is None else min(max(i + d, 0), last)
                   for d in range(-self.left, self.right + 1)]
            num = np.concatenate([self._feat[j] for j in idx])[None]
            seq = FeatureSequence(np.zeros((1, 0), np.int32), np.ascontiguousarray(num, np.float32), 0)
            self._rows[i] = self.mapper.predict_windows(seq)[0]
            self._n_rows = i + 1
            self._feat.pop(i - self.left, None)        # no later row reads it (keys are every frame in turn)

    # --- frames out -----------------------------------------------------------------------------------------
    def _emit(self, n_frames: int | None = None) -> list[dict]:
        out = []
        half = self.L // 2
        while True:
            k = self._emitted
            if n_frames is None:
                if k + half >= self._n_rows or k + self.lookahead >= self._n_quiet:
                    break
            elif k >= n_frames:
                break
            rows = [(i, self._rows[i]) for i in range(max(k - half, 0), k + half + 1)
                    if n_frames is None or i < n_frames]
            acc = np.zeros(rows[0][1].shape[1])
            for i, r in rows:
                acc += r[k - i + half]
            track = ((acc / len(rows)).astype(np.float32) * self.mapper.y_std_ + self.mapper.y_mean_).astype(np.float32)
            track = self.system.for_animation(track)
            h = min(k + self.lookahead, (n_frames or 10 ** 12) - 1)
            ready = max(self._feat_at.get(h, self._n), self._quiet_at.get(h, self._n)) / RATE
            out.append(self._frame(k, track, ready))
            self._emitted = k + 1
            self._rows.pop(k - half, None)             # what no later frame reads (keys are every frame in turn)
            for d in (self._feat_at, self._quiet_at, self._quiet):
                d.pop(k - 2, None)
        return out

    def _long_pause(self, k: int) -> tuple[bool, bool]:
        """``(in a pause at all, in one of REST_PAUSE as far as the lookahead shows)``."""
        if not self._quiet[k]:
            self._run_before = 0
            return False, False
        run, j = self._run_before + 1, k + 1
        while j <= k + self.lookahead and j in self._quiet and self._quiet[j] and run < self._min_pause:
            run += 1
            j += 1
        self._run_before += 1
        return True, run >= self._min_pause

    def _frame(self, k: int, track: np.ndarray, ready: float) -> dict:
        from common.lipsync.blendshapes import blendshapes
        from common.lipsync.geometry import geometry
        from common.lipsync.shapes import REST_PAUSE, check_shapes, rig_shape, shape_of

        aam = self.system.aam
        shape = aam.inverse_transform([track[None]])[0][0].reshape(-1, 2)
        pause, long_pause = self._long_pause(k)
        g = geometry(shape[None], self._groups, self._rest)
        lip = None
        if self.system.info.get("lip_shapes"):     # its classifier reads the geometry against the AAM's mean, as fitted
            lip = self.system.lip_shapes(track[None], geometry(shape[None], self._groups,
                                                                  aam.shape_mean_.reshape(-1, 2)))[0]
        raw = shape_of(float(g["opening"][0]), float(g["width"][0]), float(g["lower_thick"][0]), long_pause, pause,
                          lip=lip)
        if raw == self._shape or self._shape is None or raw in "AG" or self._held >= self._min_hold:
            if raw != self._shape:
                self._shape, self._held = raw, 0
        self._held += 1
        s = rig_shape(self._shape, self.shapes)
        if long_pause:
            self._rest_seen.append(shape)
            self._rest_new += 1
            if self._rest_new >= REST_FRAMES or len(self._rest_seen) == REST_FIRST:
                self._rest = np.median(np.stack(self._rest_seen), axis=0)
                self._rest_new = 0
        weights = blendshapes(g)
        frame = {"frame": k, "time": round(k / self.fps, 4), "shape": s,
                 "weights": {name: round(float(v[0]), 4) for name, v in weights.items()},
                 "ready": round(ready, 4)}
        if self.lips:
            frame["lips"] = self._lip_points(shape)
        if self.aam:
            frame["aam"] = track.tolist()
        return frame

    def _lip_points(self, shape: np.ndarray) -> dict:
        rest = self._rest
        out = {}
        for name in ("outer_lip", "inner_lip"):
            if name in self._groups:
                a, b = self._groups[name]
                out[name] = shape[a:b]
        if not out:
            return {}
        a, b = self._groups.get("outer_lip", next(iter(self._groups.values())))
        xs = rest[a:b, 0]
        width = max(float(xs.max() - xs.min()), 1e-9)
        centre = rest[a:b].mean(0)
        return {k: np.round((v - centre) / width, 4).tolist() for k, v in out.items()}
