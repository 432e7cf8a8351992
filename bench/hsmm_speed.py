"""HSMM forward-backward against hmmlearn's GaussianHMM EM iteration on the same 100,000 frames.

vsynth: 1,000 utterances of 100 frames, each a chain of 40 states (8 units x 5) with durations up to 20
frames, one EM step of :class:`hsmm.model.TiedHSMM` (200 tied states, 5 dims). hmmlearn: one EM iteration of
a 40-state diagonal GaussianHMM (full transition matrix, parameters set by hand so that no k-means
initialisation is timed) on the same frames as 1,000 sequences.
"""

import time
import warnings

import numpy as np

from hsmm.model import TiedHSMM


def main():
    rng = np.random.default_rng(0)
    seqs = [rng.normal(size=(100, 5)) for _ in range(1000)]
    chains = [rng.integers(0, 40, 8)[:, None] * 5 + np.arange(5) for _ in range(1000)]
    chains = [c.ravel() for c in chains]
    m = TiedHSMM(200, 5, max_duration=20)
    m.init_uniform(seqs, chains)
    t0 = time.perf_counter()
    m.em_step(seqs, chains)
    ours = time.perf_counter() - t0
    from hmmlearn.hmm import GaussianHMM

    X = np.concatenate(seqs)
    lengths = [100] * 1000
    h = GaussianHMM(n_components=40, covariance_type="diag", n_iter=1, init_params="", random_state=0)
    h.startprob_ = np.full(40, 1 / 40)
    h.transmat_ = np.full((40, 40), 1 / 40)
    h.means_ = rng.normal(size=(40, 5))
    h.covars_ = np.ones((40, 5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        h.fit(X, lengths)
        theirs = time.perf_counter() - t0
    print(f"hsmm: one EM step on 100,000 frames (40-state chains, D_max 20): {ours:.2f} s; hmmlearn GaussianHMM "
          f"(40 states) one EM iteration: {theirs:.2f} s; ratio {ours / theirs:.2f} (goal: within 2x)")


if __name__ == "__main__":
    main()
