"""A saved DNN's forward pass in NumPy, so that ``vsynth say`` and lip-sync predict without importing torch
(or scikit-learn): :func:`numpy_forward`, :class:`NumpyDNN` (a fitted :class:`dnn.DNNRegressor`'s
prediction from its saved state) and its streaming twin :class:`DNNStream`; and the check that saved
weights fit their configuration."""

from __future__ import annotations

import numpy as np

from common.errors import ModelFileError, VsynthError
from common.features.columns import FeatureSequence
from common.features.windows import OverlapStream, overlap_average


def check_dnn_weights(w, n_onehot, n_numeric, h, n_output_frames, n_dims):
    """The saved weights of a :class:`dnn.modules.FeedForward` have the shapes its configuration gives.

    Parameters
    ----------
    w : dict
        Parameter name -> array, as the module's ``state_dict`` names them.
    n_onehot, n_numeric : int
        The input's one-hot width and numeric columns.
    h : dict
        The hyperparameters; ``hidden`` and ``n_layers`` are read.
    n_output_frames, n_dims : int
        L and the dimensions of a frame (the last layer has ``L * n_dims`` outputs).

    Returns
    -------
    None

    Raises
    ------
    ModelFileError
        If a weight is missing, extra or of another shape; the message names up to four.

    Examples
    --------
    >>> import numpy as np
    >>> w = {"inp.table.weight": np.eye(6, 3, dtype=np.float32), "inp.bias": np.zeros(3, np.float32),
    ...      "body.2.weight": np.ones((2, 3), np.float32), "body.2.bias": np.zeros(2, np.float32)}
    >>> check_dnn_weights(w, 6, 0, {"hidden": 3, "n_layers": 1}, n_output_frames=1, n_dims=2)     # fits
    >>> check_dnn_weights(w, 6, 0, {"hidden": 3, "n_layers": 1}, n_output_frames=3, n_dims=2)
    Traceback (most recent call last):
    ...
    common.errors.ModelFileError: the weights do not fit the configuration (body.2.bias, body.2.weight: ...
    """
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


def numpy_forward(w, idx, num, chunk: int = 4096):
    """:class:`dnn.modules.FeedForward`'s forward pass (eval mode) in NumPy float32 from its state dict ``w``:
    the index-coded input layer as a sum of table rows plus the numeric part, then ReLU / Linear layers.

    Parameters
    ----------
    w : dict
        Parameter name -> float32 array (a saved ``state_dict``).
    idx : int array ``(n_frames, n_blocks)``
        Offset column of the one in each one-hot block.
    num : float32 array ``(n_frames, n_numeric)``
    chunk : int
        Frames computed at a time.

    Returns
    -------
    float32 array ``(n_frames, n_out)``

    Examples
    --------
    >>> import numpy as np
    >>> w = {"inp.table.weight": np.eye(6, 3, dtype=np.float32), "inp.bias": np.zeros(3, np.float32),
    ...      "body.2.weight": np.ones((2, 3), np.float32), "body.2.bias": np.zeros(2, np.float32)}
    >>> numpy_forward(w, np.array([[0, 4], [1, 2]]), np.zeros((2, 0), np.float32)).tolist()
    [[1.0, 1.0], [2.0, 2.0]]
    """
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


class NumpyDNN:
    """A fitted :class:`dnn.DNNRegressor`'s prediction with NumPy alone, from its saved weights and state: the
    forward pass (:func:`numpy_forward`), the average of the overlapping output windows, the standardisation
    undone (:meth:`dnn.DNNRegressor.predict` gives the same numbers without torch).

    Parameters
    ----------
    weights : dict, the network's saved ``state_dict`` (float32 arrays)
    n_onehot, n_numeric : int, the input's one-hot width and numeric columns
    n_output_frames : int, L
    n_dims : int, the track's dimensions
    y_mean, y_std : arrays ``(n_dims,)``, the targets' standardisation
    """

    def __init__(self, weights, n_onehot, n_numeric, n_output_frames, n_dims, y_mean, y_std):
        self.weights = {k: np.asarray(v) for k, v in weights.items()}
        self.n_onehot, self.n_numeric = int(n_onehot), int(n_numeric)
        self.L, self.n_dims = int(n_output_frames), int(n_dims)
        self.y_mean, self.y_std = np.asarray(y_mean, np.float32), np.asarray(y_std, np.float32)

    @classmethod
    def from_saved(cls, params: dict, state: dict) -> "NumpyDNN":
        """From a saved DNNRegressor's parameters and state (the weights checked against its configuration)."""
        check_dnn_weights(state["weights"], state["n_onehot"], state["n_numeric"], state["hyper"],
                          params["n_output_frames"], state["n_dims"])
        return cls(state["weights"], state["n_onehot"], state["n_numeric"], params["n_output_frames"],
                   state["n_dims"], state["y_mean"], state["y_std"])

    def _check(self, x: FeatureSequence) -> None:
        if x.n_onehot != self.n_onehot or x.numeric.shape[1] != self.n_numeric:
            raise VsynthError(f"features have {x.n_onehot} one-hot and {x.numeric.shape[1]} numeric columns; "
                              f"the model was trained on {self.n_onehot} and {self.n_numeric} (other "
                              f"feature settings?)")

    def predict_windows(self, x: FeatureSequence) -> np.ndarray:
        """The network's standardised outputs for one feature sequence, ``(n, L, n_dims)``: row i the L frames
        centred on frame i."""
        self._check(x)
        y = numpy_forward(self.weights, x.indices.astype(np.int64), np.ascontiguousarray(x.numeric, np.float32))
        return y.reshape(len(x), self.L, self.n_dims)

    def predict(self, X) -> list[np.ndarray]:
        """The track ``(n_frames, n_dims)`` of each feature sequence, float32."""
        out = []
        for x in X:
            n = len(x)
            pred = overlap_average(self.predict_windows(x), np.arange(n) - self.L // 2, n)
            out.append((pred * self.y_std + self.y_mean).astype(np.float32))
        return out

    def stream(self) -> "DNNStream":
        """The streaming twin of :meth:`predict` for numeric-only rows."""
        return DNNStream(self.predict_windows, self.L, self.y_mean, self.y_std)


class DNNStream:
    """Rows of a DNN's input in, frames of its track out as soon as every output that overlaps them is
    computed (:class:`common.features.windows.OverlapStream`): the DNN's ``predict`` frame by frame, the same
    numbers.

    Parameters
    ----------
    predict_windows : callable, a feature sequence -> its standardised outputs ``(n, L, n_dims)``
    L : int, output frames per row
    y_mean, y_std : arrays ``(n_dims,)``, the targets' standardisation
    """

    def __init__(self, predict_windows, L: int, y_mean, y_std):
        self._windows, self.L = predict_windows, int(L)
        self._y_mean, self._y_std = y_mean, y_std
        self._average = OverlapStream(self.L)

    @property
    def n_rows(self) -> int:
        """Rows computed so far."""
        return self._average.n_rows

    def add(self, i: int, row: np.ndarray) -> None:
        """Row ``i`` of the input (the next one), one frame's numeric features."""
        seq = FeatureSequence(np.zeros((1, 0), np.int32), np.ascontiguousarray(row[None], np.float32), 0)
        self._average.add(i, self._windows(seq)[0])

    def frames(self, n_frames: int | None = None) -> list[tuple[int, np.ndarray]]:
        """The track's frames ``(k, float32 (n_dims,))`` now complete, in order (``n_frames``: the stream ended)."""
        return [(k, (avg * self._y_std + self._y_mean).astype(np.float32)) for k, avg in self._average.frames(n_frames)]
