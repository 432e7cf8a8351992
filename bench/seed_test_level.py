"""How often each seed test calls a true null significant, and how often it finds a real difference.

Simulated paired differences ``d[s, u] = effect + seed_s + utterance_u + residual`` (3 seeds x 60
utterances, normal effects with the sds of each case), tested one-sided at 5% by
:func:`common.stats.directional`: on every seed's values (``crossed``) and on the values averaged over
the seeds (``averaged``, Wilcoxon, the findings' default). A test whose level is far above 5% decides by which
seeds happened to be drawn. Run: ``python bench/seed_test_level.py [TABLES]`` (default 2000 a case).
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from common.stats import directional  # noqa: E402

CASES = [  # (what, seed sd, utterance sd, residual sd)
    ("the seeds dominate", 1.0, 0.3, 0.3),
    ("the utterances dominate", 0.0, 1.0, 0.3),
    ("seed variance a tenth of the utterances'", 0.3, 1.0, 0.3),
    ("residual only", 0.0, 0.0, 1.0),
]


def main(n: int = 2000, seeds: int = 3, utts: int = 60) -> None:
    rng = np.random.default_rng(0)
    print(f"{seeds} seeds x {utts} utterances, {n} tables a case; one-sided 5% (p_better < 0.05)")
    print(f"{'case':<42} {'level crossed':>14} {'level averaged':>15} {'power crossed':>14} {'power averaged':>15}")
    for what, sa, sb, se in CASES:
        sd_mean = np.sqrt(sa ** 2 / seeds + sb ** 2 / utts + se ** 2 / (seeds * utts))
        row = []
        for effect in (0.0, 2.5 * sd_mean):           # a true null, and an effect 2.5 standard errors large
            hits = {"crossed": 0, "averaged": 0}
            for _ in range(n):
                d = (effect + rng.normal(0, sa, (seeds, 1)) + rng.normal(0, sb, (1, utts))
                     + rng.normal(0, se, (seeds, utts)))
                z = np.zeros_like(d)
                hits["crossed"] += directional(d, z, n_boot=1)["p_better"] < 0.05
                hits["averaged"] += directional(d.mean(0), z[0], n_boot=1)["p_better"] < 0.05
            row += [hits["crossed"] / n, hits["averaged"] / n]
        print(f"{what:<42} {row[0]:>14.3f} {row[1]:>15.3f} {row[2]:>14.3f} {row[3]:>15.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
