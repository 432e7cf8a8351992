import numpy as np
import pytest
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import Pipeline

from common.errors import VsynthError
from common.features.linguistic import LinguisticFeatures
from common.features.windows import make_windows, overlap_average
from common.framewise import FramewiseRidge
from common.labels import Interval, Utterance, full_context_labels, questions
from common.phones import QUESTIONS


def she_looked():
    """The paper's Figure 1: "she looked" with /l/ at frames 7-8."""
    spans = [("sil", 0, 1), ("sh", 1, 5), ("iy", 5, 7), ("l", 7, 9), ("uh", 9, 11), ("k", 11, 13),
             ("t", 13, 15), ("sil", 15, 17)]
    phones = [Interval(p, a, b, 1 if p in ("iy", "uh") else None) for p, a, b in spans]
    words = [Interval("she", 1, 7), Interval("looked", 7, 15)]
    return Utterance.from_alignment("fig1", 29.97, words, phones)


def test_figure_1_example():
    utt = she_looked()
    # the paper writes the vowel of "she" as ih; CMUdict's is iy: the test follows the figure's frames
    f = LinguisticFeatures(units="ph", context=5, normalise=False).fit([utt])
    seq = f.transform([utt])[0]
    names = f.feature_names()
    dense = seq.toarray()[7]
    on = [n for n, v in zip(names, dense) if v == 1 and "=" in n]
    assert [n.split("=")[1] for n in on if n.startswith("ph[")] == ["iy", "iy", "l", "l", "uh"]
    assert "ph_position=start" in on
    assert dense[names.index("ph_frames")] == 2 and dense[names.index("ph_forward_span")] == 1
    assert [n.split("=")[1] for n in on if n.startswith("ph_quin")] == ["sh", "iy", "l", "uh", "k"]
    # the figure's dynamic visemes: at t = 7 the quinviseme is v4 v2 v6 v15 v3 and v6 spans 3 phonemes
    dvs = [Interval(v, a, b) for v, a, b in (("v4", 0, 4), ("v2", 4, 6), ("v6", 6, 10), ("v15", 10, 12),
                                              ("v3", 12, 15), ("v17", 15, 17))]
    with_dv = utt.with_tier("dvs", dvs)
    f = LinguisticFeatures(units="dv", context=5, normalise=False).fit([with_dv])
    names = f.feature_names()
    dense = f.transform([with_dv])[0].toarray()[7]
    on = [n for n, v in zip(names, dense) if v == 1 and "=" in n]
    assert [n.split("=")[1] for n in on if n.startswith("dv_quin")] == ["v4", "v2", "v6", "v15", "v3"]
    assert dense[names.index("dv_phones_in_unit")] == 3
    assert [n.split("=")[1] for n in on if n.startswith("dv[")] == ["v2", "v6", "v6", "v6", "v6"]


def test_dimensions_per_unit_setting(small_corpus):
    utts = small_corpus.utterances("train")
    dims = {}
    for units in ("ph", "sv", "ph+sv"):
        f = LinguisticFeatures(units=units, context=11).fit(utts)
        seq = f.transform(utts[:1])[0]
        assert seq.n_features == f.n_features_ == len(f.feature_names())
        dims[units] = f.n_features_
    shared = (5 + 1) + (10 + 2) + 15          # word, phrase and utterance positions (5-way one-hots) and counts
    assert dims["ph"] == 11 * 41 + 3 + 2 + 57 + 5 * 42 + (5 + 1) + shared
    assert dims["sv"] == 11 * 24 + 3 + 2 + 5 * 25 + 1 + (5 + 1) + shared
    assert dims["ph+sv"] == dims["ph"] + dims["sv"] - shared
    narrow = LinguisticFeatures(units="ph", context=5, framing="concatenated").fit(utts)
    assert narrow.n_features_ == 5 * (41 + 3 + 2 + 57 + 5 * 42 + (5 + 1) + shared)


def test_acoustic_features_agree_with_hts_questions(small_corpus):
    utt = small_corpus.utterances("train")[0]
    f = LinguisticFeatures(units="ph", context=1, groups=("acoustic",), normalise=False).fit([utt])
    dense = f.transform([utt])[0].toarray()
    qs = {q.name: q for q in questions()}
    labels = full_context_labels(utt)
    for t in range(0, utt.n_frames, 3):
        lab = labels[utt.phone_at_frame[t]]
        expect = [qs[f"C-{name}"].matches(lab) for name in QUESTIONS]
        assert list(dense[t].astype(bool)) == expect


def test_dynamic_viseme_units(small_corpus):
    utt = small_corpus.utterances("train")[0]
    with pytest.raises(VsynthError, match="has no dynamic-viseme tier"):
        LinguisticFeatures(units="dv").fit([utt])
    cuts = list(range(0, utt.n_frames, 6)) + [utt.n_frames]
    dvs = [Interval(f"dv{k % 7}", a, b) for k, (a, b) in enumerate(zip(cuts, cuts[1:]))]
    with_dv = utt.with_tier("dvs", dvs)
    f = LinguisticFeatures(units="ph+dv", context=3).fit([with_dv])
    assert f.inventories_["dv"] == tuple(f"dv{k}" for k in range(7))
    names = f.feature_names()
    dense = f.transform([with_dv])[0].toarray()
    assert dense[:, names.index("dv_phones_in_unit")].std() > 0


def test_normalisation_uses_training_statistics(small_corpus):
    utts = small_corpus.utterances("train")
    f = LinguisticFeatures(units="ph", context=1, groups=("duration", "span")).fit(utts)
    num = np.concatenate([s.numeric for s in f.transform(utts)])
    assert np.allclose(num.mean(0), 0, atol=1e-5) and np.allclose(num.std(0), 1, atol=1e-4)


def test_bad_parameters():
    utt = she_looked()
    with pytest.raises(VsynthError, match="context must be a positive odd"):
        LinguisticFeatures(context=4).fit([utt])
    with pytest.raises(VsynthError, match="units must be one of"):
        LinguisticFeatures(units="words").fit([utt])


def test_windows_and_overlap_average():
    x = np.arange(10, dtype=float)[:, None]
    win, first = make_windows(x, K=5, L=3)
    assert win.shape == (12, 5, 1)
    # an identity "model" that returns the centre L frames of each window reproduces the input
    centre = win[:, 1:4]
    assert np.allclose(overlap_average(centre, first, 10), x)
    # each interior frame is covered by L windows
    counts = np.zeros(10)
    for f0 in first:
        for k in range(3):
            if 0 <= f0 + k < 10:
                counts[f0 + k] += 1
    assert counts.min() == 3


def test_grid_search_over_contexts(small_corpus, small_aam):
    from common.aam import corpus_clips
    ids = small_corpus.split("train")
    X = small_corpus.utterances("train")
    y = small_aam.transform(corpus_clips(small_corpus, ids))
    pipe = Pipeline([("features", LinguisticFeatures()), ("model", FramewiseRidge(alpha=10.0))])
    search = GridSearchCV(pipe, {"features__context": [1, 5, 11]}, cv=GroupKFold(n_splits=3))
    search.fit(X, y, groups=ids)
    scores = search.cv_results_["mean_test_score"]
    assert len(scores) == 3 and np.all(np.isfinite(scores))
    assert search.best_params_["features__context"] in (5, 11)
    assert scores[0] < max(scores[1:])  # context helps


def test_syllable_word_phrase_utterance_features_agree_with_the_hts_fields(generated_utterances):
    """Counts equal HTS's fields (b3 phones in the syllable, e2 syllables in the word, h1 / h2 syllables and
    words in the phrase) and positions follow its forward/backward position fields."""
    from common.labels import context_fields

    for utt in generated_utterances[:12]:
        f = LinguisticFeatures(units="ph", context=1, groups=("syllable", "word", "phrase", "utterance"),
                               normalise=False).fit([utt])
        names = f.feature_names()
        dense = f.transform([utt])[0].toarray()
        fields = context_fields(utt)

        def pos(t, what):
            return next(n.split("=")[1] for n in names if n.startswith(what + "=") and dense[t, names.index(n)])
        for t in range(utt.n_frames):
            row = fields[utt.phone_at_frame[t]]
            if row["b3"] == "x":             # a pause: no syllable, word or phrase
                assert pos(t, "ph_in_syllable") == pos(t, "syllable_in_word") == "none"
                assert dense[t, names.index("syllables_in_word")] == 0
                continue
            assert dense[t, names.index("ph_units_in_syllable")] == int(row["b3"])
            assert dense[t, names.index("syllables_in_word")] == int(row["e2"])
            assert dense[t, names.index("syllables_in_phrase")] == int(row["h1"])
            assert dense[t, names.index("words_in_phrase")] == int(row["h2"])
            fw, bw = int(row["b4"]), int(row["b5"])
            expect = "single" if fw == bw == 1 else "start" if fw == 1 else "end" if bw == 1 else "middle"
            assert pos(t, "syllable_in_word") == expect
            fw, bw = int(row["e3"]), int(row["e4"])
            expect = "single" if fw == bw == 1 else "start" if fw == 1 else "end" if bw == 1 else "middle"
            assert pos(t, "word_in_phrase") == expect
            fw, n_phr = int(row["h3"]), int(row["j3"])
            expect = "single" if n_phr == 1 else "start" if fw == 1 else "end" if fw == n_phr else "middle"
            assert pos(t, "phrase_in_utterance") == expect


def test_viseme_features_do_not_see_phone_boundaries_inside_a_viseme():
    """Table 1's V column: a DV-only featurizer's output does not change when a phone boundary inside one DV
    moves (here across a syllable boundary, the DV's middle staying in the same syllable)."""
    from common.text.frontend import FrontEnd

    utt = FrontEnd(fps=29.97)("Seventy people gathered.")
    phones = list(utt.phones)
    # a boundary between two phones of one word, neither phone a single frame
    k = next(i for i in range(2, len(phones) - 2) if phones[i].start > 8 and phones[i - 1].n_frames >= 3
             and phones[i].n_frames >= 3 and utt.parents["word"][i] == utt.parents["word"][i - 1] >= 0)
    b = phones[k].start
    dvs = [Interval("dv0", 0, b - 2), Interval("dv1", b - 2, b + 6), Interval("dv0", b + 6, utt.n_frames)]
    moved = list(phones)
    moved[k - 1] = Interval(phones[k - 1].label, phones[k - 1].start, b - 1, phones[k - 1].stress)
    moved[k] = Interval(phones[k].label, b - 1, phones[k].end, phones[k].stress)
    other = Utterance.from_alignment(utt.id, utt.fps, list(utt.words), moved)
    a, c = utt.with_tier("dvs", dvs), other.with_tier("dvs", dvs)
    assert other.phones != utt.phones
    f = LinguisticFeatures(units="dv", context=5).fit([a, c])
    x, y = (s.toarray() for s in f.transform([a, c]))
    np.testing.assert_array_equal(x, y)
    # ... while a phoneme featurizer does see the move
    g = LinguisticFeatures(units="ph", context=5).fit([a, c])
    assert not np.array_equal(*(s.toarray() for s in g.transform([a, c])))


def test_an_utterance_that_is_one_pause_has_features():
    """A second of silence (no syllables, words or phrases): every frame still gets its features (the rest
    pose of a lip-sync model is its prediction for one)."""
    from common.features.linguistic import LinguisticFeatures
    from common.speech.recognise import utterance_from_phones

    utt = utterance_from_phones([("sil", 0.0, 1.0)], 25.0, id="rest")
    assert not utt.syllables and utt.n_frames == 25
    for units in ("ph", "sv"):
        out = LinguisticFeatures(units=units).fit([utt]).transform([utt])[0]
        assert len(out) == 25 and np.isfinite(out.numeric).all()


def test_not_fitted_is_said():
    from sklearn.exceptions import NotFittedError

    for call in (lambda f: f.transform([she_looked()]), lambda f: f.feature_names()):
        with pytest.raises(NotFittedError, match="LinguisticFeatures is not fitted: call fit"):
            call(LinguisticFeatures(units="ph"))
