"""The files animation tools read (common.lipsync.exporters): Rhubarb's layouts byte for byte (its documentation's),
parsed back with their cue times, Moho's .dat, Live Link Face's CSV, and resampling per-frame values."""

import json
from xml.etree import ElementTree

import numpy as np
import pytest

from common.errors import LipSyncError
from common.lipsync import exporters as lf
from common.lipsync.shapes import clip_cues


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


# --- the layouts, byte for byte ---------------------------------------------------------------------------
CUES = [(0.0, 0.05, "X"), (0.05, 0.27, "D"), (0.27, 0.31, "C"), (0.31, 0.43, "B"), (0.43, 0.47, "X"),
        (0.47, 0.51, "G"), (0.51, 0.66, "H"), (0.66, 0.92, "X")]


SOUND = r"C:\Users\Daniel\Desktop\av\test & demo.wav"


def test_tsv_layout():
    assert lf.export_cues(CUES, "tsv", sound_file=SOUND, duration=0.92) == (
        "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tG\n0.51\tH\n0.66\tX\n0.92\tX\n")


def test_json_layout():
    assert lf.export_cues(CUES, "json", sound_file=SOUND, duration=0.92) == (
        '{\n'
        '  "metadata": {\n'
        '    "soundFile": "C:\\\\Users\\\\Daniel\\\\Desktop\\\\av\\\\test & demo.wav",\n'
        '    "duration": 0.92\n'
        '  },\n'
        '  "mouthCues": [\n'
        '    { "start": 0.00, "end": 0.05, "value": "X" },\n'
        '    { "start": 0.05, "end": 0.27, "value": "D" },\n'
        '    { "start": 0.27, "end": 0.31, "value": "C" },\n'
        '    { "start": 0.31, "end": 0.43, "value": "B" },\n'
        '    { "start": 0.43, "end": 0.47, "value": "X" },\n'
        '    { "start": 0.47, "end": 0.51, "value": "G" },\n'
        '    { "start": 0.51, "end": 0.66, "value": "H" },\n'
        '    { "start": 0.66, "end": 0.92, "value": "X" }\n'
        '  ]\n'
        '}\n')


def test_xml_layout():
    assert lf.export_cues(CUES[:2], "xml", sound_file=SOUND, duration=0.27) == (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<rhubarbResult>\n'
        '  <metadata>\n'
        '    <soundFile>C:\\Users\\Daniel\\Desktop\\av\\test &amp; demo.wav</soundFile>\n'
        '    <duration>0.27</duration>\n'
        '  </metadata>\n'
        '  <mouthCues>\n'
        '    <mouthCue start="0.00" end="0.05">X</mouthCue>\n'
        '    <mouthCue start="0.05" end="0.27">D</mouthCue>\n'
        '  </mouthCues>\n'
        '</rhubarbResult>\n')


def test_dat_layout():
    # Moho's switch file: frame numbers from 1 at --datFrameRate; Preston Blair's names on request
    assert lf.export_cues(CUES, "dat", duration=0.92) == (
        "MohoSwitch1\n1 X\n2 D\n7 C\n8 B\n11 X\n12 G\n13 H\n16 X\n23 X\n")
    assert lf.export_cues(CUES[:4], "dat", duration=0.43, preston_blair=True) == (
        "MohoSwitch1\n1 rest\n2 AI\n7 E\n8 etc\n11 rest\n")


def test_six_shape_rig_gets_rhubarbs_fallbacks():
    """``--extendedShapes ""``: G -> A, H -> C, X -> A, merged with a neighbour of the same shape; the
    closing line of the TSV is A, as Rhubarb's is without X."""
    assert lf.export_cues(CUES, "tsv", duration=0.92, shapes="") == (
        "0.00\tA\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tA\n0.51\tC\n0.66\tA\n0.92\tA\n")
    only_x = lf.export_cues(CUES, "json", duration=0.92, shapes="X")
    assert {c["value"] for c in json.loads(only_x)["mouthCues"]} == {"X", "D", "C", "B", "A"}
    with pytest.raises(LipSyncError, match="not a valid"):
        lf.export_cues(CUES, "tsv", duration=0.92, shapes="GQ")


def test_cues_end_with_the_sound():
    """The last cue is clipped to the recording's duration (Rhubarb states it in whole centiseconds), and a
    cue that would start after it is dropped."""
    from common.lipsync.recording import sound_duration

    assert sound_duration(47648) == 2.97                        # 2.978 s: truncated, not rounded
    c = clip_cues([(0.0, 1.0, "X"), (1.0, 2.9, "B"), (2.9, 3.0, "X"), (3.0, 3.1, "A")], 2.97)
    assert c[-1] == (2.9, 2.97, "X") and len(c) == 3


def test_xml_escapes_quotes_in_the_sound_file_as_boost_does():
    xml = lf.export_cues([(0.0, 0.1, "A")], "xml", sound_file="it's \"q\" & <b>.wav", duration=0.1)
    assert "<soundFile>it&apos;s &quot;q&quot; &amp; &lt;b&gt;.wav</soundFile>" in xml
    assert lf.read_cues(xml, "xml") == [(0.0, 0.1, "A")]
