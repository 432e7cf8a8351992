"""Audio-driven lip motion on GRID test clips, with and without the transcript.

    python bench/lipsync_grid.py MODEL_DIR CORPUS_DIR [N_CLIPS|all] [SPLIT]

MODEL_DIR: a system trained on the imported GRID corpus CORPUS_DIR (``vsynth train DNN_PH --corpus
CORPUS_DIR -o MODEL_DIR``). For each of the first N clips of SPLIT (default: all of the test split) the clip's audio is timed two
ways, by forced alignment to its transcript and by phone recognition alone (:mod:`common.speech.recognise`), and
mapped to an AAM track. The predicted lip aperture (inner-lip gap over mouth width, from the AAM shape) is
correlated (Pearson r per clip, then averaged) with the aperture of the clip's tracked landmarks: the measure
of issue #18, on which Rhubarb Lip Sync 1.14 scores 0.64 with the transcript and 0.57 without. Mouth shapes:
the share of frames whose Rhubarb shape (:func:`common.lipsync.shapes.frame_shapes`) from the predicted geometry
(with the model folder's lip-shape classifier where it has one, :mod:`common.lipsync.classifier`, as the cues take
it) equals the one from the tracked geometry; rest: the share of frames inside the corpus's pauses of 0.2 s or
more (its alignment's silences) that the cues make X, as ``vsynth lipsync`` writes them, and the share of
frames inside its speech (no pause phone) that they make X (a rest where the speaker talks). Blendshapes (as
``vsynth lipsync --format csv`` writes them, against the rest pose of :func:`reports.lipsync.rest_shape`):
the median of each weight over those pause frames, and jawOpen's 95th percentile beside the tracked face's
(the same formula and rest rule on the clip's real AAM track, the face as tracked with head pose and light
taken out). Systems on audio
features (AUDIO_DNN) get the clip's sound as well; their timing only places the pauses (without a transcript
from the sound's energy: :func:`reports.lipsync.time_sound`). Time: seconds of work per second of speech on one thread, split
into reading the audio (from a 16 kHz WAV file, as ``lipsync`` and ``rhubarb`` take it; the corpus's own mp4
decoding is printed apart), timing it, and features + prediction; "x real time" is speech over work.
The track is the one the lip-sync outputs show (with the model folder's motion scale, where it has one:
:meth:`reports.model_folder.TrainedSystem.for_animation`).
``main`` returns the figures, per clip as well (``r_by_clip``), for paired comparisons of two systems.
Without arguments (``make bench``) it says what it needs and returns.
"""

import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def main(model_dir=None, corpus_dir=None, n=None, split="test"):
    if model_dir is None or corpus_dir is None:
        print("lipsync_grid: skipped; give MODEL_DIR CORPUS_DIR (a system trained on an imported GRID corpus, "
              "see the docstring)")
        return
    import torch

    torch.set_num_threads(1)
    from common.audio import write_wav
    from common.corpus import load_corpus
    from common.corpus.cache import corpus_tracks
    from common.files import Cache
    from common.lipsync.blendshapes import blendshapes
    from common.lipsync.geometry import geometry, lip_aperture
    from common.lipsync.recording import read_speech
    from common.lipsync.shapes import frame_shapes
    from reports.lipsync.calibration import tracked_shapes
    from reports.lipsync.outputs import rest_shape
    from reports.lipsync.system import LipSyncSystem
    from reports.lipsync.timing import Timed, time_sound

    system = LipSyncSystem.load(model_dir)
    corpus = load_corpus(corpus_dir)
    ids = corpus.split(split)[: int(n) if n and n != "all" else None]
    groups = system.groups
    rest = system.aam.shape_mean_.reshape(-1, 2)
    real_groups = corpus.info.landmark_groups
    tracked = tracked_shapes(corpus, ids, system.aam)           # the tracked lips' shapes
    real_tracks = corpus_tracks(corpus, system.aam, ids, log=lambda *a: None, cache=Cache.from_env())
    tracked_jaw = []
    res = {how: {"r": [], "r_by_clip": {}, "agree": [], "rest": [], "false_rest": [], "jaw": [], "pause_w": [], "time": 0.0,
                 "predict": 0.0, "failed": []} for how in ("transcript", "none")}
    speech, t_read, t_decode = 0.0, 0.0, 0.0
    wav_dir = Path(tempfile.mkdtemp(prefix="vsynth-bench-"))
    for uid in ids:
        t0 = time.perf_counter()
        samples = corpus.audio(uid)                       # the clip's sound track, decoded from its mp4 by ffmpeg
        t_decode += time.perf_counter() - t0
        write_wav(wav_dir / f"{uid}.wav", samples, 16000)
        t0 = time.perf_counter()
        samples, _ = read_speech(wav_dir / f"{uid}.wav", uid)    # what lipsync and rhubarb are given: a WAV file
        t_read += time.perf_counter() - t0
        (wav_dir / f"{uid}.wav").unlink()
        speech += len(samples) / 16000
        real = corpus.landmarks(uid)
        real_ap = lip_aperture(real, real_groups)
        real_shape = tracked[uid]
        real_shapes = system.aam.inverse_transform([real_tracks[uid]])[0]
        cu = Timed(corpus.utterance(uid), "the corpus's alignment")
        tracked_jaw.append(blendshapes(geometry(real_shapes, groups, rest_shape(system, real_shapes, cu)))
                           ["jawOpen"])
        for how, text in (("transcript", corpus.utterance(uid).text), ("none", None)):
            r = res[how]
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    timed = time_sound(samples, system, text, uid, id=uid)
            except Exception as exc:  # noqa: BLE001 - a clip the timing refuses is counted, not fatal
                r["failed"].append(f"{uid}: {exc}")
                continue
            t1 = time.perf_counter()
            track = system.animate(timed.utterance)                     # as vsynth lipsync shows it
            t2 = time.perf_counter()
            r["time"] += t1 - t0
            r["predict"] += t2 - t1
            shapes = system.aam.inverse_transform([track])[0]
            pred_ap = lip_aperture(shapes, groups)
            m = min(len(pred_ap), len(real_ap))
            if np.std(pred_ap[:m]) > 0 and np.std(real_ap[:m]) > 0:
                r["r"].append(np.corrcoef(pred_ap[:m], real_ap[:m])[0, 1])
                r["r_by_clip"][uid] = r["r"][-1]
            pred_g = geometry(shapes, groups, rest)
            lips = system.lip_shapes(track, pred_g)       # the folder's classifier where it has one, as the cues
            pred_shape = frame_shapes(pred_g, lips=lips)
            r["agree"].append(np.mean(np.array(pred_shape[:m]) == np.array(real_shape[:m])))
            cue_shapes = frame_shapes(pred_g, timed.phones, fps=system.fps, lips=lips)
            pause = np.zeros(len(cue_shapes), bool)          # the corpus's own pauses of 0.2 s or more
            real_pause = cu.long_pauses(0.2)
            pause[: len(real_pause)] = real_pause[: len(pause)]
            if pause.any():
                r["rest"].append((np.sum(np.array(cue_shapes)[pause] == "X"), int(pause.sum())))
            speaking = np.zeros(len(cue_shapes), bool)       # frames of the corpus's own phones, no pause at all
            talk = ~cu.long_pauses(1e-6)
            speaking[: len(talk)] = talk[: len(speaking)]
            r["false_rest"].append((np.sum(np.array(cue_shapes)[speaking] == "X"), int(speaking.sum())))
            w = blendshapes(geometry(shapes, groups, rest_shape(system, shapes, timed)))
            r["jaw"].append(w["jawOpen"])
            if pause.any():
                r["pause_w"].append({k: v[pause[: len(v)]] for k, v in w.items()})
    tracked_p95 = np.percentile(np.concatenate(tracked_jaw), 95)
    print(f"lip-sync on {len(ids)} GRID {split} clips ({speech:.0f} s of speech), {system.info['system']} "
          f"({system.info['preset']} preset), one thread; reading each clip's sound as a 16 kHz WAV file "
          f"{t_read / speech:.4f} s per s of speech (decoding it from the corpus's mp4, not counted: "
          f"{t_decode / speech:.3f})")
    for how, label in (("transcript", "with the transcript (forced alignment)"),
                       ("none", "without a transcript (phone recognition, or the sound's energy for a system on sound)")):
        r = res[how]
        work = t_read + r["time"] + r["predict"]
        print(f"  {label}: aperture r mean {np.mean(r['r']):.3f}, median {np.median(r['r']):.3f} "
              f"({len(r['r'])} clips); same mouth shape as the tracked lips on {100 * np.mean(r['agree']):.1f}% of "
              f"frames; X on {100 * sum(a for a, _ in r['rest']) / max(sum(b for _, b in r['rest']), 1):.1f}% of "
              f"the frames in pauses >= 0.2 s and on {100 * sum(a for a, _ in r['false_rest']) / max(sum(b for _, b in r['false_rest']), 1):.1f}% "
              f"of those in speech; timing {r['time'] / speech:.3f} + prediction {r['predict'] / speech:.3f} s per s of speech: "
              f"{speech / work:.1f}x real time; {len(r['failed'])} clips refused")
        med = {k: float(np.median(np.concatenate([d[k] for d in r["pause_w"]]))) for k in r["pause_w"][0]}
        worst = max(med, key=med.get)
        print(f"    blendshapes: largest median over pause frames {worst} {med[worst]:.3f}; jawOpen 95th percentile "
              f"{np.percentile(np.concatenate(r['jaw']), 95):.3f} against the tracked face's {tracked_p95:.3f}")
        for f in r["failed"][:5]:
            print(f"    {f}")
    return res


if __name__ == "__main__":
    main(*sys.argv[1:])
