"""Live lip-sync: a stream of 16 kHz samples in, one mouth frame out as soon as it is final, never revised.

:class:`LiveLipSync` runs a system on the sound itself (AUDIO_DNN and its shorter-lookahead variants, see
:data:`reports.systems.SYSTEMS`) incrementally: :meth:`LiveLipSync.push` takes samples in chunks of any size
and returns the frames that became final; :meth:`LiveLipSync.finish` ends the stream and returns the rest.
It only composes the streaming twins of the offline steps, each beside its original so the two cannot
drift: the features (:class:`common.features.mel.MelStream`, :meth:`AudioFeatures.stream
<common.features.audio.AudioFeatures.stream>`), the mapper and the averaging of its overlapping outputs
(:class:`dnn.numpy_forward.DNNStream`, :meth:`NumpyDNN.stream <dnn.numpy_forward.NumpyDNN.stream>`) and the
pauses (:class:`common.lipsync.pauses.PauseStream`). Frames come out in order, each exactly once, and depend
only on the samples, not on how they were chunked, so the same samples give the same numbers bit for bit;
for the same model the track equals the offline one (what the offline exports show,
:meth:`~reports.lipsync.system.LipSyncSystem.animate`) frame for frame, to float rounding.

When a frame is final: the mapper's row ``i`` reads features ``i - left`` to ``i + right``, and output frame
``k`` averages the rows ``k - L//2`` to ``k + L//2`` (L the mapper's output frames). So frame ``k`` waits for
the features of frame ``k + lookahead``, ``lookahead = right + L // 2`` video frames
(:attr:`LiveLipSync.lookahead_s`), and for the pause flags that far; at the end of the stream the edges are
repeated, as offline.

What each frame carries (:meth:`LiveLipSync.push`'s dicts): ``frame``, ``time`` (its start on the audio
clock, seconds from the first sample), ``shape`` (Rhubarb's A-H or X), ``weights`` (the ARKit blendshapes of
:data:`common.lipsync.blendshapes.BLENDSHAPES`, the offline exports' calibration), ``lips`` (the outer and
inner lip points, in units of the rest mouth's width from its centre, x right, y down: for drawing) and
``ready`` (the audio clock, seconds, at which the frame became final: ``ready - time`` is the latency the
stream adds, before computing).

Causal versions of the offline rules that look at the whole recording:

- Pauses: :class:`common.lipsync.pauses.PauseStream`; a frame is at rest (X) when its run of quiet frames, as
  far as the lookahead shows, lasts :data:`common.lipsync.shapes.REST_PAUSE`. With a lookahead shorter than
  that, a pause's first frames show after it has lasted long enough.
- Shapes: a shape, once shown, is held :data:`MIN_HOLD` seconds before another replaces it, except a
  closure (A, G), which always shows (Rhubarb's hold rule needs the next shapes; this one does not).
- Rest pose (blendshapes weigh 0 at rest): the system's own
  (:attr:`~reports.lipsync.system.LipSyncSystem.rest_pose`) until the stream has had :data:`REST_FIRST` frames
  at rest, then the median predicted shape over the last :data:`REST_KEEP` of them (the offline exports take
  the recording's pauses), updated every :data:`REST_FRAMES` frames at rest.

:func:`run_stream` feeds a source of chunks (:mod:`reports.lipsync.sources`) to an engine and hands every
frame to its outputs (stdout's JSON lines, :mod:`reports.lipsync.server`, :mod:`reports.lipsync.vmc`).
"""

from __future__ import annotations

import json
import signal
import threading
import time
from collections import deque

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.features.mel import AudioColumns
from common.lipsync.blendshapes import blendshapes
from common.lipsync.pauses import PauseStream
from common.lipsync.shapes import rig_shape, shape_of
from reports.lipsync.options import parse_shapes

MIN_HOLD = 0.06
REST_FIRST, REST_FRAMES, REST_KEEP = 5, 25, 250


def offline_frames(n_samples: int, fps: float) -> int:
    """The number of video frames the offline path gives a recording of ``n_samples`` (its utterance from
    :func:`common.lipsync.pauses.pauses_from_energy`, which ends where the recording does)."""
    return max(1, int(np.ceil(n_samples / RATE * fps)))


def _live_parts(system):
    """``(features, mapper)`` of a system that can run live (the sound's features and a feedforward mapper, as
    the runtime or as estimators: a mapper with a streaming twin), or a clear error."""

    steps = getattr(system.model, "steps", None) or []
    feats, mapper = (steps[0][1], steps[-1][1]) if len(steps) == 2 else (None, None)
    if not (system.needs_audio and not system.needs_phones) or not callable(getattr(mapper, "stream", None)) or \
            not isinstance(feats, AudioColumns):
        where = f" ({system.path})" if getattr(system, "path", None) else ""
        raise VsynthError(f"{system.name}{where} cannot run live: live lip-sync needs a system on the sound "
                          f"itself with a feedforward mapper (AUDIO_DNN or AUDIO_DNN_LA0-4), not one on "
                          f"phones, which would need a transcript or recognition")
    return feats, mapper


class LiveLipSync:
    """Incremental lip-sync of a sample stream (see the module docstring).

    Parameters
    ----------
    system : reports.lipsync.system.LipSyncSystem
        A system on the sound itself whose mapper is a feedforward DNN (its runtime, or a :class:`dnn.DNNRegressor`).
    shapes : str
        The extended shapes the rig has (Rhubarb's ``--extendedShapes``); the others take Rhubarb's fallbacks.
    lips : bool
        Whether frames carry their lip points (``lips``).
    aam : bool
        Whether frames carry the predicted AAM vector (``aam``: what :meth:`common.aam.AAM.inverse_transform`
        and the renderer take).
    """

    def __init__(self, system, shapes: str = "GHX", lips: bool = True, aam: bool = False):
        feats, mapper = _live_parts(system)
        self.system = system
        self.fps = system.fps
        self._features = feats.stream(self.fps)
        self._mapper = mapper.stream()
        self._pauses = PauseStream(self.fps)
        self.lookahead = self._features.right + self._mapper.L // 2
        self.lookahead_s = self.lookahead / self.fps
        self.shapes, self.lips, self.aam = parse_shapes(shapes), lips, aam
        self._groups = system.groups
        self._rest = system.rest_pose
        self._rest_seen: deque = deque(maxlen=REST_KEEP)
        self._rest_new = 0
        self._min_hold = max(1, int(np.ceil(MIN_HOLD * self.fps - 1e-9)))
        self._n = 0                           # samples received
        self._tracks: deque = deque()         # (k, track) averaged, waiting for their pause flags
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
        x = x.reshape(-1)
        self._n += x.size
        for i, row in self._features.push(x):
            self._mapper.add(i, row)
        self._pauses.push(x)
        self._tracks.extend(self._mapper.frames())
        return self._emit()

    def finish(self) -> list[dict]:
        """End the stream: the remaining frames (edges repeated, as offline), up to the recording's length."""
        if self._done:
            return []
        self._done = True
        if self._n == 0:                                 # nothing was heard: no frames
            return []
        n_frames = offline_frames(self._n, self.fps)
        for i, row in self._features.finish(n_frames):
            self._mapper.add(i, row)
        self._pauses.push(np.zeros(0, np.int16), n_frames)
        self._tracks.extend(self._mapper.frames(n_frames))
        return self._emit(n_frames)

    @property
    def audio_seconds(self) -> float:
        """The audio clock: seconds of samples received."""
        return self._n / RATE

    # --- frames out -----------------------------------------------------------------------------------------
    def _emit(self, n_frames: int | None = None) -> list[dict]:
        out = []
        while self._tracks:
            k, track = self._tracks[0]
            if n_frames is None and k + self.lookahead >= self._pauses.n_final:
                break
            self._tracks.popleft()
            track = self.system.for_animation(track)
            h = min(k + self.lookahead, (n_frames or 10 ** 12) - 1)
            ready = max(self._features.ready_at(h), self._pauses.ready_at(h)) / RATE
            out.append(self._frame(k, track, ready))
            self._emitted = k + 1
            self._features.forget(k - 2)
        return out

    def _frame(self, k: int, track: np.ndarray, ready: float) -> dict:
        system = self.system
        shape = system.points(track[None])[0].reshape(-1, 2)
        pause, long_pause = self._pauses.frame(k, self.lookahead)
        g = system.geometry(shape[None], self._rest)
        lip = None
        if system.info.get("lip_shapes"):     # its classifier reads the geometry against the AAM's mean, as fitted
            lip = system.lip_shapes(track[None], system.geometry(shape[None]))[0]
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


def json_line(frame: dict) -> str:
    """One frame as a JSON line (no spaces)."""
    return json.dumps(frame, separators=(",", ":"))


class Stopped(Exception):
    """Raised by an output whose reader has gone (stdout closed): the stream stops cleanly."""


def run_stream(live, chunks, outputs) -> dict:
    """Feed ``chunks`` to a :class:`LiveLipSync` and hand every final frame to each of
    ``outputs`` (callables), in order; Ctrl-C or the end of the chunks ends the stream, and the frames made
    final by then are handed out too (:meth:`LiveLipSync.finish`). An output raising
    :class:`Stopped` ends it the same way. Ctrl-C never cuts a frame in half: arriving while a chunk is
    processed or its frames handed out, it takes effect after them. Returns what was done: frames, seconds
    of audio, how it ended, per-frame wall-clock compute times."""
    ended, frames, compute, failed = "the end of the input", 0, deque(maxlen=100_000), None
    busy = {"now": False, "stop": False}

    def on_sigint(signum, frame):
        if busy["now"] and not busy["stop"]:        # a second Ctrl-C does not wait (a stalled reader of stdout)
            busy["stop"] = True
        else:
            raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)

    def hand(batch):
        nonlocal frames
        for f in batch:
            for out in outputs:
                out(f)
            frames += 1
    try:
        try:
            for chunk in chunks:
                busy["now"] = True
                t0 = time.perf_counter()
                batch = live.push(chunk)
                if batch:
                    compute.append((time.perf_counter() - t0) / len(batch))
                hand(batch)
                busy["now"] = False
                if busy["stop"]:
                    raise KeyboardInterrupt
        except KeyboardInterrupt:
            busy["now"] = True                     # from here on a (first) Ctrl-C waits for the last frames
            ended = "Ctrl-C"
        except VsynthError as exc:                 # the source failed (e.g. a stream cut mid-sample): what it
            busy["now"] = True                     # gave is still lip-synced, then the error is reported
            ended, failed = f"an error of the input ({exc})", exc
        finally:
            busy["now"] = True
            close = getattr(chunks, "close", None)
            if close is not None:
                close()
        hand(live.finish())
    except Stopped:
        ended = "the reader closed the output"
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if failed is not None:
        raise failed
    return {"frames": frames, "seconds": live.audio_seconds, "ended": ended, "compute": list(compute)}
