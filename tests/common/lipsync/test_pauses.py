"""The pauses of a recording from its energy (common.lipsync.pauses): offline, and its causal twin."""

import numpy as np
import pytest

from common.lipsync.pauses import PauseStream, pauses_from_energy
from common.lipsync.shapes import long_pauses


def test_pauses_from_the_sound_energy():
    """For a system on the sound itself: 0.5 s of silence, 1 s of noise, 0.3 s of silence, 0.5 s of noise,
    0.05 s of silence, 0.4 s of noise, 0.5 s of silence -> pauses where the silences of 0.1 s or more are."""
    from common.errors import VsynthError
    from common.lipsync.pauses import pauses_from_energy

    rng = np.random.default_rng(0)
    parts = [(0.5, 0), (1.0, 3000), (0.3, 0), (0.5, 3000), (0.05, 0), (0.4, 3000), (0.5, 0)]
    x = np.concatenate([rng.normal(0, a, int(d * 16000)) if a else rng.normal(0, 3, int(d * 16000))
                        for d, a in parts]).astype(np.int16)
    utt = pauses_from_energy(x, 25.0, "x.wav")
    labels = [(p.label, p.start, p.end) for p in utt.phones]
    assert [lab for lab, _, _ in labels] == ["sil", "ah", "sil", "ah", "sil"]      # the 50 ms gap is no pause
    bounds = [labels[1][1], labels[2][1], labels[2][2], labels[-1][1]]       # 0.5, 1.5, 1.8, 2.75 s at 25 fps
    assert all(abs(b - t) <= 1 for b, t in zip(bounds, (12.5, 37.5, 45, 68.75))), labels
    pause = long_pauses([utt.phones[i].label for i in utt.phone_at_frame], utt.fps)
    assert pause[:12].all() and not pause[14:37].any()
    with pytest.raises(VsynthError, match="x.wav: no speech"):
        pauses_from_energy(np.zeros(16000, np.int16), 25.0, "x.wav")
    # a line trimmed to its speech (no floor far below it) has no pauses, not false ones in its quiet sounds
    trimmed = (rng.normal(0, 1, 32000) * np.repeat(rng.uniform(800, 4000, 40), 800)).astype(np.int16)
    assert [p.label for p in pauses_from_energy(trimmed, 25.0, "t.wav").phones] == ["ah"]


@pytest.mark.parametrize("click, splits", [(120, False), (1000, True)])
def test_a_faint_click_in_a_pause_leaves_it_a_pause(click, splits):
    """A 50 ms click in a 0.6 s pause, rising less than PAUSE_PEAK_DB over the pause threshold (a breath, a
    lip smack), is not speech; a loud one is, and cuts the pause in two."""
    from common.lipsync.pauses import PAUSE_PEAK_DB, pauses_from_energy

    assert PAUSE_PEAK_DB > 0
    rng = np.random.default_rng(1)
    parts = [(0.3, 3), (0.8, 3000), (0.3, 3), (0.05, click), (0.3, 3), (0.8, 3000), (0.3, 3)]
    x = np.concatenate([rng.normal(0, a, int(d * 16000)) for d, a in parts]).astype(np.int16)
    labels = [p.label for p in pauses_from_energy(x, 25.0, "click.wav").phones]
    assert labels == (["sil", "ah", "sil", "ah", "sil", "ah", "sil"] if splits else ["sil", "ah", "sil", "ah", "sil"])


def _speech_and_silence(seed=0):
    rng = np.random.default_rng(seed)
    parts = [(0.5, 3), (1.0, 3000), (0.4, 3), (0.8, 3000), (0.5, 3)]
    return np.concatenate([rng.normal(0, a, int(d * 16000)) for d, a in parts]).astype(np.int16)


def _stream(x, sizes, seed, fps=25.0, lookahead=2):
    pauses, rng, pos, out = PauseStream(fps), np.random.default_rng(seed), 0, []
    n_frames = int(np.ceil(len(x) / 16000 * fps))
    while pos < len(x):
        n = int(rng.integers(1, sizes + 1))
        pauses.push(x[pos:pos + n])
        pos += n
        while len(out) + lookahead < pauses.n_final:
            out.append(pauses.frame(len(out), lookahead))
    pauses.push(np.zeros(0, np.int16), n_frames)
    while len(out) < n_frames:
        out.append(pauses.frame(len(out), lookahead))
    return out


def test_the_causal_pause_rule_does_not_depend_on_the_chunks_and_finds_the_pauses():
    """PauseStream decides each video frame from what has been heard: the same decisions however the samples
    are chunked, and, after its first half second of history, the long pauses where the offline rule has them."""
    x = _speech_and_silence()
    one = _stream(x, len(x), 0)
    for seed, size in ((1, 7), (2, 500), (3, 4000)):
        assert _stream(x, size, seed) == one
    offline = pauses_from_energy(x, 25.0, "x.wav")
    rest_off = long_pauses([offline.phones[i].label for i in offline.phone_at_frame], 25.0)
    rest_live = np.array([long for _, long in one])
    assert len(rest_live) == len(rest_off)
    later = slice(25, None)                   # the live threshold needs some speech in its history first
    assert np.mean(rest_live[later] == rest_off[later]) > 0.95
    assert rest_live[39:46].all() and not rest_live[20:30].any()     # the pause of 1.5-1.9 s; the speech
