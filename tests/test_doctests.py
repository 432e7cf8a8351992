"""The examples in the docstrings of ``common``, ``hsmm`` and ``dnn`` run, and print what they say."""

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                 for pkg in ("common", "hsmm", "dnn") for p in (ROOT / pkg).rglob("*.py")
                 if ">>> " in p.read_text(encoding="utf-8"))


# over 1.5 s each: torch (dnn.device's lazy torch proxy is imported by doctest's finder), sound, video
SLOW = {"dnn.estimators", "dnn.device", "dnn.checkpoints", "common.features.audio", "common.aam.model"}


def test_there_are_examples():
    assert len(MODULES) >= 10, MODULES


@pytest.mark.parametrize("name", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW else m for m in MODULES])
def test_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (run python -m doctest)"
    assert result.attempted > 0, f"{name}: every example is skipped"
