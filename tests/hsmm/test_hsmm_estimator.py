"""HSMMRegressor: full-context training, tree clustering on known context effects, synthesis, persistence."""

import random

import numpy as np
import pytest
from conftest import random_text
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from common.errors import ModelFileError, VsynthError
from common.labels import Interval, format_hts, questions
from common.labels.hts import format_label
from hsmm import ContextLabels
from hsmm.context import (
    VISEME_LAYOUT,
    answers,
    compile_questions,
    format_context,
    layout,
    unit_contexts,
    verify_compiled,
    viseme_questions,
)
from hsmm.estimator import HSMMRegressor
from hsmm.frames import downsample, state_durations, upsample

FPS = 29.97
BILABIAL = {"p", "b", "m"}
PH = layout("ph")


def hsmm(units="ph", question_file=None, **kw):
    """The HMM system: ContextLabels then HSMMRegressor, as the registry builds it."""
    from sklearn.pipeline import Pipeline

    return Pipeline([("features", ContextLabels(units=units, question_file=question_file)),
                     ("model", HSMMRegressor(**kw))])


def contexts(utts, units="ph"):
    return [f for u in utts for f in unit_contexts(u, units)[1]]


def truth(utt):
    """A known context effect, noiseless: dim 0 is 3 in /p b m/, dim 1 is 2 in primary-stressed vowels."""
    y = np.zeros((utt.n_frames, 2))
    for ph in utt.phones:
        if ph.label in BILABIAL:
            y[ph.start:ph.end, 0] = 3.0
        if ph.stress == 1:
            y[ph.start:ph.end, 1] = 2.0
    return y


@pytest.fixture(scope="module")
def data():
    from common.text.frontend import FrontEnd

    rng = random.Random(7)
    fe = FrontEnd(fps=FPS)
    utts = [fe(random_text(rng) + " " + random_text(rng), id=f"u{k:02d}") for k in range(48)]
    noise = np.random.default_rng(0)
    clean = [truth(u) for u in utts]
    noisy = [c + noise.normal(0, 0.15, c.shape) for c in clean]
    return utts, clean, noisy


@pytest.fixture(scope="module")
def fitted(data):
    utts, _, noisy = data
    return hsmm(n_mono_iter=3, n_tied_iter=2, min_occupancy=20).fit(utts[:40], noisy[:40])


def test_predictions_follow_the_known_context_effects(data, fitted):
    utts, clean, _ = data
    pred = fitted.predict(utts[40:])
    for p, c, u in zip(pred, clean[40:], utts[40:]):
        assert p.shape == c.shape and p.dtype == np.float32
        assert np.corrcoef(p[:, 0], c[:, 0])[0, 1] > 0.85, u.id
        assert np.corrcoef(p[:, 1], c[:, 1])[0, 1] > 0.85, u.id


def test_trees_split_on_the_effects(fitted):
    """Every state tree asks first about the current phone's class (bilabial, or vowel: stressed vowels are
    vowels), asks about bilabials within three splits and about stress within six."""
    for tree in fitted[-1].trees_:
        first = tree.split_order[:6]
        assert first[0] in ("C-Bilabial", "C-Vowel"), first
        assert {"C-Bilabial", "C-Vowel"} <= set(first[:3]), first
        assert any(q.startswith("C-Syl_Stress") for q in first), first


def test_log_likelihood_rises(fitted):
    mono, tied = fitted[-1].log_likelihood_["monophone"], fitted[-1].log_likelihood_["tied"]
    assert all(b >= a - 1e-9 for a, b in zip(mono, mono[1:]))
    assert all(b >= a - 1e-9 for a, b in zip(tied, tied[1:]))
    assert tied[-1] > mono[-1]


def test_save_load_round_trip(tmp_path, data, fitted):
    utts = data[0][40:43]
    model = fitted[-1]
    model.save(tmp_path / "m.npz")
    back = HSMMRegressor.load(tmp_path / "m.npz")
    seqs = fitted[0].transform(utts)
    for a, b in zip(model.predict(seqs), back.predict(seqs)):
        np.testing.assert_array_equal(a, b)
    assert back.get_params() == model.get_params()
    raw = bytearray((tmp_path / "m.npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    (tmp_path / "bad.npz").write_bytes(bytes(raw))
    with pytest.raises(ModelFileError, match="bad.npz"):
        HSMMRegressor.load(tmp_path / "bad.npz")


def test_gv_generation_raises_the_variance(data, fitted):
    seqs = fitted[0].transform(data[0][40:])
    model = fitted[-1]
    gv = clone(model).set_params(gv=True)
    gv.__dict__.update({k: v for k, v in model.__dict__.items() if k.endswith("_") or k == "_compiled_qs"})
    plain = np.mean([p.var(0).mean() for p in model.predict(seqs)])
    boosted = np.mean([p.var(0).mean() for p in gv.predict(seqs)])
    assert boosted > plain


def test_contract(data):
    utts, _, noisy = data
    m = hsmm()
    with pytest.raises(NotFittedError):
        HSMMRegressor().predict(ContextLabels().fit(utts[:1]).transform(utts[:1]))
    assert clone(m).get_params()["model__alpha"] == m.get_params()["model__alpha"]
    with pytest.raises(VsynthError, match="utterance u00: labels cover"):
        m.fit(utts[:2], [noisy[0][:-1], noisy[1]])
    with pytest.raises(VsynthError, match="units must be"):
        hsmm(units="words").fit(utts[:2], noisy[:2])
    with pytest.raises(VsynthError, match="no dynamic-viseme tier"):
        hsmm(units="dv").fit(utts[:2], noisy[:2])
    with pytest.raises(VsynthError, match="takes unit sequences from hsmm.ContextLabels"):
        HSMMRegressor().fit(utts[:2], noisy[:2])
    bad = noisy[1].copy()
    bad[5, 1] = np.nan
    with pytest.raises(VsynthError, match="utterance u01: track frame 5"):
        m.fit(utts[:2], [noisy[0], bad])


@pytest.mark.slow
def test_grid_search_by_utterance(data):
    from sklearn.model_selection import GridSearchCV, GroupKFold

    utts, _, noisy = data
    X, y = utts[:10], noisy[:10]
    search = GridSearchCV(hsmm(n_mono_iter=1, n_tied_iter=1, min_occupancy=20),
                          {"features__units": ["ph", "sv", "ph+sv"]}, cv=GroupKFold(2))
    search.fit(X, y, groups=[u.id for u in X])
    assert list(search.cv_results_["param_features__units"]) == ["ph", "sv", "ph+sv"]
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()


@pytest.mark.slow
def test_embedded_re_estimation(data):
    utts, clean, noisy = data
    short = sorted(range(40), key=lambda k: utts[k].n_frames)[:6]      # whole-utterance passes cost T x states
    m = hsmm(boundaries="embedded", n_mono_iter=2, n_tied_iter=1, min_occupancy=20).fit(
        [utts[k] for k in short], [noisy[k] for k in short])
    mono = m[-1].log_likelihood_["monophone"]
    assert mono[1] >= mono[0]
    p = m.predict(utts[40:42])
    assert np.corrcoef(p[0][:, 0], clean[40][:, 0])[0, 1] > 0.7


@pytest.mark.slow
def test_dynamic_viseme_units(data):
    utts, _, noisy = data
    # a stand-in DV tier: gestures of 4 frames, labelled by whether they hold a bilabial
    tiered = []
    for u, y in zip(utts[:20], noisy[:20]):
        b = list(range(0, u.n_frames, 4)) + [u.n_frames]
        if b[-1] - b[-2] < 2:
            b.pop(-2)
        labs = ["dv001" if y[a:c, 0].mean() > 1.0 else "dv000" for a, c in zip(b[:-1], b[1:])]
        tiered.append(u.with_tier("dvs", [Interval(lab, a, c) for lab, a, c in zip(labs, b[:-1], b[1:])]))
    m = hsmm(units="dv", n_mono_iter=1, n_tied_iter=1, min_occupancy=20).fit(tiered[:16], noisy[:16])
    assert m[-1].units_ == ["dv000", "dv001"]
    assert m[-1].trees_[2].split_order[0] in ("V-C-dv001", "V-C-dv000")
    p = m.predict(tiered[16:])
    assert all(a.shape == b.shape for a, b in zip(p, noisy[16:]))
    # phones with the DV around each as context: the same trees split on the DV questions too
    both = hsmm(units="ph+dv", n_mono_iter=1, n_tied_iter=1, min_occupancy=20).fit(tiered[:16], noisy[:16])
    asked = {q for t in both[-1].trees_ for q in t.split_order}
    assert any(q.startswith("V-") for q in asked) and any(q.startswith("C-") for q in asked)


@pytest.mark.slow
def test_own_questions_compile_to_exact_field_tests(generated_utterances):
    qs = questions()
    compiled = compile_questions(qs, PH)
    assert all(c.field is not None for c in compiled)
    ctx = contexts(generated_utterances[:30])
    assert verify_compiled(compiled, ctx, PH) == compiled
    A = answers(ctx, compiled, PH)
    labels = [format_label(f) for f in ctx]
    R = np.array([[q.matches(lab) for lab in labels] for q in qs])
    np.testing.assert_array_equal(A, R)
    dq = viseme_questions(["dv000", "dv001"], VISEME_LAYOUT)
    dctx = [{"v1": "x", "v2": "dv000", "v3": "dv001", "v4": "dv001", "v5": "x", "vn": "3"}]
    dA = answers(dctx, compile_questions(dq, VISEME_LAYOUT), VISEME_LAYOUT)
    np.testing.assert_array_equal(dA[:, 0], [q.matches(format_context(dctx[0], VISEME_LAYOUT)) for q in dq])
    # phones + static visemes: the phone questions rewritten for the longer label still compile exactly
    feats = ContextLabels(units="ph+sv").fit(generated_utterances[:5])
    lay = feats.layout_
    both = compile_questions(feats.questions_, lay)
    assert all(c.field is not None for c in both)
    bctx = contexts(generated_utterances[:5], "ph+sv")
    assert verify_compiled(both, bctx, lay) == both
    blabels = [format_context(f, lay) for f in bctx]
    np.testing.assert_array_equal(answers(bctx, both, lay),
                                  [[q.matches(lab) for lab in blabels] for q in feats.questions_])


def test_a_glob_that_is_not_a_field_test_is_still_answered(generated_utterances):
    from common.labels.hts_questions import Question

    q = Question("odd", ("*a*",))
    ctx = contexts(generated_utterances[:3])
    compiled = verify_compiled(compile_questions([q], PH), ctx, PH)
    assert compiled[0].field is None
    assert answers(ctx, compiled, PH)[0].tolist() == [q.matches(format_label(f)) for f in ctx]


@pytest.mark.parametrize("T", [5, 6, 9, 17, 40])
def test_state_durations(T):
    mean, var = np.array([1.0, 2.0, 6.0, 2.0, 1.0]), np.array([0.5, 1.0, 4.0, 1.0, 0.5])
    d = state_durations(mean, var, T)
    assert d.sum() == T and (d >= 1).all()
    if T >= 12:
        assert d.argmax() == 2          # the long, variable state takes up the stretch
    np.testing.assert_array_equal(state_durations(mean, var, 12), [1, 2, 6, 2, 1])


def test_resampling_round_trip():
    t = np.arange(90) / FPS
    track = np.stack([np.sin(2 * np.pi * 1.3 * t), np.cos(2 * np.pi * 0.7 * t)], axis=1)
    up = upsample(track, FPS, 200.0)
    assert len(up) == round(90 * 200 / FPS)
    back = downsample(up, 90, FPS, 200.0)
    assert np.abs(back - track).max() < 0.01


def test_hts_labels_of_training_data_are_what_the_model_asks(data):
    """The contexts the HSMM clusters are the HTS labels vsynth writes (one per phone)."""
    utt = data[0][0]
    lines = format_hts(utt).splitlines()
    assert [ln.split()[2] for ln in lines] == [format_label(f) for f in unit_contexts(utt, "ph")[1]]


@pytest.mark.slow
def test_a_question_file_of_ones_own(data, tmp_path):
    """Questions come from an HTS question file; one glob that is no single-field test is still asked."""
    utts, clean, noisy = data
    path = tmp_path / "q.hed"
    path.write_text('QS "C-Bilabial" {*-p+*,*-b+*,*-m+*}\nQS "Has-aa-anywhere" {*aa*}\n'
                    'QS "C-Syl_Stress==1" {*/B:1-*}\n')
    m = hsmm(question_file=str(path), n_mono_iter=1, n_tied_iter=1, min_occupancy=20).fit(utts[:20], noisy[:20])
    assert [q.name for q in m[-1].questions_] == ["C-Bilabial", "Has-aa-anywhere", "C-Syl_Stress==1"]
    assert [c.field for c in m[-1]._compiled_qs] == ["p3", None, "b1"]
    assert m[-1].trees_[2].split_order[0] == "C-Bilabial"
    with pytest.raises(VsynthError, match="does not test one field"):
        hsmm(units="ph+sv", question_file=str(path)).fit(utts[:2], noisy[:2])
    assert np.corrcoef(m.predict(utts[40:41])[0][:, 0], clean[40][:, 0])[0, 1] > 0.8
