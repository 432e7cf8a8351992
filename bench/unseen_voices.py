"""The voice-independent check of the lip-sync models: on voices they never trained on, does the mouth still
follow the speech?

There are no tracked lips for a synthetic voice, so the reference is a system that never hears the voice:
``--reference`` (DNN_PH trained on GRID s1: the phones' linguistic features only) driven by our forced
alignment of the clip's transcript (pocketsphinx's acoustic model is speaker-independent). Against it, per
clip, the Pearson r of the predicted lip aperture (inner-lip gap over mouth width) of

- the sound model (lip-sync without a transcript: the shipped ``lipsync-grid-s1``, or ``--model``), and
- the transcript-and-sound model (with it: ``lipsync-grid-s1-text``, or ``--text-model``),

and, from the sound model's mouth cues as ``rhubarb`` makes them without a dialog: the share of 10 ms
speech frames given X (rest) and of frames in pauses of 100 ms or more (both from the alignment), and the
share of m, b, p phones an A overlaps (20 ms either side). On the corpus's own recordings (``grid``) the r
against the tracked lips comes first: the reference is only what there is for voices without video::

    python bench/unseen_voices.py GRID_CORPUS --reference DNN_PH_DIR [--voices grid,flite:slt,...]
                                  [--split test] [--n 30] [--model DIR] [--text-model DIR] [--out DIR]
                                  [--baseline DIR/clips.json]
    python bench/unseen_voices.py --clips FOLDER --reference DNN_PH_DIR      # STEM.wav + STEM.txt pairs

Voices (:mod:`common.speech.voices`): ``grid`` (the corpus's recordings), ``espeak:VOICE``, ``flite:VOICE``,
``festival:VOICE``, each speaking the first N transcripts of the split, with 0.4 s of a quiet room (pink
noise 60 dB below full scale) before and after it, as a recording has it. ``--out`` writes ``table.md`` and
``clips.json`` (every clip's values); ``--baseline`` an earlier run's ``clips.json``: each measure, paired over
the clips both have, new minus baseline, with its 95% interval and the Wilcoxon signed-rank p.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

DEFAULT_VOICES = ("grid", "flite:slt", "flite:awb", "flite:rms", "flite:kal16", "espeak:en-us", "espeak:en-us+f3",
                  "festival:cmu_us_slt_arctic_hts")
MEASURES = ("r_sound", "r_text", "x_speech", "x_pause", "a_mbp", "r_sound_lips", "r_text_lips")
PAUSE_MIN = 0.1
PAD = 0.4
"""Seconds of a quiet room (-60 dBFS pink noise) around a synthetic voice's line."""


def _aperture(system, track) -> np.ndarray:
    from common.lipsync.geometry import lip_aperture

    return lip_aperture(system.points(track), system.groups)


def _on(a, fps: float, to_fps: float) -> np.ndarray:
    """A per-frame series at ``fps`` read at the frame centres of ``to_fps`` (linear; the same if equal)."""
    if fps == to_fps:
        return np.asarray(a, float)
    n = int(round(len(a) / fps * to_fps))
    return np.interp((np.arange(n) + 0.5) / to_fps, (np.arange(len(a)) + 0.5) / fps, np.asarray(a, float))


def _r(a, b) -> float:
    m = min(len(a), len(b))
    a, b = np.asarray(a[:m], float), np.asarray(b[:m], float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3 or np.std(a[ok]) == 0 or np.std(b[ok]) == 0:
        return float("nan")
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


def _frames(phones, duration: float):
    """Per 10 ms frame: in speech, in a pause of at least PAUSE_MIN (from the alignment's phones)."""
    t = (np.arange(int(duration * 100)) + 0.5) / 100
    speech, pause = np.zeros(len(t), bool), np.zeros(len(t), bool)
    for lab, a, b in phones:
        inside = (t >= a) & (t < b)
        if lab in ("sil", "sp"):
            pause |= inside & (b - a >= PAUSE_MIN)
        else:
            speech |= inside
    return t, speech, pause


def measure_clip(samples, text: str, uid: str, systems: dict, landmarks=None, corpus_groups=None) -> dict | None:
    """The clip's measures (see the module docstring), or None where our alignment of it fails."""
    from lipsync_shapes import hits

    from common.lipsync.geometry import lip_aperture
    from common.lipsync.recording import sound_duration
    from reports.lipsync.options import Options
    from reports.lipsync.outputs import mouth_cues
    from reports.lipsync.timing import NoSpeech, TranscriptMismatch, time_sound, time_speech

    ref, sound, with_text = systems["reference"], systems["sound"], systems["text"]
    try:
        timed = time_speech(samples, ref.fps, text, uid, id=uid)
    except (TranscriptMismatch, NoSpeech):
        return None
    phones = [(lab.rstrip("012"), a, b) for lab, a, b in timed.segments]
    duration = sound_duration(len(samples))
    reference = _aperture(ref, ref.animate(timed.utterance))       # each model's r on its own frames
    out = {"uid": uid, "seconds": duration}
    try:
        heard = time_sound(samples, sound, None, uid, id=uid)
    except NoSpeech:
        return None
    track = sound.animate(heard.utterance)
    out["r_sound"] = _r(_aperture(sound, track), _on(reference, ref.fps, sound.fps))
    cue_list = mouth_cues(sound, track, heard, Options(), duration)
    t, speech, pause = _frames(phones, duration)
    shape = np.full(len(t), "", object)
    for c0, c1, s in cue_list:
        shape[(t >= c0) & (t < c1)] = s
    out["x_speech"] = [int(np.sum(shape[speech] == "X")), int(speech.sum())]
    out["x_pause"] = [int(np.sum(shape[pause] == "X")), int(pause.sum())]
    out["a_mbp"] = list(hits(cue_list, phones, "A"))
    aligned = time_sound(samples, with_text, text, uid, id=uid)
    text_track = with_text.animate(aligned.utterance)
    out["r_text"] = _r(_aperture(with_text, text_track), _on(reference, ref.fps, with_text.fps))
    if landmarks is not None:
        real = lip_aperture(landmarks, corpus_groups)
        out["r_sound_lips"] = _r(_aperture(sound, track), real)
        out["r_text_lips"] = _r(_aperture(with_text, text_track), real)
    return out


def summary(clips: list[dict]) -> dict:
    """Per measure: the mean of the clips' r, or the pooled share of frames (phones) for the counts."""
    out = {"clips": len(clips)}
    for m in MEASURES:
        vals = [c[m] for c in clips if m in c]
        if not vals:
            continue
        if isinstance(vals[0], list):
            out[m] = 100 * sum(a for a, _ in vals) / max(sum(b for _, b in vals), 1)
        else:
            out[m] = float(np.nanmean(vals))
    return out


def table(results: dict, trained: set) -> str:
    head = ("| voice | clips | r sound vs reference | r transcript+sound vs reference | X on speech | X on pauses "
            "| A on m/b/p (no dialog) | r sound / transcript+sound vs tracked lips |\n"
            "|---|---|---|---|---|---|---|---|\n")
    rows = []
    for voice, clips in results.items():
        s = summary(clips)
        mark = " (trained on)" if voice in trained else ""
        lips = (f"{s['r_sound_lips']:.3f} / {s['r_text_lips']:.3f}" if "r_sound_lips" in s else "")
        rows.append(f"| {voice}{mark} | {s['clips']} | {s.get('r_sound', np.nan):.3f} | {s.get('r_text', np.nan):.3f} "
                    f"| {s.get('x_speech', np.nan):.1f}% | {s.get('x_pause', np.nan):.1f}% "
                    f"| {s.get('a_mbp', np.nan):.1f}% | {lips} |")
    return head + "\n".join(rows) + "\n"


def paired(results: dict, baseline: dict, log=print) -> None:
    """Each measure, new minus baseline, paired over the clips both have (per clip: r, or the clip's share)."""
    from common.stats import directional

    def value(c, m):
        v = c.get(m)
        if isinstance(v, list):
            return v[0] / v[1] if v[1] else np.nan
        return np.nan if v is None else v

    for voice, clips in results.items():
        old = {c["uid"]: c for c in baseline.get(voice, [])}
        for m in MEASURES:
            pairs = [(value(c, m), value(old[c["uid"]], m)) for c in clips if c["uid"] in old]
            pairs = [(a, b) for a, b in pairs if np.isfinite(a) and np.isfinite(b)]
            if len(pairs) < 6:
                continue
            a, b = np.array(pairs).T
            r = directional(a, b, higher_is_better=m != "x_speech", what=m)
            scale = 1 if m.startswith("r_") else 100
            log(f"  {voice} {m}: new - baseline {scale * r['effect']:+.3f} [{scale * r['ci'][0]:+.3f}, "
                f"{scale * r['ci'][1]:+.3f}], p {r['p']:.2g} ({len(pairs)} clips)")


def _clips(args, corpus, voice, work):
    """``(uid, text, samples, landmarks or None)`` of a voice."""
    from common.audio import read_audio
    from common.speech.perturb import padded
    from common.speech.voices import synthesise

    if args.clips:
        for wav in sorted(Path(args.clips).glob("*.wav")):
            txt = wav.with_suffix(".txt")
            if txt.is_file():
                yield wav.stem, txt.read_text(encoding="utf-8").strip(), read_audio(wav), None
        return
    ids = corpus.split(args.split)[: None if args.n == "all" else int(args.n)]
    for uid in ids:
        text = corpus.utterance(uid).text
        if voice == "grid":
            yield uid, text, corpus.audio(uid), corpus.landmarks(uid)
        else:                    # the line in a quiet room, as a recording has it (engines stop on the speech)
            rng = np.random.default_rng(zlib.crc32(f"{voice}/{uid}".encode()))
            yield uid, text, padded(synthesise(voice, text)[0], PAD, PAD, rng), None


def run(args, log=print) -> dict:
    from common.corpus import load_corpus
    from reports.lipsync.defaults import SOUND_DIR, TEXT_DIR
    from reports.lipsync.system import LipSyncSystem

    systems = {"reference": LipSyncSystem.load(args.reference, runtime=True),
               "sound": LipSyncSystem.load(args.model or SOUND_DIR, runtime=True),
               "text": LipSyncSystem.load(args.text_model or TEXT_DIR, runtime=True)}
    trained = set((systems["sound"].info.get("recipe") or {}).get("voices", [])) | {"grid"}
    corpus = None if args.clips else load_corpus(args.corpus)
    voices = ["clips"] if args.clips else args.voices.split(",")
    results = {}
    with tempfile.TemporaryDirectory() as work:
        for voice in voices:
            clips, failed = [], 0
            for uid, text, samples, lm in _clips(args, corpus, voice, work):
                m = measure_clip(samples, text, uid, systems, lm, corpus.info.landmark_groups if corpus else None)
                if m is None:
                    failed += 1
                else:
                    clips.append(m)
            results[voice] = clips
            s = summary(clips)
            log(f"{voice}: {len(clips)} clips ({failed} our alignment refused); " +
                ", ".join(f"{k} {v:.3f}" for k, v in s.items() if k != "clips"))
    text = table(results, trained)
    log(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(text)
        (out / "clips.json").write_text(json.dumps(results, indent=1))
    if args.baseline:
        paired(results, json.loads(Path(args.baseline).read_text()), log)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus", nargs="?", help="the imported GRID corpus (not with --clips)")
    ap.add_argument("--reference", required=True, help="the phones-only reference system (DNN_PH on GRID s1)")
    ap.add_argument("--voices", default=",".join(DEFAULT_VOICES))
    ap.add_argument("--split", default="test")
    ap.add_argument("--n", default="30")
    ap.add_argument("--model", help="the sound model's folder (default: the shipped one)")
    ap.add_argument("--text-model", help="the transcript-and-sound model's folder (default: the shipped one)")
    ap.add_argument("--clips", help="a folder of STEM.wav with STEM.txt, instead of a corpus and voices")
    ap.add_argument("--out")
    ap.add_argument("--baseline")
    args = ap.parse_args(argv)
    if not args.clips and not args.corpus:
        ap.error("give the corpus, or --clips FOLDER")
    run(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
