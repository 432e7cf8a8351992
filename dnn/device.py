"""Where the mappers train and in what precision: ``torch`` imported on first use, the device and precision
policy (see :mod:`dnn.estimators`), and training examples kept on the device."""

from __future__ import annotations

from common.errors import VsynthError


class _Torch:
    """``torch``, imported on first use: importing it costs a second or more, and a saved DNN predicts
    without it (:meth:`dnn.estimators.DNNRegressor.predict`), so ``vsynth say`` never pays for it."""

    def __getattr__(self, name):
        import torch as module

        return getattr(module, name)


torch = _Torch()

CUDA_HELP = ("install a CUDA build of torch, e.g. pip install torch==2.13.0 --index-url "
             "https://download.pytorch.org/whl/cu126 (see the README, 'Choosing a CPU or CUDA build of torch')")


def resolve_device(device, fallback: bool = False) -> torch.device:
    """``"auto"`` -> cuda, then mps, then cpu; an explicit device must be available (a clear error otherwise,
    or with ``fallback`` the CPU and a warning: a saved model trained on a GPU still loads without one).

    Parameters
    ----------
    device : str, torch.device or None
        ``"auto"`` (or None), ``"cpu"``, ``"cuda"``, ``"cuda:N"`` or ``"mps"``.
    fallback : bool
        Use the CPU, with a :class:`~common.errors.VsynthWarning`, where the device asked for is not available.

    Returns
    -------
    torch.device

    Raises
    ------
    VsynthError
        If ``device`` names no device torch knows, or (without ``fallback``) one that is not available here.

    Examples
    --------
    >>> import warnings
    >>> resolve_device("cpu")
    device(type='cpu')
    >>> resolve_device("meta")                                   # a torch device, but not one to train on
    Traceback (most recent call last):
    ...
    common.errors.VsynthError: device must be 'auto', 'cpu', 'cuda', 'cuda:N' or 'mps', got 'meta'
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     dev = resolve_device("meta", fallback=True)
    >>> dev, caught[0].category.__name__
    (device(type='cpu'), 'VsynthWarning')
    """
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
    fp16 with gradient scaling on other GPUs, fp32 otherwise; or ``"fp32"``, ``"bf16"``, ``"fp16"``.

    Parameters
    ----------
    precision : {"auto", "fp32", "bf16", "fp16"}
    device : torch.device
        Read for ``"auto"`` and ``"fp16"`` only.

    Returns
    -------
    {"fp32", "bf16", "fp16"}

    Raises
    ------
    VsynthError
        If ``precision`` is none of the four, or is ``"fp16"`` on the CPU.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> resolve_precision("fp32", None), resolve_precision("bf16", SimpleNamespace(type="cpu"))
    ('fp32', 'bf16')
    >>> resolve_precision("fp16", SimpleNamespace(type="cpu"))
    Traceback (most recent call last):
    ...
    common.errors.VsynthError: precision 'fp16' needs a GPU; on the CPU use 'bf16' or 'fp32'
    """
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


def to_cpu(obj):
    """Tensors of a (nested) state dict moved to the CPU.

    Parameters
    ----------
    obj : Tensor, dict, list or anything else
        Dicts and lists are walked; anything that is neither they nor a tensor is returned as it is.

    Returns
    -------
    object
        The same structure (new dicts and lists), each tensor detached and on the CPU.

    Examples
    --------
    >>> state = {"w": torch.ones(2, requires_grad=True), "steps": [torch.zeros(1), 3], "lr": 0.1}
    >>> out = to_cpu(state)
    >>> out["w"].device.type, out["w"].requires_grad, out["steps"][1], out["lr"], out is state
    ('cpu', False, 3, 0.1, False)
    """
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [to_cpu(v) for v in obj]
    return obj


class Batches:
    """Training examples (index-coded inputs, numeric inputs, targets) kept on the training device, so a
    batch is one gather there: no per-batch Python loop over utterances and, on a GPU, no per-batch copy.
    Examples too large for the GPU stay in pinned host memory and each batch is copied asynchronously.

    Parameters
    ----------
    tensors : sequence of Tensor
        Inputs and targets, each with one row per example.
    device : torch.device

    Attributes
    ----------
    n : int
        Number of examples.
    device : torch.device
    on_device : bool
        Whether the examples are on ``device`` (always on the CPU; on a GPU, where they take at most
        :attr:`MAX_DEVICE_BYTES`).
    tensors : tuple of Tensor
        The examples, on ``device`` or in pinned host memory.

    Examples
    --------
    >>> data = Batches([torch.arange(10.0).reshape(5, 2), torch.arange(5)], torch.device("cpu"))
    >>> data.n, data.on_device, [b.tolist() for b in data.ordered(2)]
    (5, True, [[0, 1], [2, 3], [4]])
    >>> x, t = data.batch(torch.tensor([4, 0]))
    >>> x.tolist(), t.tolist()
    ([[8.0, 9.0], [0.0, 1.0]], [4, 0])
    >>> [len(b) for b in data.shuffled(2)], sorted(torch.cat(data.shuffled(2, subsample=2, epoch=1)).tolist())
    ([2, 2, 1], [1, 3])
    """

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
        ``epoch`` mod k, so k epochs together see every example once.

        Parameters
        ----------
        batch : int
            Examples per batch (the last one may be smaller).
        subsample, epoch : int

        Returns
        -------
        list of long Tensor
            The example indices of each batch, drawn with the torch RNG.
        """
        perm = torch.randperm(self.n, device=self.device if self.on_device else "cpu")
        if subsample > 1:
            perm = perm[perm % subsample == epoch % subsample]
        return [perm[b0:b0 + batch] for b0 in range(0, len(perm), batch)]

    def ordered(self, batch: int):
        """The examples in order, in batches of ``batch``.

        Parameters
        ----------
        batch : int

        Returns
        -------
        list of long Tensor
            The example indices of each batch.
        """
        idx = torch.arange(self.n, device=self.device if self.on_device else "cpu")
        return [idx[b0:b0 + batch] for b0 in range(0, self.n, batch)]

    def batch(self, sel):
        """The rows ``sel`` of every tensor, on ``device``.

        Parameters
        ----------
        sel : long Tensor
            Example indices (from :meth:`shuffled` or :meth:`ordered`).

        Returns
        -------
        tuple of Tensor
        """
        if self.on_device:
            return tuple(t[sel] for t in self.tensors)
        return tuple(t[sel].to(self.device, non_blocking=True) for t in self.tensors)
