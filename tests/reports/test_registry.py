"""The registry defines the paper's systems: each pinned here against a small transcription of the paper's
Tables 2, 4, 5, 6 and 8 (written from the paper, not from the registry), so an edit cannot drift."""

import json

import pytest
from conftest import ROOT

from common.features.linguistic import GROUPS
from common.visemes.labelling import DVLabeller, PredictedDVs
from reports.listen.study import DEFAULT_PAIRS
from reports.systems import SYSTEMS, TABLES, estimator

# Table 2: phoneme context M and the frame-level features marked with a cross
TABLE2 = {"A": (1, {"position", "frames"}), "B": (11, set()), "C": (1, {"acoustic"}),
          "D": (11, {"acoustic", "span"}), "E": (11, {"position", "frames", "span"}),
          "F": (11, {"position", "frames", "acoustic"}), "G": (11, {"position", "frames", "acoustic", "span"})}
OUR_GROUP = {"position": "position", "frames": "duration", "acoustic": "acoustic", "span": "span"}
# "All of these frame-level combinations are augmented with segment, syllable, word, phrase and utterance"
AUGMENTED = {"segment", "syllable", "word", "phrase", "utterance"}
# Table 4: all on phonemes + DVs, 11 input vectors, 3 output vectors
TABLE4 = [("DNN", "wide"), ("DNN", "concatenated"), ("LSTM", "many_to_one"), ("LSTM", "encoder_decoder")]
# Table 5: DNN (wide window M = 11) and many-to-many LSTM (K = 17), L = 3
TABLE5 = [(m, u) for m in ("DNN", "LSTM") for u in ("ph", "sv", "dv", "ph+dv")]
# Table 6: system -> model, speech unit, source of the DV labels (LSTM_PH_DV_PRED: the paper prints DNN)
TABLE6 = {"HMM_PH": ("HMM", "ph", None), "HMM_DV": ("HMM", "dv", "reference"),
          "DNN_PH": ("DNN", "ph", None), "DNN_DV": ("DNN", "dv", "reference"),
          "DNN_PH_DV": ("DNN", "ph+dv", "reference"), "DNN_PH_DV_PRED": ("DNN", "ph+dv", "predicted"),
          "LSTM_PH": ("LSTM", "ph", None), "LSTM_DV": ("LSTM", "dv", "reference"),
          "LSTM_PH_DV": ("LSTM", "ph+dv", "reference"), "LSTM_PH_DV_PRED": ("LSTM", "ph+dv", "predicted")}
TABLE8 = [("ORIG", "HMM_PH"), ("ORIG", "DNN_PH_DV"), ("ORIG", "LSTM_PH_DV"), ("HMM_PH", "DNN_PH_DV"),
          ("HMM_PH", "LSTM_PH_DV"), ("DNN_PH_DV", "LSTM_PH_DV"), ("LSTM_PH_DV", "LSTM_PH"),
          ("LSTM_PH_DV", "LSTM_PH_DV_PRED")]


def describe(est):
    """(model family, units, DV source, featurizer params, model params) of a registry estimator."""
    if isinstance(est, PredictedDVs):
        fam, units, _, f, m = describe(est.second)
        first = describe(est.first)
        assert first[0] == fam and first[1] == "ph" and first[2] is None, "the first stage is phonemes only"
        return fam, units, "predicted", f, m
    steps = dict(est.steps)
    dv = "reference" if isinstance(est.steps[0][1], DVLabeller) else None
    model = steps["model"]
    fam = {"HSMMRegressor": "HMM", "DNNRegressor": "DNN", "LSTMRegressor": "LSTM"}[type(model).__name__]
    return fam, steps["features"].units, dv, steps["features"].get_params(), model.get_params()


def test_table2_feature_systems():
    assert TABLES["table3"] == [f"FEAT_{k}" for k in "ABCDEFG"]
    for k, (M, marked) in TABLE2.items():
        fam, units, dv, f, m = describe(estimator(f"FEAT_{k}"))
        groups = set(f["groups"] or GROUPS)
        assert (fam, units, dv, f["context"], f["framing"], m["n_output_frames"]) == ("DNN", "ph", None, M, "wide", 3)
        assert groups == {"context"} | {OUR_GROUP[x] for x in marked} | AUGMENTED, k


def test_table4_windowing():
    assert len(TABLES["table4"]) == len(TABLE4)
    for name, (model, framing) in zip(TABLES["table4"], TABLE4):
        fam, units, dv, f, m = describe(estimator(name))
        assert (fam, units, dv, m["n_output_frames"]) == (model, "ph+dv", "reference", 3), name
        if model == "DNN":
            assert (f["framing"], f["context"]) == (framing, 11)
        else:
            assert (m["architecture"], m["window"], f["context"]) == (framing, 11, 1)


def test_table5_units():
    rows = [n for n in TABLES["table5"] if n != "UNIT_DNN_PH_SV"]
    assert len(rows) == len(TABLE5)
    for name, (model, unit) in zip(rows, TABLE5):
        fam, units, dv, f, m = describe(estimator(name))
        assert (fam, units, dv, m["n_output_frames"]) == (model, unit, "reference" if "dv" in unit else None, 3)
        if model == "DNN":
            assert (f["context"], f["framing"]) == (11, "wide")
        else:
            assert (m["window"], f["context"]) == (17, 1)


def test_table6_systems():
    assert TABLES["table7"] == list(TABLE6)
    for name, want in TABLE6.items():
        fam, units, dv, f, m = describe(estimator(name))
        assert (fam, units, dv) == want, name
        if fam == "DNN":
            assert (f["context"], f["framing"], m["n_output_frames"]) == (11, "wide", 3)
        if fam == "LSTM":
            assert (m["architecture"], m["window"], m["n_output_frames"], f["context"]) == ("encoder_decoder", 17, 3, 1)


def test_table8_pairs_and_the_paper_file():
    assert DEFAULT_PAIRS == TABLE8
    paper = json.loads((ROOT / "reports" / "experiments" / "paper.json").read_text())
    assert [(r["a"], r["b"]) for r in paper["table8"]["rows"]] == TABLE8
    # every row of the paper's objective tables names a system of the registry in the same table
    for t in ("table3", "table4", "table5", "table7"):
        assert set(paper[t]["rows"]) <= set(TABLES[t]), t
        assert set(TABLES[t]) - set(paper[t]["rows"]) <= {"UNIT_DNN_PH_SV"}, t


@pytest.mark.parametrize("name", ["SWEEP_K_DNN_5", "SWEEP_K_LSTM_23", "SWEEP_L_DNN_9", "SWEEP_L_LSTM_1"])
def test_sweep_systems(name):
    fam, units, dv, f, m = describe(estimator(name))
    _, axis, model, x = name.split("_")
    assert (fam, units, dv) == (model, "ph+dv", "reference")
    if axis == "K":
        assert m["n_output_frames"] == 3 and (f["context"] if fam == "DNN" else m["window"]) == int(x)
    else:
        assert m["n_output_frames"] == int(x) and (f["context"] if fam == "DNN" else m["window"]) == \
            (11 if fam == "DNN" else 17)
    assert name in SYSTEMS
