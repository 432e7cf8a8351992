import numpy as np
import pytest

from common.aam import AAM, AAMError
from common.aam import procrustes as pr
from common.aam.evaluate import evaluate, side_by_side
from common.aam.fitting import AAMFitter
from common.aam.warp import Template
from common.errors import ModelFileError, VsynthError


def rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def test_similarity_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(30, 2))
    dst = 2.5 * src @ rot(0.3).T + [4.0, -1.0]
    s, R, t = pr.similarity(src, dst)
    assert np.isclose(s, 2.5) and np.allclose(R, rot(0.3)) and np.allclose(t, [4, -1])
    s2, R2, t2 = pr.invert(s, R, t)
    assert np.allclose(pr.apply(s2, R2, t2, dst), src)
    sb, Rb, tb = pr.similarity_batch(src[None].repeat(3, 0), dst)
    assert np.allclose(pr.apply_batch(sb, Rb, tb, src[None].repeat(3, 0)), dst)


def test_similarity_never_reflects():
    src = np.random.default_rng(1).normal(size=(10, 2))
    _, R, _ = pr.similarity(src, src * [-1, 1])
    assert np.isclose(np.linalg.det(R), 1.0)


def test_generalised_procrustes_removes_pose():
    rng = np.random.default_rng(2)
    base = rng.normal(size=(20, 2))
    shapes = np.stack([rng.uniform(0.5, 2) * base @ rot(rng.uniform(-1, 1)).T + rng.normal(size=2) * 5
                       for _ in range(12)])
    mean, (s, R, t) = pr.generalised_procrustes(shapes)
    aligned = pr.apply_batch(s, R, t, shapes)
    assert np.allclose(aligned, mean, atol=1e-6) and np.isclose(np.linalg.norm(mean), 1.0)
    with pytest.raises(VsynthError, match="frame 3 contain NaN"):
        bad = shapes.copy()
        bad[3, 0, 0] = np.nan
        pr.generalised_procrustes(bad)
    with pytest.raises(VsynthError, match="degenerate shape at frame 1"):
        bad = shapes.copy()
        bad[1] = 7.0
        pr.generalised_procrustes(bad)


def test_piecewise_affine_warp_is_exact_for_an_affine_motion():
    rng = np.random.default_rng(3)
    mean = rng.uniform(5, 45, size=(15, 2))
    tpl = Template(mean, (50, 50), [])
    A = np.array([[1.1, 0.2], [-0.1, 0.9]])
    shape = mean @ A.T + [20, 10]
    yy, xx = np.mgrid[0:100, 0:100]
    image = (2.0 * xx + 3.0 * yy).astype(np.float32)
    src = tpl.pixels @ A.T + [20, 10]
    assert np.allclose(tpl.sample(image, shape), 2 * src[:, 0] + 3 * src[:, 1], atol=1e-3)


def test_aam_dimensions_and_reconstruction(small_aam, small_corpus):
    dims = small_aam.dims_
    assert dims["shape"] >= 3 and dims["jaw"] >= 3 and dims["mouth"] >= 1 and dims["combined"] >= 3
    r = evaluate(small_aam, small_corpus, "train", max_utterances=4)
    assert r["shape_rms_px"] < 0.6 and r["appearance_psnr_db"] > 35
    # the first AAM coefficient varies over an utterance and the track has no NaN
    uid = small_corpus.split("train")[0]
    v = small_aam.project(small_corpus.frames(uid), small_corpus.landmarks(uid))
    assert v.shape == (small_corpus.utterance(uid).n_frames, dims["combined"]) and np.isfinite(v).all()
    assert v[:, 0].std() > 0.5 * np.sqrt(small_aam.comb_var_[0])


def test_shape_tracks_follow_the_mouth(small_aam, small_corpus):
    from common.corpus.stats import lip_aperture

    uid = small_corpus.split("train")[1]
    lm = small_corpus.landmarks(uid)
    v = small_aam.project(small_corpus.frames(uid), lm)
    rec = small_aam.shapes_in_image(v, small_aam.pose(lm))
    full = lm.copy()
    full[:, small_aam.modelled_] = rec
    groups = small_corpus.info.landmark_groups
    assert np.corrcoef(lip_aperture(full, groups), lip_aperture(lm, groups))[0, 1] > 0.95


def test_inverse_transform_and_shape_params(small_aam, small_corpus):
    uid = small_corpus.split("train")[0]
    lm = small_corpus.landmarks(uid)
    v = small_aam.project(small_corpus.frames(uid), lm)
    shapes = small_aam.inverse_transform([v])[0]
    assert shapes.shape == (len(v), len(small_aam.modelled_), 2)
    # landmarks alone give the shape parameters that the combined vector reconstructs
    b = small_aam.shape_params(lm)
    rec = (shapes.reshape(len(v), -1) - small_aam.shape_mean_) @ small_aam.shape_components_.T
    assert np.corrcoef(b[:, 0], rec[:, 0])[0, 1] > 0.95


def test_save_load_round_trip(small_aam, small_corpus, tmp_path):
    path = tmp_path / "aam.npz"
    small_aam.save(path)
    again = AAM.load(path)
    uid = small_corpus.split("train")[0]
    args = (small_corpus.frames(uid), small_corpus.landmarks(uid))
    assert np.array_equal(again.project(*args), small_aam.project(*args))
    assert again.dims_ == small_aam.dims_
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError, match="truncated"):
        AAM.load(path)
    corrupt = bytearray(raw)
    corrupt[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(corrupt))
    with pytest.raises(ModelFileError, match="corrupt|truncated|not a readable"):
        AAM.load(path)
    with pytest.raises(ModelFileError, match="not found"):
        AAM.load(tmp_path / "missing.npz")


def test_bad_input_errors(small_aam, small_corpus):
    uid = small_corpus.split("train")[0]
    frames, lm = small_corpus.frames(uid), small_corpus.landmarks(uid).copy()
    bad = lm.copy()
    bad[5, 2] = np.nan
    with pytest.raises(AAMError, match="frame 5 contain NaN"):
        small_aam.project(frames, bad)
    bad = lm.copy()
    bad[2] = 10.0
    with pytest.raises(AAMError, match="frame 2 is a degenerate shape"):
        small_aam.project(frames, bad)
    with pytest.raises(AAMError, match="frames are 64x112, the model was built on 128x112"):
        small_aam.project(frames[:, :, :64], lm)
    with pytest.raises(AAMError, match="landmarks have 20 points, the model has 34"):
        small_aam.project(frames, lm[:, :20])
    other = type("C", (), {"info": type("I", (), {"n_points": 67, "image_size": (360, 288), "name": "grid"})()})()
    with pytest.raises(AAMError, match="built on corpus 'vs16'.*build an AAM on this corpus"):
        small_aam.check_corpus(other)


def test_track_to_video_and_sklearn_params(small_aam, small_corpus, tmp_path):
    from sklearn.base import clone

    from common.video import read_video
    uid = small_corpus.split("train")[0]
    v = small_aam.project(small_corpus.frames(uid), small_corpus.landmarks(uid))
    small_aam.write_video(v, tmp_path / "t.mp4", 29.97, scale=2.0)
    assert read_video(tmp_path / "t.mp4").shape[0] == len(v)
    fresh = clone(small_aam)
    assert fresh.get_params() == {"template_width": 80, "variance": 0.98} and not hasattr(fresh, "dims_")


def test_not_fitted():
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        AAM().project(np.zeros((1, 8, 8), np.uint8), np.zeros((1, 3, 2)))


def test_render_and_side_by_side(small_aam, small_corpus):
    uid = small_corpus.split("train")[0]
    v = small_aam.project(small_corpus.frames(uid), small_corpus.landmarks(uid))
    imgs = small_aam.render(v[:3], scale=2.0)
    w, h = small_aam.template_.size
    assert imgs.shape == (3, round(h * 2 / 2) * 2, round(w * 2 / 2) * 2) and imgs.dtype == np.uint8
    sbs = side_by_side(small_aam, small_corpus, uid)
    assert sbs.shape[1:] == (112, 256)
    # the reconstruction resembles the original inside the face
    left, right = sbs[:, 30:80, 30:98].astype(float), sbs[:, 30:80, 158:226].astype(float)
    assert np.abs(left - right).mean() < 8


def test_fitting_without_landmarks_recovers_a_displaced_start(small_aam, small_corpus):
    uid = small_corpus.split("train")[0]
    lm = small_corpus.landmarks(uid)[:, small_aam.modelled_].astype(float)
    frames = small_corpus.frames(uid)
    fitter = AAMFitter(small_aam)
    errs = []
    for i in (5, 15, 25):
        start = lm[i] + [1.5, -1.0]
        fit, _ = fitter.fit_frame(frames[i].astype(np.float32), start)
        errs.append(np.sqrt(((fit - lm[i]) ** 2).sum(-1).mean()))
    assert np.mean(errs) < 0.9  # from 1.8 px
