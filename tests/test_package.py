"""The installable package: the wheel holds every file the code reads, and what the extras promise.

(`.ci/wheel-check` installs the wheel outside the tree with the base dependencies alone and runs the
commands; here, what the wheel holds and what the metadata declares.)"""

import shutil
import subprocess
import sys
import tomllib
import zipfile

import pytest
from conftest import ROOT

PACKAGES = ("common", "dnn", "hsmm", "reports")
NOT_PACKAGE_DATA = {"reports/builtin-fast/": "the committed report: the output of `vsynth report`, read by no code"}
TRAINING_STACK = ("scikit-learn", "torch", "pandas", "hmmlearn", "matplotlib")


def _data_the_code_opens() -> list[str]:
    """The files beside the code that modules open, by the names the modules give them."""
    from common.text.letter_to_sound import SHIPPED
    from reports.lipsync.defaults import SOUND_DIR, TEXT_DIR
    from reports.lipsync.server import PAGE
    from reports.model_folder import FILES, SAY_DIR

    paths = [SHIPPED, PAGE, ROOT / "reports" / "experiments" / "paper.json",
             ROOT / "reports" / "listen" / "static" / "index.html"]
    paths += [folder / name for folder in (SOUND_DIR, TEXT_DIR, SAY_DIR) for name in FILES + ("README.md",)]
    return [p.resolve().relative_to(ROOT).as_posix() for p in paths]


def _project_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", *PACKAGES],
                         cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    return [f for f in out if f and (ROOT / f).is_file() and "__pycache__" not in f]


@pytest.mark.slow
def test_the_wheel_holds_every_file_the_code_reads(tmp_path):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs the git checkout, to know the project's files")
    src = tmp_path / "src"
    files = _project_files()
    for f in files + ["pyproject.toml", "README.md", "LICENSE"]:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, src / f)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "--disable-pip-version-check", "-w",
                    str(tmp_path / "dist"), str(src)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("vsynth-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    opened = _data_the_code_opens()
    assert [f for f in opened if f not in names] == []
    kept_out = [f for f in files if f not in names]
    assert [f for f in kept_out if not f.startswith(tuple(NOT_PACKAGE_DATA))] == []
    assert not any(n.startswith(("tests/", "bench/", "docs/")) for n in names)


def test_the_base_install_is_lip_sync_without_the_training_stack():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    base = " ".join(meta["dependencies"])
    assert not [p for p in TRAINING_STACK if p in base]
    extras = meta["optional-dependencies"]
    train = " ".join(extras["train"])
    assert all(p in train for p in TRAINING_STACK)          # the design card's packages stay the project's
    assert "vsynth[all]" in extras["dev"] and set(extras) >= {"train", "study", "live", "track", "speech", "all"}
