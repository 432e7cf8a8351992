import json

import numpy as np
import pytest

from common.corpus import CorpusError, load_corpus
from common.corpus.builtin import synthesise
from common.corpus.generic import import_folder
from common.corpus.grid import interpolate_gaps
from common.corpus.store import CorpusInfo, CorpusWriter, assign_splits
from common.labels import write_textgrid
from common.lipsync.geometry import lip_aperture
from common.video import write_video


@pytest.fixture(scope="module")
def samples():
    out = []
    for k, text in enumerate(["Bob saw a cat.", "Five thin moons.", "Measure the beige rope."]):
        out.append(synthesise(text, f"u{k}", seed=1, k=k))
    return out


def info():
    return CorpusInfo(name="t", fps=29.97, n_points=34, landmark_groups={"outer_lip": [0, 12],
                      "inner_lip": [12, 20], "jaw": [20, 34]}, image_size=(128, 112))


@pytest.fixture()
def corpus_dir(tmp_path, samples):
    w = CorpusWriter(tmp_path / "c", info())
    for utt, lm, frames, _ in samples:
        w.add(utt, lm, utt.text, frames=frames)
    w.finish()
    return tmp_path / "c"


def test_write_and_load(corpus_dir, samples):
    c = load_corpus(corpus_dir)
    assert c.ids == ["u0", "u1", "u2"] and sum(len(v) for v in c.splits.values()) == 3
    for utt, lm, frames, _ in samples:
        assert c.utterance(utt.id) == utt
        assert np.array_equal(c.landmarks(utt.id), lm)
        dec = c.frames(utt.id)
        assert dec.shape == frames.shape and np.abs(dec.astype(int) - frames).mean() < 2.0
        c.check(utt.id)
    first, again = c.frames("u0"), c.frames("u0")
    # decoded frames are shared between callers, so they are read-only: no caller can change another's
    assert np.array_equal(first, again) and not again.flags.writeable
    with pytest.raises(ValueError):
        again[0, 0, 0] = 0


def test_splits_are_80_10_10_and_stable():
    ids = [f"x{k:03d}" for k in range(200)]
    s = assign_splits(ids)
    assert [len(s[k]) for k in ("train", "val", "test")] == [160, 20, 20]
    assert assign_splits(list(reversed(ids))) == s
    assert not set(s["train"]) & set(s["test"])


def test_missing_video_names_the_utterance(corpus_dir):
    (corpus_dir / "utterances" / "u1" / "video.mp4").unlink()
    with pytest.raises(CorpusError, match="utterance u1: video .* is missing; re-import"):
        load_corpus(corpus_dir).frames("u1")


def test_truncated_landmarks_name_the_utterance(corpus_dir):
    p = corpus_dir / "utterances" / "u2" / "landmarks.npy"
    p.write_bytes(p.read_bytes()[:300])
    with pytest.raises(CorpusError, match="utterance u2: cannot read .*landmarks.npy.*truncated"):
        load_corpus(corpus_dir).landmarks("u2")


def test_landmarks_shorter_than_labels(corpus_dir):
    p = corpus_dir / "utterances" / "u0" / "landmarks.npy"
    np.save(p, np.load(p)[:-3])
    with pytest.raises(CorpusError, match=r"utterance u0: labels cover \d+ frames but the landmark track has"):
        load_corpus(corpus_dir).landmarks("u0")


def test_disagreeing_frame_rate(corpus_dir, samples):
    meta = corpus_dir / "corpus.json"
    data = json.loads(meta.read_text())
    data["fps"] = 25.0
    meta.write_text(json.dumps(data))
    c = load_corpus(corpus_dir)
    with pytest.raises(CorpusError, match="video is 29.97 fps but the corpus is 25 fps"):
        c.check("u0")


def test_not_a_corpus(tmp_path):
    with pytest.raises(CorpusError, match="not found"):
        load_corpus(tmp_path / "nope")
    with pytest.raises(CorpusError, match="no corpus.json"):
        load_corpus(tmp_path)


def test_failed_write_leaves_no_half_utterance(tmp_path, samples):
    utt, lm, frames, _ = samples[0]
    w = CorpusWriter(tmp_path / "c", info())
    bad = frames.copy().astype(np.float32)
    with pytest.raises(Exception):
        w.add(utt, lm, "x", frames=bad)
    assert list((tmp_path / "c" / "utterances").iterdir()) == []
    with pytest.raises(CorpusError, match="landmarks have shape"):
        w.add(utt, lm[:-1], "x", frames=frames)
    (tmp_path / "c" / "utterances" / ".u9.abc.tmp").mkdir()
    CorpusWriter(tmp_path / "c", info())
    assert list((tmp_path / "c" / "utterances").iterdir()) == []


def test_interpolate_gaps():
    lm = np.arange(10 * 2 * 2, dtype=np.float32).reshape(10, 2, 2)
    holey = lm.copy()
    holey[3:5] = np.nan
    assert np.allclose(interpolate_gaps(holey, 2, "x"), lm)
    holey[0] = np.nan
    assert np.allclose(interpolate_gaps(holey, 2, "x")[0], lm[1])
    holey[5:9] = np.nan
    with pytest.raises(CorpusError, match="utterance x: frames 3-8 .* more than --max-gap 2"):
        interpolate_gaps(holey, 2, "x")


def test_lip_aperture_orders_open_and_closed(samples):
    utt, lm, _, params = samples[0]
    ap = lip_aperture(lm, info().landmark_groups)
    assert np.corrcoef(ap, params[:, 1] * (0.15 + params[:, 0]))[0, 1] > 0.8


def _user_folder(tmp_path, samples):
    src = tmp_path / "src"
    src.mkdir()
    for utt, lm, frames, _ in samples:
        write_video(src / f"{utt.id}.mp4", frames, 29.97)
        write_textgrid(utt, src / f"{utt.id}.TextGrid")
        np.savetxt(src / f"{utt.id}.csv", lm.reshape(len(lm), -1), delimiter=",",
                   header=",".join(f"x{k},y{k}" for k in range(34)), comments="")
    return src


def test_generic_import(tmp_path, samples):
    src = _user_folder(tmp_path, samples)
    c, report = import_folder(src, tmp_path / "out", groups={"outer_lip": [0, 12], "inner_lip": [12, 20]})
    assert report["imported"] == 3 and c.info.fps == 29.97
    assert c.utterance("u1").phones == samples[1][0].phones
    assert np.allclose(c.landmarks("u1"), samples[1][1], atol=1e-4)


def test_generic_import_bad_input(tmp_path, samples):
    src = _user_folder(tmp_path, samples)
    (src / "u1.mp4").unlink()
    with pytest.raises(CorpusError, match="utterance u1: no video"):
        import_folder(src, tmp_path / "out")
    c, report = import_folder(src, tmp_path / "out2", skip_bad=True)
    assert [s["id"] for s in report["skipped"]] == ["u1"] and c.ids == ["u0", "u2"]
    write_video(src / "u1.mp4", samples[1][2], 25.0)
    with pytest.raises(CorpusError, match="utterance u1: video is 25 fps but earlier videos are 29.97 fps"):
        import_folder(src, tmp_path / "out3")
    write_video(src / "u1.mp4", samples[1][2], 29.97)
    lines = (src / "u2.csv").read_text().splitlines()
    (src / "u2.csv").write_text("\n".join(lines[:-1] + [lines[-1][:40]]) + "\n")
    with pytest.raises(CorpusError, match=r"u2.csv:\d+: utterance u2: expected 68 values"):
        import_folder(src, tmp_path / "out4")


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_grid_import_refuses_a_bad_worker_count_before_anything_is_written(tmp_path, jobs):
    from common.corpus.grid import import_grid

    with pytest.raises(CorpusError, match=f"jobs must be .*; got {jobs!r}"):
        import_grid(tmp_path, tmp_path / "out", jobs=jobs)
    assert not (tmp_path / "out").exists()


def test_grid_import(tmp_path, grid_dir):
    from common.corpus.grid import import_grid
    from common.labels import read_grid_align

    lms = np.load(grid_dir / "landmarks.npz")
    holey = next(k for k in sorted(lms.files) if np.isnan(lms[k]).any())
    ids = ["bbaf2n", "lgaz8p", holey]
    c, report = import_grid(grid_dir, tmp_path / "g", jobs=1, ids=ids)
    assert report["imported"] + report["excluded"] == 3 and report["fallback"] == 0
    for uid in c.ids:
        utt = c.utterance(uid)
        words = [w for w in read_grid_align(grid_dir / "align" / f"{uid}.align") if not w.is_pause]
        assert [w.label for w in utt.words] == [w.word for w in words]
        for w, g in zip(utt.words, words):  # phone timing stays inside GRID's own word boundaries
            assert abs(w.start - g.start * 25) <= 1 and abs(w.end - g.end * 25) <= 1
        assert np.isfinite(c.landmarks(uid)).all() and c.landmarks(uid).shape[1:] == (67, 2)
        assert c.frames(uid).shape[1:] == (288, 360, 3) and c.audio(uid).size > 40000
        c.check(uid)
    f = [p.label for p in c.utterance("bbaf2n").phones]
    assert f == "sil b ih n b l uw ae t eh f t uw n aw sil".split()
    assert set(c.info.landmark_groups) == {"outer_lip", "inner_lip", "jaw", "reference"}
    log = json.loads((tmp_path / "g" / "import_log.json").read_text())
    assert {e["id"] for e in log["excluded"]} | set(c.ids) == set(ids)


def test_tracker_on_grid_clips(tmp_path, grid_dir):
    """MediaPipe (the optional extra) tracks GRID clips as GRID's own landmarks were made, with depth, and the
    generic importer stores both."""
    pytest.importorskip("mediapipe", reason="the tracker needs the optional extra: pip install 'vsynth[track]'")
    import shutil

    from common.corpus.generic import track_mediapipe
    from common.corpus.grid import import_clip
    from common.labels import write_textgrid
    from common.text.lexicon import Lexicon
    from common.video import read_video

    lms = np.load(grid_dir / "landmarks.npz")
    for uid in ("bbaf2n", "lgaz8p"):
        frames = read_video(grid_dir / "video" / f"{uid}.mp4", gray=False)
        lm, depth = track_mediapipe(frames)
        ok = np.isfinite(lms[uid]).all((1, 2))
        err = np.linalg.norm(lm[ok] - lms[uid][ok], axis=-1)
        assert np.median(err) < 0.5 and np.isfinite(depth[ok]).all()
        # the nose tip is nearer the camera than the ears
        assert (depth[ok][:, 61] > depth[ok][:, [40, 60]].max(1)).mean() > 0.9
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(grid_dir / "video" / "bbaf2n.mp4", src / "bbaf2n.mp4")
    utt, _, _, _ = import_clip(grid_dir, "bbaf2n", lms["bbaf2n"], Lexicon())
    write_textgrid(utt, src / "bbaf2n.TextGrid")
    corpus, report = import_folder(src, tmp_path / "out", track=True)
    assert report["imported"] == 1 and corpus.info.landmark_groups["reference"] == [61, 67]
    assert corpus.landmarks("bbaf2n").shape == (75, 67, 2) and corpus.depth("bbaf2n").shape == (75, 67)


def test_tracker_missing_names_the_fix(tmp_path, monkeypatch):
    import builtins

    from common.corpus.generic import track_mediapipe

    real = builtins.__import__

    def no_mediapipe(name, *a, **k):
        if name == "mediapipe":
            raise ImportError(name)
        return real(name, *a, **k)
    monkeypatch.setattr(builtins, "__import__", no_mediapipe)
    with pytest.raises(CorpusError, match=r"utterance u9: landmark tracking needs MediaPipe.*vsynth\[track\]"):
        track_mediapipe(np.zeros((2, 8, 8, 3), np.uint8), where="utterance u9")


def test_a_damaged_track_cache_is_projected_again(small_corpus, small_aam, isolated_cache):
    from common.corpus.cache import corpus_tracks

    ids = small_corpus.split("val")
    first = corpus_tracks(small_corpus, small_aam, ids, log=lambda *a: None, cache=isolated_cache)
    (path,) = (isolated_cache / "tracks").glob("*.npz")
    path.write_bytes(path.read_bytes()[:100])                 # truncated
    again = corpus_tracks(small_corpus, small_aam, ids, log=lambda *a: None, cache=isolated_cache)
    assert all(np.array_equal(first[u], again[u]) for u in ids) and path.is_file()
