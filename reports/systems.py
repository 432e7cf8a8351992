"""The system registry: every system name of the paper -> its feature settings and estimator.

Each entry is ``{"features": LinguisticFeatures parameters or None, "model": (estimator class, parameters)}``
(``features`` None: the estimator reads utterances itself, as :class:`hsmm.HSMMRegressor` does), or for the
two-stage _PRED systems ``{"stages": (phoneme system, phoneme+DV system)}``: the paper's Figure 6, where the
phoneme-only system synthesises an AAM track, the track is segmented and labelled with dynamic visemes, and
the phoneme+DV system runs on those labels. Systems on dynamic visemes read a ``dvs`` tier; at evaluation it
is labelled from the reference track of the real video (the paper's "DV" systems), except in _PRED systems.

Groups (``TABLES``), after the paper:

- Table 7 (systems of Table 6): ``HMM_PH HMM_DV DNN_PH DNN_DV DNN_PH_DV DNN_PH_DV_PRED LSTM_PH LSTM_DV
  LSTM_PH_DV LSTM_PH_DV_PRED``; the DNNs use a wide M = 11 window and L = 3 output frames, the LSTMs the
  encoder-decoder with K = 17, L = 3 on narrow (one-frame) features.
- Table 3 (feature systems of Table 2): ``FEAT_A`` .. ``FEAT_G``, the DNN_PH setting with the cumulative
  feature groups A-G of :data:`common.features.SYSTEMS` (G, all groups, is DNN_PH itself).
- Table 4 (windowing): ``WIN_WIDE_L1 WIN_WIDE_L3 WIN_CONCAT_L1 WIN_CONCAT_L3``: an M = 11 input window either
  as one wide context block or as 11 concatenated narrow vectors (the paper's Eq. 6), predicting L = 1 or
  L = 3 output frames (overlaps averaged). WIN_WIDE_L3 is DNN_PH.
- Table 5 (units): ``UNIT_PH UNIT_SV UNIT_DV UNIT_PH_SV UNIT_PH_DV``: the DNN_PH setting on phonemes, static
  visemes, dynamic visemes and their combinations (UNIT_PH = DNN_PH, UNIT_DV = DNN_DV, UNIT_PH_DV =
  DNN_PH_DV).

Systems whose settings are the same are trained once (the report caches models by configuration).
"""

from __future__ import annotations

from common.errors import VsynthError
from common.features import GROUPS
from common.features import SYSTEMS as FEATURE_SYSTEMS


def _dnn(units="ph", context=11, framing="wide", groups=None, L=3):
    feats = {"units": units, "context": context, "framing": framing}
    if groups is not None and tuple(groups) != tuple(GROUPS):      # all groups is the default
        feats["groups"] = list(groups)
    return {"features": feats, "model": ("DNNRegressor", {"n_output_frames": L})}


def _lstm(units="ph", architecture="encoder_decoder"):
    return {"features": {"units": units, "context": 1, "framing": "wide"},
            "model": ("LSTMRegressor", {"architecture": architecture, "window": 17, "n_output_frames": 3})}


SYSTEMS: dict[str, dict] = {
    "HMM_PH": {"features": None, "model": ("HSMMRegressor", {"units": "ph"})},
    "HMM_DV": {"features": None, "model": ("HSMMRegressor", {"units": "dv"})},
    "DNN_PH": _dnn("ph"),
    "DNN_DV": _dnn("dv"),
    "DNN_PH_DV": _dnn("ph+dv"),
    "DNN_PH_DV_PRED": {"stages": ("DNN_PH", "DNN_PH_DV")},
    "LSTM_PH": _lstm("ph"),
    "LSTM_DV": _lstm("dv"),
    "LSTM_PH_DV": _lstm("ph+dv"),
    "LSTM_PH_DV_PRED": {"stages": ("LSTM_PH", "LSTM_PH_DV")},
    "LSTM_PH_M2O": _lstm("ph", "many_to_one"),
    **{f"FEAT_{k}": _dnn("ph", groups=g) for k, g in FEATURE_SYSTEMS.items()},
    "WIN_WIDE_L1": _dnn(L=1),
    "WIN_WIDE_L3": _dnn(L=3),
    "WIN_CONCAT_L1": _dnn(framing="concatenated", L=1),
    "WIN_CONCAT_L3": _dnn(framing="concatenated", L=3),
    "UNIT_PH": _dnn("ph"),
    "UNIT_SV": _dnn("sv"),
    "UNIT_DV": _dnn("dv"),
    "UNIT_PH_SV": _dnn("ph+sv"),
    "UNIT_PH_DV": _dnn("ph+dv"),
}

TABLES = {
    "table7": ["HMM_PH", "HMM_DV", "DNN_PH", "DNN_DV", "DNN_PH_DV", "DNN_PH_DV_PRED", "LSTM_PH", "LSTM_DV",
               "LSTM_PH_DV", "LSTM_PH_DV_PRED"],
    "table3": [f"FEAT_{k}" for k in FEATURE_SYSTEMS],
    "table4": ["WIN_WIDE_L1", "WIN_WIDE_L3", "WIN_CONCAT_L1", "WIN_CONCAT_L3"],
    "table5": ["UNIT_PH", "UNIT_SV", "UNIT_DV", "UNIT_PH_SV", "UNIT_PH_DV"],
}


def spec(name: str) -> dict:
    if name not in SYSTEMS:
        raise VsynthError(f"unknown system {name!r}; available: {', '.join(SYSTEMS)}")
    return SYSTEMS[name]


def is_pred(name: str) -> bool:
    return "stages" in spec(name)


def uses_dvs(s: dict) -> bool:
    """Whether a (single-stage) system's units include dynamic visemes (its utterances need a ``dvs`` tier)."""
    feats = s.get("features") or {}
    return "dv" in feats.get("units", "") or s["model"][1].get("units") == "dv"


def estimator(name: str, preset: str = "fast", **overrides):
    """A configured, unfitted estimator for a single-stage system: a Pipeline of LinguisticFeatures and the
    mapper, or the HSMMRegressor alone; ``overrides`` go to the mapper."""
    from sklearn.pipeline import Pipeline

    from common.features import LinguisticFeatures

    s = spec(name)
    if "stages" in s:
        raise VsynthError(f"{name} is two systems in a row ({' then '.join(s['stages'])}); train each")
    cls, params = s["model"]
    model = make_model(cls, params, preset, overrides)
    if s["features"] is None:
        return model
    return Pipeline([("features", LinguisticFeatures(**s["features"])), ("model", model)])


HSMM_PRESETS = {"fast": {"n_mono_iter": 3, "n_tied_iter": 2}, "paper": {"n_mono_iter": 5, "n_tied_iter": 4}}


def make_model(cls: str, params: dict, preset: str, overrides: dict):
    if preset not in ("fast", "paper"):
        raise VsynthError(f"unknown preset {preset!r}; available: fast, paper")
    if cls == "HSMMRegressor":
        from hsmm import HSMMRegressor

        return HSMMRegressor(**{**params, **HSMM_PRESETS[preset], **overrides})
    from dnn import DNNRegressor, LSTMRegressor

    return {"DNNRegressor": DNNRegressor, "LSTMRegressor": LSTMRegressor}[cls](**{**params, "preset": preset,
                                                                                  **overrides})
