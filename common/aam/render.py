"""Drawing AAM vectors: on the template canvas, or into the video's own frame with a pose, in colour.

:class:`Rendering` is the AAM's rendering half (a mixin of :class:`~common.aam.AAM`); see the AAM module
docstring for the appearance decoder and the plate it draws with.
"""

from __future__ import annotations

import numpy as np

from ..errors import AAMError
from .light import Light
from .pose import Pose
from .warp import bilinear, feathered, warp_to_image


def _gray(frame: np.ndarray) -> np.ndarray:
    """Luminance (BT.601 Y) of an RGB frame; a gray frame as it is."""
    if frame.ndim == 3 and frame.shape[-1] == 3:
        return frame[..., 0] * 0.299 + frame[..., 1] * 0.587 + frame[..., 2] * 0.114
    return frame


def _chroma(frame: np.ndarray) -> np.ndarray:
    """BT.601 Cb, Cr ``(h, w, 2)`` of an RGB frame."""
    f = frame.astype(np.float32)
    cb = 128 - 0.168736 * f[..., 0] - 0.331264 * f[..., 1] + 0.5 * f[..., 2]
    cr = 128 + 0.5 * f[..., 0] - 0.418688 * f[..., 1] - 0.081312 * f[..., 2]
    return np.stack([cb, cr], -1)


def _to_rgb(y: np.ndarray, cbcr: np.ndarray) -> np.ndarray:
    cb, cr = cbcr[..., 0] - 128, cbcr[..., 1] - 128
    return np.stack([y + 1.402 * cr, y - 0.344136 * cb - 0.714136 * cr, y + 1.772 * cb], -1)



class Rendering:
    """The AAM's drawing methods (mixed into :class:`~common.aam.AAM`).

    Attributes
    ----------
    colour : bool
        Whether the model draws in colour: built on RGB frames and with an appearance decoder.

    Examples
    --------
    >>> import numpy as np
    >>> from common.examples import toy_aam
    >>> aam, frames, lm = toy_aam()                      # an AAM of 12 frames of the virtual face
    >>> v = aam.transform([(frames, lm)])[0]
    >>> aam.render(v[:2]).shape, aam.render(v[:2], scale=2).shape, aam.colour, aam.default_scale()
    ((2, 24, 40), (2, 46, 80), False, 2.0)
    >>> aam.render_frames(v[:2]).shape, aam.render_frames(v[:2], pose=aam.pose(lm[:2]), background=frames[:2]).shape
    ((2, 112, 128), (2, 112, 128))
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     aam.write_video(v[:4], d + "/out.mp4", fps=25).name
    'out.mp4'
    """

    def _decoder_inputs(self, vectors: np.ndarray, design: np.ndarray | None, light: Light | None = None) -> np.ndarray:
        parts = [np.ones((len(vectors), 1)), np.asarray(vectors, dtype=np.float64)]
        if self.head_pose_ == "regression":
            parts.append(np.zeros((len(vectors), self.pose_model_.n_terms)) if design is None else design)
        if self.photometric_ == "cootes":       # the chroma's response to the light (luminance: Light.apply)
            parts.append(np.zeros((len(vectors), 2)) if light is None else light.features())
        return np.concatenate(parts, 1)

    def _check_light(self, light: Light | None, n: int) -> Light | None:
        if light is not None and len(light) != n:
            raise AAMError(f"{n} AAM vectors but a light of {len(light)} frames")
        return light if self.photometric_ == "cootes" else None

    def _appearance(self, vectors: np.ndarray, pose: Pose | None, light: Light | None = None) -> np.ndarray:
        """What a frame looks like: template pixel values ``(n, n_pix)`` (luminance) or ``(n, n_pix, 3)``
        (RGB), from the appearance decoder (see the module docstring), under ``light`` (None: neutral)."""
        self._refuse_shape_only("render a face")
        vectors = np.atleast_2d(np.asarray(vectors, dtype=np.float64))
        light = self._check_light(light, len(vectors))
        if getattr(self, "decoder_", None) is None:        # a format-1 model: the PCA reconstruction
            return self._pca_appearance(vectors, pose, light)
        D = self._pose_design(pose, len(vectors))
        out = self._decoder_inputs(vectors, D, light) @ self.decoder_
        n_pix = self.template_.n_pixels
        if light is not None:
            out[:, :n_pix] = light.apply(out[:, :n_pix])
        if self.channels_ == 1:
            return out
        ycc = out.reshape(len(vectors), 3, -1).transpose(0, 2, 1)
        return _to_rgb(ycc[..., 0], ycc[..., 1:])

    @property
    def colour(self) -> bool:
        """Whether the model draws in colour: built on RGB frames and with an appearance decoder."""
        return self.channels_ == 3 and getattr(self, "decoder_", None) is not None

    def _background_level(self) -> float:
        return float(np.median(self.app_["jaw"][0])) if len(self.app_["jaw"][0]) else 128.0

    def render(self, vectors, scale: float = 1.0, pose: Pose | None = None, light: Light | None = None) -> np.ndarray:
        """Images of AAM vectors on the template canvas scaled by ``scale``: ``(n, h, w)`` uint8, or
        ``(n, h, w, 3)`` for a colour model; ``pose`` adds each frame's out-of-plane pose effect, ``light``
        its lighting (None: the neutral pose and light).

        Parameters
        ----------
        vectors : array ``(n_frames, n_components)``
        scale : float
            Of the template canvas; each side is rounded to an even number of pixels.
        pose : Pose, optional
        light : Light, optional

        Returns
        -------
        uint8 array ``(n_frames, h, w)`` or ``(n_frames, h, w, 3)``
            The area outside the face is the median of the mean jaw-region appearance.
        """
        self._require_fitted()
        vectors = np.atleast_2d(np.asarray(vectors))
        shapes = self._shapes(vectors, pose)
        values = self._appearance(vectors, pose, light)
        tw, th = self.template_.size
        size = (int(round(tw * scale / 2)) * 2, int(round(th * scale / 2)) * 2)
        bg = self._background_level()
        out = []
        for i in range(len(shapes)):
            img, _ = warp_to_image(self.template_, values[i], shapes[i] * scale, size, bg)
            out.append(np.clip(img + 0.5, 0, 255).astype(np.uint8))
        return np.stack(out)

    def render_frames(self, vectors, pose: Pose | None = None, background=None, scale: float = 1.0,
                      light: Light | None = None) -> np.ndarray:
        """AAM vectors drawn into the video's own frame (its size and the face's own scale, times ``scale``).

        Parameters
        ----------
        vectors : array ``(n_frames, n_components)``
        pose : Pose, optional
            Each frame's placement and out-of-plane pose (e.g. the utterance's own, :meth:`pose`); None: the
            neutral pose, placed where the plate's face is.
        background : None, "flat" or array ``(n, h, w[, 3])``
            What the face is drawn on: None, the stored plate (a training frame of the speaker); "flat", a
            uniform gray; or given frames (e.g. the original video).
        scale : float
            Of the video's frame size; each side is rounded to an even number of pixels.
        light : Light, optional
            Each frame's lighting (e.g. the utterance's own, :meth:`light`); None: the plate's own light when
            drawing on the plate (so the face matches it), the neutral (average) light otherwise.

        Returns
        -------
        uint8 array ``(n_frames, H, W)`` or ``(n_frames, H, W, 3)`` for a colour model
            The face blended into the background through a feathered mask.

        Raises
        ------
        AAMError
            If ``background`` frames or ``light`` do not have one frame per vector.
        """
        self._require_fitted()
        vectors = np.atleast_2d(np.asarray(vectors))
        n = len(vectors)
        shapes = self.shapes_in_image(vectors, pose)
        on_plate = background is None and getattr(self, "plate_", None) is not None
        if light is None and on_plate and self.photometric_ == "cootes":
            light = Light.repeat(self.plate_light_, n)
        values = self._appearance(vectors, pose, light)
        w, h = self.image_size_
        W, H = int(round(w * scale / 2)) * 2, int(round(h * scale / 2)) * 2
        chans = (3,) if self.colour else ()
        if on_plate:
            plate = self.plate_ if self.colour or self.plate_.ndim == 2 else _gray(self.plate_)
            if self.colour and plate.ndim == 2:
                plate = np.repeat(plate[..., None], 3, -1)
            bgs = [_resize(plate, W, H)] * n
        elif background is None or (isinstance(background, str) and background == "flat"):
            bgs = [np.full((H, W) + chans, self._background_level(), np.float32)] * n
        else:
            background = np.asarray(background)
            if len(background) != n:
                raise AAMError(f"{n} AAM vectors but {len(background)} background frames")
            bgs = [_match_channels(_resize(b, W, H), self.colour) for b in background]
        out = []
        for i in range(n):
            img, covered = warp_to_image(self.template_, values[i], shapes[i] * [W / w, H / h], (W, H), 0.0)
            alpha = feathered(covered)
            if img.ndim == 3:
                alpha = alpha[..., None]
            frame = alpha * img + (1 - alpha) * bgs[i]
            out.append(np.clip(frame + 0.5, 0, 255).astype(np.uint8))
        return np.stack(out)

    def default_scale(self) -> float:
        """The scale :meth:`write_video` uses: the source's own, doubled for frames under 256 pixels wide.

        Returns
        -------
        float
        """
        return 2.0 if self.image_size_[0] < 256 else 1.0

    def write_video(self, vectors, path, fps: float, scale: float | None = None, audio=None, pose=None,
                    background=None, chunk: int = 64, light: Light | None = None):
        """Render an AAM track ``(n_frames, n_components)`` into the video's frame (:meth:`render_frames`) and
        write an mp4 (with optional audio, as :func:`common.video.write_video` takes it). Frames are rendered
        and encoded ``chunk`` at a time, so a long track needs memory for ``chunk`` frames, not all of them.

        Parameters
        ----------
        vectors : array ``(n_frames, n_components)``
        path : str or Path
        fps : float
        scale : float, optional
            None: :meth:`default_scale`.
        audio : str, Path or (samples, rate), optional
        pose, background, light : optional
            As :meth:`render_frames` takes them, one frame per vector.
        chunk : int
            Frames rendered at a time.

        Returns
        -------
        Path
            The video written.

        Raises
        ------
        AAMError
            If ``background`` frames do not have one frame per vector.
        """
        from ..video import write_video

        vectors = np.atleast_2d(np.asarray(vectors))
        scale = self.default_scale() if scale is None else scale
        if background is not None and not isinstance(background, str) and len(background) != len(vectors):
            raise AAMError(f"{len(vectors)} AAM vectors but {len(background)} background frames")

        def frames():
            for a in range(0, len(vectors), chunk):
                sl = slice(a, a + chunk)
                bg = background if background is None or isinstance(background, str) else background[sl]
                yield from self.render_frames(vectors[sl], pose=None if pose is None else pose[sl], background=bg,
                                              scale=scale, light=None if light is None else light[sl])
        return write_video(path, frames(), fps, audio=audio)


def _resize(img: np.ndarray, W: int, H: int) -> np.ndarray:
    """Bilinear resize of an image to ``W x H`` (float32)."""

    h, w = img.shape[:2]
    if (w, h) == (W, H):
        return img.astype(np.float32)
    yy, xx = np.mgrid[0:H, 0:W]
    xy = np.stack([(xx.ravel() + 0.5) * w / W - 0.5, (yy.ravel() + 0.5) * h / H - 0.5], 1)
    return bilinear(img, xy).reshape((H, W) + img.shape[2:])


def _match_channels(img: np.ndarray, colour: bool) -> np.ndarray:
    if colour and img.ndim == 2:
        return np.repeat(img[..., None], 3, -1)
    if not colour and img.ndim == 3:
        return _gray(img)
    return img


