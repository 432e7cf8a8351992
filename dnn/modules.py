"""Torch modules of the mappers: an input layer that reads one-hot blocks as indices, the feedforward DNN,
the many-to-one LSTM and the bidirectional-LSTM encoder-decoder."""

from __future__ import annotations

import torch
from torch import nn


class IndexedLinear(nn.Module):
    """``Linear`` on ``[one_hot(indices), numeric]`` without building the one-hot part.

    ``forward(indices, numeric)`` with ``indices`` long ``(..., n_blocks)`` (columns of the ones, already
    offset) and ``numeric`` ``(..., n_numeric)`` computes exactly ``dense @ W.T + b``: the sum of the rows of
    ``W.T`` picked by the indices plus ``numeric @ W_num.T + b``. Its cost grows with the number of blocks,
    not with the width of the one-hot part.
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
    """Below this one-hot width a scatter into a dense one-hot and one matmul is faster on the CPU than a
    gather-sum (measured by ``bench/mapper_speed.py``); both compute the same function."""

    def forward(self, indices: torch.Tensor, numeric: torch.Tensor) -> torch.Tensor:
        lead = indices.shape[:-1]
        flat = indices.reshape(-1, indices.shape[-1])
        if not indices.shape[-1]:
            out = 0
        elif self.n_onehot < self.DENSE_BELOW:
            onehot = torch.zeros(flat.shape[0], self.n_onehot, dtype=self.table.weight.dtype)
            onehot.scatter_(1, flat, 1.0)
            out = (onehot @ self.table.weight[: self.n_onehot]).reshape(*lead, -1)
        else:
            out = self.table(flat).reshape(*lead, -1)
        if self.numeric is not None:
            return out + self.numeric(numeric)
        return out + self.bias

    def dense_weight(self) -> torch.Tensor:
        """The equivalent ``Linear`` weight ``(out, n_onehot + n_numeric)``."""
        parts = [self.table.weight[: self.n_onehot].T]
        if self.numeric is not None:
            parts.append(self.numeric.weight)
        return torch.cat(parts, 1)


class FeedForward(nn.Module):
    """Input layer, ``n_layers`` hidden ReLU layers of ``hidden`` units with dropout, linear output."""

    def __init__(self, n_onehot: int, n_numeric: int, hidden: int, n_layers: int, n_out: int, dropout: float):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        layers = []
        for _ in range(n_layers - 1):
            layers += [nn.ReLU(), nn.Dropout(dropout), nn.Linear(hidden, hidden)]
        layers += [nn.ReLU(), nn.Dropout(dropout), nn.Linear(hidden, n_out)]
        self.body = nn.Sequential(*layers)

    def forward(self, indices, numeric):
        return self.body(self.inp(indices, numeric))


class ManyToOneLSTM(nn.Module):
    """A window of K frames -> stacked LSTM -> the last state -> L output frames."""

    def __init__(self, n_onehot, n_numeric, hidden, n_layers, n_out_frames, n_dims, dropout):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        self.lstm = nn.LSTM(hidden, hidden, n_layers, batch_first=True, dropout=dropout if n_layers > 1 else 0)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(hidden, n_out_frames * n_dims)
        self.L, self.D = n_out_frames, n_dims

    def forward(self, indices, numeric):
        h, _ = self.lstm(self.inp(indices, numeric))
        return self.out(self.drop(h[:, -1])).view(-1, self.L, self.D)


class EncoderDecoder(nn.Module):
    """Bidirectional LSTM encoder (``n_layers`` x ``hidden`` each way) -> a context layer of ``context``
    units -> unidirectional LSTM decoder (``n_layers`` x ``hidden``) unrolled for L steps -> L frames."""

    def __init__(self, n_onehot, n_numeric, hidden, n_layers, context, n_out_frames, n_dims, dropout):
        super().__init__()
        self.inp = IndexedLinear(n_onehot, n_numeric, hidden)
        self.enc = nn.LSTM(hidden, hidden, n_layers, batch_first=True, bidirectional=True,
                           dropout=dropout if n_layers > 1 else 0)
        self.ctx = nn.Sequential(nn.Linear(2 * hidden * 2, context), nn.Tanh(), nn.Dropout(dropout))
        self.dec = nn.LSTM(context, hidden, n_layers, batch_first=True, dropout=dropout if n_layers > 1 else 0)
        self.out = nn.Linear(hidden, n_dims)
        self.L = n_out_frames

    def forward(self, indices, numeric):
        h, _ = self.enc(self.inp(indices, numeric))
        half = h.shape[-1] // 2
        summary = torch.cat([h[:, -1, :half], h[:, 0, half:], h.mean(1)], -1)  # final states both ways + mean
        c = self.ctx(summary)
        d, _ = self.dec(c.unsqueeze(1).expand(-1, self.L, -1).contiguous())
        return self.out(d)
