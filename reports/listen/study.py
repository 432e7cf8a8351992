"""A preference study on disk, its trial design, and ``vsynth listen prepare``.

Layout of ``STUDY_DIR``::

    study.json         the study id, pairs, sentences, trials per pair per participant, the stimuli (with
                       their durations) and, for a study with participant codes, the codes' salted hashes
    stimuli/KEY.mp4    one rendered animation per (system, sentence); KEY is an opaque hash, so neither the
                       page nor its URLs tell a participant which system made a video
    responses.sqlite   written by ``vsynth listen serve`` (see :mod:`reports.listen.store`), stamped with the
                       study id: responses are never counted for another study

``prepare`` writes into a new or empty folder, or a study folder of its own without responses (a folder
with ``responses.sqlite`` holding participants is refused: its votes belong to that study). Participant codes
(``--codes N``, or a file of codes): each starts one participant; the codes are printed (or written to a
file) once and stored only as salted SHA-256 hashes.

Design (the paper's Table 8 test): each participant judges ``per_pair`` (4) sentences of every pair, drawn
at random without replacement from the study's sentences; all trials in random order; which system plays on
the left is drawn per trial. ``ORIG`` is the AAM reconstruction of the real video's track (the paper's
reference), so every stimulus, the original included, is rendered by the same AAM.

:data:`DEFAULT_PAIRS` are the paper's eight pairs, in Table 8's order (``reports/experiments/paper.json`` transcribes
the table): the real video against the HMM, DNN and LSTM systems, the three systems against one another, and
LSTM_PH_DV against phonemes alone and against predicted dynamic visemes.
"""

from __future__ import annotations

import hashlib
import json
import math
import secrets
import time
from pathlib import Path

import numpy as np

from common.audio import RATE
from common.errors import VsynthError
from common.files import atomic_write_text

FORMAT = "vsynth-study"
DEFAULT_PAIRS = [("ORIG", "HMM_PH"), ("ORIG", "DNN_PH_DV"), ("ORIG", "LSTM_PH_DV"), ("HMM_PH", "DNN_PH_DV"),
                 ("HMM_PH", "LSTM_PH_DV"), ("DNN_PH_DV", "LSTM_PH_DV"), ("LSTM_PH_DV", "LSTM_PH"),
                 ("LSTM_PH_DV", "LSTM_PH_DV_PRED")]


def parse_pairs(text: str) -> list[tuple[str, str]]:
    """``"ORIG:LSTM_PH_DV,HMM_PH:LSTM_PH_DV"`` -> pairs."""
    pairs = []
    for item in text.split(","):
        parts = [p.strip() for p in item.split(":")]
        if len(parts) != 2 or not all(parts) or parts[0] == parts[1]:
            raise VsynthError(f"--pairs takes A:B,C:D,... with two different systems per pair; got {item!r}")
        pairs.append((parts[0], parts[1]))
    if len(set(pairs)) != len(pairs):
        raise VsynthError("--pairs lists a pair twice")
    return pairs


def _strings(v, what, where):
    if not isinstance(v, list) or not all(isinstance(x, str) and 0 < len(x) <= 200 for x in v):
        raise VsynthError(f"{where}: {what} must be a list of names")
    return v


class Study:
    """A loaded ``study.json`` (validated: a crafted or damaged file is one clear error)."""

    def __init__(self, root, config: dict):
        self.root = Path(root)
        where = self.root / "study.json"
        self.config = config
        pairs = config["pairs"]
        if not isinstance(pairs, list) or not all(isinstance(p, list) and len(_strings(p, "a pair", where)) == 2
                                                  for p in pairs):
            raise VsynthError(f"{where}: pairs must be a list of [system, system]")
        self.pairs = [tuple(p) for p in pairs]
        self.sentences = list(_strings(config["sentences"], "sentences", where))
        per_pair = config["per_pair"]
        if not isinstance(per_pair, int) or isinstance(per_pair, bool) or not 1 <= per_pair <= 10 ** 4:
            raise VsynthError(f"{where}: per_pair must be a whole number from 1 to 10000, got {str(per_pair)[:40]}")
        self.per_pair = per_pair
        stimuli = config["stimuli"]
        if not isinstance(stimuli, dict) or not all(isinstance(v, dict) for v in stimuli.values()):
            raise VsynthError(f"{where}: stimuli must map keys to {{system, sentence, file}}")
        self.stimuli = stimuli            # key -> {"system", "sentence", "file", "seconds"}
        self.key_of = {(v["system"], v["sentence"]): k for k, v in self.stimuli.items()}
        self.study_id = config.get("study_id")
        codes = config.get("codes")
        if codes is not None and not (isinstance(codes, dict) and isinstance(codes.get("salt"), str)
                                      and isinstance(codes.get("hashes"), list)):
            raise VsynthError(f"{where}: codes must be {{salt, hashes}}")
        self.codes = codes

    @classmethod
    def load(cls, root) -> "Study":
        root = Path(root)
        path = root / "study.json"
        try:
            cfg = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise VsynthError(f"{root}: not a study (no study.json); make one with 'vsynth listen prepare'") from None
        except (ValueError, RecursionError, UnicodeDecodeError) as exc:
            raise VsynthError(f"{path}: not valid JSON ({type(exc).__name__}: {str(exc)[:80]})") from None
        if not isinstance(cfg, dict) or cfg.get("format") != FORMAT:
            raise VsynthError(f"{path}: not a vsynth study file")
        try:
            study = cls(root, cfg)
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            if isinstance(exc, VsynthError):
                raise
            raise VsynthError(f"{path}: incomplete study definition ({type(exc).__name__}: {str(exc)[:80]})") from None
        study.check()
        return study

    @property
    def stimuli_dir(self) -> Path:
        return (self.root / "stimuli").resolve()

    def _resolved(self, item) -> Path | None:
        """The file of a stimulus entry, resolved; None unless it lies inside the study's stimuli folder."""
        f = item.get("file") if isinstance(item, dict) else None
        if not isinstance(f, str) or not f:
            return None
        path = (self.root / f).resolve()
        return path if path.parent == self.stimuli_dir and path.suffix == ".mp4" else None

    def check(self) -> None:
        where = self.root / "study.json"
        if not self.pairs:
            raise VsynthError(f"{where}: a study needs at least one pair")
        if self.per_pair > len(self.sentences):
            raise VsynthError(f"{where}: per_pair = {self.per_pair} but only {len(self.sentences)} sentences")
        for key, item in self.stimuli.items():
            if self._resolved(item) is None:
                raise VsynthError(f"{where}: stimulus {key}'s file {str(item.get('file'))[:80]!r} is not an .mp4 in "
                                  f"the study's stimuli folder")
            sec = item.get("seconds", 0.0)
            if not isinstance(sec, (int, float)) or isinstance(sec, bool) or not (math.isfinite(sec) and sec >= 0):
                raise VsynthError(f"{where}: stimulus {key}'s seconds must be a duration, got {str(sec)[:40]}")
        for a, b in self.pairs:
            for s in (a, b):
                for u in self.sentences:
                    key = self.key_of.get((s, u))
                    if key is None:
                        raise VsynthError(f"{where}: no stimulus of system {s} for sentence {u}")
                    f = self._resolved(self.stimuli[key])
                    if not f.is_file():
                        raise VsynthError(f"{where}: stimulus {f} is missing; prepare the study again")

    def file_of(self, key: str) -> Path | None:
        """The stimulus file of ``key``, or None (only the study's own stimuli, inside its stimuli folder,
        can be served)."""
        item = self.stimuli.get(key) if isinstance(key, str) else None
        return None if item is None else self._resolved(item)

    def seconds(self, key: str) -> float:
        """How long stimulus ``key`` plays (0 where the study does not say)."""
        return float(self.stimuli.get(key, {}).get("seconds", 0.0))

    def code_hash(self, code) -> str | None:
        """The stored hash of participant code ``code``, or None if it is not one of the study's codes."""
        if self.codes is None or not isinstance(code, str) or not 0 < len(code) <= 64:
            return None
        h = hash_code(self.codes["salt"], code)
        return h if h in set(self.codes["hashes"]) else None

    def assign(self, seed: int) -> list[dict]:
        """The trials of one participant (see the module docstring)."""
        rng = np.random.default_rng(seed)
        trials = []
        for p, (a, b) in enumerate(self.pairs):
            for k in rng.choice(len(self.sentences), size=self.per_pair, replace=False):
                u = self.sentences[int(k)]
                left, right = (a, b) if rng.random() < 0.5 else (b, a)
                trials.append({"pair": p, "a": a, "b": b, "sentence": u, "left": left, "right": right,
                               "left_key": self.key_of[(left, u)], "right_key": self.key_of[(right, u)]})
        order = rng.permutation(len(trials))
        return [trials[i] for i in order]


def write_study(root, pairs, sentences, per_pair: int, stimuli: dict, extra: dict | None = None,
                study_id: str | None = None, codes: list[str] | None = None) -> Study:
    """Write ``study.json`` for stimuli already under ``root`` and return the loaded study; ``codes``, the
    participant codes, are stored as salted hashes."""
    root = Path(root)
    cfg = {"format": FORMAT, "study_id": study_id or secrets.token_hex(8), "pairs": [list(p) for p in pairs],
           "sentences": list(sentences), "per_pair": int(per_pair), "stimuli": stimuli,
           "created": time.strftime("%Y-%m-%d %H:%M:%S"), **(extra or {})}
    if codes:
        salt = secrets.token_hex(8)
        cfg["codes"] = {"salt": salt, "hashes": sorted(hash_code(salt, c) for c in codes)}
    atomic_write_text(root / "study.json", json.dumps(cfg, indent=1) + "\n")
    return Study.load(root)


def stimulus_key(salt: str, system: str, sentence: str) -> str:
    return hashlib.sha256(f"{salt}/{system}/{sentence}".encode()).hexdigest()[:16]


def hash_code(salt: str, code: str) -> str:
    return hashlib.sha256(f"{salt}:{code.strip().upper()}".encode()).hexdigest()


CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"       # no 0/O or 1/I: codes are read and typed by people


def make_codes(n: int) -> list[str]:
    """``n`` distinct random participant codes (10 characters, about 50 bits each)."""
    if not isinstance(n, int) or not 1 <= n <= 100000:
        raise VsynthError(f"--codes must be a number of participants from 1 to 100000, got {n}")
    out: set[str] = set()
    while len(out) < n:
        out.add("".join(secrets.choice(CODE_ALPHABET) for _ in range(10)))
    return sorted(out)


def read_codes(path) -> list[str]:
    """Participant codes from a file, one per line (blank lines and ``#`` comments skipped)."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise VsynthError(f"{path}: cannot read the codes ({exc})") from None
    codes = [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    bad = next((k + 1 for k, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")
                and not 4 <= len(ln.strip()) <= 64), None)
    if bad is not None:
        raise VsynthError(f"{path}:{bad}: a code must be 4 to 64 characters")
    if not codes or len({c.upper() for c in codes}) != len(codes):
        raise VsynthError(f"{path}: needs at least one code and no code twice")
    return codes


def _old_stimuli(out: Path) -> dict:
    """The stimuli a study folder's previous study.json lists (ours to remove once unused), if it has one."""
    try:
        cfg = json.loads((out / "study.json").read_text(encoding="utf-8"))
        st = cfg["stimuli"] if cfg.get("format") == FORMAT else {}
    except (OSError, ValueError, RecursionError, UnicodeDecodeError, KeyError, AttributeError, TypeError):
        return {}
    return st if isinstance(st, dict) else {}


def is_study_folder(path) -> bool:
    try:
        cfg = json.loads((Path(path) / "study.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError, UnicodeDecodeError):
        return False
    return isinstance(cfg, dict) and cfg.get("format") == FORMAT


def claim(out) -> Path:
    """Refuse ``out`` before any rendering unless it can take a study: a new or empty folder, or a study folder
    of ours holding no responses (those belong to the study that collected them)."""
    from common.files import claim_output_dir

    out = claim_output_dir(out, is_study_folder, "a study")
    db = out / "responses.sqlite"
    if db.exists():
        from .store import Store

        people, votes = Store(db).counts()
        if people:
            raise VsynthError(f"{out}: holds the responses of its study ({people} participants, {votes} judgments "
                              f"in responses.sqlite); a new study would count them for other pairs: prepare it "
                              f"in another folder (or move responses.sqlite away first)")
    return out


def prepare(corpus, pairs, out, preset: str = "fast", n_sentences: int = 12, per_pair: int = 4, seed: int = 0,
            overrides: dict | None = None, scale: float | None = None, log=print, codes: list[str] | None = None,
            cache=None) -> Study:
    """Render every system of ``pairs`` on ``n_sentences`` test sentences of ``corpus`` (with the corpus's
    audio where it has some) into a study folder. Systems come from the report's model cache (trained there
    if missing). ``codes``: participant codes (the study then admits only their holders)."""
    from common.corpus.cache import corpus_tracks
    from reports.experiments.report import Report
    from reports.systems import SYSTEMS

    systems = list(dict.fromkeys(s for p in pairs for s in p))
    unknown = [s for s in systems if s != "ORIG" and s not in SYSTEMS]
    if unknown:
        raise VsynthError(f"unknown system(s) {', '.join(unknown)}; use ORIG or a registry system")
    test = corpus.split("test")
    if len(test) < per_pair:
        raise VsynthError(f"the test split has {len(test)} sentences; a study needs at least per_pair={per_pair}")
    rng = np.random.default_rng(seed)
    chosen = [test[i] for i in sorted(rng.choice(len(test), size=min(n_sentences, len(test)), replace=False))]
    out = claim(out)
    old = _old_stimuli(out)
    (out / "stimuli").mkdir(parents=True, exist_ok=True)
    report = Report(corpus, preset, overrides=overrides, log=log, progress=False, cache=cache)
    trained = {s: report.system(s) for s in systems if s != "ORIG"}
    aam = next(iter(trained.values())).aam if trained else report.system("DNN_PH").aam
    refs = corpus_tracks(corpus, aam, chosen, log, cache)
    salt = secrets.token_hex(8)
    stimuli = {}
    for u in chosen:
        utt = corpus.utterance(u)
        audio = _audio(corpus, u)
        for s in systems:
            if s == "ORIG":
                track = refs[u]
            else:
                track = trained[s].predict_corpus([utt], [refs[u]])[0]
            key = stimulus_key(salt, s, u)
            path = out / "stimuli" / f"{key}.mp4"
            aam.write_video(track, path, corpus.info.fps, scale=scale, audio=audio)
            stimuli[key] = {"system": s, "sentence": u, "file": f"stimuli/{key}.mp4",
                            "seconds": round(len(track) / corpus.info.fps, 3)}
        log(f"rendered {len(systems)} systems for {u}")
    study = write_study(out, pairs, chosen, per_pair, stimuli,
                        {"corpus": corpus.info.name, "corpus_path": str(corpus.root), "preset": preset,
                         "fps": corpus.info.fps, "seed": seed}, study_id=salt, codes=codes)
    for key, item in old.items():           # the previous study's stimuli (ours), now unused
        f = study._resolved(item) if key not in stimuli else None
        if f is not None:
            f.unlink(missing_ok=True)
    return study


def _audio(corpus, uid):
    try:
        samples = corpus.audio(uid)
    except (VsynthError, OSError):
        return None
    return None if samples is None or len(samples) == 0 else (samples, RATE)
