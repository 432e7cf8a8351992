"""The system registry: every system name of the paper -> one unfitted scikit-learn estimator.

``estimator(name, preset)`` gives it: ``fit(utterances, tracks)`` / ``predict(utterances)``, ``clone``-able,
searchable with ``GridSearchCV`` and ``GroupKFold`` by utterance, saved and loaded by
:mod:`common.persist`. Every system is a Pipeline of a featurizer and a model, with a dynamic-viseme
labelling step first when its units include DVs:

- deep mappers: ``[("dvs", DVLabeller()),] ("features", LinguisticFeatures(...)), ("model", DNNRegressor |
  LSTMRegressor)``;
- the HMM baseline: ``[("dvs", DVLabeller()),] ("features", ContextLabels(units)), ("model",
  HSMMRegressor())``;
- the _PRED systems (the paper's Figure 6): ``PredictedDVs(first=<the phoneme system>, second=<the
  phoneme+DV system>)``.

The ``DVLabeller`` learns the DV inventory from the training tracks and labels each utterance from its
``reference`` track: for a corpus utterance, its real video's (the paper's reference DV systems; see
:mod:`common.visemes.labelling`). Entries of :data:`SYSTEMS` are ``{"features": LinguisticFeatures or ContextLabels
parameters, "model": (class name, parameters)}`` or ``{"stages": (first, second)}``.

Groups (``TABLES``), the paper's experiments (its Sections 6 and 7) as we read them:

- Table 7 (the systems of Table 6): ``HMM_PH HMM_DV DNN_PH DNN_DV DNN_PH_DV DNN_PH_DV_PRED LSTM_PH LSTM_DV
  LSTM_PH_DV LSTM_PH_DV_PRED``; the DNNs use a wide M = 11 window and L = 3 output frames, the LSTMs the
  many-to-many encoder-decoder with K = 17, L = 3 on narrow (M = 1) features (Section 7). Table 6 gives
  "DNN" as the model of LSTM_PH_DV_PRED; its name, Section 7.2 and Table 8 make it the LSTM: we read LSTM.
- Table 3 (the feature systems of Table 2): ``FEAT_A`` .. ``FEAT_G``: the phoneme DNN (wide window, L = 3)
  with Table 2's frame-level features and phoneme context M, each "augmented with segment, syllable, word,
  phrase and utterance features": A = M 1 + position + frames in phoneme; B = M 11 alone; C = M 1 +
  acoustic class; D = M 11 + acoustic class + forward span; E = M 11 + position + frames + span; F = M 11 +
  position + frames + acoustic class; G = all (DNN_PH itself).
- Table 4 (windowing, Section 6.2.1): on phoneme + dynamic viseme features, 11 input vectors, L = 3:
  ``WIN_DNN_WIDE`` (M = 11, DNN_PH_DV itself), ``WIN_DNN_CONCAT`` (K = 11 concatenated narrow vectors, Eq. 6),
  ``WIN_LSTM_M2O`` (many-to-one, K = 11), ``WIN_LSTM_M2M`` (encoder-decoder, K = 11). The paper prints the
  same numbers for its K = 11 many-to-many row as for Table 7's LSTM_PH_DV (K = 17); we train K = 11 here.
- Table 5 (speech units, Section 6.3): the DNN (M = 11) and the LSTM (K = 17), L = 3, on phonemes, static
  visemes, dynamic visemes and phonemes + DVs: ``UNIT_{DNN,LSTM}_{PH,SV,DV,PH_DV}``; ``UNIT_DNN_PH_SV``
  (phonemes + static visemes) is ours, not the paper's.
- Figures 4 and 5 (Section 6.2.2): the DNN (wide window) and the encoder-decoder LSTM on phonemes + DVs,
  ``SWEEP_K_{DNN,LSTM}_{K}`` for K = 1, 3, ..., 23 at L = 3 (the DNN's K is its window M), and
  ``SWEEP_L_{DNN,LSTM}_{L}`` for L = 1, 3, 5, 7, 9 at the chosen K (11 for the DNN, 17 for the LSTM).

Systems whose settings are the same are trained once (the report caches models by configuration).
"""

from __future__ import annotations

from common.errors import VsynthError
from common.features.columns import GROUPS

TABLE2 = {  # system: (phoneme context M, position in phoneme, frames in phoneme, acoustic class, forward span)
    "A": (1, True, True, False, False),
    "B": (11, False, False, False, False),
    "C": (1, False, False, True, False),
    "D": (11, False, False, True, True),
    "E": (11, True, True, False, True),
    "F": (11, True, True, True, False),
    "G": (11, True, True, True, True),
}
ALWAYS = ("segment", "syllable", "word", "phrase", "utterance")
"""The groups every system of Table 2 is "augmented with"."""


def table2_features(system: str) -> dict:
    """LinguisticFeatures parameters of Table 2's system ``system`` (see :data:`TABLE2`)."""
    M, position, frames, acoustic, span = TABLE2[system]
    chosen = {"position": position, "duration": frames, "acoustic": acoustic, "span": span}
    groups = ["context"] + [g for g in GROUPS if chosen.get(g)] + list(ALWAYS)
    return {"units": "ph", "context": M, "framing": "wide",
            **({} if set(groups) == set(GROUPS) else {"groups": [g for g in GROUPS if g in groups]})}


def _dnn(units="ph", context=11, framing="wide", L=3, features=None):
    feats = features or {"units": units, "context": context, "framing": framing}
    return {"features": feats, "model": ("DNNRegressor", {"n_output_frames": L})}


def _lstm(units="ph", architecture="encoder_decoder", K=17, L=3):
    return {"features": {"units": units, "context": 1, "framing": "wide"},
            "model": ("LSTMRegressor", {"architecture": architecture, "window": K, "n_output_frames": L})}


def _hmm(units="ph"):
    return {"features": {"units": units}, "model": ("HSMMRegressor", {})}


SWEEP_K = tuple(range(1, 24, 2))
SWEEP_L = (1, 3, 5, 7, 9)

SYSTEMS: dict[str, dict] = {
    "HMM_PH": _hmm("ph"),
    "HMM_DV": _hmm("dv"),
    "DNN_PH": _dnn("ph"),
    "DNN_DV": _dnn("dv"),
    "DNN_PH_DV": _dnn("ph+dv"),
    "DNN_PH_DV_PRED": {"stages": ("DNN_PH", "DNN_PH_DV")},
    "LSTM_PH": _lstm("ph"),
    "LSTM_DV": _lstm("dv"),
    "LSTM_PH_DV": _lstm("ph+dv"),
    "LSTM_PH_DV_PRED": {"stages": ("LSTM_PH", "LSTM_PH_DV")},
    **{f"FEAT_{k}": _dnn(features=table2_features(k)) for k in TABLE2},
    "WIN_DNN_WIDE": _dnn("ph+dv", 11, "wide"),
    "WIN_DNN_CONCAT": _dnn("ph+dv", 11, "concatenated"),
    "WIN_LSTM_M2O": _lstm("ph+dv", "many_to_one", K=11),
    "WIN_LSTM_M2M": _lstm("ph+dv", "encoder_decoder", K=11),
    **{f"UNIT_DNN_{u.upper().replace('+', '_')}": _dnn(u) for u in ("ph", "sv", "dv", "ph+dv", "ph+sv")},
    **{f"UNIT_LSTM_{u.upper().replace('+', '_')}": _lstm(u) for u in ("ph", "sv", "dv", "ph+dv")},
    **{f"SWEEP_K_DNN_{k}": _dnn("ph+dv", k) for k in SWEEP_K},
    **{f"SWEEP_K_LSTM_{k}": _lstm("ph+dv", K=k) for k in SWEEP_K},
    **{f"SWEEP_L_DNN_{L}": _dnn("ph+dv", 11, L=L) for L in SWEEP_L},
    **{f"SWEEP_L_LSTM_{L}": _lstm("ph+dv", K=17, L=L) for L in SWEEP_L},
    # ours: sound to motion, no phones (log-mel frames, 7 video frames either side; with the mapper's 3 output
    # frames a lookahead of 8 frames, 0.32 s at 25 fps)
    "AUDIO_DNN": {"features": {"audio": {"n_mels": 40, "left": 7, "right": 7}},
                  "model": ("DNNRegressor", {"n_output_frames": 3})},
    # the same with a bounded lookahead, for live use (reports.lipsync.live): LA a waits a video frames (a-1 of right
    # context and the mapper's 3 output frames; LA0 none: no right context, one output frame)
    "AUDIO_DNN_LA0": {"features": {"audio": {"n_mels": 40, "left": 7, "right": 0}},
                      "model": ("DNNRegressor", {"n_output_frames": 1})},
    **{f"AUDIO_DNN_LA{a}": {"features": {"audio": {"n_mels": 40, "left": 7, "right": a - 1}},
                            "model": ("DNNRegressor", {"n_output_frames": 3})} for a in (1, 2, 3, 4)},
    # the sound and the phones aligned to a transcript together (DNN_PH's features beside AUDIO_DNN's)
    "AUDIO_PH_DNN": {"features": {"audio": {"n_mels": 40, "left": 7, "right": 7},
                                  "phones": {"units": "ph", "context": 11}},
                     "model": ("DNNRegressor", {"n_output_frames": 3})},
}

TABLES = {
    "table7": ["HMM_PH", "HMM_DV", "DNN_PH", "DNN_DV", "DNN_PH_DV", "DNN_PH_DV_PRED", "LSTM_PH", "LSTM_DV",
               "LSTM_PH_DV", "LSTM_PH_DV_PRED"],
    "table3": [f"FEAT_{k}" for k in TABLE2],
    "table4": ["WIN_DNN_WIDE", "WIN_DNN_CONCAT", "WIN_LSTM_M2O", "WIN_LSTM_M2M"],
    "table5": ["UNIT_DNN_PH", "UNIT_DNN_SV", "UNIT_DNN_DV", "UNIT_DNN_PH_DV", "UNIT_LSTM_PH", "UNIT_LSTM_SV",
               "UNIT_LSTM_DV", "UNIT_LSTM_PH_DV", "UNIT_DNN_PH_SV"],
}
SWEEPS = {
    "fig4": {model: [f"SWEEP_K_{model}_{k}" for k in SWEEP_K] for model in ("DNN", "LSTM")},
    "fig5": {model: [f"SWEEP_L_{model}_{L}" for L in SWEEP_L] for model in ("DNN", "LSTM")},
}
"""Figures 4 (x = K) and 5 (x = L): per model, the systems in the order of the x axis."""
SWEEP_X = {"fig4": SWEEP_K, "fig5": SWEEP_L}
EXTRA = {"UNIT_DNN_PH_SV", "AUDIO_DNN", "AUDIO_PH_DNN", *(f"AUDIO_DNN_LA{a}" for a in range(5))}
"""Rows that are ours, not the paper's."""

PRESETS = ("fast", "paper")
HSMM_PRESETS = {"fast": {"n_mono_iter": 3, "n_tied_iter": 2}, "paper": {"n_mono_iter": 5, "n_tied_iter": 4}}


def spec(name: str) -> dict:
    if name not in SYSTEMS:
        raise VsynthError(f"unknown system {name!r}; available: {', '.join(SYSTEMS)}")
    return SYSTEMS[name]


def is_pred(name: str) -> bool:
    return "stages" in spec(name)


def uses_dvs(s: dict) -> bool:
    """Whether a (single-stage) system's units include dynamic visemes (a DVLabeller step comes first)."""
    return "dv" in (s.get("features") or {}).get("units", "")


def uses_audio(s: dict) -> bool:
    """Whether a (single-stage) system maps the utterance's recording, not its phones
    (:class:`common.features.audio.AudioFeatures`)."""
    return "audio" in (s.get("features") or {})


def estimator(name: str, preset: str = "fast", checkpoint_dir: str | None = None, device: str | None = None,
              memory=None, **overrides):
    """The unfitted estimator of system ``name`` at ``preset`` (see the module docstring). ``overrides``
    replace parameters of the model step; ``checkpoint_dir`` is where the deep mappers checkpoint and
    ``device`` where they train (``auto``, ``cpu``, ``cuda[:N]``, ``mps``; the HSMM runs on the CPU);
    ``memory`` (a ``joblib.Memory``) caches the fitted steps before the model, as ``Pipeline(memory=...)``
    does, so systems that share their DV labelling and features compute them once."""
    from sklearn.pipeline import Pipeline

    from common.visemes.labelling import DVLabeller, PredictedDVs

    s = spec(name)
    if preset not in PRESETS:
        raise VsynthError(f"unknown preset {preset!r}; available: {', '.join(PRESETS)}")
    if "stages" in s:
        first, second = (estimator(n, preset, checkpoint_dir, device, memory, **overrides) for n in s["stages"])
        return PredictedDVs(first=first, second=second)
    cls, params = s["model"]
    steps = [("dvs", DVLabeller())] if uses_dvs(s) else []
    if cls == "HSMMRegressor":
        from hsmm import ContextLabels, HSMMRegressor

        model = HSMMRegressor(**{**params, **HSMM_PRESETS[preset], **overrides})
        steps += [("features", ContextLabels(**s["features"])), ("model", model)]
    else:
        from common.features.linguistic import LinguisticFeatures
        from dnn import DNNRegressor, LSTMRegressor

        mapper = {"DNNRegressor": DNNRegressor, "LSTMRegressor": LSTMRegressor}[cls]
        model = mapper(**{**params, "preset": preset, "checkpoint_dir": checkpoint_dir,
                          **({"device": device} if device is not None else {}), **overrides})
        if uses_audio(s):
            from common.features.audio import AudioFeatures

            phones = s["features"].get("phones")
            features = AudioFeatures(**s["features"]["audio"],
                                     phones=None if phones is None else LinguisticFeatures(**phones))
        else:
            features = LinguisticFeatures(**s["features"])
        steps += [("features", features), ("model", model)]
    return Pipeline(steps, memory=memory)


def describe(name: str) -> str:
    """One line: what system ``name`` is."""
    s = spec(name)
    if "stages" in s:
        return " then ".join(s["stages"]) + " (DVs from the first's synthesised track)"
    feats = ", ".join(f"{k}={v}" for k, v in s["features"].items())
    dv = "DV labels from the reference track; " if uses_dvs(s) else ""
    params = ", ".join(f"{k}={v}" for k, v in s["model"][1].items())
    return f"{dv}features ({feats}); {s['model'][0]}({params})"
