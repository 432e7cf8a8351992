"""A recording as lip-sync takes it: read at 16 kHz mono (:func:`read_speech`, notes on what was done to it),
checked for sound (:func:`silence`: too short or too quiet to hold speech) and clipping, and its duration as
Rhubarb states it (:func:`sound_duration`)."""

from __future__ import annotations

import numpy as np

from common.audio import RATE, audio_info, read_audio
from common.errors import MediaError, VsynthError

CLIP_LEVEL = 32000
"""A sample at or above this (of 32767) is clipped."""
SILENT_PEAK = 300
"""A recording whose peak stays under this (of 32767) holds no speech."""
SHORTEST = 1600
"""Samples (0.1 s): a recording shorter than this holds no speech."""


def sound_duration(n_samples: int, rate: int = RATE) -> float:
    """A recording's duration as Rhubarb states it: whole centiseconds, truncated.

    Parameters
    ----------
    n_samples : int
    rate : int, Hz

    Returns
    -------
    float, seconds

    Examples
    --------
    >>> sound_duration(16159), sound_duration(16160)
    (1.0, 1.01)
    """
    return int(100 * n_samples // rate) / 100


def silence(samples) -> str | None:
    """Why a recording holds no speech (too short, or its peak under :data:`SILENT_PEAK`), or None if it may.

    Parameters
    ----------
    samples : int16 array ``(n_samples,)`` at 16 kHz

    Returns
    -------
    str or None

    Examples
    --------
    >>> silence(np.zeros(800, np.int16)), silence(np.full(16000, 100, np.int16)), silence(np.full(16000, 900, np.int16))
    ('0.05 s of audio is too short', 'the recording is silent (peak level 100 of 32767)', None)
    """
    if len(samples) < SHORTEST:
        return f"{len(samples) / RATE:.2f} s of audio is too short"
    x = np.asarray(samples)
    peak = max(int(x.max()), -int(x.min()))             # (no int32 copy: an hour's would be 230 MB)
    return f"the recording is silent (peak level {peak} of 32767)" if peak < SILENT_PEAK else None


def read_speech(path, where=None, quiet_ok: bool = False):
    """``(16 kHz mono int16 samples, notes)``: a recording, resampled if it is not 16 kHz mono (a note says
    so), refused if it holds no sound (:func:`silence`; unless ``quiet_ok``: the caller rests the mouth
    throughout, as Rhubarb does); a note warns of clipping.

    Parameters
    ----------
    path : path of any recording ffmpeg reads
    where : str, optional, what the messages name (default the path)
    quiet_ok : bool, whether a recording without speech is returned rather than refused

    Returns
    -------
    samples : int16 array ``(n_samples,)``
    notes : list of str

    Raises
    ------
    VsynthError
        If it is not audio, or (without ``quiet_ok``) holds no speech.
    """
    where = where or str(path)
    try:
        info = audio_info(path)
    except MediaError as exc:
        raise VsynthError(f"{where}: not an audio file ffmpeg can read ({str(exc).split(': ', 1)[-1]})") from None
    samples = read_audio(path)
    notes = []
    if (info["rate"], info["channels"]) != (RATE, 1):
        notes.append(f"resampled from {info['rate']} Hz, {info['channels']} channel(s) to 16 kHz mono")
    why = None if quiet_ok else silence(samples)
    if why is not None:
        raise VsynthError(f"{where}: {why}")
    clipped = ((np.count_nonzero(samples >= CLIP_LEVEL) + np.count_nonzero(samples <= -CLIP_LEVEL)) / len(samples)
               if len(samples) else 0.0)
    if clipped > 0.001:
        notes.append(f"{100 * clipped:.1f}% of the samples are clipped: the mouth may open less than it should")
    return samples, notes
