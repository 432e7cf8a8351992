"""The report's figures, after the paper's: 3 (feature systems A and B against the reference), 4 and 5 (NRMSE
and GV against the input length K and the output length L), 7 (reference and predicted dynamic visemes
against the reference track) and 8 (rendered faces of the three)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLOURS = {"ORIG": "k", "FEAT_A": "tab:blue", "FEAT_B": "tab:red", "LSTM_PH_DV": "tab:green",
           "LSTM_PH_DV_PRED": "tab:orange", "DNN": "tab:blue", "LSTM": "tab:red"}


def _save(fig, path) -> None:
    import matplotlib.pyplot as plt

    from common.files import atomic_path

    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def trajectories(tracks: dict, utt, path, title: str, labels: dict | None = None, boundaries: bool = False):
    """The first AAM coefficient of ``tracks`` (name -> track) over time; with ``boundaries`` the phoneme
    boundaries of ``utt`` as vertical lines (Figure 3); the reference ``ORIG`` thick and black."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for name, t in tracks.items():
        x = np.arange(len(t)) / utt.fps
        ax.plot(x, t[:, 0], lw=2.2 if name == "ORIG" else 1.3, ls=":" if name == "FEAT_A" else "-",
                color=COLOURS.get(name), label=(labels or {}).get(name, name))
    if boundaries:
        for p in utt.phones[1:]:
            ax.axvline(p.start / utt.fps, color="0.8", lw=0.6, zorder=0)
        for p in utt.phones:
            if p.label not in ("sil", "sp"):
                ax.text((p.start + p.end) / 2 / utt.fps, 1.0, p.label, transform=ax.get_xaxis_transform(),
                        ha="center", va="bottom", fontsize=6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("AAM coefficient 1")
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9, pad=14 if boundaries else 6)
    fig.tight_layout()
    _save(fig, path)


def sweep(values: dict, xs, xlabel: str, path, title: str) -> None:
    """NRMSE and GV (two panels) against ``xs`` for each model of ``values`` (model -> list of results)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for model, results in values.items():
        for ax, key, lab in ((axes[0], "nrmse", "NRMSE (x 100)"), (axes[1], "gv", "GV")):
            m = [r[f"{key}_mean"] if r else np.nan for r in results]
            ax.plot(xs, m, "o-", color=COLOURS.get(model), label=model, ms=4)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(lab)
            ax.set_xticks(list(xs))
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def frame_strip(aam, tracks: dict, fps: float, path, labels: dict | None = None, n: int = 6) -> None:
    """Rendered faces of each track (one row per track) at ``n`` moments (Figure 8)."""
    import textwrap

    import matplotlib.pyplot as plt

    T = min(len(t) for t in tracks.values())
    at = np.linspace(0.15 * T, 0.85 * T, n).astype(int)
    fig, axes = plt.subplots(len(tracks), n, figsize=(1.4 * n + 0.4, 1.5 * len(tracks)), squeeze=False)
    for r, (name, t) in enumerate(tracks.items()):
        imgs = aam.render(t[at], scale=1.0)
        for c in range(n):
            ax = axes[r, c]
            ax.imshow(imgs[c], cmap="gray", vmin=0, vmax=255)
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(textwrap.fill((labels or {}).get(name, name), 16, break_long_words=False), fontsize=7)
            if r == 0:
                ax.set_title(f"{at[c] / fps:.2f} s", fontsize=7)
    fig.tight_layout()
    _save(fig, Path(path))
