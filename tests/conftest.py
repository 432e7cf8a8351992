import os
import random
from pathlib import Path

import numpy as np
import pytest

# tests cache what they build (AAMs, tracks, corpora) inside the checkout, not in the
# user's ~/.cache; the folder is ignored by git
# user's ~/.cache: the library's default cache (common.files.Cache()) is $XDG_CACHE_HOME/vsynth, the command
# line's $VSYNTH_CACHE, so both are pointed at one folder (tests running the CLI in a subprocess see the same)
os.environ["XDG_CACHE_HOME"] = str(Path(__file__).resolve().parents[1] / ".cache" / "test-home")
os.environ["VSYNTH_CACHE"] = str(Path(os.environ["XDG_CACHE_HOME"]) / "vsynth")
# with one pytest-xdist worker per core, one thread per worker (and per subprocess it starts): numpy's and
# torch's thread pools would otherwise oversubscribe the cores
if os.environ.get("PYTEST_XDIST_WORKER"):
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")

GRID = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "grid_s1"
ROOT = Path(__file__).resolve().parents[1]
"""The checkout."""
DATA = Path(__file__).resolve().parent / "data"
SPEECH_WAV = DATA / "speech.wav"
"""A committed recording (espeak-ng's en-us voice, 4.1 s, 16 kHz mono; 0.3 s of a quiet room either side) of
the sentence in ``speech.txt``, with espeak's own phone timings in ``speech.phones.json``: lip-sync and live
tests run on it whether or not espeak-ng is installed."""
SPOKEN = (DATA / "speech.txt").read_text(encoding="utf-8").strip()
"""The committed recording's line."""
TINY = {"hidden": 16, "n_layers": 1, "max_epochs": 2, "batch_size": 128}
"""The tiny DNN_PH every test that needs a trained model folder shares (:func:`tiny_model`)."""

VOCAB = ("the a cat sat on mat quickly nobody knew why seven strange birds flew over london bridge "
         "she looked at him and smiled people often say that rhythm matters most stretch your "
         "arms towards the bright yellow window thousands gathered in extraordinary numbers").split()


def random_text(rng: random.Random) -> str:
    words = []
    for _ in range(rng.randint(1, 14)):
        words.append(rng.choice(VOCAB))
        r = rng.random()
        if r < 0.1:
            words[-1] += ","
        elif r < 0.15:
            words[-1] += "."
    return " ".join(words).capitalize() + rng.choice([".", "!", "?", ""])


MOUTH_GROUPS = {"outer_lip": [0, 12], "inner_lip": [12, 20], "jaw": [20, 31]}


def mouth(gap=0.5, width=1.0, lower_thick=8.0, jaw=0.0, smile=0.0):
    """A synthetic mouth (outer lip 12, inner lip 8, jaw 11 points), 40 px wide at rest, y down: ``gap`` the
    inner-lip gap (px), ``width`` a factor on the width, ``lower_thick`` the lower lip's height (8 at rest),
    ``jaw`` the chin's drop, ``smile`` the corners' rise (px)."""
    W = 40.0 * width
    a = np.linspace(0, np.pi, 7)
    up_x, up_y = -W / 2 * np.cos(a), -(gap / 2 + 7) * np.sin(a)
    lo_x, lo_y = W / 2 * np.cos(a[1:-1]), (gap / 2 + lower_thick) * np.sin(a[1:-1])
    outer = np.stack([np.concatenate([up_x, lo_x]), np.concatenate([up_y, lo_y])], 1)
    outer[[0, 6], 1] -= smile
    b = np.linspace(0, np.pi, 5)
    iu = np.stack([-0.4 * W * np.cos(b), -gap / 2 * np.sin(b)], 1)
    il = np.stack([0.4 * W * np.cos(b[1:-1]), gap / 2 * np.sin(b[1:-1])], 1)
    inner = np.concatenate([iu, il])
    c = np.linspace(-np.pi / 2, np.pi / 2, 11)
    jawpts = np.stack([30 * np.sin(c), 10 + (20 + jaw) * np.cos(c)], 1)
    return np.concatenate([outer, inner, jawpts]) + [100, 100]


def wav_bytes(samples, rate=16000, channels=1, width=2, pipe=False) -> bytes:
    """A WAV file's bytes (``pipe``: with the unknown sizes a header written to a pipe has)."""
    import io
    import struct
    import wave

    buf = io.BytesIO()
    with wave.open(buf, "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(np.repeat(samples, channels).astype(np.int16 if width == 2 else np.uint8).tobytes())
    data = bytearray(buf.getvalue())
    if pipe:                                    # a header written before the length was known, as ffmpeg's to a pipe
        data[4:8] = struct.pack("<I", 0xFFFFFFFF)
        data[40:44] = struct.pack("<I", 0xFFFFFFFF)
    return bytes(data)


@pytest.fixture(scope="session")
def generated_utterances():
    """100 seeded utterances from the front end, at assorted frame rates and speaking rates."""
    from common.text.durations import DurationModel
    from common.text.frontend import FrontEnd

    rng = random.Random(1234)
    utts = []
    for k in range(100):
        fps = rng.choice([25.0, 29.97, 50.0, 100.0])
        fe = FrontEnd(fps=fps, durations=DurationModel(rate=rng.uniform(0.7, 1.5)))
        utts.append(fe(random_text(rng), id=f"gen{k:03d}"))
    return utts


@pytest.fixture(scope="session")
def grid_dir():
    if not (GRID / "align").is_dir():
        pytest.skip(f"GRID s1 data not found at {GRID}")
    return GRID


@pytest.fixture(scope="session")
def grid_corpus(grid_dir, tmp_path_factory):
    """60 GRID s1 clips imported into a corpus (once per session; skipped without the data)."""
    from common.corpus.grid import import_grid

    ids = sorted((grid_dir / "utterances.txt").read_text().split())[::13][:60]
    corpus, _ = import_grid(grid_dir, tmp_path_factory.mktemp("grid") / "g60", jobs=2, ids=ids)
    return corpus


@pytest.fixture(scope="session")
def small_corpus(tmp_path_factory):
    """A 16-utterance virtual-speaker corpus (generated once per session)."""
    from common.corpus.builtin import generate

    return generate(tmp_path_factory.mktemp("vs16") / "vs16", n=16, seed=5, jobs=2)


@pytest.fixture(scope="session")
def small_aam(small_corpus):
    from common.aam import AAM, corpus_clips

    ids = small_corpus.split("train")
    return AAM().fit(corpus_clips(small_corpus, ids), landmark_groups=small_corpus.info.landmark_groups,
                     corpus_name="vs16")


@pytest.fixture(scope="session")
def tiny_model(small_corpus, tmp_path_factory):
    """A model folder of a tiny DNN_PH (:data:`TINY`) on the 16-utterance corpus, trained once per session
    (into its own cache); copy it before changing it."""
    from common.files import Cache
    from reports.model_folder import train

    home = tmp_path_factory.mktemp("tiny")
    return train("DNN_PH", small_corpus, "fast", home / "DNN_PH", log=lambda *a: None, cache=Cache(home / "cache"),
                 **TINY)


@pytest.fixture(scope="session")
def speech():
    """The committed recording (:data:`SPEECH_WAV`) as int16 samples at 16 kHz."""
    from common.audio import read_audio

    return read_audio(SPEECH_WAV)


@pytest.fixture(scope="session")
def speech_phones():
    """``(phone, start s, end s)`` of the committed recording, espeak-ng's own timings."""
    import json

    return [tuple(p) for p in json.loads((DATA / "speech.phones.json").read_text())["phones"]]


@pytest.fixture(scope="session")
def shipped_sound():
    """The shipped lip-sync model on the sound alone, as lip-sync runs it."""
    from reports.lipsync.defaults import SOUND_DIR
    from reports.lipsync.system import LipSyncSystem

    return LipSyncSystem.load(SOUND_DIR)


@pytest.fixture(scope="module")
def isolated_cache(tmp_path_factory):
    """A fresh cache for one test module (models and results trained there stay there): the library's default
    (``Cache()``) and the command line's (``$VSYNTH_CACHE``) both; yields it as a :class:`common.files.Cache`."""
    from common.files import Cache

    home = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(home))
        mp.setenv("VSYNTH_CACHE", str(home / "vsynth"))
        yield Cache()


@pytest.fixture
def chromium():
    """``(headless Chromium, chromedriver)`` paths for the browser tests, or a skip that says what is missing."""
    import shutil

    pytest.importorskip("selenium", reason="selenium is not installed (pip install -e .[dev])")
    browser = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    driver = shutil.which("chromedriver")
    if browser is None or driver is None:
        pytest.skip("headless Chromium and chromedriver are not installed (apt-get install chromium "
                    "chromium-driver; .ci/run does this)")
    return browser, driver


# the files that take longest on two cores (make test's durations), started first: pytest-xdist hands out whole files
# (--dist loadfile), and a long file started last would leave the other worker idle at the end
LONGEST_FIRST = ("test_listen.py", "test_aam.py", "test_report.py", "test_hsmm_estimator.py", "test_rhubarb.py",
                 "test_model_folder.py", "test_live.py", "test_persist.py", "test_hsmm_model.py", "test_cli.py",
                 "test_hsmm_tree.py", "test_integrity.py", "test_doctests.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))        # stable: the rest keep their order
