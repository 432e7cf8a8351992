"""scikit-learn estimators around the torch mappers: ``DNNRegressor`` and ``LSTMRegressor``.

Contract: ``fit(X, y)`` with X a list of per-utterance :class:`~common.features.linguistic.FeatureSequence` (the output
of :class:`~common.features.linguistic.LinguisticFeatures`) and y a list of AAM tracks ``(n_frames, n_dims)``;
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
lives there and the training examples are moved there once (:class:`dnn.device.Batches`). ``precision="auto"`` runs
the forward pass under bf16 autocast where the device has bf16 units (a CPU with AVX512-BF16 or AMX: about
twice as fast to train, ``bench/train_speed.py``), fp16 with gradient scaling on GPUs without, else fp32;
``"fp32"`` is exact.
``random_state`` seeds a forked torch RNG inside ``fit``, so the same seed gives the same weights on the same
device, and the global RNG is left as it was.

Prediction runs in fp32 on the CPU (bf16 speeds training up but saves nothing at prediction sizes, and costs
accuracy) and under the training precision on a GPU. A saved DNN loaded into a process that has not imported
torch predicts with NumPy (:func:`dnn.numpy_forward.numpy_forward`: the same function as the torch module, to float32
rounding, tested) unless a device other than ``auto``/``cpu`` is asked for; the torch module is built from the
weights when it predicts through torch or :meth:`DNNRegressor.torch_module` is called.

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

import time

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.estimator import SequenceRegressor, init_from
from common.features.windows import make_windows, overlap_average

from .checkpoints import Checkpoints
from .device import Batches, resolve_device, resolve_precision, torch
from .numpy_forward import DNNStream, NumpyDNN, check_dnn_weights
from .presets import _MAPPER_DOC, MAPPER_PARAMS, PRESETS


def _stack(X):
    idx = np.concatenate([x.indices for x in X]).astype(np.int64)
    num = np.concatenate([x.numeric for x in X]).astype(np.float32)
    return idx, num




class _Mapper(Checkpoints, SequenceRegressor):
    """Shared training loop; subclasses build the module and the (input, target) examples."""

    kind = "dnn"
    _fitted_attr = "n_epochs_"
    _covers = "its features cover"
    _state_attrs = ("y_mean", "y_std", "n_dims", "n_onehot", "n_numeric", "loss_curve", "validation_curve",
                    "n_epochs", "fit_seconds")

    # --- examples -------------------------------------------------------------------------------------
    def _examples(self, X, Y=None):
        """Per utterance: inputs and, if Y, targets, plus what is needed to assemble predictions."""
        raise NotImplementedError

    def _check_input(self, x, name):
        if not hasattr(x, "indices"):
            raise VsynthError(f"utterance {name}: inputs must be FeatureSequence objects from LinguisticFeatures "
                              f"(or AudioFeatures), got {type(x).__name__}")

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
        stopping watches; without it a ``validation_fraction`` of ``X`` is held out for it.

        Parameters
        ----------
        X, y : list of FeatureSequence, list of arrays ``(n_frames_i, n_dims)``
        validation : tuple ``(X_val, y_val)`` or None

        Returns
        -------
        self
        """
        X, y = self._check_sequences(X, y)
        if validation is not None:
            try:
                Xv, yv = validation
            except (TypeError, ValueError):
                raise VsynthError("validation must be a pair (X_val, y_val)") from None
            validation = self._check_sequences(Xv, yv)
        h = self._hyper()
        self.device_ = self._device()
        self.precision_ = self._precision(self.device_, h)
        rng = np.random.default_rng(self.random_state)
        tr, va, key = self._training_examples(X, y, validation, rng)
        dev = self.device_
        with torch.random.fork_rng(devices=[dev.index or 0] if dev.type == "cuda" else []):
            torch.manual_seed(int(rng.integers(2**31)))
            self.module_ = self._new_module(h)
            self._train(tr, va, h, key)
        self.module_.eval()
        return self

    def _training_examples(self, X, y, validation, rng):
        """The output standardisation and the sizes from the training tracks; the training and validation
        examples on the device (without ``validation``, a ``validation_fraction`` of the utterances, drawn
        with ``rng``, holds out); the checkpoint key."""
        Y = np.concatenate(y)
        self.y_mean_, self.y_std_ = Y.mean(0), np.maximum(Y.std(0), 1e-6)
        self.n_dims_ = Y.shape[1]
        self.n_onehot_, self.n_numeric_ = X[0].n_onehot, X[0].numeric.shape[1]
        order = rng.permutation(len(X))
        yn = [(t - self.y_mean_) / self.y_std_ for t in y]
        if validation is None:
            n_val = int(round(self.validation_fraction * len(X))) if len(X) > 2 else 0
            val, train = order[:n_val], order[n_val:]
            Xv, yvn = [X[i] for i in val], [yn[i] for i in val]
        else:
            Xv, yv = validation
            train, yvn = order, [(t - self.y_mean_) / self.y_std_ for t in yv]
        tr = Batches(self._examples([X[i] for i in train], [yn[i] for i in train]), self.device_)
        va = Batches(self._examples(Xv, yvn), self.device_) if Xv else None
        return tr, va, self._config_key(X, y, self._hyper(), Xv, yvn)

    def _train(self, tr, va, h, key):
        """Epochs of ``tr`` until ``max_epochs`` or ``patience`` epochs without a better loss on ``va``; the
        best epoch's weights kept; checkpoints every ``checkpoint_every`` epochs (resumed with ``resume``)."""
        opt = self._optimizer(self.module_.parameters(), h)
        start, best, best_state, self.loss_curve_, self.validation_curve_ = 0, np.inf, None, [], []
        bad = 0
        ck = self._load_checkpoint(key, opt) if self.resume else None
        if ck is not None:
            start, best, bad, best_state = ck
        t0 = time.perf_counter()
        step = self._stepper(opt)
        for epoch in range(start, h["max_epochs"]):
            self.module_.train()
            total = torch.zeros((), device=self.device_)
            for sel in tr.shuffled(h["batch_size"], h.get("subsample", 1), epoch):
                total += step(tr, sel) * len(sel)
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

    def _stepper(self, opt):
        """One optimiser step on a batch, returning its loss (detached); fp16 scales the gradients."""
        scaler = torch.amp.GradScaler(self.device_.type) if self.precision_ == "fp16" else None

        def step(data, sel):
            loss = self._loss(data, sel)
            opt.zero_grad(set_to_none=True)
            if scaler is not None:
                scaler.scale(loss).backward()
                scaler.step(opt)
                scaler.update()
            else:
                loss.backward()
                opt.step()
            return loss.detach()
        return step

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
    def torch_module(self):
        """The fitted torch module. A loaded mapper has only its saved weights (it may predict through NumPy,
        without importing torch) until this is first called: then the module is built on the resolved device
        and ``module_``, ``device_`` and ``precision_`` are set."""
        self._check_fitted()
        saved = self.__dict__.get("_saved")
        if saved is not None:
            self._build_saved(saved)
        return self.module_

    def _numpy_path(self) -> bool:
        import sys

        return ("module_" not in self.__dict__ and self.kind == "dnn" and str(self.device) in ("auto", "cpu")
                and (str(self.device) == "cpu" or "torch" not in sys.modules))

    def predict(self, X):
        """AAM tracks of the utterances' feature sequences ``X``, overlapping output windows averaged.

        Parameters
        ----------
        X : list of FeatureSequence

        Returns
        -------
        list of float32 arrays ``(n_frames_i, n_dims)``
        """
        self._check_fitted()
        X = list(X)
        for x in X:
            self._check_columns(x)
        if self._numpy_path():
            return self._numpy().predict(X)
        out = []
        for x in X:
            idx, num, assemble = self._inputs(x)
            pred = assemble(self._torch_forward(idx, num))
            out.append((pred * self.y_std_ + self.y_mean_).astype(np.float32))
        return out

    def _check_columns(self, x):
        if x.n_onehot != self.n_onehot_ or x.numeric.shape[1] != self.n_numeric_:
            raise VsynthError(f"features have {x.n_onehot} one-hot and {x.numeric.shape[1]} numeric columns; "
                              f"the model was trained on {self.n_onehot_} and {self.n_numeric_} (other "
                              f"feature settings?)")

    def _torch_forward(self, idx, num):
        self.torch_module().eval()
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

    # --- persistence (common.persist) -----------------------------------------------------------------------
    def _get_state(self) -> dict:
        if "module_" not in self.__dict__:
            weights = self._saved["weights"]
        else:
            weights = {k: v.detach().cpu().float().numpy() if v.is_floating_point() else v.detach().cpu().numpy()
                       for k, v in self.module_.state_dict().items()}
        return {"weights": weights, **super()._get_state(), "hyper": self._hyper()}

    def _set_state(self, st: dict) -> None:
        super()._set_state(st)
        for name in ("module_", "device_", "precision_"):
            self.__dict__.pop(name, None)
        weights = {k: np.asarray(v) for k, v in st["weights"].items()}
        self._saved = {"weights": weights, "hyper": st["hyper"]}
        if self.kind == "dnn":
            check_dnn_weights(weights, self.n_onehot_, self.n_numeric_, st["hyper"], self.n_output_frames,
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
    {mapper}

    Examples
    --------
    >>> from sklearn.pipeline import Pipeline
    >>> from common.features.linguistic import LinguisticFeatures
    >>> from dnn import DNNRegressor
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data()                 # eight short utterances, a random track for each
    >>> model = Pipeline([("features", LinguisticFeatures()),
    ...                   ("model", DNNRegressor(hidden=16, n_layers=1, max_epochs=2))]).fit(utts, tracks)
    >>> [p.shape for p in model.predict(utts[:2])]
    [(50, 5), (48, 5)]
    """

    kind = "dnn"

    __doc__ = (__doc__ or "").replace("{mapper}", _MAPPER_DOC)      # (no docstrings under python -OO)
    __init__ = init_from(MAPPER_PARAMS)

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
        scales back with ``y_std_`` and ``y_mean_``); :meth:`stream` is its streaming twin. The same call shape
        gives the same numbers bit for bit.

        Parameters
        ----------
        x : FeatureSequence

        Returns
        -------
        float32 array ``(n_frames, n_output_frames, n_dims)``
        """
        self._check_fitted()
        self._check_columns(x)
        if self._numpy_path():
            return self._numpy().predict_windows(x)
        idx, num, _ = self._inputs(x)
        return self._torch_forward(idx, num).reshape(len(x), self.n_output_frames, self.n_dims_)

    def _numpy(self) -> NumpyDNN:
        """The saved weights' NumPy forward pass (built once per loaded state)."""
        saved = self._saved
        if saved.get("numpy") is None:
            saved["numpy"] = NumpyDNN(saved["weights"], self.n_onehot_, self.n_numeric_, self.n_output_frames,
                                      self.n_dims_, self.y_mean_, self.y_std_)
        return saved["numpy"]

    def stream(self) -> DNNStream:
        """The streaming twin of :meth:`predict` for numeric-only input rows (the sound's features of
        :class:`common.features.mel.MelStream`): a :class:`dnn.numpy_forward.DNNStream` over this mapper's
        :meth:`predict_windows`.

        Returns
        -------
        DNNStream
        """
        self._check_fitted()
        return DNNStream(self.predict_windows, self.n_output_frames, self.y_mean_, self.y_std_)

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

    Parameters
    ----------
    architecture : {"encoder_decoder", "many_to_one"}
    window : int
        K, the frames of each input window.
    context : int or None
        The context layer's size (encoder-decoder only); None: the preset's.
    {mapper}

    Examples
    --------
    >>> from sklearn.pipeline import Pipeline
    >>> from common.features.linguistic import LinguisticFeatures
    >>> from dnn import LSTMRegressor
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data()                 # eight short utterances, a random track for each
    >>> lstm = LSTMRegressor(window=5, hidden=8, n_layers=1, context=8, max_epochs=2)
    >>> model = Pipeline([("features", LinguisticFeatures()), ("model", lstm)]).fit(utts, tracks)
    >>> [p.shape for p in model.predict(utts[:2])]
    [(50, 5), (48, 5)]
    """

    __doc__ = (__doc__ or "").replace("{mapper}", _MAPPER_DOC)      # (no docstrings under python -OO)
    __init__ = init_from({"architecture": "encoder_decoder", "preset": "fast", "window": 17, "n_output_frames": 3,
                          "hidden": None, "n_layers": None, "context": None, **MAPPER_PARAMS})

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
