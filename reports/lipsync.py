"""``vsynth lipsync``: recordings -> mouth cues, blendshape weights or landmarks, many files at once.

Per file: the audio is read (any format ffmpeg reads, resampled to 16 kHz mono, which is said), checked
(a file that is not audio, silence, clipping), timed (forced alignment to its transcript when ``--text-dir``
has ``STEM.txt``, else phone recognition: :mod:`common.speech.recognise`; a transcript that does not fit is a hint, as
Rhubarb's dialog: said in the file's notes, and the sound times the file), mapped to an AAM track by a trained
system, and turned into the chosen format (:mod:`common.lipsync`):

- ``tsv``, ``json``, ``xml``, ``dat``: Rhubarb Lip Sync's mouth cues (A-F, G, H, X) in its own layouts;
- ``csv``, ``blendshapes``, ``livelinkface``: per-frame ARKit blendshape weights as CSV, JSON or Live Link
  Face's CSV (the 52 ARKit columns in its order, integer frame rates: the model's when whole, else 30),
  at ``--fps`` (interpolated); measured against the rest pose (:func:`rest_shape`: the mouth in the
  recording's pauses), so a pause weighs 0;
- ``landmarks``: the predicted lip and jaw points per frame in the training corpus's image coordinates
  (the face where the AAM's plate has it), with the point layout named, as JSON.

Files are processed by ``jobs`` worker processes, each loading the model once; one failing file is reported
(one line naming it) and the others are still written.

A folder ``-o`` must be new, empty, or one this command wrote before: its :data:`MANIFEST` lists the files
it wrote, and only those are ever replaced (a file of the same name that vsynth did not write is refused
before any work).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.errors import VsynthError

FORMATS = {"tsv": ".tsv", "json": ".json", "xml": ".xml", "dat": ".dat", "csv": ".csv", "blendshapes": ".json",
           "livelinkface": ".csv", "landmarks": ".json"}
CLIP_LEVEL = 32000
SILENT_PEAK = 300
"""A recording whose peak stays under this (of 32767) holds no speech."""
MANIFEST = ".vsynth-lipsync.json"


def _manifest(folder: Path) -> dict | None:
    try:
        m = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError, UnicodeDecodeError):
        return None
    return m if isinstance(m, dict) and isinstance(m.get("files"), list) else None


def _claim_folder(out: Path, targets) -> dict:
    """Refuse, before any work, a folder ``out`` that holds files vsynth did not write, or a target among
    them; returns the folder's manifest (empty for a new folder)."""
    from common.files import claim_output_dir

    claim_output_dir(out, lambda p: _manifest(p) is not None, "a folder of lip-sync outputs")
    manifest = _manifest(out) or {"format": "vsynth-lipsync", "files": []}
    ours = set(manifest["files"])
    for t in targets:
        if t.exists() and t.name not in ours:
            raise VsynthError(f"{t}: exists and was not written by vsynth lipsync; remove it or choose another -o")
    return manifest


@dataclass
class Options:
    fmt: str = "tsv"
    fps: float | None = None
    dat_fps: float = 24.0
    preston_blair: bool = False
    min_cue: float = 0.06
    shapes: str = "GHX"          # the extended shapes the rig has (Rhubarb's --extendedShapes)


def sound_duration(n_samples: int, rate: int = 16000) -> float:
    """A recording's duration as Rhubarb states it: whole centiseconds, truncated."""
    return int(100 * n_samples // rate) / 100


def read_speech(path, where=None, quiet_ok: bool = False):
    """``(16 kHz mono int16 samples, notes)``: a recording, resampled if it is not 16 kHz mono (a note says
    so), refused if it holds no sound (unless ``quiet_ok``: the caller rests the mouth throughout, as
    Rhubarb does); a note warns of clipping."""
    from common.video import MediaError, audio_info, read_audio

    where = where or str(path)
    try:
        info = audio_info(path)
    except MediaError as exc:
        raise VsynthError(f"{where}: not an audio file ffmpeg can read ({str(exc).split(': ', 1)[-1]})") from None
    samples = read_audio(path)
    notes = []
    if (info["rate"], info["channels"]) != (16000, 1):
        notes.append(f"resampled from {info['rate']} Hz, {info['channels']} channel(s) to 16 kHz mono")
    if len(samples) < 1600 and not quiet_ok:
        raise VsynthError(f"{where}: {len(samples) / 16000:.2f} s of audio is too short")
    level = np.abs(samples.astype(np.int32))
    peak = int(level.max()) if len(level) else 0
    if peak < SILENT_PEAK and not quiet_ok:
        raise VsynthError(f"{where}: the recording is silent (peak level {peak} of 32767)")
    clipped = float(np.mean(level >= CLIP_LEVEL))
    if clipped > 0.001:
        notes.append(f"{100 * clipped:.1f}% of the samples are clipped: the mouth may open less than it should")
    return samples, notes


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


def pauses_from_energy(samples, fps: float, where: str, id: str = "audio"):
    """An utterance that only places the pauses of a recording, from its energy: runs of 10 ms frames
    :data:`PAUSE_SHARE` quiet (with the loud runs between them that never rise :data:`PAUSE_PEAK_DB` above
    the threshold), lasting at least :data:`common.lipsync.shapes.REST_PAUSE`, are ``sil``, the rest one speech
    span each (labelled ``ah``, no phones: for the systems on the sound itself, whose features are the
    recording, not the labels)."""
    from common.lipsync.shapes import REST_PAUSE, _runs
    from common.speech.recognise import utterance_from_phones

    x = np.asarray(samples, dtype=np.float64)
    hop = 160
    n = max(1, len(x) // hop)
    energy = 10 * np.log10(np.add.reduceat(x[: n * hop] ** 2, np.arange(0, n * hop, hop)) / hop + 1.0)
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
        label = "sil" if is_quiet and (j - k) * hop / 16000 >= REST_PAUSE else "ah"
        if segs and segs[-1][0] == label:
            segs[-1] = (label, segs[-1][1], j * hop / 16000)
        else:
            segs.append((label, k * hop / 16000, j * hop / 16000))
    segs[-1] = (segs[-1][0], segs[-1][1], len(x) / 16000)
    if all(lab == "sil" for lab, _, _ in segs):
        raise NoSpeech(f"{where}: no speech found in the recording")
    return utterance_from_phones(segs, fps, id=id)


class NoSpeech(VsynthError):
    """A recording with no speech in it (silence, or nothing recognised as speech)."""


class TranscriptMismatch(VsynthError):
    """A transcript that does not fit its recording (it does not align, or holds nothing to speak)."""


def time_sound(samples, system, text: str | None, where: str):
    """``(utterance, how it was timed)`` for ``system``: a system on the sound itself (AUDIO_DNN) needs the
    phones only for the pauses, so without a transcript they come from the energy (no recognition); with one,
    and for the systems on phones (AUDIO_PH_DNN too), :func:`time_speech`."""
    if system.needs_audio and not text and not system.needs_phones:
        utt = pauses_from_energy(samples, system.fps, where, id=Path(where).stem)
        return utt.with_audio(samples), "the sound itself (pauses from its energy)"
    utt, how = time_speech(samples, system.fps, text, where)
    return (utt.with_audio(samples) if system.needs_audio else utt), how


def time_with_hint(samples, systems, text: str | None, where: str, note, given=None, what: str = "transcript"):
    """``(system, utterance, how it was timed)`` of a recording, its transcript ``text`` (or None) a hint, as
    Rhubarb treats its dialog: the system for it (``given``, else :meth:`LipSyncSystems.for_transcript
    <reports.model_folder.LipSyncSystems.for_transcript>` of ``systems``) times it with the transcript; one
    that does not fit is said to ``note`` (naming it ``what``) and the system without a transcript times the
    recording from its sound (or recognition, for a system on phones). :class:`NoSpeech` is the caller's."""
    system = given or systems.for_transcript(bool(text))
    try:
        utt, how = time_sound(samples, system, text, where)
    except TranscriptMismatch as exc:
        system = given or systems.sound
        instead = "its phones are recognised instead" if system.needs_phones else "the sound alone times it"
        note(f"the {what} does not fit the recording ({str(exc).split(': ', 1)[-1][:160]}); {instead}")
        utt, how = time_sound(samples, system, None, where)
    return system, utt, how


def time_speech(samples, fps: float, text: str | None, where: str):
    """``(utterance, how it was timed)`` of a recording: forced alignment to ``text`` if given, else phone
    recognition."""
    if text:
        from common.speech.align import AlignmentError
        from common.speech.timing import utterance_from_audio

        try:
            return utterance_from_audio(samples, text, fps, id=Path(where).stem)
        except AlignmentError as exc:
            raise TranscriptMismatch(f"{where}: the transcript does not match the recording ({exc})") from None
        except VsynthError as exc:                       # e.g. a transcript with nothing speakable
            raise TranscriptMismatch(_naming(exc, where)) from None
    from common.speech.recognise import NoSpeechRecognised, recognise_phones, utterance_from_phones

    try:
        utt = utterance_from_phones(recognise_phones(samples, where), fps, id=Path(where).stem)
    except NoSpeechRecognised as exc:
        raise NoSpeech(_naming(exc, where)) from None
    except VsynthError as exc:
        raise _naming(exc, where) from None
    return utt, "phone recognition (no transcript)"


def absolute(path) -> str:
    """The path as Rhubarb writes ``soundFile``: made absolute, not normalised."""
    import os

    p = str(path)
    return p if os.path.isabs(p) else os.path.join(os.getcwd(), p)


def _naming(exc: VsynthError, where: str) -> VsynthError:
    """``exc`` as an error that names the file ``where`` (once)."""
    return VsynthError(str(exc) if where in str(exc) else f"{where}: {exc}")


MOTION_SCALE_RANGE = (1.0, 3.0)
"""The motion scale widens a coefficient's deviations by the real face's spread over the prediction's, kept in
this range: never narrowed, at most tripled."""


def motion_scale(system, corpus, split: str = "val", log=print, cache=None) -> dict:
    """The motion scale of a trained system (:meth:`reports.model_folder.TrainedSystem.for_animation`),
    measured on ``split`` of its corpus (the validation split: the test split is not looked at): per AAM
    coefficient, the real tracks' mean and the ratio of their standard deviation to the predictions'
    (:data:`MOTION_SCALE_RANGE`), the recordings timed as lip-sync times them (with their transcripts for a
    system that reads phones, else from the sound)."""
    from common.corpus.cache import corpus_tracks

    ids = corpus.split(split)
    if not ids:
        raise VsynthError(f"{corpus.info.name}: no {split} split to measure the motion scale on")
    real = corpus_tracks(corpus, system.aam, ids, log=log, cache=cache)
    pred, ref = [], []
    for uid in ids:
        text = corpus.utterance(uid).text if system.needs_phones else None
        utt, _ = time_sound(corpus.audio(uid), system, text, uid)
        p, r = system.predict([utt])[0], real[uid]
        m = min(len(p), len(r))
        pred.append(p[:m])
        ref.append(r[:m])
    pred, ref = np.concatenate(pred), np.concatenate(ref)
    ratio = np.clip(ref.std(0) / np.maximum(pred.std(0), 1e-9), *MOTION_SCALE_RANGE)
    return {"mean": [round(float(v), 5) for v in ref.mean(0)], "ratio": [round(float(v), 5) for v in ratio],
            "split": split, "utterances": len(ids), "frames": int(len(ref))}


def modelled_groups(aam) -> dict:
    """The lip and jaw groups of the AAM's modelled points (indices into its shapes)."""
    pos = {p: i for i, p in enumerate(aam.modelled_)}
    return {k: [pos[a], pos[b - 1] + 1] for k, (a, b) in aam.landmark_groups_.items()
            if k in ("outer_lip", "inner_lip", "jaw") and a in pos}


def tracked_shapes(corpus, ids, aam) -> dict:
    """``{id: each frame's Rhubarb shape}`` of recordings' tracked lips (:func:`common.lipsync.shapes.frame_shapes` of
    their landmarks' geometry, in ``aam``'s lip and jaw groups, against the mean of those recordings' points,
    which are in image coordinates): what lip-sync's shapes are fitted to (:func:`reports.shipped.fit_lip_shapes`)
    and measured against (``bench/lipsync_grid.py``)."""
    from common.lipsync.blendshapes import blendshapes
    from common.lipsync.geometry import geometry
    from common.lipsync.shapes import clip_cues, cues, frame_shapes

    groups = modelled_groups(aam)
    lip_groups = {k: v for k, v in corpus.info.landmark_groups.items() if k in groups}
    points = {uid: corpus.landmarks(uid) for uid in ids}
    rest = np.mean([lm.mean(0) for lm in points.values()], 0)
    return {uid: frame_shapes(geometry(lm, lip_groups, rest)) for uid, lm in points.items()}


def rest_pose(system) -> np.ndarray:
    """A trained system's rest pose ``(n_points, 2)`` in its AAM's shape frame: what it predicts in the middle
    of a second of silence (a pause for the systems on phones, a silent recording for those on sound),
    computed once per loaded system. Blendshape weights are measured from it, so a pause weighs 0."""
    cached = getattr(system, "_rest_pose", None)
    if cached is not None:
        return cached
    from common.speech.recognise import utterance_from_phones

    utt = utterance_from_phones([("sil", 0.0, 1.0)], system.fps, id="rest")
    if system.needs_audio:              # a quiet room (RMS 100 of 32767), not digital zeros, which no corpus has
        noise = np.random.default_rng(0).normal(0.0, 100.0, 16000)
        utt = utt.with_audio(np.round(noise).astype(np.int16))
    track = system.animate(utt)
    rest = system.aam.inverse_transform([track[len(track) // 2][None]])[0][0].reshape(-1, 2)
    system._rest_pose = rest
    return rest


def pause_frames(utt, min_pause: float | None = None) -> np.ndarray:
    """Frames inside the utterance's pauses (runs of ``sil`` and ``sp`` phones) of at least ``min_pause``
    seconds (default :data:`common.lipsync.shapes.REST_PAUSE`): :func:`common.lipsync.shapes.long_pauses` of its phones."""
    from common.lipsync.shapes import REST_PAUSE, long_pauses

    return long_pauses([utt.phones[i].label for i in utt.phone_at_frame], utt.fps,
                       REST_PAUSE if min_pause is None else min_pause)


def rest_shape(system, shapes: np.ndarray, utt) -> np.ndarray:
    """The rest pose blendshapes are measured from, for one recording: the median predicted shape over its
    pauses of at least :data:`common.lipsync.shapes.REST_PAUSE` (at least 3 frames of them), so that the mouth
    between sentences weighs 0 whatever the recording's silence sounds like; without pauses, the system's
    own rest pose (:func:`rest_pose`)."""
    pause = pause_frames(utt)[: len(shapes)]
    if pause.sum() >= 3:
        return np.median(shapes[pause], axis=0)
    return rest_pose(system)


def mouth_cues(system, track, utt, opts: Options, sound_seconds: float | None = None):
    """The mouth cues ``(start s, end s, shape)`` of a predicted track, within the sound's duration."""
    from common.lipsync.blendshapes import blendshapes
    from common.lipsync.geometry import geometry
    from common.lipsync.shapes import clip_cues, cues, frame_shapes

    aam = system.aam
    shapes = aam.inverse_transform([track])[0]
    g = geometry(shapes, modelled_groups(aam), aam.shape_mean_.reshape(-1, 2))
    phones = [utt.phones[i].label for i in utt.phone_at_frame]
    lips = system.lip_shapes(track, g)
    cue_list = cues(frame_shapes(g, phones, fps=system.fps, lips=lips), system.fps, opts.min_cue)
    return clip_cues(cue_list, utt.duration if sound_seconds is None else sound_seconds)


def outputs(system, track, utt, opts: Options, sound_file: str = "", sound_seconds: float | None = None) -> str:
    """The text of one output file for a predicted track (see the module docstring); ``sound_seconds`` the
    recording's duration (the last cue ends there)."""
    from common.lipsync import exporters as lf
    from common.lipsync.blendshapes import blendshapes
    from common.lipsync.geometry import geometry
    from common.lipsync.shapes import clip_cues, cues, frame_shapes

    aam = system.aam
    fps = system.fps
    if opts.fmt == "landmarks":
        pts = aam.shapes_in_image(track)
        if opts.fps:
            pts = lf.interpolate_frames(pts, fps, opts.fps)
        layout = {k: list(v) for k, v in modelled_groups(aam).items()}
        return json.dumps({"fps": opts.fps or fps, "units": "pixels of the training corpus's frames (x right, y down)",
                           "image_size": list(aam.image_size_), "layout": layout, "corpus": aam.corpus_name_,
                           "points": np.round(pts, 2).tolist()}) + "\n"
    if opts.fmt in ("csv", "blendshapes", "livelinkface"):
        shapes = aam.inverse_transform([track])[0]
        w = blendshapes(geometry(shapes, modelled_groups(aam), rest_shape(system, shapes, utt)))
        out_fps = opts.fps or (fps if opts.fmt != "livelinkface" or float(fps).is_integer() else 30.0)
        if out_fps != fps:
            w = {k: lf.interpolate_frames(v, fps, out_fps) for k, v in w.items()}
        return lf.export_blendshapes(w, out_fps, {"blendshapes": "json"}.get(opts.fmt, opts.fmt))
    duration = utt.duration if sound_seconds is None else sound_seconds
    return lf.export_cues(mouth_cues(system, track, utt, opts, duration), opts.fmt, sound_file=sound_file,
                          duration=duration, dat_fps=opts.dat_fps, preston_blair=opts.preston_blair, shapes=opts.shapes)


_worker = {}


def _init(model_dir, cache=None):
    from .model_folder import lipsync_systems

    _worker["systems"] = lipsync_systems(model_dir, log=lambda m: None, cache=cache)


def _transcript(path) -> str | None:
    """The text of a transcript file (None if there is none), refused with its name if it cannot be read."""
    if path is None or not Path(path).is_file():
        return None
    try:
        return Path(path).read_text(encoding="utf-8").strip()
    except UnicodeDecodeError as exc:
        raise VsynthError(f"{path}: the transcript is not UTF-8 text (byte {exc.start})") from None


def process(path, out_path, text, opts: Options, system=None) -> dict:
    """One recording -> one output file; returns what was done (or raises :class:`VsynthError`). ``text``
    is the transcript, or a :class:`~pathlib.Path` of one (read here, so a bad one fails only this file);
    ``system`` the system to use, else the worker's: the one for recordings with a transcript when there is
    one (:func:`reports.model_folder.lipsync_systems`)."""
    from common.files import atomic_write_text

    where = str(path)
    t0 = time.perf_counter()
    if isinstance(text, Path):
        text = _transcript(text)
    samples, notes = read_speech(path, where)
    system, utt, how = time_with_hint(samples, _worker.get("systems"), text, where, notes.append, given=system)
    track = system.animate(utt)
    atomic_write_text(out_path, outputs(system, track, utt, opts, sound_file=absolute(path),
                                        sound_seconds=sound_duration(len(samples))))
    return {"file": where, "output": str(out_path), "timing": how, "notes": notes, "seconds": len(samples) / 16000,
            "wall": time.perf_counter() - t0, "system": system.name}


def _safe(args):
    path, out_path, text, opts = args
    try:
        return process(path, out_path, text, opts)
    except VsynthError as exc:
        return {"file": str(path), "error": str(exc)}
    except OSError as exc:
        return {"file": str(path), "error": f"{path}: {exc.strerror or exc}"}
    except Exception as exc:      # one file's failure must not stop the batch: reported, the others go on
        return {"file": str(path), "error": f"{path}: failed ({type(exc).__name__}: {exc})"}


def run(paths, model_dir, out, opts: Options, text_dir=None, jobs: int = 1, progress: bool = True, cache=None):
    """Lip-sync every file of ``paths`` (see the module docstring); returns one result dict per file (with
    ``error`` for those that failed), in input order. Without ``model_dir`` the default systems are used (the
    fallback one kept in ``cache``)."""
    from concurrent.futures import ProcessPoolExecutor

    if opts.fmt not in FORMATS:
        raise VsynthError(f"--format must be one of {', '.join(FORMATS)}, got {opts.fmt!r}")
    if jobs < 1:
        raise VsynthError(f"--jobs must be at least 1, got {jobs}")
    paths = [Path(p) for p in paths]
    if not paths:
        raise VsynthError("give at least one recording to lip-sync")
    out = Path(out)
    if text_dir is not None and not Path(text_dir).is_dir():
        raise VsynthError(f"--text-dir {text_dir}: no such folder")
    single = len(paths) == 1 and out.suffix.lower() == FORMATS[opts.fmt]
    tasks, seen = [], {}
    for p in paths:
        target = out if single else out / (p.stem + FORMATS[opts.fmt])
        if target in seen:
            raise VsynthError(f"{seen[target]} and {p} would both be written to {target} (outputs and "
                              f"transcripts are named by the file's stem): lip-sync them into different folders")
        seen[target] = p
        text = None if text_dir is None else Path(text_dir) / f"{p.stem}.txt"
        tasks.append((p, target, text, opts))
    if single:
        if out.is_dir():
            raise VsynthError(f"{out}: is a folder; give a file name for one recording's output, or a folder name "
                              f"without the {FORMATS[opts.fmt]} suffix")
        from common.files import writable

        writable(out)
    else:
        from common.files import atomic_write_text

        manifest = _claim_folder(out, [t[1] for t in tasks])
        # listed before any is written, so that an interrupted batch's files are still known as ours
        manifest["files"] = sorted(set(manifest["files"]) | {t[1].name for t in tasks})
        atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), desc="lip-sync", unit="file", disable=not progress or None)
    results = [None] * len(tasks)
    init = (None if model_dir is None else str(model_dir), None if cache is None else str(cache))
    if jobs == 1:
        _init(*init)
        for k, t in enumerate(tasks):
            results[k] = _safe(t)
            bar.update()
    else:
        with ProcessPoolExecutor(jobs, initializer=_init, initargs=init) as pool:
            futures = {pool.submit(_safe, t): k for k, t in enumerate(tasks)}
            from concurrent.futures import as_completed

            for f in as_completed(futures):
                results[futures[f]] = f.result()
                bar.update()
    bar.close()
    return results
