"""Linguistic features at paper scale: 700,000 frames, PH+DV units with V = 160, M = 11.

Prints extraction speed (frames/s) and the peak memory of the features (tracemalloc: every numpy and
Python allocation made while fitting and transforming), against the goal of 2 GB.
"""

import time
import tracemalloc

import numpy as np

from common.features.linguistic import LinguisticFeatures
from common.labels import Interval
from common.text.frontend import FrontEnd

TARGET_FRAMES = 700_000


def main():
    fe = FrontEnd()
    texts = ["Seven strange birds flew over the bridge, and nobody knew why.",
             "Stretch your arms towards the bright yellow window.",
             "Thousands gathered in extraordinary numbers near the old harbour.",
             "She looked at him and smiled, then walked quietly away."]
    rng = np.random.default_rng(0)
    base = []
    for k, t in enumerate(texts * 5):
        u = fe(t, id=f"b{k}")
        cuts = np.unique(np.concatenate([[0], np.cumsum(rng.integers(3, 9, size=u.n_frames)), [u.n_frames]]))
        cuts = cuts[cuts <= u.n_frames]
        dvs = [Interval(f"dv{(len(base) * 37 + j) % 160:03d}", int(a), int(b)) for j, (a, b) in
               enumerate(zip(cuts, cuts[1:]))]
        base.append(u.with_tier("dvs", dvs))
    per = sum(u.n_frames for u in base)
    utts = base * (TARGET_FRAMES // per + 1)
    n_frames = sum(u.n_frames for u in utts)
    tracemalloc.start()
    t0 = time.perf_counter()
    f = LinguisticFeatures(units="ph+dv", context=11).fit(base)
    feats = f.transform(utts)
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    stored = sum(s.indices.nbytes + s.numeric.nbytes for s in feats)
    print(f"features: {n_frames} frames of PH+DV (V={len(f.inventories_['dv'])}, M=11), dense width "
          f"{f.n_features_}; {n_frames / dt:,.0f} frames/s")
    print(f"features: stored {stored / 2**20:.0f} MB as indices + float32; peak while extracting "
          f"{peak / 2**20:.0f} MB (goal: under 2048 MB); the dense float32 matrix would be "
          f"{n_frames * f.n_features_ * 4 / 2**30:.1f} GB")


if __name__ == "__main__":
    main()
