"""scikit-learn estimators around the torch mappers: ``DNNRegressor`` and ``LSTMRegressor``.

Contract: ``fit(X, y)`` with X a list of per-utterance :class:`~common.features.FeatureSequence` (the output
of :class:`~common.features.LinguisticFeatures`) and y a list of AAM tracks ``(n_frames, n_dims)``;
``predict(X)`` returns a list of tracks. So ``Pipeline([("features", LinguisticFeatures(...)),
("model", DNNRegressor(...))])`` maps utterances to tracks and works with ``GridSearchCV``.

Training: inputs are read as one-hot indices plus numeric columns (see :class:`dnn.modules.IndexedLinear`);
outputs are standardised with the training tracks' mean and deviation; a ``validation_fraction`` of the
training utterances (whole utterances) is held out for early stopping after ``patience`` epochs without
improvement, and the best epoch's weights are kept; ``loss_curve_`` and ``validation_curve_`` hold the
per-epoch losses. Every ``checkpoint_every`` epochs the state (weights, optimiser, epoch, curves, random
states) is written to ``checkpoint_dir`` through a temporary file, named by a digest of everything the fit
depends on (the parameters and every value of the training and validation inputs and targets); only a fit
asked to (``resume=True``, ``vsynth train --resume``) goes on from a checkpoint, and only from one of the
same digest, so by default ``fit(X2)`` after an interrupted ``fit(X1)`` is a fresh ``fit(X2)``, as
scikit-learn requires. A fit that ends removes its checkpoint (unless ``keep_checkpoints``).
Fitted mappers are saved with :mod:`common.persist` (weights as float32 arrays, no pickle).
Device and precision: ``device="auto"`` trains on CUDA, then MPS, then the CPU; every tensor and module
lives there and the training examples are moved there once (:class:`_Batches`). ``precision="auto"`` runs
the forward pass under bf16 autocast where the device has bf16 units (this CPU does: about twice as fast to
train, ``bench/train_speed.py``), fp16 with gradient scaling on GPUs without, else fp32; ``"fp32"`` is exact.
``random_state`` seeds a forked torch RNG inside ``fit``, so the same seed gives the same weights on the same
device, and the global RNG is left as it was.

Prediction runs in fp32 on the CPU (bf16 speeds training up but saves nothing at prediction sizes, and costs
accuracy) and under the training precision on a GPU. A saved DNN loaded into a process that has not imported
torch predicts with NumPy (:func:`_numpy_forward`: the same function as the torch module, to float32
rounding, tested) unless a device other than ``auto``/``cpu`` is asked for; the torch module is built when
anything else needs it.

Presets (:data:`PRESETS`): ``paper`` is the paper's settings (with Keras's default initialisation, which its
Keras models had: :func:`dnn.modules.keras_init`), ``fast`` is sized for the built-in corpus on 2 cores
(Adam, PyTorch's initialisation) and keeps the paper's relative sizes, so that comparisons between the
models are the paper's: all three networks 2 layers deep (the paper's 3), each an eighth of the paper's
width (DNN 2 x 375 for 3 x 3000; both LSTMs 2 x 32 for 3 x 256, the encoder-decoder's context 96 for 768).
It trains in fp32 (on this CPU, at these sizes, bf16 autocast measured 2.2x slower for the DNN and 1.9x
for the encoder-decoder: its casts cost more than its matrix units save) and each epoch on every other
frame's window (``subsample=2``, alternating the half epoch by epoch: neighbouring frames' windows are
nearly the same example), so that the report's 49 models x 3 seeds fit on 2 cores.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin

from common.errors import ModelFileError, VsynthError
from common.features import make_windows, overlap_average
from common.files import atomic_path
from common.persist import Persistent



class _Torch:
    """``torch``, imported on first use: importing it costs a second or more, and a saved DNN predicts
    without it (:meth:`_Mapper.predict`), so ``vsynth say`` never pays for it."""

    def __getattr__(self, name):
        import torch as module

        return getattr(module, name)


torch = _Torch()

PRESETS = {
    "dnn": {
        "paper": dict(hidden=3000, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=0.3, momentum=0.9,
                      batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto", subsample=1),
        "fast": dict(hidden=375, n_layers=2, dropout=0.2, optimizer="adam", learning_rate=1e-3, momentum=0.9,
                     batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2),
    },
    "many_to_one": {
        "paper": dict(hidden=256, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=3e-5, momentum=0.9,
                      batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto", subsample=1),
        "fast": dict(hidden=32, n_layers=2, dropout=0.1, optimizer="adam", learning_rate=2e-3, momentum=0.9,
                     batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2),
    },
    "encoder_decoder": {
        "paper": dict(hidden=256, n_layers=3, context=768, dropout=0.5, optimizer="sgd", learning_rate=3e-5,
                      momentum=0.9, batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto",
                      subsample=1),
        "fast": dict(hidden=32, n_layers=2, context=96, dropout=0.1, optimizer="adam", learning_rate=2e-3,
                     momentum=0.9, batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32",
                     subsample=2),
    },
}


CUDA_HELP = ("install a CUDA build of torch, e.g. pip install torch==2.13.0 --index-url "
             "https://download.pytorch.org/whl/cu126 (see the README, 'Choosing a CPU or CUDA build of torch')")


def resolve_device(device, fallback: bool = False) -> torch.device:
    """``"auto"`` -> cuda, then mps, then cpu; an explicit device must be available (a clear error otherwise,
    or with ``fallback`` the CPU and a warning: a saved model trained on a GPU still loads without one)."""
    d = "auto" if device is None else str(device)
    if d == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda")
        mps = getattr(torch.backends, "mps", None)
        return torch.device("mps") if mps is not None and mps.is_available() else torch.device("cpu")
    try:
        dev = torch.device(d)
    except RuntimeError:
        raise VsynthError(f"device must be 'auto', 'cpu', 'cuda', 'cuda:N' or 'mps', got {device!r}") from None
    problem = None
    if dev.type == "cuda" and not torch.cuda.is_available():
        problem = (f"device {d!r}: this torch ({torch.__version__}) has no CUDA" if torch.version.cuda is None else
                   f"device {d!r}: no CUDA GPU is visible") + f"; {CUDA_HELP}"
    elif dev.type == "cuda" and (dev.index or 0) >= torch.cuda.device_count():
        problem = f"device {d!r}: only {torch.cuda.device_count()} CUDA device(s)"
    elif dev.type == "mps" and not (getattr(torch.backends, "mps", None) and torch.backends.mps.is_available()):
        problem = f"device {d!r}: Apple's MPS is not available here"
    elif dev.type not in ("cpu", "cuda", "mps"):
        problem = f"device must be 'auto', 'cpu', 'cuda', 'cuda:N' or 'mps', got {device!r}"
    if problem is None:
        return dev
    if fallback:
        import warnings

        from common.errors import VsynthWarning

        warnings.warn(f"{problem}; using the CPU", VsynthWarning)
        return torch.device("cpu")
    raise VsynthError(problem)


def resolve_precision(precision: str, device: torch.device) -> str:
    """``"auto"``: bf16 where the device computes it natively (CUDA with bf16, CPUs with AVX512-BF16/AMX),
    fp16 with gradient scaling on other GPUs, fp32 otherwise; or ``"fp32"``, ``"bf16"``, ``"fp16"``."""
    if precision not in ("auto", "fp32", "bf16", "fp16"):
        raise VsynthError(f"precision must be 'auto', 'fp32', 'bf16' or 'fp16', got {precision!r}")
    if precision == "auto":
        if device.type == "cuda":
            return "bf16" if torch.cuda.is_bf16_supported() else "fp16"
        if device.type == "cpu":
            return "bf16" if torch.ops.mkldnn._is_mkldnn_bf16_supported() else "fp32"
        return "fp32"
    if precision == "fp16" and device.type == "cpu":
        raise VsynthError("precision 'fp16' needs a GPU; on the CPU use 'bf16' or 'fp32'")
    return precision


def _to_cpu(obj):
    """Tensors of a (nested) state dict moved to the CPU."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_to_cpu(v) for v in obj]
    return obj


class _Batches:
    """Training examples (index-coded inputs, numeric inputs, targets) kept on the training device, so a
    batch is one gather there: no per-batch Python loop over utterances and, on a GPU, no per-batch copy.
    Examples too large for the GPU stay in pinned host memory and each batch is copied asynchronously."""

    MAX_DEVICE_BYTES = 2 << 30

    def __init__(self, tensors, device: torch.device):
        self.n = len(tensors[0])
        self.device = device
        size = sum(t.element_size() * t.numel() for t in tensors)
        self.on_device = device.type == "cpu" or size <= self.MAX_DEVICE_BYTES
        if self.on_device:
            self.tensors = tuple(t.to(device) for t in tensors)
        else:
            self.tensors = tuple(t.pin_memory() for t in tensors)

    def shuffled(self, batch: int, subsample: int = 1, epoch: int = 0):
        """Shuffled batches of the examples; with ``subsample`` k > 1 only every k-th example, starting at
        ``epoch`` mod k, so k epochs together see every example once."""
        perm = torch.randperm(self.n, device=self.device if self.on_device else "cpu")
        if subsample > 1:
            perm = perm[perm % subsample == epoch % subsample]
        return [perm[b0:b0 + batch] for b0 in range(0, len(perm), batch)]

    def ordered(self, batch: int):
        idx = torch.arange(self.n, device=self.device if self.on_device else "cpu")
        return [idx[b0:b0 + batch] for b0 in range(0, self.n, batch)]

    def batch(self, sel):
        if self.on_device:
            return tuple(t[sel] for t in self.tensors)
        return tuple(t[sel].to(self.device, non_blocking=True) for t in self.tensors)


def _stack(X):
    idx = np.concatenate([x.indices for x in X]).astype(np.int64)
    num = np.concatenate([x.numeric for x in X]).astype(np.float32)
    return idx, num


class _Mapper(Persistent, RegressorMixin, BaseEstimator):
    """Shared training loop; subclasses build the module and the (input, target) examples."""

    kind = "dnn"

    # --- examples -------------------------------------------------------------------------------------
    def _examples(self, X, Y=None):
        """Per utterance: inputs and, if Y, targets, plus what is needed to assemble predictions."""
        raise NotImplementedError

    def _check_xy(self, X, y):
        X, y = list(X), list(y)
        if len(X) != len(y) or not X:
            raise VsynthError(f"need one track per utterance: {len(X)} feature sequences, {len(y)} tracks")
        for k, (a, b) in enumerate(zip(X, y)):
            if not hasattr(a, "indices"):
                raise VsynthError(f"utterance {k}: inputs must be FeatureSequence objects from "
                                  f"LinguisticFeatures, got {type(a).__name__}")
            if len(a) != len(b):
                raise VsynthError(f"utterance {k}: {len(a)} feature frames but the track has {len(b)}")
        return X, [np.asarray(b, dtype=np.float32) for b in y]

    def _hyper(self):
        preset = PRESETS[self.kind].get(self.preset)
        if preset is None:
            raise VsynthError(f"preset must be one of {sorted(PRESETS[self.kind])}, got {self.preset!r}")
        h = dict(preset)
        for k in h:
            v = getattr(self, k, None)
            if v is not None and not (k == "precision" and v == "auto"):
                h[k] = v
        return h

    def _optimizer(self, params, h):
        """The preset's optimiser, fused where torch has a fused kernel for the device (one pass over the
        parameters instead of one per operation: a third of a paper-size DNN step on this CPU)."""
        if h["optimizer"] not in ("sgd", "adam"):
            raise VsynthError(f"optimizer must be 'sgd' or 'adam', got {h['optimizer']!r}")
        params = list(params)
        make = ((lambda **kw: torch.optim.SGD(params, lr=h["learning_rate"], momentum=h["momentum"], **kw))
                if h["optimizer"] == "sgd" else (lambda **kw: torch.optim.Adam(params, lr=h["learning_rate"], **kw)))
        try:
            return make(fused=True)
        except (RuntimeError, TypeError, ValueError):
            return make()

    def _new_module(self, h):
        """A freshly initialised module of hyperparameters ``h`` (the preset's initialisation) on
        ``device_``, from the torch RNG."""
        from .modules import keras_init

        module = self._build(h)
        if h.get("init") == "keras":
            keras_init(module)
        return module.to(self.device_)

    # --- device and precision ------------------------------------------------------------------------------
    def _device(self) -> torch.device:
        return resolve_device(self.device)

    def _precision(self, device: torch.device, h: dict) -> str:
        """``precision``, or with ``auto`` the preset's (``auto`` again: the device's choice)."""
        return resolve_precision(h.get("precision", "auto"), device)

    def _autocast(self):
        dtype = {"bf16": torch.bfloat16, "fp16": torch.float16}.get(self.precision_)
        return torch.autocast(self.device_.type, dtype=dtype or torch.float32, enabled=dtype is not None)

    # --- fit ---------------------------------------------------------------------------------------------
    def fit(self, X, y, validation=None):
        """Train on utterances ``X`` (feature sequences) and tracks ``y``. ``validation``, a pair ``(X_val,
        y_val)`` of held-out utterances (a corpus's own validation split, as the paper keeps one), is what early
        stopping watches; without it a ``validation_fraction`` of ``X`` is held out for it."""
        X, y = self._check_xy(X, y)
        if validation is not None:
            try:
                Xv, yv = validation
            except (TypeError, ValueError):
                raise VsynthError("validation must be a pair (X_val, y_val)") from None
            Xv, yv = self._check_xy(Xv, yv)
        h = self._hyper()
        self.device_ = self._device()
        self.precision_ = self._precision(self.device_, h)
        Y = np.concatenate(y)
        self.y_mean_, self.y_std_ = Y.mean(0), np.maximum(Y.std(0), 1e-6)
        self.n_dims_ = Y.shape[1]
        self.n_onehot_, self.n_numeric_ = X[0].n_onehot, X[0].numeric.shape[1]
        rng = np.random.default_rng(self.random_state)
        order = rng.permutation(len(X))
        yn = [(t - self.y_mean_) / self.y_std_ for t in y]
        if validation is None:
            n_val = int(round(self.validation_fraction * len(X))) if len(X) > 2 else 0
            val, train = order[:n_val], order[n_val:]
            Xv, yvn = [X[i] for i in val], [yn[i] for i in val]
        else:
            train, Xv, yvn = order, Xv, [(t - self.y_mean_) / self.y_std_ for t in yv]
        tr = _Batches(self._examples([X[i] for i in train], [yn[i] for i in train]), self.device_)
        va = _Batches(self._examples(Xv, yvn), self.device_) if Xv else None
        key = self._config_key(X, y, h, Xv, yvn)
        dev = self.device_
        with torch.random.fork_rng(devices=[dev.index or 0] if dev.type == "cuda" else []):
            torch.manual_seed(int(rng.integers(2**31)))
            self.module_ = self._new_module(h)
            opt = self._optimizer(self.module_.parameters(), h)
            scaler = torch.amp.GradScaler(dev.type) if self.precision_ == "fp16" else None
            start, best, best_state, self.loss_curve_, self.validation_curve_ = 0, np.inf, None, [], []
            bad = 0
            ck = self._load_checkpoint(key, opt) if self.resume else None
            if ck is not None:
                start, best, bad, best_state = ck
            t0 = time.perf_counter()
            for epoch in range(start, h["max_epochs"]):
                self.module_.train()
                total = torch.zeros((), device=dev)
                for sel in tr.shuffled(h["batch_size"], h.get("subsample", 1), epoch):
                    loss = self._loss(tr, sel)
                    opt.zero_grad(set_to_none=True)
                    if scaler is not None:
                        scaler.scale(loss).backward()
                        scaler.step(opt)
                        scaler.update()
                    else:
                        loss.backward()
                        opt.step()
                    total += loss.detach() * len(sel)
                self.loss_curve_.append(float(total) / max(1, -(-tr.n // h.get("subsample", 1))))
                if va is not None:
                    v = self._evaluate(va)
                    self.validation_curve_.append(v)
                    if v < best - 1e-5:
                        best, bad = v, 0
                        best_state = {k: t.detach().clone() for k, t in self.module_.state_dict().items()}
                    else:
                        bad += 1
                if self.checkpoint_dir and (epoch + 1) % self.checkpoint_every == 0:
                    self._save_checkpoint(key, opt, epoch + 1, best, bad, best_state)
                if va is not None and bad >= h["patience"]:
                    break
            if best_state is not None:
                self.module_.load_state_dict(best_state)
            if self.checkpoint_dir and not self.keep_checkpoints:
                self._ck_paths(key).unlink(missing_ok=True)
            self.n_epochs_ = len(self.loss_curve_)
            self.fit_seconds_ = time.perf_counter() - t0
        self.module_.eval()
        return self

    def _loss(self, data, sel):
        idx, num, tgt = data.batch(sel)
        with self._autocast():
            out = self.module_(idx, num)
        return torch.nn.functional.mse_loss(out.float(), tgt)

    def _evaluate(self, data):
        self.module_.eval()
        total = torch.zeros((), device=self.device_)
        with torch.no_grad():
            for sel in data.ordered(4096):
                idx, num, tgt = data.batch(sel)
                with self._autocast():
                    out = self.module_(idx, num)
                total += torch.nn.functional.mse_loss(out.float(), tgt, reduction="sum")
        return float(total) / (data.n * data.tensors[2][0].numel())

    # --- predict ------------------------------------------------------------------------------------------
    def _require(self):
        if "module_" not in self.__dict__ and "_saved" not in self.__dict__:
            from sklearn.exceptions import NotFittedError

            raise NotFittedError(f"this {type(self).__name__} is not fitted: call fit() or load()")

    def __getattr__(self, name):
        # a loaded mapper builds its torch module (and resolves its device) when something first needs it
        saved = self.__dict__.get("_saved")
        if saved is None or name not in ("module_", "device_", "precision_"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        self._build_saved(saved)
        return self.__dict__[name]

    def _numpy_path(self) -> bool:
        import sys

        return ("module_" not in self.__dict__ and self.kind == "dnn" and str(self.device) in ("auto", "cpu")
                and (str(self.device) == "cpu" or "torch" not in sys.modules))

    def predict(self, X):
        self._require()
        use_numpy = self._numpy_path()
        out = []
        for x in X:
            self._check_columns(x)
            idx, num, assemble = self._inputs(x)
            if use_numpy:
                y = _numpy_forward(self._saved["weights"], idx, num)
            else:
                y = self._torch_forward(idx, num)
            pred = assemble(y)
            out.append((pred * self.y_std_ + self.y_mean_).astype(np.float32))
        return out

    def _check_columns(self, x):
        if x.n_onehot != self.n_onehot_ or x.numeric.shape[1] != self.n_numeric_:
            raise VsynthError(f"features have {x.n_onehot} one-hot and {x.numeric.shape[1]} numeric columns; "
                              f"the model was trained on {self.n_onehot_} and {self.n_numeric_} (other "
                              f"feature settings?)")

    def _torch_forward(self, idx, num):
        self.module_.eval()
        parts = []
        with torch.no_grad():
            for b0 in range(0, len(idx), 2048):
                a = torch.from_numpy(idx[b0:b0 + 2048]).to(self.device_)
                b = torch.from_numpy(num[b0:b0 + 2048]).to(self.device_)
                if self.device_.type == "cpu":
                    y = self.module_(a, b)
                else:
                    with self._autocast():
                        y = self.module_(a, b)
                parts.append(y.float().cpu())
        return torch.cat(parts).numpy()

    def score(self, X, y, sample_weight=None):
        from common.metrics import evaluate

        return evaluate(list(y), self.predict(X))["corr_mean"]

    # --- persistence -----------------------------------------------------------------------------------------
    def _config_key(self, X, y, h, Xv=(), yv=()) -> str:
        """A digest of everything a fit depends on: the parameters (but ``resume`` and where checkpoints go),
        the preset's values, and every input and target value of the training and validation utterances."""
        params = {k: v for k, v in self.get_params().items() if k not in ("resume", "checkpoint_dir", "keep_checkpoints")}
        hsh = hashlib.sha256(json.dumps({"params": params, "h": h}, sort_keys=True, default=str).encode())
        for part, (xs, ys) in (("train", (X, y)), ("validation", (Xv, yv))):
            hsh.update(part.encode())
            for a, b in zip(xs, ys):
                for arr in (a.indices, a.numeric, b):
                    arr = np.ascontiguousarray(arr)
                    hsh.update(f"{arr.dtype}{arr.shape}".encode())
                    hsh.update(arr.tobytes())
        return hsh.hexdigest()[:24]

    def _ck_paths(self, key):
        d = Path(self.checkpoint_dir)
        return d / f"checkpoint-{key}.pt"

    def _save_checkpoint(self, key, opt, epoch, best, bad, best_state):
        """Everything to resume exactly, as CPU tensors (so any machine can read it)."""
        path = self._ck_paths(key)
        dev = self.device_
        state = {"epoch": epoch, "best": best, "bad": bad, "model": _to_cpu(self.module_.state_dict()),
                 "optimizer": _to_cpu(opt.state_dict()), "best_state": _to_cpu(best_state),
                 "loss_curve": self.loss_curve_, "validation_curve": self.validation_curve_,
                 "torch_rng": torch.get_rng_state(), "device": dev.type, "precision": self.precision_,
                 "cuda_rng": torch.cuda.get_rng_state(dev) if dev.type == "cuda" else None}
        with atomic_path(path, suffix=".pt") as tmp:
            torch.save(state, tmp)

    def _load_checkpoint(self, key, opt):
        if not self.checkpoint_dir:
            return None
        path = self._ck_paths(key)
        if not path.is_file():
            return None
        import warnings

        from common.errors import VsynthWarning

        try:
            state = torch.load(path, weights_only=True, map_location="cpu")
        except Exception as exc:  # a torn or foreign file: start afresh, say so
            warnings.warn(f"{path}: unreadable checkpoint ({exc}); training from the start", VsynthWarning)
            return None
        made = (state.get("device", "cpu"), state.get("precision", "fp32"))
        if made != (self.device_.type, self.precision_):
            warnings.warn(f"{path}: a checkpoint of a {made[0]} / {made[1]} run resumed on {self.device_.type} / "
                          f"{self.precision_}: training goes on from its weights and optimiser state, but will not "
                          f"repeat the other run's numbers exactly", VsynthWarning)
        dev = self.device_
        self.module_.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        self.loss_curve_ = list(state["loss_curve"])
        self.validation_curve_ = list(state["validation_curve"])
        torch.set_rng_state(state["torch_rng"])
        if dev.type == "cuda" and state.get("cuda_rng") is not None and made[0] == "cuda":
            torch.cuda.set_rng_state(state["cuda_rng"], dev)
        best_state = state["best_state"]
        if best_state is not None:
            best_state = {k: v.to(dev) for k, v in best_state.items()}
        return state["epoch"], state["best"], state["bad"], best_state

    # --- persistence (common.persist) -----------------------------------------------------------------------
    def _get_state(self) -> dict:
        if "module_" not in self.__dict__:
            weights = self._saved["weights"]
        else:
            weights = {k: v.detach().cpu().float().numpy() if v.is_floating_point() else v.detach().cpu().numpy()
                       for k, v in self.module_.state_dict().items()}
        return {"weights": weights, "y_mean": np.asarray(self.y_mean_, np.float32),
                "y_std": np.asarray(self.y_std_, np.float32), "hyper": self._hyper(), "n_dims": self.n_dims_,
                "n_onehot": self.n_onehot_, "n_numeric": self.n_numeric_, "loss_curve": list(self.loss_curve_),
                "validation_curve": list(self.validation_curve_), "n_epochs": self.n_epochs_,
                "fit_seconds": self.fit_seconds_}

    def _set_state(self, st: dict) -> None:
        self.n_dims_, self.n_onehot_, self.n_numeric_ = st["n_dims"], st["n_onehot"], st["n_numeric"]
        self.y_mean_, self.y_std_ = st["y_mean"], st["y_std"]
        self.loss_curve_, self.validation_curve_ = st["loss_curve"], st["validation_curve"]
        self.n_epochs_, self.fit_seconds_ = st["n_epochs"], st["fit_seconds"]
        for name in ("module_", "device_", "precision_"):
            self.__dict__.pop(name, None)
        weights = {k: np.asarray(v) for k, v in st["weights"].items()}
        self._saved = {"weights": weights, "hyper": st["hyper"]}
        if self.kind == "dnn":
            _check_dnn_weights(weights, self.n_onehot_, self.n_numeric_, st["hyper"], self.n_output_frames,
                               self.n_dims_)
        if not self._numpy_path():
            self._build_saved(self._saved)

    def _build_saved(self, saved):
        self.device_ = resolve_device(self.device, fallback=True)
        self.precision_ = resolve_precision(self.precision, self.device_)
        module = self._build(saved["hyper"])
        try:
            module.load_state_dict({k: torch.from_numpy(v) for k, v in saved["weights"].items()})
        except RuntimeError as exc:
            raise ModelFileError(f"the weights do not fit the configuration ({exc}); train the model again") from None
        self.module_ = module.to(self.device_).eval()
        del self.__dict__["_saved"]


class DNNRegressor(_Mapper):
    """Feedforward DNN from a frame's features to ``n_output_frames`` (L) AAM frames centred on it;
    overlapping predictions are averaged (see the module docstring for training).

    Parameters
    ----------
    preset : {"fast", "paper"}
    n_output_frames : int
        L (odd).
    hidden, n_layers, dropout, optimizer, learning_rate, momentum, batch_size, max_epochs, patience, subsample :
        Override the preset where not None (``subsample`` k: each epoch trains on every k-th example).
    validation_fraction : float
    device : {"auto", "cpu", "cuda", "cuda:N", "mps"}
        Where to train and predict; ``auto`` picks CUDA, then MPS, then the CPU. An explicit device that is
        not available is an error.
    precision : {"auto", "fp32", "bf16", "fp16"}
        Autocast dtype: ``auto`` is the preset's (``fast``: fp32; ``paper``: the device's, bf16 where it
        computes it natively (this CPU does), fp16 with gradient scaling on GPUs without bf16, else fp32).
    checkpoint_dir : str or None
        Where training checkpoints go (a killed fit resumes from one); None: none are written.
    checkpoint_every : int
    keep_checkpoints : bool
        Keep the last checkpoint after a successful fit; by default it is removed.
    random_state : int
    resume : bool
        Go on from a checkpoint of this very fit (same parameters and data) if ``checkpoint_dir`` holds one;
        by default every fit starts afresh.
    """

    kind = "dnn"

    def __init__(self, preset="fast", n_output_frames=3, hidden=None, n_layers=None, dropout=None, optimizer=None,
                 learning_rate=None, momentum=None, batch_size=None, max_epochs=None, patience=None,
                 validation_fraction=0.1, device="auto", precision="auto", checkpoint_dir=None, checkpoint_every=5,
                 keep_checkpoints=False, random_state=0, subsample=None, resume=False):
        self.preset = preset
        self.n_output_frames = n_output_frames
        self.hidden = hidden
        self.n_layers = n_layers
        self.dropout = dropout
        self.optimizer = optimizer
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.validation_fraction = validation_fraction
        self.device = device
        self.precision = precision
        self.checkpoint_dir = checkpoint_dir
        self.checkpoint_every = checkpoint_every
        self.keep_checkpoints = keep_checkpoints
        self.random_state = random_state
        self.subsample = subsample
        self.resume = resume

    def _build(self, h):
        from .modules import FeedForward

        return FeedForward(self.n_onehot_, self.n_numeric_, h["hidden"], h["n_layers"],
                           self.n_output_frames * self.n_dims_, h["dropout"])

    def _targets(self, y):
        L = self.n_output_frames
        n = len(y)
        src = np.clip(np.arange(n)[:, None] + np.arange(L)[None, :] - L // 2, 0, n - 1)
        return y[src].reshape(n, -1)

    def _examples(self, X, Y=None):
        idx, num = _stack(X)
        tgt = np.concatenate([self._targets(t) for t in Y]) if Y is not None else None
        return (torch.from_numpy(idx), torch.from_numpy(num), torch.from_numpy(tgt.astype(np.float32)))

    def predict_windows(self, x) -> np.ndarray:
        """The network's raw outputs for the frames of one feature sequence ``x``: ``(n, L, D)``, row i the L
        frames centred on frame i, standardised (what :meth:`predict` averages where windows overlap, then
        scales back with ``y_std_`` and ``y_mean_``). For streaming (:mod:`reports.live`), which averages
        them itself as the frames arrive; the same call shape gives the same numbers bit for bit."""
        self._require()
        self._check_columns(x)
        idx, num, _ = self._inputs(x)
        y = _numpy_forward(self._saved["weights"], idx, num) if self._numpy_path() else self._torch_forward(idx, num)
        return y.reshape(len(x), self.n_output_frames, self.n_dims_)

    def _inputs(self, x):
        n, L, D = len(x), self.n_output_frames, self.n_dims_

        def assemble(out):
            first = np.arange(n) - L // 2
            return overlap_average(out.reshape(n, L, D), first, n)
        return x.indices.astype(np.int64), np.ascontiguousarray(x.numeric, np.float32), assemble


class LSTMRegressor(_Mapper):
    """LSTM mappers over windows of K frames that emit L frames, windows advanced one frame at a time and
    overlapping outputs averaged: ``architecture="encoder_decoder"`` (bidirectional encoder, context layer,
    unidirectional decoder; the paper's many-to-many model) or ``"many_to_one"``.

    Parameters as :class:`DNNRegressor`, plus ``architecture``, ``window`` (K, default 17) and ``context``
    (the context layer's size; encoder-decoder only).
    """

    def __init__(self, architecture="encoder_decoder", preset="fast", window=17, n_output_frames=3, hidden=None,
                 n_layers=None, context=None, dropout=None, optimizer=None, learning_rate=None, momentum=None,
                 batch_size=None, max_epochs=None, patience=None, validation_fraction=0.1, device="auto",
                 precision="auto", checkpoint_dir=None, checkpoint_every=5, keep_checkpoints=False, random_state=0,
                 subsample=None, resume=False):
        self.architecture = architecture
        self.preset = preset
        self.window = window
        self.n_output_frames = n_output_frames
        self.hidden = hidden
        self.n_layers = n_layers
        self.context = context
        self.dropout = dropout
        self.optimizer = optimizer
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.validation_fraction = validation_fraction
        self.device = device
        self.precision = precision
        self.checkpoint_dir = checkpoint_dir
        self.checkpoint_every = checkpoint_every
        self.keep_checkpoints = keep_checkpoints
        self.random_state = random_state
        self.subsample = subsample
        self.resume = resume

    @property
    def kind(self):
        if self.architecture not in ("encoder_decoder", "many_to_one"):
            raise VsynthError(f"architecture must be 'encoder_decoder' or 'many_to_one', got {self.architecture!r}")
        return self.architecture

    def _build(self, h):
        from .modules import EncoderDecoder, ManyToOneLSTM

        if self.architecture == "many_to_one":
            return ManyToOneLSTM(self.n_onehot_, self.n_numeric_, h["hidden"], h["n_layers"], self.n_output_frames,
                                 self.n_dims_, h["dropout"])
        return EncoderDecoder(self.n_onehot_, self.n_numeric_, h["hidden"], h["n_layers"], h["context"],
                              self.n_output_frames, self.n_dims_, h["dropout"])

    def _examples(self, X, Y=None):
        ids, nums, tgts = [], [], []
        K, L = self.window, self.n_output_frames
        for k, x in enumerate(X):
            wi, first = make_windows(x.indices.astype(np.int64), K, L)
            wn, _ = make_windows(x.numeric, K, L)
            ids.append(wi)
            nums.append(wn)
            if Y is not None:
                y = Y[k]
                src = np.clip(first[:, None] + np.arange(L)[None, :], 0, len(y) - 1)
                tgts.append(y[src])
        out = (torch.from_numpy(np.concatenate(ids)), torch.from_numpy(np.concatenate(nums)))
        return out + ((torch.from_numpy(np.concatenate(tgts).astype(np.float32)),) if Y is not None else ())

    def _inputs(self, x):
        K, L = self.window, self.n_output_frames
        wi, first = make_windows(x.indices.astype(np.int64), K, L)
        wn, _ = make_windows(x.numeric, K, L)

        def assemble(out):
            return overlap_average(out, first, len(x))
        return wi, np.ascontiguousarray(wn, np.float32), assemble


def _check_dnn_weights(w, n_onehot, n_numeric, h, n_output_frames, n_dims):
    """The saved weights of a :class:`dnn.modules.FeedForward` have the shapes its configuration gives."""
    H = h["hidden"]
    want = {"inp.table.weight": (max(n_onehot, 1), H)}
    want.update({"inp.numeric.weight": (H, n_numeric), "inp.numeric.bias": (H,)} if n_numeric else {"inp.bias": (H,)})
    for k in range(h["n_layers"]):
        n_out = n_output_frames * n_dims if k == h["n_layers"] - 1 else H
        want.update({f"body.{3 * k + 2}.weight": (n_out, H), f"body.{3 * k + 2}.bias": (n_out,)})
    got = {k: tuple(v.shape) for k, v in w.items()}
    if got != want:
        wrong = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
        raise ModelFileError(f"the weights do not fit the configuration ({', '.join(wrong[:4])}: expected "
                             f"{[want.get(k) for k in wrong[:4]]}, found {[got.get(k) for k in wrong[:4]]}); "
                             f"train the model again")


def _numpy_forward(w, idx, num, chunk: int = 4096):
    """:class:`dnn.modules.FeedForward`'s forward pass (eval mode) in NumPy float32 from its state dict ``w``:
    the index-coded input layer as a sum of table rows plus the numeric part, then ReLU / Linear layers."""
    table = w["inp.table.weight"]
    layers = []
    k = 2
    while f"body.{k}.weight" in w:
        layers.append((np.ascontiguousarray(w[f"body.{k}.weight"].T), w[f"body.{k}.bias"]))
        k += 3
    out = []
    for b0 in range(0, len(idx), chunk):
        ix, nm = idx[b0:b0 + chunk], num[b0:b0 + chunk]
        h = np.zeros((len(ix), table.shape[1]), np.float32)
        for col in range(ix.shape[1]):
            h += table[ix[:, col]]
        if "inp.numeric.weight" in w:
            h += nm @ w["inp.numeric.weight"].T + w["inp.numeric.bias"]
        else:
            h += w["inp.bias"]
        for W, b in layers:
            h = np.maximum(h, 0) @ W + b
        out.append(h)
    return np.concatenate(out) if out else np.zeros((0, layers[-1][1].shape[0]), np.float32)
