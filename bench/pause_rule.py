"""How the pauses found in a recording's energy (``common.lipsync.pauses.pauses_from_energy``, the lip-sync of the
systems on sound without a transcript) cover a corpus's own pauses, for several ``PAUSE_PEAK_DB`` margins::

    python bench/pause_rule.py CORPUS_DIR [SPLIT] [MARGINS]

For the clips of SPLIT (default ``train``: choose on it, not on the test split) and each margin in dB
(default ``0,3,6,9``): the share of the frames inside the corpus's pauses of 0.2 s or more (its alignment's
silences) that fall in an energy pause, and the share of its speech frames (no pause phone) that do. Without
arguments (``make bench``) it says what it needs and returns.
"""

import sys

import numpy as np


def main(corpus_dir=None, split="train", margins="0,3,6,9"):
    if corpus_dir is None:
        print("pause_rule: skipped; give CORPUS_DIR (an imported corpus with sound, e.g. GRID s1)")
        return None
    from common.corpus import load_corpus
    from common.lipsync import pauses as rl
    from reports.lipsync.timing import Timed

    corpus = load_corpus(corpus_dir)
    ids = corpus.split(split)
    sound = {uid: corpus.audio(uid) for uid in ids}
    kept, out = rl.PAUSE_PEAK_DB, {}
    try:
        for margin in [float(m) for m in str(margins).split(",")]:
            rl.PAUSE_PEAK_DB = margin
            counts = np.zeros(4)
            for uid in ids:
                cu = Timed(corpus.utterance(uid), "the corpus's alignment")
                found = rl.pauses_from_energy(sound[uid], cu.utterance.fps, uid, uid)
                in_pause = np.array([found.phones[i].label == "sil" for i in found.phone_at_frame])
                n = min(len(in_pause), cu.utterance.n_frames)
                pause, speech = cu.long_pauses(0.2)[:n], ~cu.long_pauses(1e-6)[:n]
                counts += [(pause & in_pause[:n]).sum(), pause.sum(), (speech & in_pause[:n]).sum(), speech.sum()]
            out[margin] = (counts[0] / counts[1], counts[2] / counts[3])
            print(f"{split} ({len(ids)} clips), PAUSE_PEAK_DB {margin:g}: {100 * out[margin][0]:.1f}% of the frames "
                  f"of pauses >= 0.2 s and {100 * out[margin][1]:.1f}% of the speech frames in an energy pause",
                  flush=True)
    finally:
        rl.PAUSE_PEAK_DB = kept
    return out


if __name__ == "__main__":
    main(*sys.argv[1:])
