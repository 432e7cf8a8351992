"""Audio features (log-mel frames at the video's rate, windows of them) and the system on them, AUDIO_DNN."""

import numpy as np
import pytest

from common.audio import RATE
from common.errors import VsynthError
from common.features.audio import AudioFeatures
from common.features.mel import log_mel, mel_filterbank, to_video_frames, windows


def test_a_tone_lights_its_own_mel_band():
    t = np.arange(RATE) / RATE
    fb = mel_filterbank(40, 512)
    freqs = np.linspace(0, RATE / 2, 257)
    for f0 in (300.0, 1000.0, 4000.0):
        tone = (8000 * np.sin(2 * np.pi * f0 * t)).astype(np.int16)
        mel, times = log_mel(tone)
        assert mel.shape == (len(times), 40) and times[0] == pytest.approx(0.0125)
        band = int(np.argmax(mel[50]))
        assert fb[band, np.argmin(abs(freqs - f0))] > 0.3          # the band whose filter covers the tone


def test_a_burst_lands_on_its_video_frames():
    """Sound in video frames 10-14 of a 25 fps clip (0.40-0.60 s) raises exactly those frames' energy."""
    rng = np.random.default_rng(0)
    x = np.zeros(RATE, np.int16)
    x[int(0.40 * RATE):int(0.60 * RATE)] = rng.normal(0, 4000, int(0.20 * RATE)).astype(np.int16)
    mel, times = log_mel(x)
    frames = to_video_frames(mel, times, 25, 25.0)
    loud = frames.mean(1) > frames.mean(1).min() + 5
    assert np.flatnonzero(loud).tolist() == [10, 11, 12, 13, 14]
    # a video frame no mel frame falls in takes its nearest one
    few = to_video_frames(mel[::10], times[::10], 25, 25.0)
    assert np.isfinite(few).all() and few.shape == (25, 40)


def test_windows_repeat_the_edges():
    f = np.arange(5, dtype=float)[:, None]
    w = windows(f, 2, 1)
    assert w.shape == (5, 4)
    assert w[0].tolist() == [0, 0, 0, 1] and w[4].tolist() == [2, 3, 4, 4]


def _utterances(n=6, seed=0):
    from common.text.frontend import FrontEnd

    rng = np.random.default_rng(seed)
    fe = FrontEnd(fps=25.0)
    out = []
    for k, text in enumerate(["Bob made maps.", "A yellow window.", "Five vivid violets.", "Wow, you owe me.",
                              "Judge the bell.", "Is it easy?"][:n]):
        u = fe(text, id=f"u{k}")
        audio = rng.normal(0, 3000, int(u.n_frames / 25.0 * RATE)).astype(np.int16)
        out.append(u.with_audio(audio))
    return out


def test_features_are_standardised_windows_and_persist(tmp_path):
    from common.persist import load, save

    X = _utterances()
    feats = AudioFeatures(n_mels=20, left=3, right=2).fit(X)
    out = feats.transform(X)
    assert [len(o) for o in out] == [u.n_frames for u in X]
    assert out[0].numeric.shape[1] == feats.n_features_out_ == 20 * 6 and out[0].indices.shape[1] == 0
    allf = np.concatenate([o.numeric[:, 3 * 20:4 * 20] for o in out])          # the centre frame's bands
    assert abs(allf.mean()) < 0.05 and allf.std() == pytest.approx(1.0, abs=0.05)
    assert len(feats.get_feature_names_out()) == feats.n_features_out_
    save(feats, tmp_path / "f.npz")
    back = load(tmp_path / "f.npz")
    assert np.array_equal(back.transform(X[:1])[0].numeric, out[0].numeric)


def test_bad_input_is_named():
    X = _utterances(2)
    with pytest.raises(VsynthError, match="utterance u0: no recording"):
        AudioFeatures().fit([X[0].with_audio(None)])
    with pytest.raises(VsynthError, match="left must be a whole number"):
        AudioFeatures(left=-1).fit(X)
    with pytest.raises(VsynthError, match="fmin < fmax"):
        AudioFeatures(fmin=5000, fmax=100).fit(X)
    with pytest.raises(VsynthError, match="mono int16"):
        X[0].with_audio(np.zeros((10, 2), np.int16))
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        AudioFeatures().transform(X)


@pytest.mark.slow
def test_audio_system_fits_and_predicts():
    """AUDIO_DNN from the registry: sound -> AAM track, one frame per video frame."""
    from reports.systems import EXTRA, estimator, spec, uses_audio

    assert "AUDIO_DNN" in EXTRA and uses_audio(spec("AUDIO_DNN"))
    X = _utterances()
    rng = np.random.default_rng(1)
    y = [rng.normal(size=(u.n_frames, 4)).astype(np.float32) for u in X]
    est = estimator("AUDIO_DNN", hidden=16, n_layers=1, max_epochs=2, random_state=0)
    est.fit(X, y)
    pred = est.predict(X[:2])
    assert [p.shape for p in pred] == [(u.n_frames, 4) for u in X[:2]]
    with pytest.raises(VsynthError, match="no recording"):
        est.predict([X[0].with_audio(None)])


def test_sound_and_aligned_phones_together(tmp_path):
    """AUDIO_PH_DNN: the phones' linguistic features beside the sound's, saved and loaded; a model folder of
    it reads phones, so a recording without a transcript is recognised, not only split at its pauses."""
    from common.features.linguistic import LinguisticFeatures
    from common.persist import load, save
    from reports.systems import EXTRA, estimator

    assert "AUDIO_PH_DNN" in EXTRA
    X = _utterances()
    rng = np.random.default_rng(2)
    y = [rng.normal(size=(u.n_frames, 3)).astype(np.float32) for u in X]
    est = estimator("AUDIO_PH_DNN", hidden=16, n_layers=1, max_epochs=2, random_state=0)
    est.fit(X, y)
    feats = est.steps[0][1]
    seq, = feats.transform(X[:1])
    ling, = LinguisticFeatures(units="ph", context=11).fit(X).transform(X[:1])
    sound, = AudioFeatures().fit(X).transform(X[:1])
    assert np.array_equal(seq.indices, ling.indices) and seq.n_onehot == ling.n_onehot
    assert np.allclose(seq.numeric, np.hstack([ling.numeric, sound.numeric]))
    assert len(feats.get_feature_names_out()) == ling.n_features + sound.n_features
    save(est, tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    assert np.allclose(back.predict(X[:2])[1], est.predict(X[:2])[1])

    from reports.model_folder import TrainedSystem

    system = TrainedSystem({"system": "AUDIO_PH_DNN", "fps": 25.0}, back, None)
    assert system.needs_audio and system.needs_phones
    plain = TrainedSystem({"system": "AUDIO_DNN", "fps": 25.0}, estimator("AUDIO_DNN"), None)
    assert plain.needs_audio and not plain.needs_phones


def test_running_normalisation_streams_as_offline_and_takes_out_the_channel(tmp_path):
    """normalise="running": the stream's rows are the offline rows (to the FFT's rounding), however the
    samples are chunked; and a recording through a fixed filter (a microphone's colour) ends with the features of the
    plain one, where the corpus standardisation keeps the colour."""
    from common.persist import load, save
    from common.speech.perturb import band
    from common.speech.recognise import utterance_from_phones

    X = _utterances()
    feats = AudioFeatures(n_mels=20, left=3, right=1, normalise="running").fit(X)
    assert feats.prior_.shape == (20,)
    long = np.concatenate([u.audio for u in X] * 3)                     # past the running mean's memory
    utt = utterance_from_phones([("ah", 0.0, len(long) / RATE)], 25.0, id="long")
    whole = feats.transform([utt.with_audio(long)])[0].numeric
    stream, rng = feats.stream(25.0), np.random.default_rng(1)
    rows, k = [], 0
    while k < len(long):
        step = int(rng.integers(1, 4000))
        rows += [r for _, r in stream.push(long[k:k + step])]
        k += step
    rows += [r for _, r in stream.finish(utt.n_frames)]
    assert np.allclose(np.stack(rows), whole, rtol=0, atol=1e-4)     # the FFT's rounding, one window or many
    coloured = np.clip(band(long, 300.0, 3400.0, tilt_db_per_octave=-4.0), -32768, 32767).astype(np.int16)
    late = slice(-50, None)
    tinted = feats.transform([utt.with_audio(coloured)])[0].numeric[late]
    fixed = AudioFeatures(n_mels=20, left=3, right=1).fit(X)
    gap_running = np.abs(tinted - whole[late]).mean()
    gap_corpus = np.abs(fixed.transform([utt.with_audio(coloured)])[0].numeric[late]
                        - fixed.transform([utt.with_audio(long)])[0].numeric[late]).mean()
    assert gap_running < 0.5 * gap_corpus
    save(feats, tmp_path / "f.npz")
    assert np.array_equal(load(tmp_path / "f.npz").transform(X[:1])[0].numeric, feats.transform(X[:1])[0].numeric)
    with pytest.raises(VsynthError, match="normalise must be"):
        AudioFeatures(normalise="per-band").fit(X)
