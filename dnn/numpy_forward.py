"""A saved DNN's forward pass in NumPy, so that ``vsynth say`` and lip-sync predict without importing torch;
and the check that saved weights fit their configuration."""

from __future__ import annotations

import numpy as np

from common.errors import ModelFileError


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
