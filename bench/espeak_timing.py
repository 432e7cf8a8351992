"""Text-to-speech in sync: espeak-ng's own phoneme events time the mouth (:mod:`common.speech.espeak`).

    python bench/espeak_timing.py [N_SENTENCES]

N sentences (default 100): twenty hand-written ones with numbers, abbreviations, punctuation and hard
clusters, then sentences of the built-in corpus's grammar (:mod:`common.corpus.sentences`, seed 7). For each,
one synthesis gives the audio and the events; counted: sentences that could not be timed (the old path fell
back to rule durations stretched over the audio when pocketsphinx could not align espeak's voice; this one has
no fallback, so a failure is an error), espeak phonemes with no ARPAbet mapping, the largest distance between
a speech phone's start and its espeak event (in video frames at 29.97 fps), and the time per sentence.
"""

import sys
import time

import numpy as np

HAND = ["Steve collects rare and novel coins.", "The quick brown fox jumps over the lazy dog.",
        "Dr. Smith paid $3.50 on 21st March 1999.", "Collects, projects, and objects.", "Hello world!",
        "Psychology and rhythm matter most.", "Nobody knew why seven strange birds flew over London.",
        "Please call Stella at 3:30, or text 555-0142.", "Zebras quietly vexed the jumping wizard.",
        "Thousands gathered in extraordinary numbers.", "Bob made maps for Pam.", "Five vivid violets.",
        "Wow, you owe me two.", "Is it easy to eat?", "Arthur and Ruth went north.", "Judge the church bell.",
        "Thirty-three thousand things.", "A yellow window.", "Measure the pleasure of leisure.",
        "Queue up, you two, at noon; then, the sixth sheikh's sixth sheep's sick."]


def main(n=100):
    from common.corpus.sentences import generate
    from common.speech import espeak

    if not espeak.available():
        print("espeak_timing: skipped; espeak-ng is not installed (apt-get install espeak-ng)")
        return
    n = int(n)
    texts = (HAND + generate(max(n - len(HAND), 0), seed=7))[:n]
    fps = 29.97
    failed, unmapped, worst, t_total, speech = [], {}, 0.0, 0.0, 0.0
    for text in texts:
        t0 = time.perf_counter()
        try:
            samples, rate, events = espeak.synthesise(text)
            utt, audio = espeak.from_events(text, samples, rate, events, fps)
        except espeak.EspeakError as exc:
            failed.append(f"{text!r}: {exc}")
            continue
        t_total += time.perf_counter() - t0
        speech += len(audio) / 16000
        ph = [(t, name) for kind, t, name in events if kind == "phoneme"]
        for _, name in ph:
            base = name.strip().lstrip("',")
            if base and not base.startswith("_") and espeak._arpabet(name) == "sp":
                unmapped[base] = unmapped.get(base, 0) + 1
        heard = np.array([t for (t, name), (t2, _) in zip(ph, ph[1:] + [(np.inf, "")])
                          if t2 > t and espeak._arpabet(name) not in ("sp", "sil", None)])
        starts = np.array([p.start for p in utt.phones if p.label not in ("sil", "sp")]) / fps
        if len(starts) != len(heard):
            failed.append(f"{text!r}: {len(starts)} speech phones for {len(heard)} espeak phonemes")
            continue
        worst = max(worst, float(np.abs(starts - heard).max()) * fps)
    ok = len(texts) - len(failed)
    print(f"espeak-ng timing on {len(texts)} sentences: {ok} timed, {len(failed)} failed (no fallback exists); "
          f"largest phone-start distance from espeak's event {worst:.2f} video frames (29.97 fps); "
          f"{1000 * t_total / max(ok, 1):.0f} ms per sentence ({speech / max(t_total, 1e-9):.0f}x real time); "
          f"espeak phonemes without an ARPAbet mapping: {unmapped or 'none'}")
    for f in failed[:10]:
        print(f"  {f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
