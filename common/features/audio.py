"""Audio features of an utterance's recording at the video's frame rate: the input of the systems that map
sound to motion directly, without recognising or aligning phones (ours, beside the paper's systems, which
map text to motion).

:class:`AudioFeatures` is a transformer from utterances carrying their recording
(:meth:`common.labels.Utterance.with_audio`: mono int16 at 16 kHz) to
:class:`~common.features.linguistic.FeatureSequence` objects of numeric columns only, one row per video frame, as the
DNN and LSTM mappers take them:

1. log-mel energies: a 25 ms Hann window every 10 ms, ``n_mels`` triangular mel bands (HTK's mel scale)
   between ``fmin`` and ``fmax``, ``log(energy + 1e-6)``;
2. resampled to the video's frames: each frame's value is the mean of the mel frames whose centres fall in
   it (a frame with none takes the first mel frame at or after its centre, or the last one), so a frame and
   its sound line up exactly;
3. standardised per band with the training utterances' mean and deviation (learnt by :meth:`fit`);
4. a window of ``left`` frames before and ``right`` after each frame (edges repeated), flattened: the
   lookahead a live use has to wait for is ``right`` frames;
5. with ``phones`` (a :class:`~common.features.linguistic.LinguisticFeatures`), the utterance's linguistic features
   beside them (its one-hot blocks, then its numeric columns, then the sound's): for recordings timed by
   forced alignment to their transcripts, the sound and the aligned phones together.

>>> from common.features.audio import AudioFeatures
>>> feats = AudioFeatures(left=7, right=7).fit(train_utterances)      # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from common.audio import RATE
from common.errors import VsynthError
from common.features.mel import AudioColumns
from common.persist import Persistent


class AudioFeatures(AudioColumns, Persistent, TransformerMixin, BaseEstimator):
    """Utterances with their recordings -> log-mel windows at the video's frame rate (see the module docstring).

    Parameters
    ----------
    n_mels : int
        Mel bands.
    left, right : int
        Video frames of context before and after each frame (``right`` is the lookahead).
    fmin, fmax : float
        The mel bands' range, Hz.
    phones : LinguisticFeatures or None
        Linguistic features to put beside the sound's (fitted on the same utterances), or None.
    normalise : {"corpus", "running"}
        ``corpus``: each band standardised with the training recordings' mean and deviation; ``running``: each
        frame first less the recording's causal running mean (:class:`common.features.mel.RunningMean`, from
        the training recordings' mean), which takes out a microphone's, a room's and a voice's average
        spectrum, then standardised the same way.

    Attributes
    ----------
    mean_, std_ : float arrays ``(n_mels,)``
        Per-band standardisation, from the training recordings.
    prior_ : float array ``(n_mels,)`` or None
        With ``normalise="running"``, the training recordings' mean log-mel frame: the running mean's start.
    n_features_out_ : int
        The sound's numeric columns.
    phones_ : LinguisticFeatures or None
        ``phones``, fitted.

    Examples
    --------
    >>> import numpy as np
    >>> from common.examples import toy_data
    >>> utts, _ = toy_data()
    >>> rng = np.random.default_rng(0)                          # noise for speech: the shapes are the point
    >>> heard = [u.with_audio(rng.normal(0, 1000, int(u.n_frames / u.fps * 16000)).astype(np.int16))
    ...          for u in utts]
    >>> feats = AudioFeatures(left=2, right=2).fit(heard)
    >>> x = feats.transform(heard[:1])[0]
    >>> len(x) == utts[0].n_frames, x.numeric.shape[1], feats.n_features_out_
    (True, 200, 200)
    """

    def __init__(self, n_mels: int = 40, left: int = 7, right: int = 7, fmin: float = 60.0, fmax: float = 7600.0,
                 phones=None, normalise: str = "corpus"):
        self.n_mels = n_mels
        self.left = left
        self.right = right
        self.fmin = fmin
        self.fmax = fmax
        self.phones = phones
        self.normalise = normalise

    def _check_params(self):
        for name in ("n_mels", "left", "right"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < (1 if name == "n_mels" else 0):
                raise VsynthError(f"AudioFeatures: {name} must be a whole number >= {1 if name == 'n_mels' else 0}, "
                                  f"got {v!r}")
        if self.normalise not in ("corpus", "running"):
            raise VsynthError(f"AudioFeatures: normalise must be 'corpus' or 'running', got {self.normalise!r}")
        if not 0 <= self.fmin < self.fmax <= RATE / 2:
            raise VsynthError(f"AudioFeatures: need 0 <= fmin < fmax <= {RATE // 2} Hz, got {self.fmin}, {self.fmax}")

    def fit(self, X, y=None):
        """Check the parameters, learn the per-band mean and deviation, fit ``phones`` (a clone) if given.

        Parameters
        ----------
        X : list of Utterance
            With their recordings.
        y : ignored

        Returns
        -------
        AudioFeatures
            ``self``.

        Raises
        ------
        VsynthError
            For a bad parameter, no utterances, or an utterance without a recording.
        """
        self._check_params()
        X = list(X)
        if not X:
            raise VsynthError("AudioFeatures.fit: no utterances")
        self.prior_ = None
        if self.normalise == "running":            # the running mean starts from the recordings' mean
            self.prior_ = _mean_std([self.frames(u) for u in X])[0]
        self.mean_, self.std_ = _mean_std([self.normalised(u) for u in X])
        self.n_features_out_ = self.n_mels * (self.left + 1 + self.right)
        if self.phones is not None:
            from sklearn.base import clone

            self.phones_ = clone(self.phones).fit(X)
        else:
            self.phones_ = None
        return self

    def get_feature_names_out(self, input_features=None):
        """Column names: ``phones0 ..`` for the linguistic features (if any), then ``mel{band}@{offset:+d}``.

        Parameters
        ----------
        input_features : ignored

        Returns
        -------
        object array of str
        """
        sound = [f"mel{b}@{d:+d}" for d in range(-self.left, self.right + 1) for b in range(self.n_mels)]
        ph = getattr(self, "phones_", None)
        ling = [] if ph is None else [f"phones{k}" for k in range(ph.n_features_)]
        return np.array(ling + sound, dtype=object)


def _mean_std(frames) -> tuple[np.ndarray, np.ndarray]:
    """Per-band mean and deviation (float32) over every row of a list of ``(n, n_mels)`` arrays."""
    total, sq, n = 0.0, 0.0, 0
    for f in frames:
        f = f.astype(np.float64)
        total, sq, n = total + f.sum(0), sq + (f ** 2).sum(0), n + len(f)
    return (total / n).astype(np.float32), np.sqrt(np.maximum(sq / n - (total / n) ** 2, 1e-8)).astype(np.float32)
