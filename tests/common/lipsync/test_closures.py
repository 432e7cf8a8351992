"""The closure detector (common.lipsync.closures): its state through system.json, and how much of a
recording's speech it may close."""

import numpy as np
import pytest

from common.errors import VsynthError
from common.lipsync import closures as cl


def _detector(threshold=0.5, left=1, right=1, n_mels=2):
    n = n_mels * (left + 1 + right)
    return cl.ClosureDetector(n_mels=n_mels, fmin=60.0, fmax=7600.0, mean=[0.0] * n_mels, std=[1.0] * n_mels,
                              left=left, right=right, coef=[0.0] * n, intercept=0.0, threshold=threshold)


def test_its_state_round_trips_and_a_malformed_one_is_named():
    d = _detector()
    back = cl.ClosureDetector(**d.to_dict())
    assert back.to_dict() == d.to_dict() and back.threshold == 0.5
    state = d.to_dict()
    del state["coef"]
    with pytest.raises(VsynthError, match="coef missing"):
        cl.ClosureDetector(**state)
    with pytest.raises(VsynthError, match="5 coefficients for 2 bands and 3 frames"):
        cl.ClosureDetector(**{**d.to_dict(), "coef": [0.0] * 5})


def test_it_closes_the_likeliest_frames_at_most_and_abstains_on_a_voice_it_misreads(monkeypatch):
    """Frames over the threshold close; over MAX_SHARE of the speech only the likeliest that share do; over
    ABSTAIN none at all."""
    d = _detector(threshold=0.5)
    n = 100
    speech = np.ones(n, bool)
    for share, expected in ((0.1, 10), (0.2, int(cl.MAX_SHARE * n)), (0.5, 0)):
        p = np.linspace(0.0, 0.4, n)
        p[: int(share * n)] = np.linspace(0.99, 0.6, int(share * n))
        monkeypatch.setattr(d, "probabilities", lambda samples, p=p: p)
        # one mel frame per 10 ms frame: frame k's middle is mel frame k - 0.75, rounded to k - 1 (k >= 1)
        got = d.frames(np.zeros(1), 100.0, n + 1, np.ones(n + 1, bool))
        assert abs(int(got.sum()) - expected) <= 1, (share, int(got.sum()))
        assert not d.frames(np.zeros(1), 100.0, n + 1, np.zeros(n + 1, bool))[60:].any()


def test_a_hidden_layer_detector_round_trips_and_computes_the_network():
    rng = np.random.default_rng(0)
    n_in, h = 6, 4
    W, b, v = rng.normal(size=(n_in, h)), rng.normal(size=h), rng.normal(size=h)
    d = cl.ClosureDetector(n_mels=2, fmin=60.0, fmax=7600.0, mean=[0.0] * 2, std=[1.0] * 2, left=1, right=1,
                           coef=v.tolist(), intercept=0.3, threshold=0.5, hidden=W.tolist(), hidden_bias=b.tolist())
    back = cl.ClosureDetector(**d.to_dict())
    x = rng.normal(size=(5, n_in))
    expected = 1 / (1 + np.exp(-(np.maximum(x @ W + b, 0) @ v + 0.3)))
    assert np.allclose(back.probability(x), expected, atol=1e-5)
    with pytest.raises(VsynthError, match="a hidden layer of shape"):
        cl.ClosureDetector(**{**d.to_dict(), "hidden": W[:5].tolist()})
    with pytest.raises(VsynthError, match="through 4 hidden units"):
        cl.ClosureDetector(**{**d.to_dict(), "coef": [0.0] * 3})


@pytest.mark.slow
@pytest.mark.parametrize("hidden", [0, 8])
def test_fit_closures_learns_a_silence_and_burst(hidden):
    """Recordings of noise with a 60 ms silence and a burst where the phones say 'b': both the logistic
    regression and the hidden layer learn to close there, within the false-closure limit, on held-out ones."""
    from common.audio import RATE
    from common.features.mel import log_mel
    from common.lipsync.learning import fit_closures

    def recording(seed):
        rng = np.random.default_rng(seed)
        x = rng.normal(0, 3000, int(2.0 * RATE))
        phones, t = [], 0.1
        while t < 1.8:
            x[int(t * RATE):int((t + 0.06) * RATE)] *= 0.01
            phones.append(("b", t, t + 0.07))
            t += float(rng.uniform(0.3, 0.5))
        return x.astype(np.int16), [("aa", 0.0, 2.0)] + phones

    train, val = [recording(s) for s in range(12)], [recording(100 + s) for s in range(4)]
    mel = np.concatenate([log_mel(s, 10, 60.0, 7600.0)[0] for s, _ in train])
    analysis = {"n_mels": 10, "fmin": 60.0, "fmax": 7600.0, "mean": mel.mean(0).tolist(), "std": mel.std(0).tolist()}
    state = fit_closures(train, val, analysis, left=3, right=3, hidden=hidden, epochs=3)
    assert state["val_hits"] >= 0.9 and state["val_false"] <= 0.015, state["val_hits"]
    assert ("hidden" in state) == bool(hidden)
    d = cl.ClosureDetector(**state)
    samples, phones = val[0]
    p = d.probabilities(samples)
    t = (np.arange(len(p)) * 160 + 200) / RATE
    inside = np.zeros(len(t), bool)
    for lab, a, b in phones[1:]:
        inside |= (t >= a) & (t < b)
    assert p[inside].mean() > p[~inside].mean() + 0.1
