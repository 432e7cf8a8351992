"""Training checkpoints of the mappers: named by a digest of everything a fit depends on, written through a
temporary file, resumed only by a fit of the same digest (see :mod:`dnn.estimators`)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from common.files import atomic_path

from .device import to_cpu, torch


class Checkpoints:
    """Mixin of :class:`dnn.estimators._Mapper`: its checkpoint files.

    A checkpoint is ``checkpoint_dir / "checkpoint-{key}.pt"``, ``key`` the first 24 hex digits of a SHA-256
    of the estimator's parameters (all but ``resume``, ``checkpoint_dir`` and ``keep_checkpoints``), the preset's
    values and every input and target array of the training and validation utterances. It holds, as CPU tensors,
    everything a fit needs to go on: the epoch, the best validation loss and the epochs since it, the module's,
    the optimiser's and the best epoch's states, both loss curves, torch's random state (and CUDA's, on a GPU),
    and the device type and precision it was made with; it is written through a temporary file. An unreadable
    checkpoint is skipped with a :class:`~common.errors.VsynthWarning` (training starts afresh); one made on
    another device or precision is resumed with a warning that the numbers will not repeat exactly.

    It has no parameters of its own (hence no Parameters section): it reads the host estimator's
    ``checkpoint_dir`` (no checkpoint is read when it is empty), ``get_params()``, ``device_``, ``precision_``
    and ``module_``.

    Attributes
    ----------
    loss_curve_, validation_curve_ : list of float
        The host's, saved with a checkpoint and set from one when it is resumed.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from common.features.linguistic import FeatureSequence
    >>> from dnn import DNNRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = [FeatureSequence(rng.integers(0, 4, (20, 1), dtype=np.int32),
    ...                      rng.normal(size=(20, 2)).astype(np.float32), 4) for _ in range(3)]   # 3 x 20 frames
    >>> y = [rng.normal(size=(20, 3)) for _ in range(3)]
    >>> d = tempfile.TemporaryDirectory()
    >>> kw = dict(hidden=8, n_layers=1, max_epochs=2, checkpoint_every=1, checkpoint_dir=d.name,
    ...           keep_checkpoints=True, device="cpu", precision="fp32")
    >>> first = DNNRegressor(**kw).fit(X, y)
    >>> [(p.name[:11], len(p.stem)) for p in Path(d.name).iterdir()]      # checkpoint-{24 hex digits}.pt
    [('checkpoint-', 35)]
    >>> again = DNNRegressor(**kw, resume=True).fit(X, y)       # the same fit, resumed after its last epoch
    >>> again.loss_curve_ == first.loss_curve_, again.n_epochs_
    (True, 2)
    >>> d.cleanup()
    """

    def _config_key(self, X, y, h, Xv=(), yv=()) -> str:
        """A digest of everything a fit depends on: the parameters (but ``resume`` and where checkpoints go),
        the preset's values, and every input and target value of the training and validation utterances."""
        params = {k: v for k, v in self.get_params().items()
                  if k not in ("resume", "checkpoint_dir", "keep_checkpoints")}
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
        state = {"epoch": epoch, "best": best, "bad": bad, "model": to_cpu(self.module_.state_dict()),
                 "optimizer": to_cpu(opt.state_dict()), "best_state": to_cpu(best_state),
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
