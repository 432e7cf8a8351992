"""``bench/unseen_voices.py`` in the suite: the voice-independent check on the two committed clips of voices no
shipped model trains on (``tests/data/voices``: flite's slt and awb), against the shipped built-in speaker's
phones-only model as the reference (the bench's own reference, DNN_PH on GRID s1, is GRID-derived and not
committed: its figures are in the README)."""

import importlib.util
import json
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import DATA, ROOT

pytestmark = pytest.mark.slow


def _bench():
    spec = importlib.util.spec_from_file_location("unseen_voices", ROOT / "bench" / "unseen_voices.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _args(out, baseline=None):
    return SimpleNamespace(corpus=None, reference=str(ROOT / "reports" / "models" / "builtin-dnn-ph"), voices="",
                           split="test", n="2", model=None, text_model=None, clips=str(DATA / "voices"),
                           out=str(out), baseline=baseline)


def test_the_bench_measures_the_committed_clips(tmp_path):
    bench, lines = _bench(), []
    results = bench.run(_args(tmp_path / "a"), log=lines.append)
    clips = results["clips"]
    assert sorted(c["uid"] for c in clips) == ["awb", "slt"]
    for c in clips:
        assert 0.4 < c["r_sound"] <= 1 and 0.4 < c["r_text"] <= 1, c     # the mouth follows the speech
        for m in ("x_speech", "x_pause", "a_mbp"):
            hit, total = c[m]
            assert 0 <= hit <= total and total > 0, (m, c[m])
    table = (tmp_path / "a" / "table.md").read_text()
    assert table.splitlines()[2].startswith("| clips | 2 |")
    assert json.loads((tmp_path / "a" / "clips.json").read_text()) == json.loads(json.dumps(results))


def test_pairing_against_a_baseline():
    """New minus baseline over the clips both have, the shares per clip; fewer than 6 pairs: no test."""
    bench, lines = _bench(), []
    rng = np.random.default_rng(0)
    old = [{"uid": f"u{i}", "r_sound": float(r), "x_speech": [2, 40]} for i, r in enumerate(rng.uniform(.5, .7, 9))]
    new = [dict(c, r_sound=c["r_sound"] + 0.05 + 0.01 * i, x_speech=[1, 40]) for i, c in enumerate(old[:8])]
    bench.paired({"v": new, "w": new[:5]}, {"v": old, "w": old[:5]}, log=lines.append)
    assert len(lines) == 2 and all(" v " in f" {x}" for x in lines), lines
    r_line, x_line = lines
    assert "r_sound: new - baseline +0.085" in r_line and "(8 clips)" in r_line
    assert "x_speech: new - baseline -2.500" in x_line


def test_the_reference_is_read_on_each_models_frames():
    bench = _bench()
    a = np.sin(np.arange(300) / 10)                          # 10 s at 29.97 fps onto 25 fps frames
    b = bench._on(a, 29.97, 25.0)
    assert len(b) == 250 and np.allclose(b, np.sin((np.arange(250) + 0.5) / 25 * 29.97 / 10 - 0.05), atol=2e-3)
