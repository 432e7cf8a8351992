"""Training speed of the paper-size mappers on the CPU against a plain fp32 PyTorch loop, measured in the same
run on the same data (the built-in corpus's phoneme + dynamic-viseme features), and the validation loss each
reaches after the same number of updates.

    python bench/train_speed.py [N_UPDATES]

"plain": the dense feature matrix into ``nn.Linear`` / multi-layer ``nn.LSTM`` with ``nn.Dropout``, fp32,
batch 128, batches gathered from host tensors. "vsynth": the estimators' own training path
(:mod:`dnn.estimators`): the index-coded input layer, bf16 autocast, fused Adam, :class:`dnn.modules.FastDropout`,
the examples kept on the device; at batch 128 and at a larger batch with the learning rate scaled (linearly
for SGD, by the square root for Adam). Both are initialised as Keras initialises (the paper preset's
:func:`dnn.modules.keras_init`) from the same seed; validation loss is the MSE of the
standardised targets on held-out utterances. Models: the DNN 3 x 3000 (dropout 0.5, SGD lr 0.3, momentum
0.9: the paper's) on PH+DV M = 11 features, L = 3; the encoder-decoder 3+3 x 256, context 768 (dropout 0.5;
Adam lr 1e-3, as the paper's SGD lr 3e-5 moves the loss too little in a few hundred updates to compare) on
narrow PH+DV features, K = 17, L = 3.
"""

import math
import sys
import time

import numpy as np
import torch
from torch import nn

from common.corpus import load_corpus
from common.corpus.cache import corpus_data
from common.features.linguistic import LinguisticFeatures
from common.features.windows import make_windows
from common.files import Cache
from common.visemes.labelling import DVLabeller
from dnn import DNNRegressor, LSTMRegressor
from dnn.modules import keras_init

torch.set_num_threads(2)


def data(n_train=200, n_val=40):
    corpus = load_corpus("builtin", Cache.from_env())
    X, y = corpus_data(corpus, "train", log=lambda *a: None, cache=Cache.from_env())
    X, y = X[: n_train + n_val], y[: n_train + n_val]
    X = DVLabeller().fit_transform(X, y)
    mean, sd = np.concatenate(y[:n_train]).mean(0), np.concatenate(y[:n_train]).std(0) + 1e-6
    y = [((t - mean) / sd).astype(np.float32) for t in y]
    return X[:n_train], y[:n_train], X[n_train:], y[n_train:]


def plain_examples(F, y, K=None, L=3):
    """Dense inputs and targets: frames (DNN, L frames centred) or windows (LSTM)."""
    xs, ts = [], []
    for f, t in zip(F, y):
        dense = f.toarray()
        n = len(t)
        if K is None:
            src = np.clip(np.arange(n)[:, None] + np.arange(L)[None] - L // 2, 0, n - 1)
            xs.append(dense)
            ts.append(t[src].reshape(n, -1))
        else:
            w, first = make_windows(dense, K, L)
            xs.append(w)
            ts.append(t[np.clip(first[:, None] + np.arange(L)[None], 0, n - 1)])
    return torch.from_numpy(np.concatenate(xs)), torch.from_numpy(np.concatenate(ts).astype(np.float32))


class PlainEncDec(nn.Module):
    def __init__(self, n_in, hidden, layers, context, L, D, p):
        super().__init__()
        self.inp = nn.Linear(n_in, hidden)
        self.enc = nn.LSTM(hidden, hidden, layers, batch_first=True, bidirectional=True, dropout=p)
        self.ctx = nn.Sequential(nn.Linear(4 * hidden, context), nn.Tanh(), nn.Dropout(p))
        self.dec = nn.LSTM(context, hidden, layers, batch_first=True, dropout=p)
        self.out = nn.Linear(hidden, D)
        self.L = L

    def forward(self, x):
        h, _ = self.enc(self.inp(x))
        half = h.shape[-1] // 2
        c = self.ctx(torch.cat([h[:, -1, :half], h[:, 0, half:], h.mean(1)], -1))
        d, _ = self.dec(c.unsqueeze(1).expand(-1, self.L, -1).contiguous())
        return self.out(d)


def run_plain(model, opt, Xtr, Ttr, Xva, Tva, n_updates, batch=128):
    torch.manual_seed(0)
    model.train()
    n = len(Xtr)
    perm = torch.randperm(n)
    step = lambda sel: (opt.zero_grad(), nn.functional.mse_loss(model(Xtr[sel]), Ttr[sel]).backward(),  # noqa
                        opt.step())
    step(perm[:batch])                                  # warm-up, not timed
    t0 = time.perf_counter()
    for k in range(n_updates):
        b0 = (k * batch) % (n - batch)
        step(perm[b0:b0 + batch])
    dt = time.perf_counter() - t0
    model.eval()
    with torch.no_grad():
        val = np.mean([float(nn.functional.mse_loss(model(Xva[i:i + 2048]), Tva[i:i + 2048]))
                       for i in range(0, len(Xva), 2048)])
    return n_updates * batch / dt, val


def run_ours(est, F, y, Fv, yv, n_updates, batch):
    """The estimator's own training step (``_loss`` under its autocast, its optimiser), for ``n_updates``."""
    est.set_params(batch_size=batch, max_epochs=1, validation_fraction=0.0)
    h = est._hyper()
    est.device_, est.precision_ = est._device(), est._precision(est._device(), est._hyper())
    est.n_dims_, est.n_onehot_, est.n_numeric_ = y[0].shape[1], F[0].n_onehot, F[0].numeric.shape[1]
    from dnn.device import Batches

    tr = Batches(est._examples(F, y), est.device_)
    va = Batches(est._examples(Fv, yv), est.device_)
    torch.manual_seed(0)
    est.module_ = est._new_module(h)
    opt = est._optimizer(est.module_.parameters(), h)
    est.module_.train()
    batches = tr.shuffled(batch)

    def step(sel):
        loss = est._loss(tr, sel)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    step(batches[0])
    t0 = time.perf_counter()
    for k in range(n_updates):
        step(batches[k % len(batches)])
    dt = time.perf_counter() - t0
    return n_updates * batch / dt, est._evaluate(va)


def main(n_updates=200):
    Xtr, ytr, Xva, yva = data()
    print(f"built-in corpus: {len(Xtr)} training and {len(Xva)} validation utterances; {n_updates} updates each")
    # --- the DNN -----------------------------------------------------------------------------------------------
    feats = LinguisticFeatures(units="ph+dv", context=11).fit(Xtr)
    F, Fv = feats.transform(Xtr), feats.transform(Xva)
    Xd, Td = plain_examples(F, ytr)
    Xdv, Tdv = plain_examples(Fv, yva)
    torch.manual_seed(0)
    H, D = 3000, 3 * ytr[0].shape[1]
    plain = keras_init(nn.Sequential(nn.Linear(Xd.shape[1], H), nn.ReLU(), nn.Dropout(0.5), nn.Linear(H, H),
                                     nn.ReLU(), nn.Dropout(0.5), nn.Linear(H, H), nn.ReLU(), nn.Dropout(0.5),
                                     nn.Linear(H, D)))
    base, base_val = run_plain(plain, torch.optim.SGD(plain.parameters(), lr=0.3, momentum=0.9), Xd, Td, Xdv, Tdv,
                               n_updates)
    print(f"DNN 3x3000 (input {Xd.shape[1]}): plain fp32, batch 128: {base:,.0f} windows/s, validation loss "
          f"{base_val:.4f}")
    for batch in (128, 512):
        est = DNNRegressor(preset="paper", n_output_frames=3, learning_rate=0.3 * batch / 128)
        speed, val = run_ours(est, F, ytr, Fv, yva, n_updates, batch)
        print(f"  vsynth ({est._precision(est._device(), est._hyper())}, batch {batch}, lr {0.3 * batch / 128:g}): {speed:,.0f} "
              f"windows/s, {speed / base:.2f}x; validation loss {val:.4f} ({100 * (val / base_val - 1):+.1f}%)")
    # --- the encoder-decoder --------------------------------------------------------------------------------------
    feats = LinguisticFeatures(units="ph+dv", context=1).fit(Xtr)
    F, Fv = feats.transform(Xtr), feats.transform(Xva)
    Xw, Tw = plain_examples(F, ytr, K=17)
    Xwv, Twv = plain_examples(Fv, yva, K=17)
    torch.manual_seed(0)
    plain = keras_init(PlainEncDec(Xw.shape[2], 256, 3, 768, 3, ytr[0].shape[1], 0.5))
    base, base_val = run_plain(plain, torch.optim.Adam(plain.parameters(), lr=1e-3), Xw, Tw, Xwv, Twv,
                               n_updates)
    print(f"encoder-decoder 3+3x256, K = 17 (input {Xw.shape[2]}): plain fp32, batch 128: {base:,.0f} windows/s, "
          f"validation loss {base_val:.4f}")
    for batch in (128, 256):
        lr = 1e-3 * math.sqrt(batch / 128)
        est = LSTMRegressor(preset="paper", window=17, n_output_frames=3, optimizer="adam", learning_rate=lr)
        speed, val = run_ours(est, F, ytr, Fv, yva, n_updates, batch)
        print(f"  vsynth ({est._precision(est._device(), est._hyper())}, batch {batch}, lr {lr:.2g}): {speed:,.0f} windows/s, "
              f"{speed / base:.2f}x; validation loss {val:.4f} ({100 * (val / base_val - 1):+.1f}%)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
