"""Global lighting of the warped face, and its removal: photometric normalisation after Cootes, Edwards and
Taylor (2001).

The paper's AAM (and the one it cites) normalises every texture sample for global lighting before the
appearance PCA: a scale ``alpha`` and an offset ``beta`` per sample, ``g = (g_im - beta) / alpha``, chosen so
that the sample matches the (normalised) mean texture. Without it, a corpus recorded under changing light
(GRID s1: sessions under different light) spends AAM dimensions on the light of each clip, which no text can
predict and which dynamic visemes, clustered on the leading coefficients, then partly encode.

What is measured (:class:`LightModel`)
    Each frame's gain and offset are the least-squares fit ``skin ≈ gain * reference + offset`` over the
    *skin* pixels of its warped texture: the face region outside the outer lip contour. The inner mouth and
    the lips are left out of the measurement because their brightness is speech (the dark of an open mouth,
    the teeth, the lips' colour as they stretch), not light; the same gain and offset then normalise the
    whole texture, both appearance regions, so that the mouth keeps its brightness relative to the skin. The
    reference is the mean normalised skin texture, estimated iteratively as Cootes et al. do, in the gauge
    where the average training frame has gain 1 and offset 0: the *neutral* light is the average one.
Over time
    Light changes slowly and speech fast, so the per-frame measurements are smoothed with a Gaussian of
    ``smoothing`` seconds (1 s by default: what is left of speech in the skin's brightness, jaw shading as the
    mouth opens, averages out, a change of light within a clip is still followed).
Frames without a measurable light
    A frame whose skin is (nearly) uniform, a black frame or one whose landmarks lie outside the image, has
    no gain to measure. Building a model refuses it, naming the utterance and frame; projecting a clip
    interpolates its light between the nearest measurable frames (held at the clip's ends) and warns
    (:class:`LightWarning`), so a track is never NaN.
Rendering
    :meth:`Light.apply` puts a light back on normalised luminance: the clip's own (from :meth:`AAM.light
    <common.aam.AAM.light>`), the plate's, or the neutral one (``Light.neutral``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import AAMError, VsynthWarning

MIN_SKIN_STD = 1.0       # grey levels: below this a frame's skin is uniform and its light cannot be measured
MIN_GAIN = 0.2           # a fitted gain below this (or negative: an inverted image) is no light either


class LightWarning(VsynthWarning):
    """Frames of a clip whose lighting could not be measured and was taken from their neighbours.

    Issued by :meth:`LightModel.measure`, so when an AAM with photometric normalisation projects a clip or
    measures its light. Its message as :class:`~common.errors.VsynthWarning`'s.

    Examples
    --------
    >>> import warnings
    >>> import numpy as np
    >>> face = np.random.default_rng(0).uniform(50, 200, 40)           # 40 skin pixels
    >>> skin = np.linspace(0.9, 1.1, 6)[:, None] * face                # six frames, the light rising
    >>> model = LightModel(smoothing=0).fit(skin, [(0, 6, "u0")], fps=25)
    >>> skin[2] = 0                                                     # a black frame
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", LightWarning)                  # refuse such clips instead
    ...     try:
    ...         model.measure(skin, "u0")
    ...     except LightWarning as w:
    ...         print(w)
    u0: frame(s) 2 have a uniform face (black, or landmarks outside the image): ...
    """


@dataclass
class Light:
    """The global lighting of each frame: luminance ``gain`` and ``offset`` ``(n,)`` each, so that a frame's
    luminance is ``gain * normalised + offset``.

    Indexing (``light[idx]``) gives the frames ``idx`` as a :class:`Light`; ``len(light)`` is the number of
    frames.

    Parameters
    ----------
    gain, offset : float arrays ``(n_frames,)``

    Attributes
    ----------
    gain, offset : float arrays ``(n_frames,)``

    Examples
    --------
    >>> import numpy as np
    >>> light = Light(np.array([2.0, 1.0]), np.array([10.0, 0.0]))
    >>> x = np.array([[1.0, 2.0], [3.0, 4.0]])
    >>> light.apply(x).tolist(), bool(np.allclose(light.normalise(light.apply(x)), x))
    ([[12.0, 14.0], [3.0, 4.0]], True)
    >>> light.features().tolist(), len(light[1:]), len(Light.repeat(light, 4)), Light.neutral(3).gain.tolist()
    ([[1.0, 0.1], [0.0, 0.0]], 1, 4, [1.0, 1.0, 1.0])
    """

    gain: np.ndarray
    offset: np.ndarray

    def __len__(self) -> int:
        return len(self.gain)

    def __getitem__(self, idx) -> "Light":
        idx = np.atleast_1d(np.arange(len(self))[idx])
        return Light(self.gain[idx], self.offset[idx])

    @classmethod
    def neutral(cls, n: int) -> "Light":
        """The average training light for ``n`` frames.

        Parameters
        ----------
        n : int

        Returns
        -------
        Light
            Gain 1, offset 0.
        """
        return cls(np.ones(n), np.zeros(n))

    @classmethod
    def repeat(cls, one: "Light", n: int) -> "Light":
        """``n`` frames of the first frame of ``one``.

        Parameters
        ----------
        one : Light
        n : int

        Returns
        -------
        Light
        """
        return cls(np.repeat(one.gain[:1], n), np.repeat(one.offset[:1], n))

    def normalise(self, values: np.ndarray) -> np.ndarray:
        """Luminance ``(n, n_pix)`` under this light -> normalised (the neutral light's).

        Parameters
        ----------
        values : array ``(n_frames, n_pix)``

        Returns
        -------
        array ``(n_frames, n_pix)``
            ``(values - offset) / gain``, frame by frame.
        """
        return (values - self.offset[:, None]) / self.gain[:, None]

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Normalised luminance ``(n, n_pix)`` -> under this light.

        Parameters
        ----------
        values : array ``(n_frames, n_pix)``

        Returns
        -------
        array ``(n_frames, n_pix)``
            ``values * gain + offset``, frame by frame.
        """
        return values * self.gain[:, None] + self.offset[:, None]

    def features(self) -> np.ndarray:
        """``(n, 2)``: gain - 1 and offset / 100, zero for the neutral light (inputs of the chroma decoder).

        Returns
        -------
        array ``(n_frames, 2)``
        """
        return np.stack([self.gain - 1.0, self.offset / 100.0], 1)


def _fit(skin: np.ndarray, ref: np.ndarray, chunk: int = 4096):
    """Least-squares gain and offset of each row of ``skin`` ``(n, m)`` against ``ref`` ``(m,)``, and the rows'
    standard deviation (in chunks of rows, so a float16 array of every training frame is never copied whole)."""
    rc = ref - ref.mean()
    den = max(float(rc @ rc), 1e-12)
    gain, offset, std = (np.empty(len(skin)) for _ in range(3))
    for c0 in range(0, len(skin), chunk):
        x = skin[c0:c0 + chunk].astype(np.float64)
        mean = x.mean(1)
        g = (x @ rc - mean * rc.sum()) / den
        gain[c0:c0 + chunk], offset[c0:c0 + chunk], std[c0:c0 + chunk] = g, mean - g * ref.mean(), x.std(1)
    return gain, offset, std


class LightModel:
    """Per-frame global light of warped textures (see the module docstring). Fitted by :meth:`fit` on training
    clips; the AAM stores its reference (:meth:`config`, :meth:`arrays`, :meth:`from_saved`).

    Parameters
    ----------
    smoothing : float
        Sd in seconds of the Gaussian the per-frame gains and offsets are smoothed with (0: none).
    iterations : int
        Rounds of the reference's estimation.

    Attributes
    ----------
    fps : float
        Frame rate of the training clips.
    reference : float array ``(n_skin,)``
        The mean normalised skin texture, in the gauge where the average training frame has gain 1, offset 0.

    Examples
    --------
    >>> import numpy as np, warnings
    >>> rng = np.random.default_rng(0)
    >>> face = rng.uniform(50, 200, size=40)                     # 40 skin pixels
    >>> gain = np.r_[np.full(10, 0.8), np.full(10, 1.2)]          # two clips under two lights
    >>> skin = gain[:, None] * face + rng.normal(0, 1, (20, 40))
    >>> bounds = [(0, 10, "u0"), (10, 20, "u1")]
    >>> model = LightModel(smoothing=0).fit(skin, bounds, fps=25)
    >>> light = model.measure_all(skin, bounds)
    >>> round(float(light.gain.mean()), 3), round(float(light.gain[15] / light.gain[5]), 3)
    (1.0, 1.501)
    >>> dark = skin[:10].copy()
    >>> dark[3] = 0                                              # a black frame
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     light = model.measure(dark, "u0")
    >>> caught[0].category.__name__, bool(np.isfinite(light.gain).all())
    ('LightWarning', True)
    """

    def __init__(self, smoothing: float = 1.0, iterations: int = 4):
        self.smoothing = smoothing
        self.iterations = iterations

    def fit(self, skin: np.ndarray, bounds: list[tuple[int, int, str]], fps: float) -> "LightModel":
        """``skin``: the skin pixels of every training frame ``(n_frames, n_skin)``; ``bounds``: each clip's
        ``(start, stop, where)`` rows. Raises :class:`AAMError` naming the first frame with no light.

        Parameters
        ----------
        skin : array ``(n_frames, n_skin)``
            Any float dtype (float16 is read in chunks, never copied whole).
        bounds : list of ``(start, stop, where)``
            Each clip's rows in ``skin`` and its name for messages.
        fps : float

        Returns
        -------
        LightModel
            ``self``.

        Raises
        ------
        AAMError
            If a frame's skin is uniform (sd below 1 grey level) or its gain is below 0.2.
        """
        self.fps = float(fps)
        ref = np.zeros(skin.shape[1])
        for c0 in range(0, len(skin), 4096):
            ref += skin[c0:c0 + 4096].astype(np.float64).sum(0)
        ref /= len(skin)
        for _ in range(self.iterations):
            gain, offset, std = _fit(skin, ref)
            self._refuse_unmeasurable(gain, std, bounds)
            norm = np.zeros_like(ref)
            for c0 in range(0, len(skin), 4096):
                sl = slice(c0, c0 + 4096)
                norm += ((skin[sl].astype(np.float64) - offset[sl, None]) / gain[sl, None]).sum(0)
            ref = norm / len(skin)
            # the gauge: the average training frame has gain 1 and offset 0 against the reference
            gain, offset, _ = _fit(skin, ref)
            ref = gain.mean() * ref + offset.mean()
        self.reference = ref
        return self

    @staticmethod
    def _refuse_unmeasurable(gain, std, bounds):
        bad = (std < MIN_SKIN_STD) | (gain < MIN_GAIN)
        if not bad.any():
            return
        k = int(np.flatnonzero(bad)[0])
        start, _, where = next(b for b in bounds if b[0] <= k < b[1])
        raise AAMError(f"{where}: frame {k - start}'s face is uniform (skin standard deviation {std[k]:.2f} grey "
                       f"levels, gain {gain[k]:.2f}: a black frame, or landmarks outside the image), so its "
                       f"lighting cannot be normalised; drop or fix that frame, or build with photometric='none'")

    def measure(self, skin: np.ndarray, where: str = "clip") -> Light:
        """The smoothed light of one clip's frames from their skin pixels ``(n, n_skin)``.

        Frames with no measurable light take theirs by linear interpolation from the measurable ones, with a
        :class:`LightWarning`.

        Parameters
        ----------
        skin : array ``(n_frames, n_skin)``
        where : str
            The clip's name, for messages.

        Returns
        -------
        Light

        Raises
        ------
        AAMError
            If no frame has a measurable light.
        """
        gain, offset, std = _fit(skin, self.reference)
        bad = (std < MIN_SKIN_STD) | (gain < MIN_GAIN)
        if bad.all():
            raise AAMError(f"{where}: no frame has a measurable light (every frame's face is uniform: black "
                           f"frames, or landmarks outside the image)")
        if bad.any():
            frames = np.flatnonzero(bad)
            shown = ", ".join(str(int(f)) for f in frames[:5]) + (" ..." if len(frames) > 5 else "")
            warnings.warn(f"{where}: frame(s) {shown} have a uniform face (black, or landmarks outside the image): "
                          f"their light is interpolated between the nearest measurable frames (held at the clip's "
                          f"ends)", LightWarning, stacklevel=3)
            good = np.flatnonzero(~bad)
            gain = np.interp(np.arange(len(gain)), good, gain[good])
            offset = np.interp(np.arange(len(offset)), good, offset[good])
        return Light(self._smooth(gain), self._smooth(offset))

    def _smooth(self, x: np.ndarray) -> np.ndarray:
        from scipy.ndimage import gaussian_filter1d  # here: rendering a saved model never needs it

        sigma = self.smoothing * self.fps
        return gaussian_filter1d(x, sigma, mode="nearest") if sigma > 0 and len(x) > 1 else x

    def measure_all(self, skin: np.ndarray, bounds: list[tuple[int, int, str]]) -> Light:
        """:meth:`measure` of every clip of the training frames, concatenated.

        Parameters
        ----------
        skin : array ``(n_frames, n_skin)``
        bounds : list of ``(start, stop, where)``

        Returns
        -------
        Light
            ``(n_frames,)`` gains and offsets.
        """
        parts = [self.measure(skin[a:b], where) for a, b, where in bounds]
        return Light(np.concatenate([p.gain for p in parts]), np.concatenate([p.offset for p in parts]))

    # --- persistence (inside the AAM's file) -------------------------------------------------------------
    def config(self) -> dict:
        """The parameters and ``fps``, as a dict of plain values for the AAM's file.

        Returns
        -------
        dict
        """
        return {"smoothing": self.smoothing, "iterations": self.iterations, "fps": self.fps}

    def arrays(self) -> dict:
        """The fitted reference, keyed ``light_reference``.

        Returns
        -------
        dict of arrays
        """
        return {"light_reference": self.reference}

    @classmethod
    def from_saved(cls, cfg: dict, arrays: dict) -> "LightModel":
        """A fitted model from :meth:`config` and :meth:`arrays`.

        Parameters
        ----------
        cfg : dict
        arrays : dict of arrays

        Returns
        -------
        LightModel
        """
        m = cls(cfg["smoothing"], cfg["iterations"])
        m.fps, m.reference = cfg["fps"], arrays["light_reference"]
        return m
