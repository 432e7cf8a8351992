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
    from common.lipsync.geometry import lip_aperture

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
    assert fresh.get_params() == {"template_width": 80, "variance": 0.98, "head_pose": "auto", "pose_components": 2,
                                  "pose_smoothing": 0.1, "template_shape": "mean", "face_region": "auto",
                                  "appearance_sigma": "auto", "photometric": "auto", "light_smoothing": 1.0} and not hasattr(fresh, "dims_")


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

    class Colour:                     # the same corpus as colour video: the gray model's pair stays gray
        def __getattr__(self, name):
            return getattr(small_corpus, name)

        def frames(self, u):
            return np.repeat(small_corpus.frames(u)[..., None], 3, -1)

    grey = side_by_side(small_aam, Colour(), uid)       # a 4-D colour stack used to reach the gray pair as is
    assert grey.shape == sbs.shape and np.abs(grey.astype(int) - sbs).max() <= 1     # luminance rounding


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


# --- head pose (real video) -----------------------------------------------------------------------------------

def _head(opening: float) -> np.ndarray:
    """A 3-D lower face (x right, y down, z towards the camera): outer lip 12, inner lip 8, jaw 11 points,
    then 4 reference points (nose tip, nose, outer eye corners); the jaw drops and the lips part with
    ``opening``."""
    a = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    outer = np.stack([0.5 * np.cos(a), 0.22 * np.sin(a), 0.35 - 0.1 * np.cos(a) ** 2], 1)
    outer[outer[:, 1] > 0, 1] += opening
    b = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    inner = np.stack([0.35 * np.cos(b), 0.02 * np.sin(b), 0.3 + 0 * b], 1)
    inner[inner[:, 1] > 0, 1] += opening
    c = np.linspace(-np.pi / 2, np.pi / 2, 11)
    jaw = np.stack([1.1 * np.sin(c), 0.1 + 0.9 * np.cos(c), -0.9 + 1.0 * np.cos(c)], 1)
    jaw[:, 1] += 0.7 * opening * np.cos(c) ** 2
    ref = np.array([[0, -0.75, 0.9], [0, -0.95, 0.7], [-0.8, -1.7, 0.0], [0.8, -1.7, 0.0]])
    return np.concatenate([outer, inner, jaw, ref])


SYN_GROUPS = {"outer_lip": [0, 12], "inner_lip": [12, 20], "jaw": [20, 31], "reference": [31, 35]}


def _rotate(pts, yaw, pitch):
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    return pts @ (Rx @ Ry).T


def _synthetic_clips(n_clips=24, n=60, seed=0):
    """Clips of the 3-D face turning and nodding (smoothly, up to 15 degrees) while the mouth opens and closes
    independently, projected orthographically into 160x160 frames of a fixed texture."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:160, 0:160]
    texture = (120 + 40 * np.sin(xx / 7.0) * np.cos(yy / 9.0) + 0.3 * xx).astype(np.uint8)
    clips, truth = [], []
    t = np.arange(n) / 25.0
    for k in range(n_clips):
        f = rng.uniform(0.2, 0.5, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        yaw = 0.26 * np.sin(2 * np.pi * f[0] * t + ph[0])
        pitch = 0.2 * np.sin(2 * np.pi * f[1] * t + ph[1])
        opening = 0.15 + 0.13 * np.sin(2 * np.pi * (2.5 + f[2]) * t + ph[2])
        lm = np.stack([_rotate(_head(o), y, p)[:, :2] * 40 + [80, 90] for o, y, p in zip(opening, yaw, pitch)])
        clips.append((np.repeat(texture[None], n, 0), lm, f"syn{k}"))
        truth.append((opening, yaw, pitch))
    return clips, [np.concatenate(x) for x in zip(*truth)]


@pytest.fixture(scope="module")
def synthetic():
    clips, truth = _synthetic_clips()
    fitted = {hp: AAM(head_pose=hp).fit(clips, landmark_groups=SYN_GROUPS, fps=25.0)
              for hp in ("similarity", "regression")}
    # the same with 99.9% of the variance kept, so that what is left of a reconstruction is the pose's
    fitted["fine"] = AAM(head_pose="regression", variance=0.999).fit(clips, landmark_groups=SYN_GROUPS, fps=25.0)
    return clips, truth, fitted


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_pose_regression_recovers_the_opening_independent_of_rotation(synthetic):
    clips, (opening, yaw, pitch), fitted = synthetic
    r = lambda a, b: abs(np.corrcoef(a, b)[0, 1])  # noqa: E731
    lead = {hp: np.concatenate([m.shape_params(lm)[:, 0] for _, lm, _ in clips]) for hp, m in fitted.items()}
    assert fitted["regression"].head_pose_ == "regression"
    assert r(lead["regression"], opening) > 0.95
    assert r(lead["regression"], yaw) < 0.1 and r(lead["regression"], pitch) < 0.1
    # without the pose regression the leading mode is (mostly) the head turning
    assert r(lead["similarity"], opening) < 0.9
    assert max(r(lead["similarity"], yaw), r(lead["similarity"], pitch)) > 0.4


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_rendering_with_the_stored_pose_reproduces_the_landmarks(synthetic):
    clips, _, fitted = synthetic
    aam = fitted["fine"]
    frames, lm, _ = clips[3]
    v = aam.project(frames, lm)
    rec = aam.shapes_in_image(v, aam.pose(lm))
    err = np.sqrt(((rec - lm[:, aam.modelled_]) ** 2).sum(-1))
    assert err.max() < 0.5
    # the neutral pose gives one shape for every frame's pose; the frames' own pose moves the points
    neutral = aam.shapes_in_image(v)
    assert np.sqrt(((neutral - lm[:, aam.modelled_]) ** 2).sum(-1)).mean() > 2 * err.mean()
    imgs = aam.render_frames(v[:4], pose=aam.pose(lm)[:4], background=frames[:4])
    assert imgs.shape == (4, 160, 160) and imgs.dtype == np.uint8


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_pose_bad_reference_points(synthetic):
    clips, _, fitted = synthetic
    aam = fitted["regression"]
    frames, lm, _ = clips[0]
    bad = lm.copy()
    bad[7, 32] = np.nan
    with pytest.raises(AAMError, match="utterance u1: landmarks of frame 7 contain NaN"):
        aam.project(frames, bad, where="utterance u1")
    flat = lm.copy()
    flat[9, 31:35] = [[10, 10], [20, 20], [30, 30], [40, 40]]
    with pytest.raises(AAMError, match="utterance u2: the reference points of frame 9 are degenerate"):
        aam.project(frames, flat, where="utterance u2")
    with pytest.raises(AAMError, match="utterance syn1: the reference points of frame 9 are degenerate"):
        AAM().fit([clips[0], (clips[1][0], flat, "syn1")], landmark_groups=SYN_GROUPS, fps=25.0)
    with pytest.raises(AAMError, match="give the clips' frame rate"):
        AAM().fit(clips[:2], landmark_groups=SYN_GROUPS)
    with pytest.raises(AAMError, match="needs a 'reference' landmark group"):
        AAM(head_pose="regression").fit(clips[:2], landmark_groups={"all": [0, 31]}, fps=25.0)
    # poses far outside the training range are clipped, never NaN
    wild = lm.copy()
    wild[:, 31] += [30.0, 0.0]
    assert np.isfinite(aam.project(frames, wild)).all()


def test_builtin_aam_unchanged(small_aam, small_corpus):
    """The built-in speaker has no reference points: its AAM is exactly the one before pose regression (numbers
    from commit 1171133 on this fixture)."""
    assert small_aam.head_pose_ == "similarity" and small_aam.template_.top == 0.0
    assert small_aam.dims_ == {"shape": 45, "mouth": 6, "jaw": 206, "combined": 90}
    uid = small_corpus.split("train")[0]
    v = small_aam.project(small_corpus.frames(uid), small_corpus.landmarks(uid))
    before = np.array([[-35.87103, -47.192623, -65.12245, 31.07552],
                       [-50.94689, -57.37327, -65.45994, 29.866531],
                       [-69.13048, -36.96634, -68.99692, 29.999746]])
    assert uid == "vs0000" and np.allclose(v[:3, :4], before, atol=2e-3)
    assert np.isclose(np.abs(v).sum(), 68120.69, rtol=1e-5)


def test_format_1_models_still_load(small_aam, small_corpus, tmp_path):
    """A model saved before pose regression, colour and the plate (format 1) loads and projects as it did."""
    from common.npzfile import save_checked

    a = small_aam
    cfg = {"format": "vsynth-aam", "format_version": 1, "variance": a.variance, "template_width": a.template_width,
           "template_size": list(a.template_.size), "n_points": a.n_points_, "landmark_groups": a.landmark_groups_,
           "image_size": list(a.image_size_), "channels": a.channels_, "t_scale": a.t_scale_,
           "shape_weight": a.shape_weight_, "dims": a.dims_, "corpus": a.corpus_name_}
    arrays = {"shape_mean": a.shape_mean_, "shape_components": a.shape_components_, "shape_var": a.shape_var_,
              "align_mean": a.align_mean_, "template_mean": a.template_.mean_shape, "comb_mean": a.comb_mean_,
              "comb_components": a.comb_components_, "comb_var": a.comb_var_, "t_offset": np.asarray(a.t_offset_)}
    for name, (m, c, v) in a.app_.items():
        arrays[f"{name}_mean"], arrays[f"{name}_components"], arrays[f"{name}_var"] = m, c, v
    save_checked(tmp_path / "v1.npz", cfg, arrays)
    old = AAM.load(tmp_path / "v1.npz")
    uid = small_corpus.split("train")[0]
    args = (small_corpus.frames(uid), small_corpus.landmarks(uid))
    v = old.project(*args)
    assert np.array_equal(v, small_aam.project(*args))
    assert old.render_frames(v[:2]).shape == (2, 112, 128)


@pytest.mark.slow
def test_grid_aam_models_speech_not_pose(grid_corpus):
    """On real GRID clips the leading AAM dimension follows lip aperture, not head pose."""
    from common.aam.evaluate import leading_dimensions

    ids = grid_corpus.split("train")[:28]
    groups, fps = grid_corpus.info.landmark_groups, grid_corpus.info.fps
    frames = {u: grid_corpus.frames(u) for u in ids}          # decoded once (about 0.7 GB) for two fits and two projections
    clips = [((lambda f=frames[u]: f), grid_corpus.landmarks(u), u) for u in ids]
    fitted = {hp: AAM(head_pose=hp).fit(clips, landmark_groups=groups, fps=fps) for hp in ("similarity", "auto")}
    out = {}
    for hp, aam in fitted.items():
        tracks = [aam.project(frames[u], grid_corpus.landmarks(u)) for u in ids]
        out[hp] = leading_dimensions(aam, grid_corpus, ids, tracks)
    new, old = out["auto"], out["similarity"]
    assert fitted["auto"].head_pose_ == "regression" and fitted["auto"].colour
    assert abs(new["r_aperture"][0]) > 0.85
    assert max(abs(x) for k in ("r_yaw", "r_pitch", "r_roll") for x in new[k]) < 0.3
    assert max(abs(x) for k in ("r_yaw", "r_pitch") for x in old[k][:2]) > 0.5
    assert fitted["auto"].dims_["combined"] < 40 < fitted["similarity"].dims_["combined"]


# --- global lighting (photometric normalisation) ---------------------------------------------------------------

def _lit_clips(n_clips=20, n=50, seed=3):
    """Frontal clips of the synthetic face whose mouth opens and closes (a dark cavity behind a band of teeth
    showing more as it opens) while each clip has its own brightness and contrast: ``frame = gain * face +
    offset``, with gain and offset drawn per clip independently of the mouth."""
    from common.aam.warp import point_in_polygon

    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:160, 0:160]
    grid = np.stack([xx.ravel(), yy.ravel()], 1).astype(np.float64)
    skin = 150 + 30 * np.sin(xx / 6.0) * np.cos(yy / 8.0) + 0.2 * (xx - 80)
    t = np.arange(n) / 25.0
    clips, opening, gains, offsets = [], [], [], []
    for k in range(n_clips):
        gain, offset = rng.uniform(0.6, 1.3), rng.uniform(-25, 25)
        op = 0.14 + 0.12 * np.sin(2 * np.pi * rng.uniform(2, 3.5) * t + rng.uniform(0, 2 * np.pi))
        lm = np.stack([_head(o)[:, :2] * 40 + [80, 90] for o in op])
        frames = []
        for pts in lm:
            img = skin.copy()
            inner = point_in_polygon(pts[12:20], grid).reshape(160, 160)
            top = pts[12:20, 1].min()
            img[inner] = np.where(yy[inner] < top + 3, 225.0, 35.0)       # teeth, then the dark of the mouth
            frames.append(np.clip(gain * img + offset, 0, 255).astype(np.uint8))
        clips.append((np.stack(frames), lm, f"lit{k}"))
        opening.append(op)
        gains.append(np.full(n, gain))
        offsets.append(np.full(n, offset))
    return clips, np.concatenate(opening), np.concatenate(gains), np.concatenate(offsets)


@pytest.fixture(scope="module")
def lit():
    clips, opening, gain, offset = _lit_clips()
    fitted = {ph: AAM(head_pose="similarity", photometric=ph).fit(clips, landmark_groups=SYN_GROUPS, fps=25.0)
              for ph in ("cootes", "none")}
    return clips, (opening, gain, offset), fitted


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_light_normalisation_leaves_the_mouth_in_the_leading_appearance_mode(lit):
    clips, (opening, gain, offset), fitted = lit
    r = lambda a, b: abs(np.corrcoef(a, b)[0, 1])  # noqa: E731
    lead = {}
    for ph, aam in fitted.items():
        params = [aam.appearance_params(f, lm) for f, lm, _ in clips]
        lead[ph] = {reg: np.concatenate([p[reg][:, 0] for p in params]) for reg in ("mouth", "jaw")}
    assert fitted["cootes"].photometric_ == "cootes" and fitted["none"].photometric_ == "none"
    for reg in ("mouth", "jaw"):
        assert r(lead["cootes"][reg], opening) > 0.95, reg
        assert r(lead["cootes"][reg], gain) < 0.1 and r(lead["cootes"][reg], offset) < 0.1, reg
    # without it the clips' light is what the leading appearance mode follows
    assert max(r(lead["none"]["jaw"], gain), r(lead["none"]["jaw"], offset)) > 0.5
    assert r(lead["none"]["jaw"], opening) < 0.5
    # and the first combined dimension (what the mappers predict) is the mouth, not the light
    v1 = np.concatenate([fitted["cootes"].project(f, lm)[:, 0] for f, lm, _ in clips])
    assert r(v1, opening) > 0.95 and r(v1, gain) < 0.1


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_rendering_with_the_stored_light_reproduces_a_frames_intensity(lit):
    clips, (_, gain, _), fitted = lit
    aam = fitted["cootes"]
    k = int(np.argmin(gain[::50]))                     # the darkest clip: far from the neutral light
    frames, lm, _ = clips[k]
    v, light = aam.project(frames, lm), aam.light(frames, lm)
    assert np.allclose(light.gain, light.gain[0], atol=0.02)        # one light for the clip, measured per frame
    own = aam.render_frames(v, pose=aam.pose(lm), light=light, background="flat")
    neutral = aam.render_frames(v, pose=aam.pose(lm), background="flat")
    from common.aam.warp import point_in_polygon

    yy, xx = np.mgrid[0:160, 0:160]
    grid = np.stack([xx.ravel(), yy.ravel()], 1).astype(np.float64)
    for i in (0, 17, 33):
        face = point_in_polygon(lm[i, 20:31], grid).reshape(160, 160)      # inside the jaw line
        face &= yy > lm[i, :12, 1].min() - 8
        orig = frames[i][face].mean()
        assert abs(own[i][face].mean() - orig) < 2.0
        assert abs(neutral[i][face].mean() - orig) > 10.0          # the neutral light is the average one
    assert np.isfinite(v).all()


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_light_bad_frames(lit):
    clips, _, fitted = lit
    aam = fitted["cootes"]
    frames, lm, _ = clips[0]
    black = frames.copy()
    black[5] = 0
    with pytest.warns(UserWarning, match="utterance u7: frame.s. 5 have a uniform face"):
        v = aam.project(black, lm, where="utterance u7")
    assert np.isfinite(v).all()
    with pytest.raises(AAMError, match="utterance bad: frame 5's face is uniform"):
        AAM(head_pose="similarity", photometric="cootes").fit([clips[1], (black, lm, "bad")],
                                                              landmark_groups=SYN_GROUPS, fps=25.0)
    with pytest.raises(AAMError, match="utterance u8: no frame has a measurable light"):
        aam.project(np.zeros_like(frames), lm, where="utterance u8")
    with pytest.raises(AAMError, match="photometric must be"):
        AAM(photometric="retinex").fit(clips[:2], landmark_groups=SYN_GROUPS, fps=25.0)


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_models_saved_before_light_normalisation_still_load(lit, tmp_path):
    """A format-3 model (no light state) loads and works as the un-normalised model it is."""
    from common.npzfile import load_checked, save_checked

    clips, _, fitted = lit
    aam = fitted["none"]
    aam.save(tmp_path / "new.npz")
    cfg, arrays = load_checked(tmp_path / "new.npz", "AAM", "")
    est = cfg["estimator"]["$estimator"]
    assert est["state"].pop("photometric") == "none"
    est["params"].pop("photometric")
    est["params"].pop("light_smoothing")
    save_checked(tmp_path / "old.npz", cfg, arrays)
    old = AAM.load(tmp_path / "old.npz")
    frames, lm, _ = clips[2]
    assert old.photometric_ == "none"
    assert np.array_equal(old.project(frames, lm), aam.project(frames, lm))
    assert old.render_frames(old.project(frames[:2], lm[:2])).shape == (2, 160, 160)


def test_the_aam_defaults_are_pinned_to_its_format_version():
    """A corpus's cached AAM is built with the defaults and keyed by FORMAT_VERSION (as are its tracks and the
    report's models): changing a default without raising FORMAT_VERSION would reuse stale models. Raise it and
    update this pin together (docs/contributing.md, the version constants)."""
    from common.aam.model import FORMAT_VERSION

    assert (FORMAT_VERSION, AAM().get_params()) == (4, {
        "appearance_sigma": "auto", "face_region": "auto", "head_pose": "auto", "light_smoothing": 1.0,
        "photometric": "auto", "pose_components": 2, "pose_smoothing": 0.1, "template_shape": "mean",
        "template_width": 80, "variance": 0.98})


def test_a_saved_aam_renders_the_same_without_the_estimator(small_aam, small_corpus, tmp_path):
    """The renderer read from a saved AAM's state (what ``vsynth say`` draws with, no scikit-learn) draws what
    the AAM draws; the saved triangulation rebuilds the template exactly, and a model saved before the template
    kept it triangulates again to the same."""
    from common.aam.decoding import AAMRenderer
    from common.npzfile import load_checked, save_checked
    from reports.lipsync.runtime import load_shapes

    small_aam.save(tmp_path / "aam.npz")
    renderer = load_shapes(tmp_path / "aam.npz", render=True)
    assert isinstance(renderer, AAMRenderer)
    uid = small_corpus.split("test")[0]
    v = small_aam.transform([(small_corpus.frames(uid), small_corpus.landmarks(uid))])[0][:5]
    assert np.array_equal(renderer.render_frames(v), small_aam.render_frames(v))
    assert np.array_equal(renderer.render(v, scale=1.5), small_aam.render(v, scale=1.5))
    assert np.array_equal(renderer.shapes_in_image(v), small_aam.shapes_in_image(v))
    for name in ("triangles", "pixels", "pixel_triangle", "bary", "mouth"):
        assert np.array_equal(getattr(renderer.template_, name), getattr(small_aam.template_, name)), name
    assert np.array_equal(renderer.template_.nearest_pixel(), small_aam.template_.nearest_pixel())
    cfg, arrays = load_checked(tmp_path / "aam.npz", "AAM", "")
    del cfg["estimator"]["$estimator"]["state"]["template_saved"]
    save_checked(tmp_path / "before.npz", cfg, arrays)
    assert np.array_equal(load_shapes(tmp_path / "before.npz", render=True).render_frames(v),
                          small_aam.render_frames(v))


@pytest.mark.slow              # its fixture fits an AAM on synthetic heads (10-20 s)
def test_a_saved_aam_with_pose_and_light_renders_the_same_without_the_estimator(lit, tmp_path):
    from reports.lipsync.runtime import load_shapes

    clips, _, fitted = lit
    aam = fitted["cootes"]
    aam.save(tmp_path / "aam.npz")
    renderer = load_shapes(tmp_path / "aam.npz", render=True)
    frames, lm, _ = clips[1]
    v = aam.project(frames[:4], lm[:4])
    light = aam.light(frames[:4], lm[:4])
    assert np.array_equal(renderer.render_frames(v, light=light), aam.render_frames(v, light=light))
    assert np.array_equal(renderer.render_frames(v), aam.render_frames(v))     # the plate's light


def test_feathering_is_scipys_gaussian_blur():
    """The face's soft edge, blurred in NumPy (so rendering needs no scipy.ndimage): SciPy's values exactly."""
    from scipy.ndimage import gaussian_filter

    from common.aam.warp import _blurred, feathered

    rng = np.random.default_rng(3)
    for _ in range(40):
        h, w = rng.integers(3, 120, 2)
        mask = np.zeros((h, w), bool)
        y0, x0 = rng.integers(0, h), rng.integers(0, w)
        mask[y0:rng.integers(y0, h + 1), x0:rng.integers(x0, w + 1)] = True
        mask[rng.random(mask.shape) < 0.03] ^= True
        sigma = float(rng.choice([0.6, 1.5, 2.2]))
        assert np.array_equal(_blurred(mask, sigma) * mask, gaussian_filter(mask.astype(np.float32), sigma) * mask)
        want = np.clip(2 * gaussian_filter(mask.astype(np.float32), 1.5) - 1, 0, 1) * mask
        assert np.array_equal(feathered(mask), want)
    assert not feathered(np.zeros((4, 5), bool)).any()
