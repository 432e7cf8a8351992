"""Torch modules of the mappers: an input layer that reads one-hot blocks as indices, the feedforward DNN,
the many-to-one LSTM and the bidirectional-LSTM encoder-decoder.

Every tensor a forward pass makes is made on its inputs' device, so a module moved to CUDA (or built on the
"meta" device) runs there whole. Dropout is :class:`FastDropout`: on the CPU, drawing a Bernoulli mask took
30% of a paper-size DNN training step and 16% of an encoder-decoder's (``bench/train_speed.py``), and uniform
random bytes compared with a threshold cost a quarter of that. The LSTMs are stacks of one-layer
``nn.LSTM`` with that dropout between the layers, the same network as ``nn.LSTM(num_layers=n,
dropout=p)``.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class FastDropout(nn.Module):
    """Inverted dropout whose mask is uniform random bytes against a threshold: ``p`` is rounded to a
    multiple of 1/256 (0.5 exactly; 0.1 becomes 0.1016). The torch RNG drives it, so a seeded fit is
    repeatable.

    Parameters
    ----------
    p : float
        Probability of dropping an element.

    Attributes
    ----------
    p : float
        As given.
    threshold : int
        ``round(256 p)``: a byte below it drops its element (0: nothing dropped; 256 or more: everything).

    Examples
    --------
    >>> import torch
    >>> _ = torch.manual_seed(0)
    >>> drop = FastDropout(0.1)
    >>> y = drop(torch.ones(1000))                            # kept elements scaled by 256 / (256 - 26)
    >>> drop.threshold, bool(0.05 < float((y == 0).float().mean()) < 0.15), round(float(y.max()), 3)
    (26, True, 1.113)
    >>> bool(torch.equal(drop.eval()(torch.ones(3)), torch.ones(3)))      # identity in eval mode
    True
    """

    def __init__(self, p: float):
        super().__init__()
        self.p = float(p)
        self.threshold = int(round(self.p * 256))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` with dropout applied in training mode (kept elements scaled by ``256 / (256 - threshold)``),
        ``x`` itself in eval mode.

        Parameters
        ----------
        x : Tensor, any shape

        Returns
        -------
        Tensor, the shape of ``x``
        """
        if not self.training or self.threshold == 0:
            return x
        if self.threshold >= 256:
            return torch.zeros_like(x)
        n = x.numel()
        m = math.ceil(n / 7)
        words = torch.randint(0, 2 ** 56, (m,), dtype=torch.int64, device=x.device)
        rand = words.view(torch.uint8).view(m, 8)[:, :7].reshape(-1)[:n].view(x.shape)
        keep = rand >= self.threshold
        return x * keep * (256.0 / (256 - self.threshold))

    def extra_repr(self) -> str:
        """``p=...``, shown in the module's repr.

        Returns
        -------
        str
        """
        return f"p={self.p}"


class StackedLSTM(nn.Module):
    """``n_layers`` one-layer LSTMs (bidirectional or not) with :class:`FastDropout` between them.

    Parameters
    ----------
    n_in : int
        Input features per step.
    hidden : int
        Hidden units of each LSTM (each way, if bidirectional).
    n_layers : int
    dropout : float
    bidirectional : bool

    Attributes
    ----------
    layers : ModuleList of LSTM
        ``batch_first``.
    drop : FastDropout

    Examples
    --------
    >>> import torch
    >>> StackedLSTM(3, 4, n_layers=2, dropout=0.5, bidirectional=True)(torch.zeros(2, 5, 3)).shape
    torch.Size([2, 5, 8])
    """

    def __init__(self, n_in: int, hidden: int, n_layers: int, dropout: float, bidirectional: bool = False):
        super().__init__()
        width = 2 * hidden if bidirectional else hidden
        self.layers = nn.ModuleList([nn.LSTM(n_in if k == 0 else width, hidden, 1, batch_first=True,
                                             bidirectional=bidirectional) for k in range(n_layers)])
        self.drop = FastDropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The last layer's outputs.

        Parameters
        ----------
        x : Tensor ``(batch, steps, n_in)``

        Returns
        -------
        Tensor ``(batch, steps, hidden)``, ``(batch, steps, 2 * hidden)`` if bidirectional
        """
        for k, layer in enumerate(self.layers):
            if k:
                x = self.drop(x)
            x, _ = layer(x)
        return x


def _cpu_autocast_dtype():
    """The CPU's autocast dtype where autocast is on there, else None (torch >= 2.4 takes the device type;
    2.3, which pyproject allows, has the CPU's own functions)."""
    try:
        return torch.get_autocast_dtype("cpu") if torch.is_autocast_enabled("cpu") else None
    except (TypeError, AttributeError):
        return torch.get_autocast_cpu_dtype() if torch.is_autocast_cpu_enabled() else None


class _GatherSum(torch.autograd.Function):
    """``embedding_bag(indices, weight, mode="sum")`` whose weight gradient is one ``index_add_`` per block
    (column of ``indices``) instead of the dense one-hot's matmul: on the CPU at the LSTMs' sizes (5888 rows
    of 22 blocks, width 1262, 32 outputs) about a tenth of the dense path's time to train, and deterministic. The
    blocks' columns are disjoint (:class:`IndexedLinear`), so a row never picks a column twice."""

    @staticmethod
    def forward(ctx, indices, weight):
        ctx.save_for_backward(indices)
        ctx.weight_shape, ctx.weight_dtype = weight.shape, weight.dtype
        return nn.functional.embedding_bag(indices, weight, mode="sum")

    @staticmethod
    def backward(ctx, grad):
        if not ctx.needs_input_grad[1]:
            return None, None
        (indices,) = ctx.saved_tensors
        grad = grad.to(ctx.weight_dtype).contiguous()
        out = torch.zeros(ctx.weight_shape, dtype=ctx.weight_dtype, device=grad.device)
        for b in range(indices.shape[1]):
            out.index_add_(0, indices[:, b], grad)
        return None, out


class IndexedLinear(nn.Module):
    """``Linear`` on ``[one_hot(indices), numeric]`` without building the one-hot part.

    ``forward(indices, numeric)`` with ``indices`` long ``(..., n_blocks)`` (columns of the ones, already
    offset) and ``numeric`` ``(..., n_numeric)`` computes exactly ``dense @ W.T + b``: the sum of the rows of
    ``W.T`` picked by the indices plus ``numeric @ W_num.T + b``. Its cost grows with the number of blocks,
    not with the width of the one-hot part.

    Parameters
    ----------
    n_onehot : int
        Width of the one-hot part.
    n_numeric : int
        Number of numeric columns.
    out : int
        Output features.

    Attributes
    ----------
    table : EmbeddingBag
        The one-hot part's weights, ``(max(n_onehot, 1), out)``.
    numeric : Linear or None
        The numeric part's weights and the bias; None without numeric columns.
    bias : Parameter ``(out,)`` or None
        The bias where there is no ``numeric``.

    Examples
    --------
    >>> import torch
    >>> _ = torch.manual_seed(0)
    >>> lin = IndexedLinear(n_onehot=6, n_numeric=2, out=3)
    >>> idx, num = torch.tensor([[0, 4], [1, 5]]), torch.randn(2, 2)      # two blocks: columns 0-3 and 4-5
    >>> dense = torch.cat([torch.nn.functional.one_hot(idx, 6).sum(1).float(), num], 1)
    >>> bool(torch.allclose(lin(idx, num), dense @ lin.dense_weight().T + lin.numeric.bias, atol=1e-6))
    True
    """

    def __init__(self, n_onehot: int, n_numeric: int, out: int):
        super().__init__()
        self.n_onehot, self.n_numeric = n_onehot, n_numeric
        self.table = nn.EmbeddingBag(max(n_onehot, 1), out, mode="sum")
        self.numeric = nn.Linear(n_numeric, out) if n_numeric else None
        self.bias = nn.Parameter(torch.zeros(out)) if not n_numeric else None
        bound = 1 / max(n_onehot + n_numeric, 1) ** 0.5  # as nn.Linear on the dense input
        nn.init.uniform_(self.table.weight, -bound, bound)
        if self.numeric is not None:
            nn.init.uniform_(self.numeric.weight, -bound, bound)
            nn.init.uniform_(self.numeric.bias, -bound, bound)

    DENSE_BELOW = 2048
    """Below this one-hot width the one-hot part is not read through the ``EmbeddingBag`` module: on a GPU a
    scatter into a dense one-hot and one matmul computes it, on the CPU :class:`_GatherSum` (the same
    gather-sum forward, a backward of one ``index_add_`` per block), which ``bench/input_layer.py`` measured
    3-11x faster than the dense matmul to train at the LSTMs' and the narrow DNNs' sizes. At this width and
    above the module's own ``embedding_bag`` backward is kept. All three compute the same function."""

    def forward(self, indices: torch.Tensor, numeric: torch.Tensor) -> torch.Tensor:
        """The layer's output.

        Parameters
        ----------
        indices : long Tensor ``(..., n_blocks)``
            Column of the one in each one-hot block, offset into the whole one-hot part.
        numeric : Tensor ``(..., n_numeric)``

        Returns
        -------
        Tensor ``(..., out)``
        """
        lead = indices.shape[:-1]
        if not indices.shape[-1]:           # no one-hot blocks (audio features): the numeric part alone
            out = 0
        elif self.n_onehot < self.DENSE_BELOW and indices.device.type == "cpu":
            out = _GatherSum.apply(indices.reshape(-1, indices.shape[-1]), self.table.weight).reshape(*lead, -1)
            dtype = _cpu_autocast_dtype()
            if dtype is not None:           # the dtype the dense path's matmul gave under autocast
                out = out.to(dtype)
        elif self.n_onehot < self.DENSE_BELOW:
            flat = indices.reshape(-1, indices.shape[-1])
            onehot = torch.zeros(flat.shape[0], self.n_onehot, dtype=self.table.weight.dtype, device=flat.device)
            onehot.scatter_(1, flat, 1.0)
            out = (onehot @ self.table.weight[: self.n_onehot]).reshape(*lead, -1)
        else:
            out = self.table(indices.reshape(-1, indices.shape[-1])).reshape(*lead, -1)
        if self.numeric is not None:
            return out + self.numeric(numeric)
        return out + self.bias

    def dense_weight(self) -> torch.Tensor:
        """The equivalent ``Linear`` weight ``(out, n_onehot + n_numeric)``.

        Returns
        -------
        Tensor ``(out, n_onehot + n_numeric)``
            One-hot columns first, then the numeric ones.
        """
        parts = [self.table.weight[: self.n_onehot].T]
        if self.numeric is not None:
            parts.append(self.numeric.weight)
        return torch.cat(parts, 1)


def keras_init(module: nn.Module) -> nn.Module:
    """Keras's default initialisation, which the paper's models had (Keras 2, Theano): Glorot-uniform weights
    and zero biases for dense layers (the index-coded input layer as the dense layer it equals); for LSTMs a
    Glorot-uniform input kernel, an orthogonal recurrent kernel, zero biases but 1 for the forget gate.

    Parameters
    ----------
    module : nn.Module
        Initialised in place, with all its submodules.

    Returns
    -------
    nn.Module
        ``module``.

    Examples
    --------
    >>> lstm = keras_init(StackedLSTM(3, 4, n_layers=1, dropout=0.0)).layers[0]
    >>> lstm.bias_ih_l0[:8].tolist(), bool((lstm.bias_hh_l0 == 0).all())     # input gate 0, forget gate 1
    ([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0], True)
    """
    for m in module.modules():
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
        elif isinstance(m, IndexedLinear):
            limit = (6 / (m.n_onehot + m.n_numeric + m.table.weight.shape[1])) ** 0.5
            nn.init.uniform_(m.table.weight, -limit, limit)
            if m.numeric is not None:
                nn.init.uniform_(m.numeric.weight, -limit, limit)
                nn.init.zeros_(m.numeric.bias)
            else:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.LSTM):
            H = m.hidden_size
            for name, p in m.named_parameters():
                if name.startswith("weight_ih"):
                    nn.init.xavier_uniform_(p)
                elif name.startswith("weight_hh"):
                    for k in range(4):
                        nn.init.orthogonal_(p.data[k * H:(k + 1) * H])
                elif name.startswith("bias_ih"):
                    nn.init.zeros_(p)
                    p.data[H:2 * H] = 1.0
                elif name.startswith("bias_hh"):
                    nn.init.zeros_(p)
    return module


class FeedForward(nn.Module):
    """Input layer, ``n_layers`` hidden ReLU layers of ``hidden`` units with dropout, linear output.

    Parameters
    ----------
    n_onehot, n_numeric : int
        The input's one-hot width and numeric columns (:class:`IndexedLinear`).
    hidden, n_layers : int
    n_out : int
        Outputs per example (``L * n_dims`` in :class:`dnn.estimators.DNNRegressor`).
    dropout : float

    Attributes
    ----------
    inp : IndexedLinear
        The input layer, ``hidden`` units.
    body : Sequential
        ReLU, :class:`FastDropout` and Linear for each further layer, the last one to ``n_out``.

    Examples
    --------
    >>> import torch
    >>> net = FeedForward(n_onehot=6, n_numeric=2, hidden=8, n_layers=2, n_out=5, dropout=0.1)
    >>> net(torch.tensor([[0, 4], [1, 5]]), torch.zeros(2, 2)).shape
    torch.Size([2, 5])
    """

    def __init__(self, n_onehot: int, n_numeric: int, hidden: int, n_layers: int, n_out: int, dropout: float):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        layers = []
        for _ in range(n_layers - 1):
            layers += [nn.ReLU(), FastDropout(dropout), nn.Linear(hidden, hidden)]
        layers += [nn.ReLU(), FastDropout(dropout), nn.Linear(hidden, n_out)]
        self.body = nn.Sequential(*layers)

    def forward(self, indices, numeric):
        """Outputs ``(..., n_out)`` of inputs as :meth:`IndexedLinear.forward` takes them.

        Parameters
        ----------
        indices : long Tensor ``(..., n_blocks)``
        numeric : Tensor ``(..., n_numeric)``

        Returns
        -------
        Tensor ``(..., n_out)``
        """
        return self.body(self.inp(indices, numeric))


class ManyToOneLSTM(nn.Module):
    """A window of K frames -> stacked LSTM -> the last state -> L output frames.

    Parameters
    ----------
    n_onehot, n_numeric : int
        The input's one-hot width and numeric columns (:class:`IndexedLinear`).
    hidden, n_layers : int
        Width of the input layer and of each LSTM, and the number of LSTMs.
    n_out_frames, n_dims : int
        L, and the dimensions of each output frame.
    dropout : float

    Attributes
    ----------
    inp : IndexedLinear
    lstm : StackedLSTM
    drop : FastDropout
    out : Linear
        From the last step's state to ``L * n_dims``.
    L, D : int
        ``n_out_frames`` and ``n_dims``.

    Examples
    --------
    >>> import torch
    >>> net = ManyToOneLSTM(6, 2, hidden=8, n_layers=1, n_out_frames=3, n_dims=5, dropout=0.1)
    >>> net(torch.zeros(2, 7, 2, dtype=torch.long), torch.zeros(2, 7, 2)).shape      # 2 windows of 7 frames
    torch.Size([2, 3, 5])
    """

    def __init__(self, n_onehot, n_numeric, hidden, n_layers, n_out_frames, n_dims, dropout):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        self.lstm = StackedLSTM(hidden, hidden, n_layers, dropout)
        self.drop = FastDropout(dropout)
        self.out = nn.Linear(hidden, n_out_frames * n_dims)
        self.L, self.D = n_out_frames, n_dims

    def forward(self, indices, numeric):
        """L output frames of each window.

        Parameters
        ----------
        indices : long Tensor ``(batch, K, n_blocks)``
        numeric : Tensor ``(batch, K, n_numeric)``

        Returns
        -------
        Tensor ``(batch, L, n_dims)``
        """
        h = self.lstm(self.inp(indices, numeric))
        return self.out(self.drop(h[:, -1])).view(-1, self.L, self.D)


class EncoderDecoder(nn.Module):
    """Bidirectional LSTM encoder (``n_layers`` x ``hidden`` each way) -> a context layer of ``context``
    units -> unidirectional LSTM decoder (``n_layers`` x ``hidden``) unrolled for L steps -> L frames.

    The context layer reads the encoder's last output forwards, its first output backwards and the mean of
    its outputs over the window; the decoder gets the context at every step.

    Parameters
    ----------
    n_onehot, n_numeric : int
        The input's one-hot width and numeric columns (:class:`IndexedLinear`).
    hidden, n_layers : int
    context : int
        Units of the context layer (tanh, with dropout).
    n_out_frames, n_dims : int
        L, and the dimensions of each output frame.
    dropout : float

    Attributes
    ----------
    inp : IndexedLinear
    enc, dec : StackedLSTM
    ctx : Sequential
        Linear ``(4 * hidden, context)``, tanh, :class:`FastDropout`.
    out : Linear
        From each decoder step to ``n_dims``.
    L : int
        ``n_out_frames``.

    Examples
    --------
    >>> import torch
    >>> net = EncoderDecoder(6, 2, hidden=8, n_layers=1, context=4, n_out_frames=3, n_dims=5, dropout=0.1)
    >>> net(torch.zeros(2, 7, 2, dtype=torch.long), torch.zeros(2, 7, 2)).shape      # 2 windows of 7 frames
    torch.Size([2, 3, 5])
    """

    def __init__(self, n_onehot, n_numeric, hidden, n_layers, context, n_out_frames, n_dims, dropout):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        self.enc = StackedLSTM(hidden, hidden, n_layers, dropout, bidirectional=True)
        self.ctx = nn.Sequential(nn.Linear(2 * hidden * 2, context), nn.Tanh(), FastDropout(dropout))
        self.dec = StackedLSTM(context, hidden, n_layers, dropout)
        self.out = nn.Linear(hidden, n_dims)
        self.L = n_out_frames

    def forward(self, indices, numeric):
        """L output frames of each window.

        Parameters
        ----------
        indices : long Tensor ``(batch, K, n_blocks)``
        numeric : Tensor ``(batch, K, n_numeric)``

        Returns
        -------
        Tensor ``(batch, L, n_dims)``
        """
        h = self.enc(self.inp(indices, numeric))
        half = h.shape[-1] // 2
        summary = torch.cat([h[:, -1, :half], h[:, 0, half:], h.mean(1)], -1)  # final states both ways + mean
        c = self.ctx(summary)
        d = self.dec(c.unsqueeze(1).expand(-1, self.L, -1).contiguous())
        return self.out(d)
