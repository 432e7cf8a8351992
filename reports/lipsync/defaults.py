"""Which model each lip-sync use runs, decided once per command.

vsynth ships two lip-sync models (:data:`MODELS_DIR`, built by :mod:`reports.lipsync.build` from GRID s1):
:data:`SOUND_DIR` (``AUDIO_DNN_LA2``, the sound alone) for a recording without a transcript and for live
lip-sync, and :data:`TEXT_DIR` (``AUDIO_PH_DNN``, the sound and the phones aligned to the transcript) for
one with. ``--model DIR`` replaces both. Where the shipped ones are not installed, the default of ``vsynth
say`` (:func:`reports.model_folder.default_model`, the built-in speaker's DNN_PH, shipped) stands in for both.

:func:`choose` names the folders (once, in the command); :func:`load` reads them (in each worker process of a
batch, which cannot share loaded models), the text model only when a recording with a transcript asks for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from common.errors import VsynthError
from reports.lipsync.system import LipSyncSystem
from reports.lipsync.system import load as load_system
from reports.model_folder import default_model

MODELS_DIR = Path(__file__).parent / "models"
SOUND_DIR = MODELS_DIR / "lipsync-grid-s1"
TEXT_DIR = MODELS_DIR / "lipsync-grid-s1-text"


def shipped_model(folder: Path = SOUND_DIR) -> Path | None:
    """A shipped lip-sync model's folder (by default the one on the sound alone; :data:`TEXT_DIR` the one with
    the transcript), or None where it is not installed."""
    return folder if (folder / "system.json").is_file() else None


@dataclass(frozen=True)
class Choice:
    """The model folders of a lip-sync command: ``sound`` for recordings without a transcript, ``text`` for
    those with one (the same folder when one model serves both)."""

    sound: Path
    text: Path

    def load(self) -> "LipSyncSystems":
        """The systems of these folders (:class:`LipSyncSystems`)."""
        return LipSyncSystems(self)


def choose(model=None) -> Choice:
    """The folders a lip-sync command uses (see the module docstring): ``model`` for both when given (refused
    now if it holds no trained system), else the shipped pair, else the default of ``vsynth say``."""
    if model is not None:
        if not (Path(model) / "system.json").is_file():
            raise VsynthError(f"{model}: no trained system there; train one (vsynth train DNN_PH --corpus CORPUS "
                              f"-o DIR)")
        return Choice(Path(model), Path(model))
    sound = shipped_model()
    if sound is None:
        fallback = default_model()
        return Choice(fallback, fallback)
    return Choice(sound, shipped_model(TEXT_DIR) or sound)


class LipSyncSystems:
    """The loaded systems of a :class:`Choice`: ``sound`` (loaded now) and ``text`` (loaded when first asked
    for, so a run without transcripts never reads it). Unpacks as ``sound, text``."""

    def __init__(self, choice: Choice):
        self.choice = choice
        self.sound = load_system(choice.sound)
        self._text = self.sound if choice.text == choice.sound else None

    @property
    def text(self) -> LipSyncSystem:
        if self._text is None:
            self._text = load_system(self.choice.text)
        return self._text

    def for_transcript(self, has_transcript: bool) -> LipSyncSystem:
        """The system for a recording with (True) or without a transcript."""
        return self.text if has_transcript else self.sound

    def __iter__(self):
        return iter((self.sound, self.text))


def live_model(model=None) -> Path:
    """The model folder of ``vsynth lipsync --live``: ``model``, else the shipped model on the sound alone
    (:data:`SOUND_DIR`, 80 ms of lookahead)."""
    if model is not None:
        return Path(model)
    live = shipped_model(SOUND_DIR)
    if live is None:
        raise VsynthError(f"{SOUND_DIR}: the shipped lip-sync model is not installed, so there is none to run "
                          f"live; give --model (a system on the sound, e.g. vsynth train AUDIO_DNN_LA2 --corpus "
                          f"CORPUS -o DIR)")
    return live
