import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import Pipeline

from common.errors import VsynthError
from common.features.linguistic import LinguisticFeatures
from dnn import DNNRegressor, LSTMRegressor
from dnn.modules import IndexedLinear

TINY = dict(hidden=16, n_layers=1, max_epochs=3, batch_size=64)


@pytest.fixture(scope="module")
def data(small_corpus, small_aam):
    from common.aam import corpus_clips
    ids = small_corpus.split("train")
    X = small_corpus.utterances("train")
    y = [t[:, :6] for t in small_aam.transform(corpus_clips(small_corpus, ids))]
    return X, y


def test_indexed_linear_equals_dense_linear():
    torch.manual_seed(0)
    for n_onehot in (30, 3000):  # both code paths
        lin = IndexedLinear(n_onehot, 4, 5)
        idx = torch.stack([torch.randint(0, n_onehot // 3, (8,)), torch.randint(n_onehot // 3, n_onehot, (8,))], 1)
        num = torch.randn(8, 4)
        dense = torch.zeros(8, n_onehot + 4)
        dense[torch.arange(8)[:, None], idx] = 1
        dense[:, n_onehot:] = num
        expect = dense @ lin.dense_weight().T + lin.numeric.bias
        assert torch.allclose(lin(idx, num), expect, atol=1e-5)


def test_indexed_linear_gradients_equal_the_dense_linears():
    """The CPU's gather-sum input layer (below DENSE_BELOW: a backward of one index_add_ per block) and the
    EmbeddingBag one (at and above it) train as the dense linear layer does: the same outputs and weight
    gradients on window-shaped (batch, K, blocks) inputs, and the same again on a second run."""
    for n_onehot in (30, 3000):
        torch.manual_seed(1)
        lin = IndexedLinear(n_onehot, 4, 5)
        third = n_onehot // 3
        idx = torch.stack([torch.randint(0, third, (6, 7)), torch.randint(third, 2 * third, (6, 7)),
                           torch.randint(2 * third, n_onehot, (6, 7))], -1)           # 6 windows of 7 frames
        num, g = torch.randn(6, 7, 4), torch.randn(6, 7, 5)
        grads = []
        for _ in range(2):
            lin.zero_grad()
            (lin(idx, num) * g).sum().backward()
            grads.append(lin.table.weight.grad.clone())
        dense = torch.nn.functional.one_hot(idx, n_onehot).sum(-2).float()
        w = lin.table.weight.detach()[:n_onehot].clone().requires_grad_(True)
        expect = dense @ w + lin.numeric(num)
        (expect * g).sum().backward()
        assert torch.allclose(lin(idx, num), expect, atol=1e-5)
        assert torch.allclose(grads[0][:n_onehot], w.grad, atol=1e-5)
        assert torch.equal(grads[0], grads[1])
        assert lin.numeric.weight.grad is not None


@pytest.mark.slow
def test_dnn_fits_and_predicts(data):
    X, y = data
    pipe = Pipeline([("features", LinguisticFeatures(context=5)), ("model", DNNRegressor(**TINY))])
    pipe.fit(X, y)
    pred = pipe.predict(X[:2])
    assert [p.shape for p in pred] == [t.shape for t in y[:2]]
    model = pipe.named_steps["model"]
    assert len(model.loss_curve_) == model.n_epochs_ and model.loss_curve_[-1] < model.loss_curve_[0]


@pytest.mark.parametrize("arch", ["encoder_decoder", "many_to_one"])
def test_lstm_architectures(data, arch):
    X, y = data
    f = LinguisticFeatures(context=1).fit(X)
    m = LSTMRegressor(architecture=arch, window=5, context=8, **TINY).fit(f.transform(X), y)
    pred = m.predict(f.transform(X[:1]))[0]
    assert pred.shape == y[0].shape and np.isfinite(pred).all()


def test_same_seed_same_weights_and_global_rng_untouched(data):
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a = DNNRegressor(random_state=7, **TINY).fit(F, y)
    after = torch.rand(1)
    b = DNNRegressor(random_state=7, **TINY).fit(F, y)
    c = DNNRegressor(random_state=8, **TINY).fit(F, y)
    assert torch.equal(before, after)
    sa, sb, sc = (m.module_.state_dict() for m in (a, b, c))
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


def test_early_stopping_on_a_given_validation_split(data):
    """With ``validation`` the curve early stopping watches is measured on those utterances (the best epoch's
    loss is the kept model's loss on them), and every training utterance is trained on; a Pipeline gets its
    validation utterances through its own fitted steps (common.validation.fit_validated)."""
    from common.validation import fit_validated

    X, y = data
    f = LinguisticFeatures(context=3).fit(X)
    F = f.transform(X)
    m = DNNRegressor(random_state=0, **{**TINY, "max_epochs": 4}).fit(F[:-3], y[:-3], validation=(F[-3:], y[-3:]))
    pred = m.predict(F[-3:])
    loss = np.mean(np.concatenate([((p - t) / m.y_std_) ** 2 for p, t in zip(pred, y[-3:])]))
    assert np.isclose(loss, min(m.validation_curve_), rtol=2e-2)
    pipe = Pipeline([("features", LinguisticFeatures(context=3)), ("model", DNNRegressor(random_state=0, **TINY))])
    fit_validated(pipe, X[:-3], y[:-3], validation=(X[-3:], y[-3:]))
    assert len(pipe.named_steps["model"].validation_curve_) == pipe.named_steps["model"].n_epochs_
    with pytest.raises(VsynthError, match="validation must be a pair"):
        DNNRegressor(**TINY).fit(F, y, validation=F)


def test_checkpoints_are_removed_after_a_fit_unless_kept(data, tmp_path):
    import stat

    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    DNNRegressor(**dict(TINY, checkpoint_every=1), checkpoint_dir=str(tmp_path / "a")).fit(F, y)
    assert not list((tmp_path / "a").glob("checkpoint-*"))
    DNNRegressor(**dict(TINY, checkpoint_every=1), checkpoint_dir=str(tmp_path / "b"), keep_checkpoints=True).fit(F, y)
    kept = list((tmp_path / "b").glob("checkpoint-*.pt"))
    assert len(kept) == 1 and stat.S_IMODE(kept[0].stat().st_mode) == 0o644


def test_killed_training_resumes_from_checkpoint(data, tmp_path, monkeypatch):
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    params = dict(TINY, max_epochs=4, patience=100, checkpoint_every=1)
    full = DNNRegressor(**params, checkpoint_dir=str(tmp_path / "a")).fit(F, y)
    # kill a second run during its third epoch's validation: checkpoints exist up to epoch 2
    real = DNNRegressor._evaluate
    calls = {"n": 0}

    def dying(self, data):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, data)
    monkeypatch.setattr(DNNRegressor, "_evaluate", dying)
    with pytest.raises(KeyboardInterrupt):
        DNNRegressor(**params, checkpoint_dir=str(tmp_path / "b")).fit(F, y)
    monkeypatch.setattr(DNNRegressor, "_evaluate", real)
    state = torch.load(next((tmp_path / "b").glob("checkpoint-*.pt")), weights_only=True)
    assert state["epoch"] == 2
    resumed = DNNRegressor(**params, checkpoint_dir=str(tmp_path / "b"), resume=True).fit(F, y)
    assert np.allclose(resumed.loss_curve_, full.loss_curve_)
    assert all(torch.allclose(resumed.module_.state_dict()[k], full.module_.state_dict()[k])
               for k in full.module_.state_dict())


def test_a_fit_resumes_only_when_asked_and_only_its_own_checkpoint(data, tmp_path):
    """By default a fit after an interrupted one is a fresh fit; with resume=True a checkpoint made from other
    features (same shapes, other values) is not taken up either."""
    from dataclasses import replace

    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    other = [replace(f, numeric=f.numeric + 0.5) for f in F]
    params = dict(TINY, max_epochs=3, patience=100, checkpoint_every=1, keep_checkpoints=True)
    first = DNNRegressor(**params, checkpoint_dir=str(tmp_path)).fit(F, y)       # leaves its last checkpoint
    assert len(list(tmp_path.glob("checkpoint-*.pt"))) == 1
    fresh = DNNRegressor(**params).fit(other, y)
    for resume in (False, True):
        m = DNNRegressor(**params, checkpoint_dir=str(tmp_path), resume=resume).fit(other, y)
        assert np.allclose(m.loss_curve_, fresh.loss_curve_) and not np.allclose(m.loss_curve_, first.loss_curve_)


def test_sklearn_contract(data):
    X, y = data
    m = DNNRegressor(hidden=8)
    assert clone(m).get_params()["hidden"] == 8
    with pytest.raises(NotFittedError):
        m.predict([])
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    with pytest.raises(VsynthError, match="need one track per utterance"):
        DNNRegressor(**TINY).fit(F, y[:-1])
    with pytest.raises(VsynthError, match="preset must be one of"):
        DNNRegressor(preset="huge").fit(F, y)
    fitted = DNNRegressor(**TINY).fit(F, y)
    other = LinguisticFeatures(context=5).fit(X).transform(X[:1])
    with pytest.raises(VsynthError, match="other feature settings"):
        fitted.predict(other)


def test_bf16_autocast_runs(data):
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    m = DNNRegressor(precision="bf16", **TINY).fit(F, y)
    assert np.isfinite(m.predict(F[:1])[0]).all()


def test_bf16_autocast_trains_both_lstms(data):
    """bf16 autocast (asked for, or the paper preset's precision on a CPU with bf16 units) trains both LSTMs on
    a one-hot part narrower than DENSE_BELOW, where the CPU's input layer is the gather-sum (which must hand
    the LSTM the autocast dtype, as the dense matmul did)."""
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    assert F[0].n_onehot < IndexedLinear.DENSE_BELOW
    for arch in ("encoder_decoder", "many_to_one"):
        lstm = LSTMRegressor(architecture=arch, window=5, context=8, precision="bf16", **TINY).fit(F, y)
        assert np.isfinite(lstm.predict(F[:1])[0]).all() and np.isfinite(lstm.loss_curve_).all()


def test_device_choice_and_errors(data):
    from dnn.device import resolve_device, resolve_precision

    X, y = data
    F = LinguisticFeatures(context=3).fit(X[:2]).transform(X[:2])
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type in ("cpu", "cuda", "mps")
    if not torch.cuda.is_available():
        with pytest.raises(VsynthError, match="(has no CUDA|no CUDA GPU is visible); install a CUDA build of torch"):
            DNNRegressor(device="cuda", **TINY).fit(F, y[:2])
        with pytest.warns(Warning, match="using the CPU"):
            assert resolve_device("cuda", fallback=True).type == "cpu"
    with pytest.raises(VsynthError, match="device must be"):
        resolve_device("tpu")
    assert resolve_precision("fp32", torch.device("cpu")) == "fp32"
    with pytest.raises(VsynthError, match="'fp16' needs a GPU"):
        resolve_precision("fp16", torch.device("cpu"))
    with pytest.raises(VsynthError, match="precision must be"):
        resolve_precision("int8", torch.device("cpu"))


class DeviceWatch(torch.overrides.TorchFunctionMode):
    """Records the device of every tensor that goes into or comes out of a torch function."""

    def __init__(self):
        super().__init__()
        self.devices = set()

    def __torch_function__(self, func, types, args=(), kwargs=None):
        out = func(*args, **(kwargs or {}))
        for x in list(args) + list((kwargs or {}).values()) + [out]:
            for t in (x if isinstance(x, (list, tuple)) else [x]):
                if isinstance(t, torch.Tensor):
                    self.devices.add(t.device.type)
        return out


@pytest.mark.parametrize("device", ["cpu", "meta"] + (["cuda"] if torch.cuda.is_available() else []))
def test_every_tensor_of_a_forward_pass_is_on_the_models_device(device):
    """The modules make every tensor on their inputs' device: on "meta" a stray CPU tensor would fail."""
    from dnn.modules import EncoderDecoder, FeedForward, ManyToOneLSTM

    for onehot in (300, 3000):          # the dense scatter and the embedding-bag input paths
        for module, shape in ((FeedForward(onehot, 5, 16, 2, 6, 0.5), (7,)),
                              (ManyToOneLSTM(onehot, 5, 8, 2, 3, 2, 0.5), (4, 7)),
                              (EncoderDecoder(onehot, 5, 8, 2, 12, 3, 2, 0.5), (4, 7))):
            module = module.to(device).train()
            idx = torch.randint(0, onehot, shape + (3,)).to(device)
            num = torch.randn(shape + (5,)).to(device)
            with DeviceWatch() as watch:
                out = module(idx, num)
                out.sum().backward() if device != "meta" else None
            assert watch.devices == {device}, (type(module).__name__, watch.devices)


def test_fit_and_predict_keep_to_the_device(data):
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    with DeviceWatch() as watch:
        m = LSTMRegressor(window=5, context=8, device="cpu", **TINY).fit(F, y)
        m.predict(F[:1])
    assert watch.devices == {"cpu"} and m.device_.type == "cpu"


def test_a_checkpoint_of_another_precision_resumes_and_says_so(data, tmp_path, monkeypatch):
    X, y = data
    F = LinguisticFeatures(context=3).fit(X).transform(X)
    params = dict(TINY, max_epochs=3, patience=100, checkpoint_every=1, keep_checkpoints=True)
    DNNRegressor(**params, precision="fp32", checkpoint_dir=str(tmp_path)).fit(F, y)
    ck = next(tmp_path.glob("checkpoint-*.pt"))
    state = torch.load(ck, weights_only=True)
    state["epoch"], state["precision"] = 1, "bf16"
    state["loss_curve"], state["validation_curve"] = state["loss_curve"][:1], state["validation_curve"][:1]
    torch.save(state, ck)
    with pytest.warns(Warning, match="a checkpoint of a cpu / bf16 run resumed on cpu / fp32"):
        m = DNNRegressor(**params, precision="fp32", checkpoint_dir=str(tmp_path), resume=True).fit(F, y)
    assert m.n_epochs_ == 3


@pytest.mark.slow
def test_a_loaded_dnn_predicts_without_torch(data, tmp_path):
    """In a process that has not imported torch, a saved DNN predicts with NumPy, the same function as the
    torch module (fp32 on the CPU), and torch is never imported; asking for it (``module_``) still works."""
    import subprocess
    import sys

    from common.persist import load, save

    X, y = data
    f = LinguisticFeatures(context=3).fit(X)
    m = DNNRegressor(hidden=16, n_layers=2, max_epochs=2, batch_size=64).fit(f.transform(X), y)
    F = f.transform(X[:3])
    expect = m.predict(F)
    save(m, tmp_path / "m.npz")
    np.savez(tmp_path / "in.npz", *[a for x in F for a in (x.indices, x.numeric)])
    code = f"""
import sys, numpy as np
from common.persist import load
from common.features.linguistic import FeatureSequence
m = load({str(tmp_path / "m.npz")!r})
a = np.load({str(tmp_path / "in.npz")!r})
xs = [a[f"arr_{{k}}"] for k in range(len(a.files))]
np.savez({str(tmp_path / "out.npz")!r}, *m.predict([FeatureSequence(i, n, {F[0].n_onehot})
                                                    for i, n in zip(xs[::2], xs[1::2])]))
assert "torch" not in sys.modules, "torch was imported"
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    got = np.load(tmp_path / "out.npz")
    for k, e in enumerate(expect):
        assert np.allclose(got[f"arr_{k}"], e, atol=1e-4)
    loaded = load(tmp_path / "m.npz")
    assert isinstance(loaded.torch_module(), torch.nn.Module)        # built from the weights (torch is imported)
    assert all(np.allclose(a, b, atol=1e-4) for a, b in zip(loaded.predict(F), expect))
