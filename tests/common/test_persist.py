"""One save/load protocol for every estimator (common.persist): each saved and loaded estimator predicts what
the fitted one does, for the parameters that change behaviour; the file refuses tampering and foreign
classes; and each fitted estimator's ``score`` (common.estimator) is the paper's Corr of its prediction."""

import json
import zipfile

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.pipeline import Pipeline

from common import persist
from common.aam import AAM
from common.errors import ModelFileError, VsynthError
from common.features.linguistic import LinguisticFeatures
from common.phones import DEFAULT_VISEME_MAP, VisemeMap
from common.visemes.dynamic import DynamicVisemes
from common.visemes.labelling import DVLabeller, PredictedDVs
from dnn import DNNRegressor, LSTMRegressor
from hsmm import ContextLabels, HSMMRegressor

TINY = dict(hidden=16, n_layers=1, max_epochs=2, batch_size=128)


@pytest.fixture(scope="module")
def data(small_corpus, small_aam):
    from common.aam import corpus_clips

    tracks = small_aam.transform(corpus_clips(small_corpus, small_corpus.ids))
    utts = [small_corpus.utterance(u).with_reference(t) for u, t in zip(small_corpus.ids, tracks)]
    return utts[:12], tracks[:12], utts[12:], tracks[12:]


def round_trip(est, path):
    persist.save(est, path)
    return persist.load(path)


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def scores_as_corr(est, X, y):
    """``est.score`` (through a Pipeline too) is the mean per-utterance Corr on the first five dims of its
    prediction, and the saved-and-loaded estimator scores the same."""
    from common.metrics import evaluate

    want = float(np.mean(evaluate(list(y), est.predict(X), dims=min(5, y[0].shape[1]))["corr"]))
    got = est.score(X, y)
    assert got == pytest.approx(want) and -1.0 <= got <= 1.0


def test_aam(small_aam, small_corpus, tmp_path):
    again = round_trip(small_aam, tmp_path / "aam.npz")
    uid = small_corpus.ids[0]
    args = (small_corpus.frames(uid), small_corpus.landmarks(uid))
    np.testing.assert_array_equal(again.project(*args), small_aam.project(*args))
    v = small_aam.project(*args)[:3]
    np.testing.assert_array_equal(again.render_frames(v), small_aam.render_frames(v))
    assert AAM.load(tmp_path / "aam.npz").dims_ == small_aam.dims_


@pytest.mark.parametrize("distance", ["euclidean", "dtw"])
def test_dynamic_visemes(data, tmp_path, distance):
    _, y, _, yt = data
    dv = DynamicVisemes(n_classes=12, distance=distance).fit(y)
    again = round_trip(dv, tmp_path / "dv.npz")
    for t in yt:
        np.testing.assert_array_equal(again.classify(t)[1], dv.classify(t)[1])
    if distance == "dtw":      # the defect of the old format: the DTW's training gestures were lost
        plain = DynamicVisemes(n_classes=12).fit(y)     # the reloaded DTW model still classifies by DTW
        assert any(not np.array_equal(plain.classify(t)[1], again.classify(t)[1]) for t in yt + y[:6])


def test_dv_labeller_and_features(data, tmp_path):
    X, y, Xt, _ = data
    lab = DVLabeller(n_classes=12).fit(X, y)
    again = round_trip(lab, tmp_path / "lab.npz")
    assert [u.dvs for u in again.transform(Xt)] == [u.dvs for u in lab.transform(Xt)]
    labelled = lab.fit_transform(X, y)
    vmap = VisemeMap({**DEFAULT_VISEME_MAP.mapping, "b": "V_bee"})
    for params in ({"units": "ph+dv", "context": 5}, {"units": "sv", "viseme_map": vmap},
                   {"units": "ph", "framing": "concatenated", "context": 3, "groups": ("context", "duration")}):
        f = LinguisticFeatures(**params).fit(labelled)
        g = round_trip(f, tmp_path / "f.npz")
        assert g.get_params() == f.get_params()
        for a, b in zip(f.transform(labelled[:2]), g.transform(labelled[:2])):
            np.testing.assert_array_equal(a.indices, b.indices)
            np.testing.assert_array_equal(a.numeric, b.numeric)


def test_context_labels(data, tmp_path):
    X, y, _, _ = data
    labelled = DVLabeller(n_classes=12).fit_transform(X, y)
    for units in ("ph", "sv", "dv", "ph+sv", "ph+dv"):
        f = ContextLabels(units=units).fit(labelled)
        g = round_trip(f, tmp_path / "c.npz")
        assert g.questions_ == f.questions_ and g.layout_ == f.layout_
        a, b = f.transform(labelled[:1])[0], g.transform(labelled[:1])[0]
        assert a.contexts == b.contexts and a.labels == b.labels


@pytest.mark.parametrize("make", [
    lambda: DNNRegressor(n_output_frames=3, **TINY),
    lambda: DNNRegressor(n_output_frames=1, precision="bf16", **TINY),
    lambda: LSTMRegressor(window=5, context=8, **TINY),
    lambda: LSTMRegressor(architecture="many_to_one", window=5, **TINY),
], ids=["dnn-L3", "dnn-bf16-L1", "encoder-decoder", "many-to-one"])
def test_mappers(data, tmp_path, make):
    X, y, Xt, yt = data
    f = LinguisticFeatures(context=3).fit(X)
    m = make().fit(f.transform(X), y)
    again = round_trip(m, tmp_path / "m.npz")
    assert again.get_params() == m.get_params() and again.n_epochs_ == m.n_epochs_
    same(again.predict(f.transform(Xt)), m.predict(f.transform(Xt)))
    assert type(m).load(tmp_path / "m.npz").loss_curve_ == m.loss_curve_
    scores_as_corr(m, f.transform(Xt), yt)
    assert again.score(f.transform(Xt), yt) == m.score(f.transform(Xt), yt)


@pytest.mark.parametrize("gv", [False, True])
@pytest.mark.slow
def test_hsmm(data, tmp_path, gv):
    X, y, Xt, yt = data
    f = ContextLabels().fit(X)
    m = HSMMRegressor(n_mono_iter=1, n_tied_iter=1, min_occupancy=20, gv=gv).fit(f.transform(X), y)
    again = round_trip(m, tmp_path / "h.npz")
    same(again.predict(f.transform(Xt)), m.predict(f.transform(Xt)))
    scores_as_corr(m, f.transform(Xt), yt)


@pytest.mark.slow
def test_pipelines_and_predicted_dvs(data, tmp_path):
    X, y, Xt, yt = data
    first = Pipeline([("features", LinguisticFeatures()), ("model", DNNRegressor(**TINY))])
    second = Pipeline([("dvs", DVLabeller(n_classes=12)), ("features", LinguisticFeatures(units="ph+dv")),
                       ("model", DNNRegressor(**TINY))])
    pred = PredictedDVs(first=first, second=second).fit(X, y)
    again = round_trip(pred, tmp_path / "p.npz")
    same(again.predict(Xt), pred.predict(Xt))
    scores_as_corr(pred, Xt, yt)
    # the chain: the second stage reads the DVs of the first stage's synthesised track, not the reference
    synth = pred.first_.predict(Xt)
    same(pred.predict(Xt), pred.second_.predict([u.with_reference(t) for u, t in zip(Xt, synth)]))
    assert not all(np.array_equal(a, b) for a, b in zip(pred.predict(Xt), pred.second_.predict(Xt)))
    # an unfitted estimator round-trips as its parameters
    fresh = round_trip(clone(pred), tmp_path / "u.npz")
    assert not hasattr(fresh, "first_") and fresh.get_params()["second__dvs__n_classes"] == 12
    hmm = Pipeline([("dvs", DVLabeller(n_classes=12)), ("features", ContextLabels(units="ph+dv")),
                    ("model", HSMMRegressor(n_mono_iter=1, n_tied_iter=1, min_occupancy=20))]).fit(X, y)
    same(round_trip(hmm, tmp_path / "hmm.npz").predict(Xt), hmm.predict(Xt))
    scores_as_corr(hmm, Xt, yt)


def test_damaged_and_foreign_files(small_aam, tmp_path):
    from common.npzfile import save_checked

    path = tmp_path / "a.npz"
    persist.save(small_aam, path)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError, match="truncated"):
        persist.load(path)
    with pytest.raises(ModelFileError, match="not found"):
        persist.load(tmp_path / "none.npz")
    tree = {"$estimator": {"class": "os:system", "params": {"command": "true"}, "state": None}}
    save_checked(tmp_path / "evil.npz", {"format": persist.FORMAT, "format_version": 1, "estimator": tree}, {})
    with pytest.raises(ModelFileError, match="not one of vsynth's"):
        persist.load(tmp_path / "evil.npz")
    tree["$estimator"]["class"] = "common.files:atomic_write_text"
    save_checked(tmp_path / "odd.npz", {"format": persist.FORMAT, "format_version": 1, "estimator": tree}, {})
    with pytest.raises(ModelFileError, match="not a vsynth estimator"):
        persist.load(tmp_path / "odd.npz")
    with zipfile.ZipFile(tmp_path / "odd.npz") as z:       # plain JSON and arrays inside: no pickle
        assert sorted(z.namelist()) == ["checksum.npy", "config.npy"]
    with pytest.raises(VsynthError, match="cannot be saved"):
        from sklearn.linear_model import Ridge
        persist.save(Ridge(), tmp_path / "r.npz")
    persist.save(small_aam, tmp_path / "b.npz")
    with pytest.raises(ModelFileError, match="holds a AAM, not a DNNRegressor"):
        DNNRegressor.load(tmp_path / "b.npz")


def test_sklearn_api_checks_of_the_aam():
    # the AAM transforms frames with their landmarks, not sample arrays, and is no TransformerMixin, so
    # scikit-learn's check generator refuses it; these API checks apply (every other estimator runs the
    # generator's checks in test_estimator.py)
    from sklearn.utils import estimator_checks as ec

    est, name = AAM(), "AAM"
    for check in ("check_no_attributes_set_in_init", "check_get_params_invariance", "check_set_params",
                  "check_estimator_cloneable", "check_estimator_repr", "check_parameters_default_constructible"):
        getattr(ec, check)(name, est)


def test_registry_estimators_are_unfitted_clonable_and_saveable(tmp_path):
    from reports.systems import SYSTEMS, estimator

    for name in SYSTEMS:
        est = estimator(name)
        c = clone(est)
        assert repr(c) == repr(est)
        persist.save(c, tmp_path / "e.npz")
        assert repr(persist.load(tmp_path / "e.npz")) == repr(est)
    cfg = json.loads(str(np.load(tmp_path / "e.npz")["config"]))
    assert cfg["format"] == "vsynth-estimator"
