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
