"""Lip-sync for animation: mouth shapes from geometry, Rhubarb's file layouts, ARKit blendshapes, phone
recognition without a transcript, espeak-ng's own timing, and the batch command."""

import json
from xml.etree import ElementTree

from pathlib import Path

import numpy as np
import pytest

from common.errors import LipSyncError
from common.lipsync import exporters as lf
from common.lipsync.blendshapes import blendshapes
from common.lipsync.geometry import geometry
from common.lipsync.shapes import SHAPES, cues, frame_shapes

GROUPS = {"outer_lip": [0, 12], "inner_lip": [12, 20], "jaw": [20, 31]}


def mouth(gap=0.5, width=1.0, lower_thick=8.0, jaw=0.0, smile=0.0):
    """A synthetic mouth (outer lip 12, inner lip 8, jaw 11 points), 40 px wide at rest, y down: ``gap`` the
    inner-lip gap (px), ``width`` a factor on the width, ``lower_thick`` the lower lip's height (8 at rest),
    ``jaw`` the chin's drop, ``smile`` the corners' rise (px)."""
    W = 40.0 * width
    a = np.linspace(0, np.pi, 7)
    up_x, up_y = -W / 2 * np.cos(a), -(gap / 2 + 7) * np.sin(a)
    lo_x, lo_y = W / 2 * np.cos(a[1:-1]), (gap / 2 + lower_thick) * np.sin(a[1:-1])
    outer = np.stack([np.concatenate([up_x, lo_x]), np.concatenate([up_y, lo_y])], 1)
    outer[[0, 6], 1] -= smile
    b = np.linspace(0, np.pi, 5)
    iu = np.stack([-0.4 * W * np.cos(b), -gap / 2 * np.sin(b)], 1)
    il = np.stack([0.4 * W * np.cos(b[1:-1]), gap / 2 * np.sin(b[1:-1])], 1)
    inner = np.concatenate([iu, il])
    c = np.linspace(-np.pi / 2, np.pi / 2, 11)
    jawpts = np.stack([30 * np.sin(c), 10 + (20 + jaw) * np.cos(c)], 1)
    return np.concatenate([outer, inner, jawpts]) + [100, 100]


REST = mouth()


def shape_of(**kw):
    g = geometry(mouth(**kw)[None], GROUPS, REST)
    return frame_shapes(g)[0]


def test_a_shape_per_geometry():
    assert shape_of(gap=0.3) == "A"                                    # lips together
    assert shape_of(gap=0.3, lower_thick=3.0) == "G"                   # the lower lip tucked under the teeth
    assert shape_of(gap=2.5) == "B"                                    # slightly open
    assert shape_of(gap=4.0, jaw=4) == "C"                             # open
    assert shape_of(gap=8.0, jaw=10) == "D"                            # wide open
    assert shape_of(gap=3.0, width=0.9) == "E"                         # slightly rounded
    assert shape_of(gap=2.0, width=0.8) == "F"                         # puckered
    g = geometry(np.stack([mouth(gap=0.3), mouth(gap=2.5), mouth(gap=2.5), mouth(gap=2.5)]), GROUPS, REST)
    assert frame_shapes(g, ["sil", "l", "l", "ah"]) == ["X", "H", "H", "B"]   # X in pauses, H on a long l


def test_hold_rule_merges_short_runs_but_keeps_closures():
    shapes = list("BBBBDBBBBAABBCC")
    c = cues(shapes, 25.0, min_cue=0.06)                           # 0.06 s = 2 frames at 25 fps
    labels = [s for _, _, s in c]
    assert "D" not in labels                                          # a one-frame D is absorbed
    assert "A" in labels                                              # the closure stays
    assert c[0][0] == 0 and c[-1][1] == pytest.approx(15 / 25)
    assert all(a[1] == b[0] for a, b in zip(c, c[1:]))


@pytest.mark.parametrize("fmt", ["tsv", "json", "xml", "dat"])
def test_formats_parse_back_and_keep_the_cue_times(fmt):
    c = [(0.0, 0.12, "X"), (0.12, 0.36, "D"), (0.36, 0.48, "C"), (0.48, 0.6, "B"), (0.6, 0.84, "A"),
         (0.84, 1.0, "X")]
    text = lf.export_cues(c, fmt, sound_file="hi.wav", duration=1.0)
    back = lf.read_cues(text, fmt)
    tol = 1 / 24 + 1e-9 if fmt == "dat" else 0.011
    assert [s for *_, s in back] == [s for *_, s in c]
    assert all(abs(a[0] - b[0]) <= tol and abs(a[1] - b[1]) <= tol for a, b in zip(back, c))
    if fmt == "tsv":      # Rhubarb's layout: "start<TAB>shape" lines, the last at the end with X
        lines = text.splitlines()
        assert lines[0] == "0.00\tX" and lines[-1] == "1.00\tX" and all(ln.count("\t") == 1 for ln in lines)
    if fmt == "json":
        doc = json.loads(text)
        assert doc["metadata"] == {"soundFile": "hi.wav", "duration": 1.0}
        assert set(doc["mouthCues"][0]) == {"start", "end", "value"}
    if fmt == "xml":
        root = ElementTree.fromstring(text)
        assert root.tag == "rhubarbResult" and root.find("metadata/duration").text == "1.00"
        assert root.find("mouthCues/mouthCue").attrib == {"start": "0.00", "end": "0.12"}
    if fmt == "dat":
        lines = text.splitlines()
        assert lines[0] == "MohoSwitch1" and lines[1] == "1 X" and lines[-1].endswith(" X")
        frames = [int(ln.split()[0]) for ln in lines[1:]]
        assert frames == sorted(set(frames))
        blair = lf.export_cues(c, "dat", preston_blair=True)
        assert "MBP" in blair and "AI" in blair and "rest" in blair
    with pytest.raises(LipSyncError, match="between 24 and 100"):
        lf.export_cues(c, "dat", dat_fps=12)


def test_dat_cues_in_one_moho_frame_keep_the_later_shape_and_closures():
    # a 40 ms closure and the wide-open vowel after it start in the same 24 fps frame: the closure keeps
    # that frame and the vowel follows (it used to be dropped, leaving the mouth closed through it)
    c = [(0.0, 0.5, "X"), (0.5, 0.54, "A"), (0.54, 1.2, "D"), (1.2, 1.5, "X")]
    assert lf.export_cues(c, "dat", duration=1.5).split("\n")[1:-1] == ["1 X", "13 A", "14 D", "29 X", "37 X"]
    # two open shapes in one frame: the later one is shown
    c = [(0.0, 0.5, "X"), (0.5, 0.52, "C"), (0.52, 1.2, "D"), (1.2, 1.5, "X")]
    assert [s for *_, s in lf.read_cues(lf.export_cues(c, "dat", duration=1.5), "dat")] == ["X", "D", "X"]


def test_blendshapes_stay_in_range_and_jaw_open_rises_with_the_opening():
    frames = np.stack([mouth(gap=g, jaw=j) for g, j in zip(np.linspace(0.3, 10, 12), np.linspace(0, 12, 12))] +
                      [mouth(width=0.8, gap=2), mouth(smile=4), mouth(lower_thick=3)])
    w = blendshapes(geometry(frames, GROUPS, REST))
    for name in ("jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthPressLeft", "mouthPressRight",
                 "mouthSmileLeft", "mouthSmileRight",
                 "mouthStretchLeft", "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthLowerDownLeft",
                 "mouthLowerDownRight", "mouthUpperUpLeft", "mouthUpperUpRight"):
        assert (w[name] >= 0).all() and (w[name] <= 1).all(), name
    assert np.all(np.diff(w["jawOpen"][:12]) >= 0) and w["jawOpen"][11] > w["jawOpen"][0] + 0.3
    assert w["mouthPucker"][12] > 0.3 and w["mouthSmileLeft"][13] > 0.3 and w["mouthRollLower"][14] > 0.3
    csv = lf.export_blendshapes(w, 30.0, "csv").splitlines()
    assert csv[0].startswith("frame,time,jawOpen") and len(csv) == len(frames) + 1
    assert json.loads(lf.export_blendshapes(w, 30.0, "json"))["names"][0] == "jawOpen"


def test_blendshapes_are_zero_at_rest_and_closures_close():
    """Measured against the rest pose, rest weighs 0 on every shape; lips shut over a dropped jaw drive
    mouthClose; shut and thinned lips drive mouthPress."""
    w = blendshapes(geometry(REST[None], GROUPS, REST))
    assert all(float(v[0]) == 0.0 for v in w.values()), {k: float(v[0]) for k, v in w.items() if v[0]}
    w = blendshapes(geometry(np.stack([mouth(gap=0.1, jaw=6), mouth(gap=8, jaw=6),
                                             mouth(gap=0.1, lower_thick=5)]), GROUPS, REST))
    assert w["mouthClose"][0] > 0.5 and w["mouthClose"][1] == 0            # shut over an open jaw; open
    assert w["mouthPressLeft"][2] > 0.2 and w["mouthPressLeft"][1] == 0 and w["mouthPressRight"][2] > 0.2


def test_live_link_face_csv():
    """Live Link Face's layout: Timecode, BlendShapeCount (61), the 52 ARKit columns in its order (ours where
    we model them, else 0), 9 head and eye angles; timecode HH:MM:SS:FF.mmm at a whole frame rate."""
    n = 70
    w = {"jawOpen": np.linspace(0, 1, n), "mouthClose": np.full(n, 0.25)}
    lines = lf.export_blendshapes(w, 30.0, "livelinkface").splitlines()
    head = lines[0].split(",")
    assert head[:4] == ["Timecode", "BlendShapeCount", "EyeBlinkLeft", "EyeLookDownLeft"]
    assert head[19:22] == ["JawOpen", "MouthClose", "MouthFunnel"] and head[-1] == "RightEyeRoll"
    assert len(head) == 63 and len(lines) == n + 1
    row = lines[65].split(",")
    assert row[0] == "00:00:02:04.000" and row[1] == "61" and len(row) == 63
    assert float(row[19]) == pytest.approx(64 / 69, abs=1e-7) and row[20] == "0.25000000"
    assert all(float(v) == 0 for k, v in enumerate(row[2:]) if k + 2 not in (19, 20))
    assert lf.timecode(30 * 3725 + 7, 30) == "01:02:05:07.000"
    with pytest.raises(LipSyncError, match="whole number of frames"):
        lf.export_blendshapes(w, 29.97, "livelinkface")
    with pytest.raises(LipSyncError, match="not ARKit"):
        lf.export_blendshapes({"mouthWobble": np.zeros(3)}, 30.0, "livelinkface")
    for fmt in ("csv", "json", "livelinkface"):                       # bad input: an error that says what is wrong
        with pytest.raises(LipSyncError, match="no blendshape weights"):
            lf.export_blendshapes({}, 30.0, fmt)
        with pytest.raises(LipSyncError, match="different lengths: jawOpen 70, mouthClose 3"):
            lf.export_blendshapes({"jawOpen": w["jawOpen"], "mouthClose": np.zeros(3)}, 30.0, fmt)
    with pytest.raises(LipSyncError, match="no MohoSwitch1 header"):
        lf.read_cues("", "dat")


def test_resampling_interpolates():
    v = np.array([0.0, 1.0, 0.0, 1.0])
    assert lf.interpolate_frames(v, 25, 50).tolist() == [0, 0.5, 1, 0.5, 0, 0.5, 1, 1]   # 0.16 s either way
    assert len(lf.interpolate_frames(np.zeros(75), 25, 60)) == 180
    assert lf.interpolate_frames(v, 25, 25).tolist() == v.tolist()
    pts = np.arange(12, dtype=float).reshape(3, 2, 2)
    assert lf.interpolate_frames(pts, 10, 20)[1].tolist() == [[2, 3], [4, 5]]


def test_recognised_phones_time_an_utterance(grid_dir):
    from common.speech.recognise import recognise_phones, utterance_from_phones
    from common.audio import read_audio

    samples = read_audio(grid_dir / "video" / "bbaf2n.mp4")
    segs = recognise_phones(samples, "bbaf2n")
    assert segs[0][1] == 0 and segs[-1][2] == pytest.approx(len(samples) / 16000)
    assert sum(p != "sil" for p, _, _ in segs) >= 8
    utt = utterance_from_phones(segs, 25.0, id="bbaf2n")
    assert utt.n_frames == int(np.ceil(len(samples) / 16000 * 25)) and len(utt.words) >= 1


def test_recognised_runs_of_very_short_phones_still_get_a_frame_each():
    # 34 recognised segments of 10-30 ms in one second: more than its 25 frames; the shortest are merged
    from common.speech.recognise import utterance_from_phones

    segs = [("sil", 0.0, 0.03)] + [("aa" if i % 2 else "m", 0.03 * i, 0.03 * (i + 1)) for i in range(1, 33)]
    utt = utterance_from_phones(segs + [("sil", 0.99, 1.0)], 25.0)
    assert utt.n_frames == 25 and len(utt.phones) == 25 and all(p.n_frames == 1 for p in utt.phones)


def test_recognition_refuses_silence():
    from common.speech.recognise import RecognitionError, recognise_phones

    with pytest.raises(RecognitionError, match="no speech was recognised|too short"):
        recognise_phones(np.zeros(16000, np.int16), "quiet.wav")


from common.speech import espeak  # noqa: E402  (the ctypes library loads on first use)

SPOKEN = (Path(__file__).parent / "data" / "speech.txt").read_text().strip()     # the committed recording's line


@pytest.fixture(scope="module")
def has_espeak():
    if not espeak.available():
        pytest.skip("espeak-ng is not installed (apt-get install espeak-ng)")


SENTENCES = ["Steve collects rare and novel coins.", "The quick brown fox jumps over the lazy dog.",
             "She sells sea shells by the sea shore.", "Collects, projects, and objects.", "Hello world!",
             "Psychology and rhythm matter most.", "Nobody knew why seven strange birds flew over London.",
             "Please call Stella at 3:30 on the 21st of March.", "Zebras quietly vexed the jumping wizard.",
             "Thousands gathered in extraordinary numbers.", "Bob made maps for Pam.", "Five vivid violets.",
             "Wow, you owe me two.", "Is it easy to eat?", "Arthur and Ruth went north.", "Judge the church bell.",
             "Thirty-three thousand things.", "A yellow window.", "Measure the pleasure of leisure.",
             "Queue up, you two, at noon."]


def test_espeak_timing_for_twenty_sentences(has_espeak):
    """Every sentence is timed by espeak-ng's own events (no alignment, so no fallback): the speech phones
    start within one video frame of espeak's phoneme events."""
    fps = 29.97
    for text in SENTENCES:
        samples, rate, events = espeak.synthesise(text)
        utt, audio = espeak.from_events(text, samples, rate, events, fps)
        ph = [(t, name) for kind, t, name in events if kind == "phoneme"]
        # the phonemes espeak gives time to (some events come twice at one instant)
        heard = np.array([t for (t, name), (t2, _) in zip(ph, ph[1:] + [(np.inf, "")])
                          if t2 > t and espeak._arpabet(name) not in ("sp", "sil", None)])
        starts = np.array([p.start for p in utt.phones if p.label not in ("sil", "sp")]) / fps
        assert len(starts) == len(heard), text
        assert np.all(np.abs(starts - heard) <= 1 / fps), text
        assert abs(len(audio) / 16000 - utt.duration) < 1 / fps and len(utt.words) >= 1


def test_espeak_words_of_text_beyond_ascii(has_espeak):
    """espeak-ng counts text positions in characters: words after an accented letter keep their own text
    (slicing the UTF-8 bytes shifted every later word and could lose one)."""
    utt, _ = espeak.utterance("café naïve dog", 29.97)
    assert [w.label for w in utt.words] == ["café", "naïve", "dog"]


@pytest.fixture(scope="module")
def model(tiny_model):
    return tiny_model


def test_lipsync_command_on_a_recording(model, speech, tmp_path, capsys):
    """A batch of three files: the committed recording twice (one with its transcript, one without) and a file
    that is not audio, which is reported while the others are written."""
    from common.audio import write_wav
    from reports.cli import main

    for k in (0, 1):
        write_wav(tmp_path / f"s{k}.wav", speech, 16000)
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "s0.txt").write_text(SPOKEN)
    (tmp_path / "junk.wav").write_text("not audio")
    files = [str(tmp_path / n) for n in ("s0.wav", "s1.wav", "junk.wav")]
    out = tmp_path / "out"
    assert main(["lipsync", *files, "--format", "json", "-o", str(out), "--model", str(model),
                 "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 2
    text = capsys.readouterr()
    assert "timing from forced alignment" in text.out and "timing from phone recognition" in text.out
    assert "junk.wav: not an audio file" in text.err and "lip-synced 2 of 3 files" in text.out
    for k in (0, 1):
        doc = json.loads((out / f"s{k}.json").read_text())
        assert doc["mouthCues"][0]["start"] == 0 and {c["value"] for c in doc["mouthCues"]} <= set(SHAPES)
    for fmt, name in (("csv", "b.csv"), ("landmarks", "p.json"), ("dat", "m.dat"), ("livelinkface", "l.csv")):
        assert main(["lipsync", files[1], "--format", fmt, "-o", str(tmp_path / name), "--model", str(model),
                     "--fps", "30", "--no-progress"]) == 0
    assert (tmp_path / "b.csv").read_text().startswith("frame,time,jawOpen")
    pts = json.loads((tmp_path / "p.json").read_text())
    assert pts["layout"]["outer_lip"] == [0, 12] and len(pts["points"][0]) == 34 and pts["image_size"] == [128, 112]
    assert (tmp_path / "m.dat").read_text().startswith("MohoSwitch1\n1 ")
    llf = (tmp_path / "l.csv").read_text().splitlines()
    assert llf[0].startswith("Timecode,BlendShapeCount,EyeBlinkLeft,") and llf[1].startswith("00:00:00:00.000,61,")
    assert llf[2].startswith("00:00:00:01.000,61,")                     # at --fps 30


def test_a_16k_mono_wav_reads_as_ffmpeg_decodes_it(tmp_path, monkeypatch):
    """The 16 kHz mono 16-bit WAV that lip-sync is usually given is read without ffmpeg, to the same samples
    ffmpeg's decoding gives (the same samples in an mp4's AAC are not bit-exact, so a FLAC copy is the check);
    a stereo or 8 kHz WAV still goes through ffmpeg and is mixed down and resampled."""
    import subprocess
    import wave

    from common.audio import audio_info, ffmpeg_exe, read_audio, write_wav

    rng = np.random.default_rng(3)
    x = np.clip(rng.normal(0, 6000, 16000), -32768, 32767).astype(np.int16)
    x[:3] = (-32768, 32767, 0)
    write_wav(tmp_path / "a.wav", x, 16000)
    subprocess.run([ffmpeg_exe(), "-v", "error", "-i", str(tmp_path / "a.wav"), str(tmp_path / "a.flac")], check=True)
    assert audio_info(tmp_path / "a.wav") == audio_info(tmp_path / "a.flac") == {"rate": 16000, "channels": 1}
    assert np.array_equal(read_audio(tmp_path / "a.wav"), x)
    assert np.array_equal(read_audio(tmp_path / "a.flac"), x)
    with monkeypatch.context() as m:                                      # and without starting ffmpeg
        m.setattr("common.video.ffmpeg_exe", lambda: pytest.fail("ffmpeg started for a 16 kHz mono WAV"))
        assert np.array_equal(read_audio(tmp_path / "a.wav"), x) and audio_info(tmp_path / "a.wav")["rate"] == 16000
    with wave.open(str(tmp_path / "st.wav"), "wb") as f:                 # the same sound on both channels
        f.setnchannels(2), f.setsampwidth(2), f.setframerate(16000)
        f.writeframes(np.repeat(x, 2).astype("<i2").tobytes())
    assert audio_info(tmp_path / "st.wav") == {"rate": 16000, "channels": 2}
    mixed = read_audio(tmp_path / "st.wav")                          # ffmpeg's down-mix (its own gain)
    assert len(mixed) == len(x) and np.corrcoef(mixed[3:], x[3:])[0, 1] > 0.99
    write_wav(tmp_path / "lo.wav", x[::2], 8000)
    assert audio_info(tmp_path / "lo.wav")["rate"] == 8000 and len(read_audio(tmp_path / "lo.wav")) == 16000


def test_bad_recordings(model, tmp_path):
    from common.errors import VsynthError
    from common.audio import write_wav
    from common.lipsync.recording import read_speech

    write_wav(tmp_path / "quiet.wav", np.zeros(16000, np.int16), 16000)
    with pytest.raises(VsynthError, match="quiet.wav: the recording is silent"):
        read_speech(tmp_path / "quiet.wav")
    t = np.arange(44100) / 44100
    loud = np.clip(3 * np.sin(2 * np.pi * 220 * t), -1, 1)
    write_wav(tmp_path / "loud.wav", loud, 44100)
    _, notes = read_speech(tmp_path / "loud.wav")
    assert any("resampled from 44100 Hz" in n for n in notes) and any("clipped" in n for n in notes)
    from reports.lipsync.batch import run
    from reports.lipsync.options import Options

    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    for d in ("a", "b"):
        write_wav(tmp_path / d / "x.wav", loud, 44100)
    with pytest.raises(VsynthError, match="would both be written to"):
        run([tmp_path / "a" / "x.wav", tmp_path / "b" / "x.wav"], model, tmp_path / "o", Options("tsv"),
            progress=False)
    with pytest.raises(VsynthError, match="--text-dir .*: no such folder"):
        run([tmp_path / "a" / "x.wav"], model, tmp_path / "o", Options("tsv"), text_dir=tmp_path / "none",
            progress=False)
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "x.txt").write_bytes(b"\xff\xfe bad")
    res = run([tmp_path / "a" / "x.wav"], model, tmp_path / "o", Options("tsv"), text_dir=tmp_path / "t",
              progress=False)
    assert "x.txt: the transcript is not UTF-8 text" in res[0]["error"]


def test_blendshape_rest_is_the_mouth_in_the_pauses():
    """The rest pose of a recording is the median predicted shape over its pauses of 0.1 s or more, so the
    mouth between sentences weighs 0; a pause shorter than that does not count."""
    from common.speech.recognise import utterance_from_phones
    from reports.lipsync.outputs import rest_shape
    from reports.lipsync.timing import Timed

    utt = utterance_from_phones([("sil", 0.0, 0.4), ("b", 0.4, 0.48), ("sil", 0.48, 0.52), ("aa", 0.52, 0.8),
                                 ("sil", 0.8, 1.2)], 25.0)
    timed = Timed(utt, "the test's phones")
    pause = timed.long_pauses()
    assert pause[:10].all() and pause[20:].all() and not pause[10:20].any()
    frames = np.stack([mouth(gap=0.8)] * 10 + [mouth(gap=g, jaw=6) for g in np.linspace(2, 9, 10)] +
                      [mouth(gap=0.8)] * 10)
    rest = rest_shape(None, frames, timed)
    w = blendshapes(geometry(frames, GROUPS, rest))
    assert all(np.median(v[pause]) == 0 for v in w.values())
    assert w["jawOpen"][15] > 0.3


@pytest.mark.slow
def test_the_bundled_espeak_speaks():
    """The espeakng-loader wheel's libespeak-ng (vsynth[speech], what ``make demo`` installs) speaks with its
    own data, chosen where the system has no library (here forced by VSYNTH_ESPEAK_LIBRARY, in a fresh
    process: one process loads one libespeak-ng)."""
    import os
    import subprocess
    import sys

    loader = pytest.importorskip("espeakng_loader", reason="vsynth[speech] is not installed")
    code = ("from common.speech import espeak; u, a = espeak.utterance('Hello world.', 25.0); "
            "print(espeak.library_path, len(a), ' '.join(p.label for p in u.phones))")
    env = dict(os.environ, VSYNTH_ESPEAK_LIBRARY=loader.get_library_path())
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    lib, n, *phones = r.stdout.split()
    assert lib == loader.get_library_path() and int(n) > 8000
    assert "hh" in phones and "l" in phones and "w" in phones
    env["VSYNTH_ESPEAK_LIBRARY"] = "/nowhere/libespeak-ng.so"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr                       # falls back to the bundled one
    assert r.stdout.split()[0] == loader.get_library_path()


def test_pauses_from_the_sound_energy():
    """For a system on the sound itself: 0.5 s of silence, 1 s of noise, 0.3 s of silence, 0.5 s of noise,
    0.05 s of silence, 0.4 s of noise, 0.5 s of silence -> pauses where the silences of 0.1 s or more are."""
    from common.errors import VsynthError
    from common.lipsync.pauses import pauses_from_energy
    from reports.lipsync.timing import Timed

    rng = np.random.default_rng(0)
    parts = [(0.5, 0), (1.0, 3000), (0.3, 0), (0.5, 3000), (0.05, 0), (0.4, 3000), (0.5, 0)]
    x = np.concatenate([rng.normal(0, a, int(d * 16000)) if a else rng.normal(0, 3, int(d * 16000))
                        for d, a in parts]).astype(np.int16)
    utt = pauses_from_energy(x, 25.0, "x.wav")
    labels = [(p.label, p.start, p.end) for p in utt.phones]
    assert [lab for lab, _, _ in labels] == ["sil", "ah", "sil", "ah", "sil"]      # the 50 ms gap is no pause
    bounds = [labels[1][1], labels[2][1], labels[2][2], labels[-1][1]]       # 0.5, 1.5, 1.8, 2.75 s at 25 fps
    assert all(abs(b - t) <= 1 for b, t in zip(bounds, (12.5, 37.5, 45, 68.75))), labels
    pause = Timed(utt, "energy").long_pauses()
    assert pause[:12].all() and not pause[14:37].any()
    with pytest.raises(VsynthError, match="x.wav: no speech"):
        pauses_from_energy(np.zeros(16000, np.int16), 25.0, "x.wav")
    # a line trimmed to its speech (no floor far below it) has no pauses, not false ones in its quiet sounds
    trimmed = (rng.normal(0, 1, 32000) * np.repeat(rng.uniform(800, 4000, 40), 800)).astype(np.int16)
    assert [p.label for p in pauses_from_energy(trimmed, 25.0, "t.wav").phones] == ["ah"]


def test_by_default_a_transcript_picks_the_shipped_model_that_reads_it(speech, tmp_path, capsys):
    """No --model: a recording with a transcript goes to AUDIO_PH_DNN (the sound and the aligned phones),
    one without to the model on the sound alone."""
    from common.audio import write_wav
    from reports.cli import main
    from reports.lipsync.build import SHIPPED
    from reports.lipsync.defaults import SOUND_DIR as SHIPPED_DIR
    from reports.lipsync.defaults import TEXT_DIR

    for k in (0, 1):
        write_wav(tmp_path / f"s{k}.wav", speech, 16000)
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "s0.txt").write_text(SPOKEN)
    assert main(["lipsync", str(tmp_path / "s0.wav"), str(tmp_path / "s1.wav"), "--format", "tsv", "-o",
                 str(tmp_path / "out"), "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 0
    lines = {ln.split(" -> ")[0].rsplit("/", 1)[-1]: ln for ln in capsys.readouterr().out.splitlines() if " -> " in ln}
    assert f"{SHIPPED[TEXT_DIR.name]}, timing from forced alignment" in lines["s0.wav"]
    assert f"{SHIPPED[SHIPPED_DIR.name]}, timing from the sound itself" in lines["s1.wav"]
    # a transcript that does not fit is a hint, as Rhubarb's dialog is: said, and the sound times the file
    (tmp_path / "texts" / "s1.txt").write_text("Please call Stella at noon on the first of March, she said.")
    assert main(["lipsync", str(tmp_path / "s1.wav"), "--format", "tsv", "-o", str(tmp_path / "one.tsv"),
                 "--text-dir", str(tmp_path / "texts"), "--no-progress"]) == 0
    line = capsys.readouterr().out
    assert "the transcript does not fit the recording" in line and "the sound alone times it" in line
    assert f"{SHIPPED[SHIPPED_DIR.name]}, timing from the sound itself" in line
    assert (tmp_path / "one.tsv").read_text().startswith("0.00\t")


@pytest.mark.parametrize("click, splits", [(120, False), (1000, True)])
def test_a_faint_click_in_a_pause_leaves_it_a_pause(click, splits):
    """A 50 ms click in a 0.6 s pause, rising less than PAUSE_PEAK_DB over the pause threshold (a breath, a
    lip smack), is not speech; a loud one is, and cuts the pause in two."""
    from common.lipsync.pauses import PAUSE_PEAK_DB, pauses_from_energy

    assert PAUSE_PEAK_DB > 0
    rng = np.random.default_rng(1)
    parts = [(0.3, 3), (0.8, 3000), (0.3, 3), (0.05, click), (0.3, 3), (0.8, 3000), (0.3, 3)]
    x = np.concatenate([rng.normal(0, a, int(d * 16000)) for d, a in parts]).astype(np.int16)
    labels = [p.label for p in pauses_from_energy(x, 25.0, "click.wav").phones]
    assert labels == (["sil", "ah", "sil", "ah", "sil", "ah", "sil"] if splits else ["sil", "ah", "sil", "ah", "sil"])
