"""Mapper speed: training windows/s and inference frames/s of vsynth's DNN and encoder-decoder against a plain
fp32 PyTorch version of the same network, measured in the same run (paper sizes, batch 128, 2 threads).

"plain": dense one-hot input to nn.Linear layers, non-fused Adam, fp32. "vsynth": the indexed input layer,
fused Adam, and bf16 autocast where shown. Ratios > 1 mean vsynth is faster.
"""

import time

import torch
from torch import nn

from dnn.modules import EncoderDecoder, FeedForward

torch.set_num_threads(2)


def timed(step, n):
    step()
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t0) / n


def dnn_case(n_onehot, n_blocks, n_numeric, label):
    B, H, OUT = 128, 3000, 3 * 30
    idx = torch.stack([torch.randint(k * (n_onehot // n_blocks), (k + 1) * (n_onehot // n_blocks), (B,))
                       for k in range(n_blocks)], 1)
    num = torch.randn(B, n_numeric)
    tgt = torch.randn(B, OUT)
    dense = torch.zeros(B, n_onehot + n_numeric)
    dense[torch.arange(B)[:, None], idx] = 1
    dense[:, n_onehot:] = num
    plain = nn.Sequential(nn.Linear(n_onehot + n_numeric, H), nn.ReLU(), nn.Linear(H, H), nn.ReLU(),
                          nn.Linear(H, H), nn.ReLU(), nn.Linear(H, OUT))
    ours = FeedForward(n_onehot, n_numeric, H, 3, OUT, 0.0)
    po = torch.optim.Adam(plain.parameters())
    oo = torch.optim.Adam(ours.parameters(), fused=True)

    def step_plain():
        loss = nn.functional.mse_loss(plain(dense), tgt)
        po.zero_grad()
        loss.backward()
        po.step()

    def step_ours(bf16=False):
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = ours(idx, num)
        loss = nn.functional.mse_loss(out.float(), tgt)
        oo.zero_grad()
        loss.backward()
        oo.step()

    t_plain = timed(step_plain, 5)
    t_ours = timed(step_ours, 5)
    t_bf = timed(lambda: step_ours(True), 5)
    with torch.no_grad():
        big = dense.repeat(16, 1)
        bidx, bnum = idx.repeat(16, 1), num.repeat(16, 1)
        i_plain = timed(lambda: plain(big), 3)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            i_bf = timed(lambda: ours(bidx, bnum), 3)
    print(f"DNN 3x3000, {label} (one-hot {n_onehot}, {n_blocks} blocks): train {B / t_plain:,.0f} -> "
          f"{B / t_ours:,.0f} windows/s fp32 ({t_plain / t_ours:.2f}x), {B / t_bf:,.0f} bf16 "
          f"({t_plain / t_bf:.2f}x); inference {16 * B / i_plain:,.0f} -> {16 * B / i_bf:,.0f} frames/s bf16 "
          f"({i_plain / i_bf:.2f}x)")


def encdec_case():
    B, K, L, D = 128, 17, 3, 30
    n_onehot, n_blocks, n_numeric = 41 + 3 + 5 * 42, 7, 77
    idx = torch.randint(0, n_onehot, (B, K, n_blocks))
    num = torch.randn(B, K, n_numeric)
    tgt = torch.randn(B, L, D)
    model = EncoderDecoder(n_onehot, n_numeric, 256, 3, 768, L, D, 0.0)
    opt_plain = torch.optim.Adam(model.parameters())
    opt_fused = torch.optim.Adam(model.parameters(), fused=True)

    def step(opt, bf16):
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = model(idx, num)
        loss = nn.functional.mse_loss(out.float(), tgt)
        opt.zero_grad()
        loss.backward()
        opt.step()

    t_plain = timed(lambda: step(opt_plain, False), 3)
    t_bf = timed(lambda: step(opt_fused, True), 3)
    with torch.no_grad():
        i_plain = timed(lambda: model(idx, num), 3)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            i_bf = timed(lambda: model(idx, num), 3)
    print(f"encoder-decoder 3+3x256, K=17, L=3: train {B / t_plain:,.0f} windows/s fp32 -> {B / t_bf:,.0f} bf16 + "
          f"fused Adam ({t_plain / t_bf:.2f}x); inference {B / i_plain:,.0f} -> {B / i_bf:,.0f} windows/s "
          f"({i_plain / i_bf:.2f}x)")


if __name__ == "__main__":
    dnn_case(741, 74, 77, "PH M=11")
    dnn_case(741 + 2589 - 18, 74 + 71, 78, "PH+DV M=11 V=160")
    encdec_case()
