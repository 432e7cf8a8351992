"""The index-coded input layer's training step (forward and backward) on the CPU, one thread: the dense
one-hot matmul (what ``IndexedLinear`` did below ``DENSE_BELOW`` before session 9) against the gather-sum with
one ``index_add_`` per block (:class:`dnn.modules._GatherSum`, what it does now on the CPU) and the
``EmbeddingBag`` module's own backward (kept at ``DENSE_BELOW`` and above), measured in the same run.

Shapes are the fast preset's on the built-in corpus: the LSTMs' windows (256 windows x K frames, 22 one-hot
blocks of 1262 columns, 32 units) and the DNNs' frames (256 frames, 42 blocks, 375 units). The last column
is the dense path's time over the gather-sum's.
"""

import time

import torch
from torch.nn import functional as F

from dnn.modules import _GatherSum

torch.set_num_threads(1)


def timed(step, n=20):
    for _ in range(3):
        step()
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t0) / n * 1000


def case(rows, blocks, width, out, label):
    torch.manual_seed(0)
    w = torch.randn(width, out, requires_grad=True)
    per = width // blocks
    idx = torch.randint(0, per, (rows, blocks)) + torch.arange(blocks) * per
    g = torch.randn(rows, out)

    def dense():
        onehot = torch.zeros(rows, width)
        onehot.scatter_(1, idx, 1.0)
        (onehot @ w).backward(g)

    ms = {"dense": timed(dense), "embedding_bag": timed(lambda: F.embedding_bag(idx, w, mode="sum").backward(g)),
          "gather-sum": timed(lambda: _GatherSum.apply(idx, w).backward(g))}
    print(f"{label:34s} " + "  ".join(f"{k} {v:6.2f} ms" for k, v in ms.items())
          + f"   dense / gather-sum {ms['dense'] / ms['gather-sum']:.1f}x")


if __name__ == "__main__":
    for K in (5, 11, 17, 23):
        case(256 * K, 22, 1262, 32, f"LSTM window K = {K}")
    case(256, 42, 1262, 375, "DNN, one-hot 1262")
    case(256, 42, 1900, 375, "DNN, one-hot 1900")
