import dataclasses

import numpy as np
import pytest

from common.errors import VsynthError
from common.phones import DEFAULT_VISEME_MAP
from common.visemes.dynamic import DynamicVisemes, segment
from common.visemes.tiers import static_viseme_tier
from common.visemes.measures import frame_labels, noise_stability, resynthesis_corr, stats


def test_segments_at_acceleration_sign_changes():
    t = np.arange(100)
    x = np.stack([np.sin(2 * np.pi * t / 20)] * 3 + [np.zeros(100)] * 5, 1)
    b = segment(x, sigma=1.0)
    # acceleration = -w^2 sin: it changes sign where sin crosses zero, every 10 frames
    assert b[0] == 0 and b[-1] == 100
    inner = b[(b > 5) & (b < 95)]  # the smoothing's edge padding may add a boundary near either end
    assert len(inner) == 9 and np.all(np.abs(inner - np.round(inner / 10) * 10) <= 1)


def test_segments_respect_min_length_and_cover():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(size=(200, 4)), 0)
    b = segment(x, min_length=4)
    assert b[0] == 0 and b[-1] == 200 and np.all(np.diff(b) >= 4)
    with pytest.raises(VsynthError, match="NaN or inf at frame 7"):
        bad = x.copy()
        bad[7, 1] = np.nan
        segment(bad)


def prototypes():
    t = np.linspace(0, 1, 8)
    return [np.stack([np.sin(np.pi * t) * a, np.cos(np.pi * t) * b, t * c] + [t * 0] * 5, 1)
            for a, b, c in ((3, 0, 1), (-2, 2, 0), (0, -3, -2))]


def synthetic_track(rng, n_gestures=30):
    protos = prototypes()
    seq = [protos[k] for k in rng.integers(0, 3, n_gestures)]
    return np.concatenate(seq) + rng.normal(0, 0.02, (8 * n_gestures, 8))


def test_clustering_recovers_prototypes():
    rng = np.random.default_rng(1)
    tracks = [synthetic_track(rng) for _ in range(10)]
    dv = DynamicVisemes(n_classes=3, sigma=0.0, min_votes=1, n_coef=3, n_dims=3).fit(tracks)
    assert dv.leave_one_out_agreement() > 0.9
    assert dv.classes_ == ["dv000", "dv001", "dv002"]
    sizes = np.bincount(dv.train_labels_)
    assert np.all(np.diff(sizes) <= 0)  # numbered by size


def test_more_classes_resynthesise_better(small_corpus, small_aam):
    from common.aam import corpus_clips
    tracks = small_aam.transform(corpus_clips(small_corpus, small_corpus.split("train")))
    few = resynthesis_corr(DynamicVisemes(n_classes=4).fit(tracks), tracks)
    many = resynthesis_corr(DynamicVisemes(n_classes=40).fit(tracks), tracks)
    assert many > few + 0.05


def test_label_gives_a_dv_tier(small_corpus, small_aam):
    from common.aam import corpus_clips
    ids = small_corpus.split("train")
    tracks = small_aam.transform(corpus_clips(small_corpus, ids))
    dv = DynamicVisemes(n_classes=12).fit(tracks)
    utt = dv.label(small_corpus.utterance(ids[0]), tracks[0])
    assert utt.dvs[0].start == 0 and utt.dvs[-1].end == utt.n_frames
    assert all(d.label in dv.classes_ for d in utt.dvs)
    assert len(frame_labels(dv, tracks[0])) == utt.n_frames
    # the DV boundaries are the track's own: not all of them coincide with phone boundaries
    phone_edges = {p.start for p in utt.phones}
    assert any(d.start not in phone_edges for d in utt.dvs[1:])
    with pytest.raises(VsynthError, match="track has 3 frames"):
        dv.label(utt, tracks[0][:3])
    dtw = DynamicVisemes(n_classes=12, distance="dtw").fit(tracks)
    b, labels = dtw.classify(tracks[1])
    assert len(labels) == len(b) - 1
    utts = [small_corpus.utterance(u) for u in ids]
    st = stats(dv, utts, tracks)
    assert st["gestures"] >= len(ids) and 0 < st["classes_used"] <= 12 and st["mean_dv_ms"] > 0
    with pytest.raises(VsynthError, match="one track per utterance: 2 utterances, 1 tracks"):
        stats(dv, utts[:2], tracks[:1])
    # each utterance's gestures in ms at its own frame rate: the same frames at twice the rate last half as long
    fast = dataclasses.replace(utts[1], fps=2 * utts[1].fps)
    one, two = stats(dv, utts[:1], tracks[:1]), stats(dv, utts[1:2], tracks[1:2])
    mixed = stats(dv, [utts[0], fast], tracks[:2])
    n0, n1 = one["gestures"], two["gestures"]
    assert mixed["mean_dv_ms"] == pytest.approx((n0 * one["mean_dv_ms"] + n1 * two["mean_dv_ms"] / 2) / (n0 + n1))
    with pytest.raises(VsynthError, match=f"utterance {ids[1]}: its track has 3 frames"):
        stats(dv, utts[:2], [tracks[0], tracks[1][:3]])
    with pytest.raises(VsynthError, match="at least one utterance"):
        noise_stability(dv, small_aam, small_corpus, [])


def test_too_few_gestures():
    with pytest.raises(VsynthError, match="fewer than n_classes=160"):
        DynamicVisemes().fit([np.zeros((30, 10)) + np.arange(30)[:, None] ** 2])


def test_static_visemes_are_one_unit_per_phoneme():
    # the paper's "number of phonemes in viseme" is always 1 for static visemes: the /m/ and /p/ of
    # "maps" are one viseme class but two units
    from common.text.frontend import FrontEnd
    utt = FrontEnd()("Bob made maps")
    tier = static_viseme_tier(utt, DEFAULT_VISEME_MAP)
    assert [(v.start, v.end) for v in tier] == [(p.start, p.end) for p in utt.phones]
    assert [v.label for v in tier] == [DEFAULT_VISEME_MAP(p.label) for p in utt.phones]
    assert any(a.label == b.label for a, b in zip(tier, tier[1:]))
