"""The mouth shapes animators look for, measured as ``rhubarb`` gives them: closed lips (A) on m, b, p, the
teeth on the lip (G) on f, v, puckered lips (F) on w, uw, ow, with and without the dialog.

For each recording, lip-sync runs as ``rhubarb`` runs it (the shipped models, or ``--model``): timed with its
transcript (forced alignment) and without (the sound alone), its cues made by
:func:`reports.lipsync.outputs.mouth_cues`; ``--legacy`` adds the cues as they were made before session 12
(on the model's frame grid, no phone rules), from the same track, for a paired comparison. A reference
phone is hit when a cue of its shape overlaps it, 20 ms either side. The references: our own forced
alignment of every recording to its transcript, and for synthetic voices the engine's own phone timings.
Also: A on speech frames more than 40 ms from any m/b/p (speech: not a pause in the reference), the
shortest cue but the last, and on the corpus's own recordings the aperture r (per recording, the predicted
mouth opening against the tracked lips', averaged; the measure of ``bench/lipsync_grid.py``)::

    python bench/lipsync_shapes.py GRID_CORPUS [--split test] [--n 30] [--voices grid,espeak:en-us,flite:slt]
                                   [--model DIR] [--legacy]

Voices: ``grid`` (the corpus's own recordings), ``espeak:VOICE`` (espeak-ng, its phoneme events as the
engine's timing), ``flite:VOICE`` (flite's ``-psdur`` segments), each speaking the corpus's transcripts.
Paired over the same recordings: Wilcoxon signed-rank on the per-recording hit shares (new minus legacy).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGETS = {"A": ("m", "b", "p"), "G": ("f", "v"), "F": ("w", "uw", "ow")}
TOL, FAR = 0.02, 0.04
PAUSE = ("sil", "sp", "pau", "h#")


def hits(cue_list, phones, shape: str) -> tuple[int, int]:
    """``(hit, total)``: reference phones of ``shape``'s targets that a cue of that shape overlaps (TOL either side)."""
    total = hit = 0
    for lab, a, b in phones:
        if lab in TARGETS[shape]:
            total += 1
            hit += any(s == shape and c0 < b + TOL and c1 > a - TOL for c0, c1, s in cue_list)
    return hit, total


def false_closures(cue_list, phones, duration: float) -> tuple[int, int]:
    """``(A frames, frames)`` over the 10 ms speech frames more than FAR from every m, b, p of the reference."""
    t = (np.arange(int(duration * 100)) + 0.5) / 100
    speech = np.zeros(len(t), bool)
    near = np.zeros(len(t), bool)
    for lab, a, b in phones:
        inside = (t >= a) & (t < b)
        speech |= inside & (lab not in PAUSE)
        if lab in TARGETS["A"]:
            near |= (t >= a - FAR) & (t < b + FAR)
    shape = np.full(len(t), "", object)
    for c0, c1, s in cue_list:
        shape[(t >= c0) & (t < c1)] = s
    sel = speech & ~near
    return int(np.sum(shape[sel] == "A")), int(sel.sum())


def shortest(cue_list) -> float:
    return min((b - a for a, b, _ in cue_list[:-1]), default=np.inf)


def legacy_cues(system, track, timed, duration: float):
    """The cues as made before session 12: on the model's frame grid, shapes from the geometry and the
    classifier only (no phone rules), the hold rule of then."""
    from common.lipsync.shapes import clip_cues, cues, frame_shapes

    g = system.geometry(system.points(track))
    shapes = frame_shapes(g, timed.phones, fps=system.fps, lips=system.lip_shapes(track, g))
    return clip_cues(cues(shapes, system.fps, 0.06, min_closure=0.0), duration)


def _aperture_r(system, track, corpus, uid) -> float:
    from common.lipsync.geometry import lip_aperture

    pred = lip_aperture(system.points(track), system.groups)
    real = lip_aperture(corpus.landmarks(uid), corpus.info.landmark_groups)
    m = min(len(pred), len(real))
    ok = np.isfinite(real[:m])
    if ok.sum() < 3 or np.std(pred[:m][ok]) == 0 or np.std(real[:m][ok]) == 0:
        return float("nan")
    return float(np.corrcoef(pred[:m][ok], real[:m][ok])[0, 1])


def _voice(voice: str, text: str, work: Path, uid: str):
    """``(16 kHz samples, the engine's phones (label, start, end))`` of a synthetic voice saying ``text``."""
    from common.audio import read_audio
    from common.speech import espeak

    engine, _, name = voice.partition(":")
    if engine == "espeak":
        utt, samples = espeak.utterance(text, 100.0, voice=name or "en-us")
        return samples, [(p.label, p.start / 100, p.end / 100) for p in utt.phones]
    wav = work / f"{uid}.wav"
    out = subprocess.run(["flite", "-voice", name or "slt", "-t", text, "-o", str(wav), "-psdur"], capture_output=True,
                         text=True, check=True).stdout.split()
    phones, t = [], 0.0
    for item in out:
        lab, _, end = item.rpartition(":")
        phones.append((lab, t, float(end)))
        t = float(end)
    return read_audio(wav), phones


def measure(corpus_dir, split="test", n=30, voices=("grid",), model=None, legacy=False, log=print):
    from common.corpus import load_corpus
    from common.errors import VsynthError
    from common.lipsync.recording import sound_duration
    from common.speech.timing import align_transcript
    from reports.lipsync.defaults import choose
    from reports.lipsync.options import Options
    from reports.lipsync.outputs import mouth_cues
    from reports.lipsync.timing import NoSpeech, time_with_hint

    corpus = load_corpus(corpus_dir)
    ids = corpus.split(split)[: int(n) if n and n != "all" else None]
    systems = choose(model).load()
    work = Path(tempfile.mkdtemp(prefix="vsynth-shapes-"))
    rows = {}
    for voice in voices:
        per, unaligned, aperture = {}, [], {}
        for uid in ids:
            text = corpus.utterance(uid).text
            if voice == "grid":
                samples, engine = corpus.audio(uid), None
            else:
                samples, engine = _voice(voice, text, work, uid)
            duration = sound_duration(len(samples))
            try:
                ours = [(lab.rstrip("012"), a, b) for a, b, lab, _ in align_transcript(samples, text, uid)[0]]
            except VsynthError:                  # our alignment failed: the engine's timing is the only reference
                ours = None
                unaligned.append(uid)
            refs = {**({"ours": ours} if ours else {}), **({"engine": engine} if engine else {})}
            if not refs:
                continue
            for dialog in (True, False):
                try:
                    system, timed = time_with_hint(samples, systems, text if dialog else None, uid, lambda m: None,
                                                   id=uid)
                except NoSpeech:
                    continue
                track = system.animate(timed.utterance)
                if voice == "grid":
                    aperture.setdefault(dialog, []).append(_aperture_r(system, track, corpus, uid))
                made = {"new": mouth_cues(system, track, timed, Options(), duration)}
                if legacy:
                    made["legacy"] = legacy_cues(system, track, timed, duration)
                for version, cue_list in made.items():
                    for ref, phones in refs.items():
                        d = per.setdefault((dialog, version, ref),
                                           {"A": [], "G": [], "F": [], "false": [], "short": []})
                        for shape in TARGETS:
                            d[shape].append(hits(cue_list, phones, shape))
                        d["false"].append(false_closures(cue_list, phones, duration))
                        d["short"].append(shortest(cue_list))
        rows[voice] = per
        source = "their own sound" if voice == "grid" else "its transcripts"
        log(f"{voice}: {len(ids)} recordings of {corpus.info.name} {split} ({source}); "
            f"our alignment failed on {len(unaligned)}")
        for (dialog, version, ref), d in sorted(per.items(), key=lambda kv: (not kv[0][0], kv[0][1], kv[0][2])):
            share = {s: 100 * sum(h for h, _ in d[s]) / max(sum(t for _, t in d[s]), 1) for s in TARGETS}
            total = {s: sum(t for _, t in d[s]) for s in TARGETS}
            fa = 100 * sum(a for a, _ in d["false"]) / max(sum(b for _, b in d["false"]), 1)
            log(f"  {'dialog   ' if dialog else 'no dialog'} {version:6s} vs {ref:6s}: "
                f"A {share['A']:5.1f}% of {total['A']} m/b/p, "
                f"G {share['G']:5.1f}% of {total['G']} f/v, F {share['F']:5.1f}% of {total['F']} w/uw/ow; "
                f"A on {fa:4.1f}% of speech frames far from m/b/p; shortest cue {1000 * min(d['short']):.0f} ms")
        for dialog, rs in aperture.items():
            log(f"  aperture r against the tracked lips, {'dialog' if dialog else 'no dialog'}: "
                f"mean {np.nanmean(rs):.3f}, "
                f"median {np.nanmedian(rs):.3f} ({len(rs)} recordings)")
        if legacy:
            _paired(per, log)
    return rows


def _paired(per, log):
    from common.stats import directional

    for (dialog, version, ref), d in per.items():
        if version != "new" or (dialog, "legacy", ref) not in per:
            continue
        old = per[(dialog, "legacy", ref)]
        for shape in TARGETS:
            a = [h / t if t else np.nan for h, t in d[shape]]
            b = [h / t if t else np.nan for h, t in old[shape]]
            keep = [k for k in range(len(a)) if np.isfinite(a[k]) and np.isfinite(b[k])]
            if len(keep) < 6:
                continue
            r = directional([a[k] for k in keep], [b[k] for k in keep], what=shape)
            log(f"    {'dialog' if dialog else 'no dialog'} vs {ref}: {shape} hit share new - legacy "
                f"{100 * r['effect']:+.1f} points [{100 * r['ci'][0]:+.1f}, {100 * r['ci'][1]:+.1f}], "
                f"Wilcoxon p {r['p']:.2g} "
                f"({len(keep)} recordings)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus", nargs="?")
    ap.add_argument("--split", default="test")
    ap.add_argument("--n", default="30")
    ap.add_argument("--voices", default="grid")
    ap.add_argument("--model")
    ap.add_argument("--legacy", action="store_true")
    a = ap.parse_args(argv)
    if a.corpus is None:
        print("lipsync_shapes: skipped; give GRID_CORPUS (an imported corpus with sound and transcripts)")
        return 0
    measure(a.corpus, a.split, a.n, a.voices.split(","), a.model, a.legacy)
    return 0


if __name__ == "__main__":
    sys.exit(main())
