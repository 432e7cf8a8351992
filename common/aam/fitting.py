"""Fitting the AAM to frames without landmarks: project-out Gauss-Newton (Matthews and Baker 2004).

The warp is parameterised by four similarity parameters and the leading ``n_shape`` shape-model parameters,
as one orthonormal basis of template-shape displacements; the leading ``n_appearance`` components of each
appearance model are projected out of the error, so the fit aligns the frame to the whole appearance
subspace, not to the mean face alone. Two update rules:

``method="forward"`` (default): forward-additive (Lucas-Kanade) steps, with the image gradient taken at the
current warp each iteration. ``method="inverse"``: project-out inverse compositional, with steepest-descent
images and Hessian precomputed on the template and the inverse incremental warp composed with the current
one in landmark space (each landmark moved through the affine maps of its triangles, averaged). The
inverse rule costs less per iteration but, on these lower faces whose training landmarks are noisy (so
that appearance modes absorb small misalignments), converges less reliably; measured in the closing note.

After each update the shape is projected back onto the shape model (parameters clipped to +-3 standard
deviations). A video is tracked frame by frame, each frame starting from the previous frame's fit.
"""

from __future__ import annotations

import numpy as np

from . import procrustes as pr
from .warp import _barycentric, bilinear


class AAMFitter:
    """Fits an :class:`~common.aam.AAM` to frames without landmarks (see the module docstring).

    Parameters
    ----------
    aam : AAM
        A built model.
    max_iter : int
        Most iterations per frame.
    tol : float
        Stop when the update is smaller (forward: its largest step in image pixels; inverse: its norm).
    n_shape : int
        Leading shape modes in the warp basis (after the four similarity parameters).
    n_appearance : int
        Leading appearance components of each region projected out of the error.
    damping : float
        Levenberg-style damping, relative to the Hessian's mean diagonal.
    method : {"forward", "inverse"}

    Attributes
    ----------
    U : array ``(n_pix, n_u)``
        The orthonormal appearance basis projected out (with the light's gain and offset for a
        light-normalised model).
    A0 : array ``(n_pix,)``
        The mean appearance.
    B : array ``(n_params, n_points, 2)``
        The orthonormal warp basis (template-shape displacements).
    R : array ``(n_params, n_pix)``
        The inverse rule's precomputed update matrix.

    Examples
    --------
    >>> import numpy as np
    >>> from common.examples import toy_aam
    >>> aam, frames, lm = toy_aam()                      # an AAM of 12 frames of the virtual face
    >>> fitter = AAMFitter(aam)
    >>> pts, iterations = fitter.fit_frame(frames[0].astype(np.float32), lm[0, aam.modelled_])
    >>> pts.shape, 1 <= iterations <= fitter.max_iter
    ((34, 2), True)
    >>> track = fitter.track(frames[:3], lm[0, aam.modelled_] + 1)      # started one pixel off
    >>> track.shape, bool(np.sqrt(((track - lm[:3, aam.modelled_]) ** 2).sum(-1).mean()) < 1)
    ((3, 34, 2), True)
    """

    def __init__(self, aam, max_iter: int = 20, tol: float = 1e-2, n_shape: int = 8, n_appearance: int = 20,
                 damping: float = 1e-3, method: str = "forward"):
        self.aam = aam
        self.method = method
        self.damping = damping
        self.max_iter = max_iter
        self.tol = tol
        tpl = aam.template_
        mean = tpl.mean_shape
        P = len(mean)
        # appearance basis over the whole template (block diagonal, orthonormal columns)
        cols = []
        for name, mask in (("mouth", tpl.mouth), ("jaw", ~tpl.mouth)):
            m, comp, _ = aam.app_[name]
            if len(m):
                full = np.zeros((min(len(comp), n_appearance), tpl.n_pixels))
                full[:, mask] = comp[:n_appearance]
                cols.append(full)
        self.U = np.concatenate(cols).T if cols else np.zeros((tpl.n_pixels, 0))
        self.A0 = np.empty(tpl.n_pixels)
        for name, mask in (("mouth", tpl.mouth), ("jaw", ~tpl.mouth)):
            if len(aam.app_[name][0]):
                self.A0[mask] = aam.app_[name][0]
        if getattr(aam, "photometric_", "none") == "cootes":
            # a model normalised for light: a frame's gain and offset (its texture plus a multiple of the mean
            # and a constant) are projected out of the error too, so the fit does not chase the light
            extra = []
            for v in (np.ones(tpl.n_pixels), self.A0.copy()):
                for u in list(self.U.T) + extra:
                    v = v - (v @ u) * u
                if np.linalg.norm(v) > 1e-8:
                    extra.append(v / np.linalg.norm(v))
            self.U = np.concatenate([self.U, np.array(extra).T], 1)
        # warp basis: similarity (scale/rotation about the centroid, translations), then the shape modes
        c = mean - mean.mean(0)
        sim = [c, np.stack([-c[:, 1], c[:, 0]], 1), np.tile([1.0, 0.0], (P, 1)), np.tile([0.0, 1.0], (P, 1))]
        shape_modes = aam.shape_components_[:n_shape].reshape(-1, P, 2)
        basis = []
        for v in [s.ravel() for s in sim] + [s.ravel() for s in shape_modes]:
            for b in basis:
                v = v - (v @ b) * b
            n = np.linalg.norm(v)
            if n > 1e-8:
                basis.append(v / n)
        self.B = np.array(basis).reshape(len(basis), P, 2)
        # steepest-descent images
        img = tpl.to_image(self.A0, fill=float(np.median(self.A0)))
        gy, gx = np.gradient(img)
        rows, cols_ = tpl.pixel_index
        grad = np.stack([gx[rows, cols_], gy[rows, cols_]], 1)          # (n_pix, 2)
        tri = tpl.triangles[tpl.pixel_triangle]                          # (n_pix, 3)
        dW = np.einsum("nk,ankd->nad", tpl.bary, self.B[:, tri])         # (n_pix, n_params, 2)
        sd = np.einsum("nd,nad->na", grad, dW)
        if self.U.shape[1]:
            sd = sd - self.U @ (self.U.T @ sd)
        H = sd.T @ sd
        self.R = np.linalg.solve(H + damping * np.trace(H) / len(H) * np.eye(len(H)), sd.T)
        # vertex -> incident triangles, for composing warps in landmark space
        self._inc_v = np.concatenate([tpl.triangles[:, k] for k in range(3)])
        self._inc_t = np.tile(np.arange(len(tpl.triangles)), 3)

    def _compose(self, current: np.ndarray, target_tpl: np.ndarray) -> np.ndarray:
        """Move template points ``target_tpl`` (P, 2) through the current template -> image warp."""
        tpl = self.aam.template_
        tris = tpl.triangles[self._inc_t]                                 # (n_inc, 3)
        bary = _barycentric(tpl.mean_shape[tris], target_tpl[self._inc_v])
        moved = np.einsum("nk,nkd->nd", bary, current[tris])
        out = np.zeros_like(current)
        np.add.at(out, self._inc_v, moved)
        counts = np.bincount(self._inc_v, minlength=len(current))[:, None]
        return out / np.maximum(counts, 1)

    def _regularise(self, pts: np.ndarray) -> np.ndarray:
        aam = self.aam
        mean = aam.template_.mean_shape
        s, R, t = pr.similarity(pts, mean)
        x = pr.apply(s, R, t, pts).ravel()
        b = (x - aam.shape_mean_) @ aam.shape_components_.T
        lim = 3 * np.sqrt(aam.shape_var_)
        b = np.clip(b, -lim, lim)
        x = (aam.shape_mean_ + b @ aam.shape_components_).reshape(-1, 2)
        return pr.apply(*pr.invert(s, R, t), x)

    def fit_frame(self, gray: np.ndarray, init: np.ndarray) -> tuple[np.ndarray, int]:
        """Fitted modelled landmarks (image pixels) of one grayscale frame, and the iterations used.

        Parameters
        ----------
        gray : array ``(h, w)``
        init : array ``(n_modelled, 2)``
            Starting landmarks, image pixels.

        Returns
        -------
        landmarks : array ``(n_modelled, 2)``
        iterations : int
        """
        if self.method == "inverse":
            return self._fit_inverse(gray, init)
        return self._fit_forward(gray, init)

    def _fit_inverse(self, gray, init):
        tpl = self.aam.template_
        pts = np.asarray(init, dtype=np.float64).copy()
        for it in range(1, self.max_iter + 1):
            err = tpl.sample(gray, pts) - self.A0
            dp = self.R @ err
            inv = tpl.mean_shape - np.einsum("a,apd->pd", dp, self.B)
            pts = self._regularise(self._compose(pts, inv))
            if np.linalg.norm(dp) < self.tol:
                break
        return pts, it

    def _fit_forward(self, gray, init):
        tpl = self.aam.template_
        gy, gx = np.gradient(gray.astype(np.float32))
        pts = np.asarray(init, dtype=np.float64).copy()
        tri = tpl.triangles[tpl.pixel_triangle]
        U = self.U
        for it in range(1, self.max_iter + 1):
            src = tpl.source_positions(pts)
            err = bilinear(gray, src) - self.A0
            grad = np.stack([bilinear(gx, src), bilinear(gy, src)], 1)            # (n_pix, 2)
            # basis in image coordinates: template displacements through the current pose
            s, R, _ = pr.similarity(tpl.mean_shape, pts)
            Bimg = s * np.einsum("apd,ed->ape", self.B, R)                          # (n_params, P, 2)
            dW = np.einsum("nk,ankd->nad", tpl.bary, Bimg[:, tri])
            J = np.einsum("nd,nad->na", grad, dW)
            if U.shape[1]:
                J = J - U @ (U.T @ J)
                err = err - U @ (U.T @ err)
            H = J.T @ J
            H += self.damping * np.trace(H) / len(H) * np.eye(len(H))
            dp = -np.linalg.solve(H, J.T @ err)
            pts = self._regularise(pts + np.einsum("a,apd->pd", dp, Bimg))
            if np.abs(dp).max() * s < self.tol:
                break
        return pts, it

    def track(self, frames: np.ndarray, init: np.ndarray) -> np.ndarray:
        """Landmarks ``(n_frames, P, 2)`` of a clip, each frame initialised from the previous fit.

        Parameters
        ----------
        frames : array ``(n_frames, h, w)`` or ``(n_frames, h, w, 3)``
            Colour frames are fitted on their luminance.
        init : array ``(n_modelled, 2)``
            Starting landmarks of the first frame.

        Returns
        -------
        array ``(n_frames, n_modelled, 2)``
        """
        from .model import _gray

        out = np.empty((len(frames),) + np.asarray(init).shape)
        cur = np.asarray(init, dtype=np.float64)
        for i, f in enumerate(frames):
            cur, _ = self.fit_frame(_gray(f).astype(np.float32), cur)
            out[i] = cur
        return out
