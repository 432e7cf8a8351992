"""How much of the light an AAM measures follows the mouth, raw and smoothed (why the light is smoothed).

    python bench/aam_light.py AAM.npz CORPUS_DIR [SMOOTHING_S] [EVERY]

For every EVERY-th training clip (default 5) of CORPUS_DIR, each frame's light (gain and offset,
:mod:`common.aam.light`) is measured with SMOOTHING_S seconds of smoothing (default 0: per frame). It prints the
ranges, the share of the variance between clips, and the correlation of the within-clip variation with lip
aperture. Without arguments (``make bench``) it says what it needs and returns.
"""

import sys


def main(aam_path=None, corpus_dir=None, smoothing="0", every="5"):
    if aam_path is None or corpus_dir is None:
        print("aam_light: skipped; give AAM.npz CORPUS_DIR [SMOOTHING_S] [EVERY] (an AAM built with light "
              "normalisation)")
        return
    import numpy as np

    from common.aam import AAM
    from common.corpus import load_corpus
    from common.lipsync.geometry import lip_aperture

    aam = AAM.load(aam_path)
    if aam.photometric_ != "cootes":
        print(f"aam_light: {aam_path} has no light normalisation")
        return
    corpus = load_corpus(corpus_dir)
    aam.light_model_.smoothing = float(smoothing)
    ids = corpus.split("train")[:: int(every)]
    gain, offset, ap, clip = [], [], [], []
    for k, u in enumerate(ids):
        lm = corpus.landmarks(u)
        light = aam.light(corpus.frames(u), lm, f"utterance {u}")
        gain.append(light.gain)
        offset.append(light.offset)
        ap.append(lip_aperture(lm, corpus.info.landmark_groups))
        clip.append(np.full(len(lm), k))
    gain, offset, ap, clip = map(np.concatenate, (gain, offset, ap, clip))

    def within(x):
        out = x.astype(np.float64).copy()
        for k in np.unique(clip):
            out[clip == k] -= x[clip == k].mean()
        return out
    print(f"{len(ids)} training clips of {corpus.info.name}, light smoothed over {float(smoothing):g} s:")
    for name, x in (("gain", gain), ("offset", offset)):
        w = within(x)
        print(f"  {name}: {x.min():.3g} to {x.max():.3g}; between-clip share {1 - w.var() / x.var():.2f}; within-clip "
              f"sd {w.std():.3g} of {x.std():.3g}; within-clip r with lip aperture {np.corrcoef(w, within(ap))[0, 1]:+.2f}")


if __name__ == "__main__":
    main(*sys.argv[1:])
