"""Head pose in the landmark tracks of real video, and the regression that takes it out of the AAM.

The paper's speaker barely moves and its AAM normalises only translation, scale and rotation in the image
plane (a similarity transform). A real speaker also turns (yaw) and nods (pitch): in 2-D landmarks these
out-of-plane rotations change the *shape* of the lips and jaw (the jaw silhouette slides across the face,
the far side of the mouth foreshortens) and the appearance of the warped face (shading, the cheek edge), so
a plain AAM of GRID spends its leading dimensions on pose. The model here removes it.

Pose features (:class:`PoseRegression`)
    Each frame's reference points (GRID: nose tip, nose bridge, outer eye corners, which move with the head
    and not with speech) are similarity-aligned onto their training mean. What is left of them, the residual
    configuration, is out-of-plane pose: when the head turns the nose, in front of the eyes, slides sideways
    between them; when it nods it slides up or down. The leading ``n_components`` principal components of
    that residual over the training frames are the pose features (two on GRID: 98% of the residual; a third
    component, 2%, follows lip opening (r = -0.5 with aperture on GRID s1: MediaPipe's nose points move a
    little with the mouth), so keeping it would take speech out with the pose). The features are smoothed in
    time with a Gaussian of ``smoothing`` seconds (the head moves slowly, tracker jitter does not) and
    standardised by their training deviation; at projection they are clipped to +-``clip`` deviations so
    that a pose never seen in training cannot extrapolate the polynomial.

Regression
    The pose design is the features and their products up to ``degree`` (2: ``f1, f2, f1^2, f1 f2, f2^2``),
    centred on the training frames, so that its mean effect is zero and the *neutral* pose is the average
    one. The AAM regresses the aligned shape and the warped appearance of every training frame on it (least
    squares, a small ridge), subtracts the fitted effect before its PCAs, and adds it back when it renders a
    track with a pose (the utterance's own, from its landmarks, or none for the neutral pose).

Measured on GRID s1 (``vsynth aam eval MODEL CORPUS --split train``, 633 training clips): with the
regression the first AAM dimension correlates r = 0.93 with lip aperture and no more than |r| = 0.08 with
the yaw, pitch and roll proxies (:func:`pose_proxies`), where the similarity-aligned AAM's first dimension
correlated 0.35 with aperture and -0.82 with pitch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import VsynthError
from . import procrustes as pr


@dataclass
class Pose:
    """Where the face of each frame sits in its image.

    Indexing (``pose[idx]``) gives the frames ``idx`` as a :class:`Pose`; ``len(pose)`` is the number of frames.

    Parameters
    ----------
    s, R, t : arrays ``(n_frames,)``, ``(n_frames, 2, 2)``, ``(n_frames, 2)``
    features : float array ``(n_frames, k)`` or None

    Attributes
    ----------
    s, R, t : arrays ``(n_frames,)``, ``(n_frames, 2, 2)``, ``(n_frames, 2)``
        The similarity mapping image pixels onto template pixels (``x_template = s x R^T + t``).
    features : float array ``(n_frames, k)`` or None
        Standardised out-of-plane pose features (:class:`PoseRegression`); None: the neutral pose.

    Examples
    --------
    >>> import numpy as np
    >>> p = Pose(np.ones(3), np.stack([np.eye(2)] * 3), np.zeros((3, 2)))
    >>> len(p), len(p[1:]), p[0].s.shape, len(Pose.repeat(p, 5)), Pose.repeat(p, 5).features
    (3, 2, (1,), 5, None)
    """

    s: np.ndarray
    R: np.ndarray
    t: np.ndarray
    features: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.s)

    def __getitem__(self, idx) -> "Pose":
        idx = np.atleast_1d(np.arange(len(self))[idx])
        return Pose(self.s[idx], self.R[idx], self.t[idx], None if self.features is None else self.features[idx])

    @classmethod
    def repeat(cls, one: "Pose", n: int) -> "Pose":
        """``n`` frames of the first frame of ``one``.

        Parameters
        ----------
        one : Pose
        n : int

        Returns
        -------
        Pose
            ``n`` copies of ``one``'s first frame (features too, where it has them).
        """
        return cls(np.repeat(one.s[:1], n, 0), np.repeat(one.R[:1], n, 0), np.repeat(one.t[:1], n, 0),
                   None if one.features is None else np.repeat(one.features[:1], n, 0))


def check_reference(ref: np.ndarray, where: str) -> None:
    """Refuse reference points that cannot carry pose: NaN, or all on a line (or on one point).

    A frame is degenerate when the smaller singular value of its centred points is at most 1e-3 of the larger.

    Parameters
    ----------
    ref : array ``(n_frames, n_ref, 2)``
        Each frame's reference points.
    where : str
        What the points belong to (e.g. a clip id), for the message.

    Returns
    -------
    None

    Raises
    ------
    VsynthError
        Naming the first frame with a missing (NaN or inf) or degenerate set of points.

    Examples
    --------
    >>> import numpy as np
    >>> ref = np.random.default_rng(0).normal(size=(10, 4, 2))
    >>> check_reference(ref, "clip u0")                          # fine: nothing happens
    >>> ref[3, :, 1] = 0                                         # frame 3 on a line
    >>> check_reference(ref, "clip u0")
    Traceback (most recent call last):
    ...
    common.errors.VsynthError: clip u0: the reference points of frame 3 are degenerate ...
    """
    ref = np.asarray(ref, dtype=np.float64)
    bad = ~np.isfinite(ref).all(axis=(1, 2))
    if bad.any():
        raise VsynthError(f"{where}: the reference points of frame {int(np.flatnonzero(bad)[0])} are missing "
                          f"(NaN); interpolate or drop those frames")
    c = ref - ref.mean(1, keepdims=True)
    sv = np.linalg.svd(c, compute_uv=False)                      # (n, 2)
    flat = sv[:, 1] <= 1e-3 * np.maximum(sv[:, 0], 1e-12)
    if flat.any():
        k = int(np.flatnonzero(flat)[0])
        raise VsynthError(f"{where}: the reference points of frame {k} are degenerate (all on a line or one "
                          f"point), so head pose cannot be read from them; fix the landmarks of that frame, or "
                          f"build the AAM with head_pose='similarity'")


def pose_proxies(landmarks: np.ndarray, reference: list[int]) -> dict[str, np.ndarray]:
    """Image-plane proxies of head pose from GRID's six reference points (nose tip, nose, two nose-bridge
    points, outer eye corners), for measuring how much pose a model keeps: yaw (nose tip's horizontal offset
    from the eye-corner midpoint over the eye distance), pitch (its vertical offset over the same), roll (the
    angle of the eye-corner line).

    Parameters
    ----------
    landmarks : array ``(n_frames, n_points, 2)``
    reference : list of int
        Indices of the reference points in ``landmarks``: the first is taken as the nose tip, the last two as
        the outer eye corners (left, right).

    Returns
    -------
    dict
        ``yaw``, ``pitch``, ``roll``: float arrays ``(n_frames,)`` (roll in radians).

    Examples
    --------
    >>> import numpy as np
    >>> lm = np.array([[[50., 60.], [40., 40.], [60., 40.]]])     # tip below the middle of the eyes
    >>> {k: round(float(v[0]), 3) for k, v in pose_proxies(lm, [0, 1, 2]).items()}
    {'yaw': 0.0, 'pitch': 1.0, 'roll': 0.0}
    """
    ref = np.asarray(landmarks, dtype=np.float64)[:, reference]
    tip, left, right = ref[:, 0], ref[:, -2], ref[:, -1]
    mid = (left + right) / 2
    dist = np.maximum(np.linalg.norm(right - left, axis=1), 1e-9)
    return {"yaw": (tip[:, 0] - mid[:, 0]) / dist, "pitch": (tip[:, 1] - mid[:, 1]) / dist,
            "roll": np.arctan2(right[:, 1] - left[:, 1], right[:, 0] - left[:, 0])}


def _terms(f: np.ndarray, degree: int) -> np.ndarray:
    """Monomials of the columns of ``f`` of degree 1 .. ``degree`` (no constant)."""
    cols = [f]
    k = f.shape[1]
    prev = [(i,) for i in range(k)]
    for _ in range(2, degree + 1):
        nxt = [p + (j,) for p in prev for j in range(p[-1], k)]
        cols.append(np.stack([np.prod(f[:, list(p)], axis=1) for p in nxt], 1))
        prev = nxt
    return np.concatenate(cols, 1)


class PoseRegression:
    """Out-of-plane pose features from aligned reference points, and their centred polynomial design (see the
    module docstring). Fitted by :meth:`fit`; the AAM stores its arrays (:meth:`config`, :meth:`arrays`,
    :meth:`from_saved`).

    Parameters
    ----------
    n_components : int
        Principal components of the residual kept as pose features.
    smoothing : float
        Sd in seconds of the Gaussian the features are smoothed with in time (0: none).
    degree : int
        Highest degree of the polynomial design.
    clip : float
        Features are clipped to +-``clip`` training deviations.

    Attributes
    ----------
    fps : float
        Frame rate the smoothing was fitted at.
    mean : array ``(n_ref * 2,)``
        Mean of the flattened residuals.
    components : array ``(k, n_ref * 2)``
        The leading principal directions, ``k = min(n_components, n_ref * 2)``, signs made repeatable.
    explained : array ``(k,)``
        Their share of the residual variance.
    scale : array ``(k,)``
        Training sd of the smoothed features.
    term_mean : array ``(n_terms,)``
        Training mean of the design's terms (subtracted by :meth:`design`).
    n_terms : int
        Columns of the design.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> clips = [rng.normal(size=(20, 4, 2)) for _ in range(3)]
    >>> reg = PoseRegression().fit(clips, fps=25)
    >>> reg.components.shape, reg.n_terms, reg.features(clips[0]).shape, reg.design(None, 4).shape
    ((2, 8), 5, (20, 2), (4, 5))
    >>> X = np.concatenate([reg.design(reg.features(c), len(c)) for c in clips])
    >>> bool(np.abs(X.mean(0)).max() < 1e-9)                     # centred on the training frames
    True
    >>> again = PoseRegression.from_saved(reg.config(), reg.arrays())
    >>> bool(np.allclose(again.features(clips[1]), reg.features(clips[1])))
    True
    """

    def __init__(self, n_components: int = 2, smoothing: float = 0.1, degree: int = 2, clip: float = 4.0):
        self.n_components = n_components
        self.smoothing = smoothing
        self.degree = degree
        self.clip = clip

    def fit(self, residuals: list[np.ndarray], fps: float) -> "PoseRegression":
        """Learn the pose components, their scale and the design's centre from training clips.

        Parameters
        ----------
        residuals : list of arrays ``(n_frames_i, n_ref, 2)``
            Per clip, the aligned reference points minus their mean (see :func:`residuals`).
        fps : float
            Frame rate of the clips.

        Returns
        -------
        PoseRegression
            ``self``.
        """
        flat = np.concatenate([r.reshape(len(r), -1) for r in residuals])
        self.fps = float(fps)
        self.mean = flat.mean(0)
        cov = np.cov(flat - self.mean, rowvar=False)
        evals, evecs = np.linalg.eigh(cov)
        order = np.argsort(evals)[::-1]
        k = min(int(self.n_components), flat.shape[1])
        comp = evecs[:, order[:k]].T
        comp *= np.sign(comp[np.arange(k), np.abs(comp).argmax(1)])[:, None]   # repeatable signs
        self.components = comp
        self.explained = evals[order[:k]] / max(evals.sum(), 1e-12)
        raw = np.concatenate([self._smoothed(r) for r in residuals])
        self.scale = np.maximum(raw.std(0), 1e-9)
        t = _terms(np.clip(raw / self.scale, -self.clip, self.clip), self.degree)
        self.term_mean = t.mean(0)
        return self

    def _smoothed(self, residual: np.ndarray) -> np.ndarray:
        from scipy.ndimage import gaussian_filter1d  # here: rendering a saved model never needs it

        f = (residual.reshape(len(residual), -1) - self.mean) @ self.components.T
        sigma = self.smoothing * self.fps
        return gaussian_filter1d(f, sigma, axis=0, mode="nearest") if sigma > 0 and len(f) > 1 else f

    def features(self, residual: np.ndarray) -> np.ndarray:
        """Standardised, smoothed, clipped pose features ``(n, k)`` of one clip's residuals.

        Parameters
        ----------
        residual : array ``(n_frames, n_ref, 2)``

        Returns
        -------
        array ``(n_frames, k)``
        """
        return np.clip(self._smoothed(residual) / self.scale, -self.clip, self.clip)

    def design(self, features: np.ndarray | None, n: int) -> np.ndarray:
        """The centred polynomial design ``(n, n_terms)``; zeros (the average pose) for ``features`` None.

        Parameters
        ----------
        features : array ``(n_frames, k)`` or None
        n : int
            Number of frames (used when ``features`` is None).

        Returns
        -------
        array ``(n_frames, n_terms)``
        """
        if features is None:
            return np.zeros((n, len(self.term_mean)))
        return _terms(np.asarray(features, dtype=np.float64), self.degree) - self.term_mean

    @property
    def n_terms(self) -> int:
        """The number of columns of :meth:`design`."""
        return len(self.term_mean)

    # --- persistence (inside the AAM's file) -------------------------------------------------------------
    def config(self) -> dict:
        """The parameters and ``fps``, as a dict of plain values for the AAM's file.

        Returns
        -------
        dict
        """
        return {"n_components": self.n_components, "smoothing": self.smoothing, "degree": self.degree,
                "clip": self.clip, "fps": self.fps}

    def arrays(self) -> dict:
        """The fitted arrays, keyed ``pose_mean``, ``pose_components``, ``pose_scale``, ``pose_term_mean``,
        ``pose_explained``.

        Returns
        -------
        dict of arrays
        """
        return {"pose_mean": self.mean, "pose_components": self.components, "pose_scale": self.scale,
                "pose_term_mean": self.term_mean, "pose_explained": self.explained}

    @classmethod
    def from_saved(cls, cfg: dict, arrays: dict) -> "PoseRegression":
        """A fitted regression from :meth:`config` and :meth:`arrays`.

        Parameters
        ----------
        cfg : dict
        arrays : dict of arrays

        Returns
        -------
        PoseRegression
        """
        p = cls(cfg["n_components"], cfg["smoothing"], cfg["degree"], cfg["clip"])
        p.fps = cfg["fps"]
        p.mean, p.components, p.scale = arrays["pose_mean"], arrays["pose_components"], arrays["pose_scale"]
        p.term_mean, p.explained = arrays["pose_term_mean"], arrays["pose_explained"]
        return p


def residuals(ref: np.ndarray, ref_mean: np.ndarray):
    """Similarity of each frame's reference points onto ``ref_mean`` and what is left of them:
    ``(s, R, t), residual (n, n_ref, 2)``.

    Parameters
    ----------
    ref : array ``(n_frames, n_ref, 2)``
    ref_mean : array ``(n_ref, 2)``

    Returns
    -------
    transforms : tuple ``(s, R, t)``
        Arrays ``(n_frames,)``, ``(n_frames, 2, 2)``, ``(n_frames, 2)``.
    residual : array ``(n_frames, n_ref, 2)``
        The aligned points minus ``ref_mean``.

    Examples
    --------
    >>> import numpy as np
    >>> ref = np.random.default_rng(0).normal(size=(10, 4, 2))
    >>> (s, R, t), res = residuals(ref, ref.mean(0))
    >>> s.shape, res.shape
    ((10,), (10, 4, 2))
    """
    s, R, t = pr.similarity_batch(ref, ref_mean)
    return (s, R, t), pr.apply_batch(s, R, t, ref) - ref_mean
