"""Measuring an AAM on a corpus split: dimensions, shape and appearance reconstruction, landmark-free fitting."""

from __future__ import annotations

import time

import numpy as np

from .fitting import AAMFitter
from .model import _gray
from .warp import warp_template_to_shape


def evaluate(aam, corpus, split: str = "test", max_utterances: int | None = None, fit_utterances: int = 0) -> dict:
    """Shape reconstruction RMS error (image pixels), appearance PSNR (dB, template pixels), projection speed,
    and, for ``fit_utterances`` clips, the landmark error and speed of fitting without landmarks."""
    aam.check_corpus(corpus)
    ids = corpus.split(split)[:max_utterances] if max_utterances else corpus.split(split)
    sq, se, n, t_proj = 0.0, 0.0, 0, 0.0
    psnr = []
    for uid in ids:
        lm, frames = corpus.landmarks(uid), corpus.frames(uid)
        t0 = time.perf_counter()
        v = aam.project(frames, lm)
        t_proj += time.perf_counter() - t0
        rec = aam.shapes_in_image(v, aam.pose(lm))
        sq += ((rec - lm[:, aam.modelled_]) ** 2).sum(-1).sum()
        se += rec.shape[0] * rec.shape[1]
        app, rapp = aam.reconstruct_appearance(frames, lm)
        mse = float(((app - rapp) ** 2).mean())
        psnr.append(10 * np.log10(255.0 ** 2 / max(mse, 1e-12)))
        n += len(frames)
    out = {"dims": dict(aam.dims_), "utterances": len(ids), "frames": n,
           "shape_rms_px": float(np.sqrt(sq / se)), "appearance_psnr_db": float(np.mean(psnr)),
           "project_fps": n / t_proj if t_proj else None}
    if fit_utterances:
        fitter = AAMFitter(aam)
        errs, nf, t0 = [], 0, time.perf_counter()
        for uid in ids[:fit_utterances]:
            lm = corpus.landmarks(uid)[:, aam.modelled_]
            fit = fitter.track(corpus.frames(uid), lm[0])
            errs.append(((fit - lm) ** 2).sum(-1).ravel())
            nf += len(lm)
        dt = time.perf_counter() - t0
        e = np.concatenate(errs)
        out.update({"fit_rms_px": float(np.sqrt(e.mean())), "fit_fps": nf / dt, "fit_frames": nf})
    return out


def side_by_side(aam, corpus, uid: str) -> np.ndarray:
    """Frames ``original | reconstruction`` (gray uint8), the reconstruction drawn in image coordinates."""
    aam.check_corpus(corpus)
    lm, frames = corpus.landmarks(uid), corpus.frames(uid)
    v = aam.project(frames, lm)
    shapes = aam.shapes_in_image(v, aam.pose(lm))
    _, app = aam._unpack(v)
    w, h = aam.image_size_
    bg = float(np.median(aam.app_["jaw"][0])) if len(aam.app_["jaw"][0]) else 128.0
    out = []
    for i in range(len(frames)):
        rec = warp_template_to_shape(aam.template_, app[i], shapes[i], (w, h), bg)
        left = _gray(frames[i]).astype(np.float32)
        pair = np.concatenate([left, rec], 1)
        out.append(np.clip(pair + 0.5, 0, 255).astype(np.uint8))
    frames_out = np.stack(out)
    if frames_out.shape[1] % 2 or frames_out.shape[2] % 2:
        frames_out = frames_out[:, : frames_out.shape[1] // 2 * 2, : frames_out.shape[2] // 2 * 2]
    return frames_out
