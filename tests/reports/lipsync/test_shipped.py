"""The shipped lip-sync model (learnt from GRID s1): what it holds, what it must not hold, and the
shape-only AAM it is made with."""

import json

import numpy as np
import pytest

from common.errors import AAMError
from reports.lipsync.build import CREDIT, MAX_BYTES, SHIPPED, SYSTEM
from reports.lipsync.defaults import MODELS_DIR, TEXT_DIR, shipped_model
from reports.lipsync.defaults import SOUND_DIR as SHIPPED_DIR
from reports.lipsync.system import LipSyncSystem


def test_shape_only_aam_gives_the_same_shapes_and_no_face(small_aam, small_corpus, tmp_path):
    from common.aam import AAM

    part = small_aam.shape_only()
    part.save(tmp_path / "s.npz")
    back = AAM.load(tmp_path / "s.npz")
    v = np.random.default_rng(0).normal(size=(6, small_aam.n_components_))
    for m in (part, back):
        assert np.array_equal(m.inverse_transform([v])[0], small_aam.inverse_transform([v])[0])
        assert np.allclose(m.shapes_in_image(v), small_aam.shapes_in_image(v))
        assert m.plate_ is None and m.decoder_ is None
        assert all(mean.size == 0 and comp.size == 0 for mean, comp, _ in m.app_.values())
        with pytest.raises(AAMError, match="shape part only.*cannot render"):
            m.render(v)
    uid = small_corpus.split("test")[0]
    with pytest.raises(AAMError, match="cannot fit frames"):
        back.project(small_corpus.frames(uid), small_corpus.landmarks(uid))
    assert (tmp_path / "s.npz").stat().st_size < (small_aam.save(tmp_path / "full.npz") or
                                                  (tmp_path / "full.npz").stat().st_size) / 4


def test_the_shipped_model_is_small_credited_and_has_no_face():
    from common.aam import AAM
    from reports.lipsync.defaults import choose
    from reports.model_folder import TrainedSystem

    assert shipped_model() == SHIPPED_DIR, f"{SHIPPED_DIR}: the shipped model is missing (make lipsync-model)"
    assert choose().sound == SHIPPED_DIR
    size = sum(p.stat().st_size for p in MODELS_DIR.rglob("*") if p.is_file())
    assert size < MAX_BYTES                            # every shipped model together
    assert {p.name for p in MODELS_DIR.iterdir() if p.is_dir()} == set(SHIPPED)
    info = json.loads((SHIPPED_DIR / "system.json").read_text())
    assert info["system"] == SYSTEM and info["corpus"] == "grid_s1" and info["shipped"]["licence"] == "CC BY 4.0"
    readme = (SHIPPED_DIR / "README.md").read_text()
    assert "Cooke" in readme and "CC BY 4.0" in readme and CREDIT in readme
    aam = AAM.load(SHIPPED_DIR / "aam.npz")
    assert aam.shape_only_ and aam.plate_ is None and aam.decoder_ is None
    assert all(mean.size == 0 and comp.size == 0 for mean, comp, _ in aam.app_.values())
    system = TrainedSystem.load(SHIPPED_DIR)           # checksums hold
    assert system.needs_audio


def test_the_shipped_pair_one_on_the_sound_one_with_the_transcript():
    from common.aam import AAM
    from reports.lipsync.defaults import choose, live_model
    from reports.lipsync.live import LiveLipSync

    sound, text = choose().load()
    assert (sound.path, text.path) == (SHIPPED_DIR, TEXT_DIR) and live_model() == SHIPPED_DIR
    assert not sound.needs_phones and text.needs_audio and text.needs_phones
    info = json.loads((TEXT_DIR / "system.json").read_text())
    assert info["system"] == SHIPPED[TEXT_DIR.name] and info["shipped"]["licence"] == "CC BY 4.0"
    for folder in (SHIPPED_DIR, TEXT_DIR):
        readme = (folder / "README.md").read_text()
        assert CREDIT in readme and "when no `--model` is given" in readme
        assert AAM.load(folder / "aam.npz").plate_ is None
    assert "--live" in (SHIPPED_DIR / "README.md").read_text()
    assert LiveLipSync(sound).lookahead_s <= 0.1
    one = choose(SHIPPED_DIR).load()                    # a model given: that one for every recording
    assert one.sound.path == one.text.path == SHIPPED_DIR and one.for_transcript(True) is one.sound


def test_a_run_without_transcripts_never_reads_the_text_model(monkeypatch):
    from reports.lipsync.defaults import choose

    loaded = []
    real = LipSyncSystem.load.__func__
    monkeypatch.setattr(LipSyncSystem, "load", classmethod(lambda cls, path: loaded.append(path) or real(cls, path)))
    systems = choose().load()
    assert systems.for_transcript(False).path == SHIPPED_DIR and loaded == [SHIPPED_DIR]
    assert systems.for_transcript(True).path == TEXT_DIR and loaded == [SHIPPED_DIR, TEXT_DIR]
    systems.text
    assert loaded == [SHIPPED_DIR, TEXT_DIR]                  # read once


def test_the_shipped_models_widen_the_motion_by_their_validation_measurement():
    """Each shipped folder carries the motion scale measured on GRID's validation split (never the test
    split): each coefficient's deviation from the real face's mean times its spread over the prediction's."""
    from reports.lipsync.calibration import MOTION_SCALE_RANGE
    from reports.model_folder import TrainedSystem

    for folder in (SHIPPED_DIR, TEXT_DIR):
        system = LipSyncSystem.load(folder)
        ms = system.info["motion_scale"]
        assert ms["split"] == "val" and ms["utterances"] == 79 and len(ms["ratio"]) == system.aam.n_components_
        lo, hi = MOTION_SCALE_RANGE
        assert all(lo <= r <= hi for r in ms["ratio"]) and max(ms["ratio"]) > 1.1
        mean, ratio = np.array(ms["mean"]), np.array(ms["ratio"])
        y = np.random.default_rng(0).normal(size=(5, len(mean))).astype(np.float32)
        assert np.allclose(system.for_animation(y), mean + (y - mean) * ratio, atol=1e-4)
        assert np.allclose(system.for_animation(mean[None]), mean[None], atol=1e-4)    # the mean stays put
    bare = LipSyncSystem(TrainedSystem({"system": "X", "fps": 25.0}, None, _NoAAM()))
    assert bare.for_animation(y) is y                                            # no scale: the track itself


def test_the_shipped_models_name_their_shapes_with_a_classifier_fitted_on_the_training_split():
    """Each shipped folder carries the lip-shape classifier (common.lipsync.classifier) fitted on GRID's 633 training
    clips as lip-sync predicts them (never the test split), and its cues come from it."""
    from common.lipsync.classifier import GEOMETRY
    from common.lipsync.classifier import LipShapeModel as LipShapes
    for folder in (SHIPPED_DIR, TEXT_DIR):
        system = LipSyncSystem.load(folder)
        state = system.info["lip_shapes"]
        assert state["split"] == "train" and state["utterances"] == 633 and not state["refused"]
        clf = LipShapes.from_dict(state)
        assert set(clf.classes_) <= set("ABCDEFG") and {"A", "B", "C", "D"} <= set(clf.classes_)
        assert clf.n_features_in_ == system.aam.n_components_ + len(GEOMETRY) and 0.7 < clf.train_agreement_ < 0.9
        mean = np.array(system.info["motion_scale"]["mean"], np.float32)
        track = np.repeat(mean[None], 4, axis=0)
        g = system.geometry(system.points(track))
        assert len(system.lip_shapes(track, g)) == 4 and set(system.lip_shapes(track, g)) <= set("AB")


def test_a_malformed_lip_shape_state_names_the_folder(tmp_path):
    from common.errors import ModelFileError
    from reports.model_folder import TrainedSystem

    system = LipSyncSystem(TrainedSystem({"system": "X", "fps": 25.0, "lip_shapes": {"classes": ["A"]}}, None,
                                         _NoAAM(), tmp_path))
    g = {"opening": [0.0], "width": [1.0], "lower_thick": [1.0]}
    with pytest.raises(ModelFileError, match=f"{tmp_path}/system.json: its lip_shapes: .*malformed.*rebuild"):
        system.lip_shapes(np.zeros((1, 2)), g)


class _NoAAM:
    """An AAM with no points: what a LipSyncSystem needs of one to be made."""

    modelled_ = ()
    landmark_groups_ = {}


def test_the_shipped_models_trained_on_the_recipe_and_no_held_out_voice():
    """Both shipped folders record the recipe they were trained on (reports.lipsync.recipe.SHIPPED_RECIPE: GRID
    s1, its perturbed copies and the training voices, with the sound's running normalisation), and none of the
    voices bench/unseen_voices.py measures them on."""
    from reports.lipsync.recipe import HELD_OUT, SHIPPED_RECIPE, Recipe

    for folder in (SHIPPED_DIR, TEXT_DIR):
        info = json.loads((folder / "system.json").read_text())
        recipe = Recipe.from_info(info["recipe"])
        assert recipe == SHIPPED_RECIPE and not set(recipe.voices) & set(HELD_OUT)
        assert info["params"] == {"features__normalise": "running"}
        assert all(v in (folder / "README.md").read_text() for v in recipe.voices)
    closures = json.loads((SHIPPED_DIR / "system.json").read_text())["closures"]
    assert len(closures["prior"]) == closures["n_mels"]          # the detector hears as the model does
