import random
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import LabelFormatError, VsynthError
from common.labels import (
    Interval,
    Utterance,
    context_fields,
    format_htk,
    format_hts,
    format_textgrid,
    full_context_labels,
    parse_grid_align,
    parse_htk,
    parse_hts,
    parse_label,
    parse_questions,
    parse_textgrid,
    question_file,
    questions,
    read_grid_align,
    to_frames,
)
from common.labels.textgrid import textgrid_to_utterance


def strip_word_text(utt):
    return replace(utt, words=tuple(Interval("", w.start, w.end) for w in utt.words), text="")


# --- round trips -------------------------------------------------------------------------------------

def test_textgrid_round_trip(generated_utterances):
    for utt in generated_utterances:
        text = format_textgrid(utt)
        back = textgrid_to_utterance(parse_textgrid(text), utt.fps, utt.id, "<mem>", text=utt.text)
        assert back == utt


def test_htk_round_trip(generated_utterances):
    for utt in generated_utterances:
        back = parse_htk(format_htk(utt), utt.fps, utt.id)
        assert replace(back, text=utt.text) == utt


def test_hts_round_trip(generated_utterances):
    for utt in generated_utterances:
        back = parse_hts(format_hts(utt), utt.fps, utt.id)
        assert strip_word_text(back) == strip_word_text(utt)
        assert [w.label for w in back.words] == ["_".join(p.label for p in utt.word_phones(k))
                                                for k in range(len(utt.words))]


def test_round_trip_with_viseme_tiers(generated_utterances):
    from common.phones import DEFAULT_VISEME_MAP
    utt = generated_utterances[0]
    vis = tuple(Interval(DEFAULT_VISEME_MAP(p.label), p.start, p.end) for p in utt.phones)
    utt = utt.with_tier("visemes", vis)
    back = textgrid_to_utterance(parse_textgrid(format_textgrid(utt)), utt.fps, utt.id, "<mem>", text=utt.text)
    assert back == utt


# --- TextGrid reading ----------------------------------------------------------------------------------

SHORT_TG = '''File type = "ooTextFile"
Object class = "TextGrid"

0
0.6
<exists>
2
"IntervalTier"
"words"
0
0.6
3
0
0.1
""
0.1
0.5
"hello"
0.5
0.6
""
"IntervalTier"
"phones"
0
0.6
6
0
0.1
""
0.1
0.2
"HH"
0.2
0.3
"AH0"
0.3
0.4
"L"
0.4
0.5
"OW1"
0.5
0.6
"spn"
'''


def test_short_format_mfa_style():
    utt = textgrid_to_utterance(parse_textgrid(SHORT_TG), 100, "u", "<mem>")
    assert [p.label for p in utt.phones] == ["sil", "hh", "ah", "l", "ow", "sil"]
    assert [s.stress for s in utt.syllables] == [0, 1]
    assert utt.words[0] == Interval("hello", 10, 50)
    assert utt.text == "hello"


def test_textgrid_errors_name_the_line():
    bad = SHORT_TG.replace('"OW1"', '"QQ1"')
    with pytest.raises(LabelFormatError, match=r"x.TextGrid:\d+: phone 'QQ1'"):
        textgrid_to_utterance(parse_textgrid(bad, "x.TextGrid"), 100, "u", "x.TextGrid")
    lines = SHORT_TG.splitlines()
    with pytest.raises(LabelFormatError, match=r"x.TextGrid:\d+: file ends early"):
        parse_textgrid("\n".join(lines[:30]), "x.TextGrid")
    with pytest.raises(LabelFormatError, match='not a TextGrid'):
        parse_textgrid("hello", "x.TextGrid")
    with pytest.raises(LabelFormatError, match="needs tiers 'words' and 'phones'"):
        textgrid_to_utterance(parse_textgrid(SHORT_TG.replace('"phones"', '"other"')), 100, "u", "x")


def test_word_not_on_phone_boundary_is_an_error():
    bad = SHORT_TG.replace("0.1\n0.5\n\"hello\"", "0.15\n0.5\n\"hello\"")
    with pytest.raises(LabelFormatError, match="word 'hello' boundary at 0.15 s is not a phone boundary"):
        textgrid_to_utterance(parse_textgrid(bad), 100, "u", "x")


def test_labels_ending_after_the_video():
    with pytest.raises(LabelFormatError, match="intervals cannot each get a frame"):
        textgrid_to_utterance(parse_textgrid(SHORT_TG), 100, "u", "x", n_frames=3)


# --- HTK / HTS / GRID errors ----------------------------------------------------------------------------

def test_htk_errors():
    with pytest.raises(LabelFormatError, match=r"f.lab:2: times must be integers"):
        parse_htk("0 100000 sil\nabc 200000 k cat\n", 100, "u", "f.lab")
    with pytest.raises(LabelFormatError, match=r"f.lab:1: expected 'start end phone \[word\]'"):
        parse_htk("0 100000\n", 100, "u", "f.lab")
    with pytest.raises(LabelFormatError, match=r"looks like a score"):
        parse_htk("0 100000 sil -12.5\n", 100, "u", "f.lab")
    with pytest.raises(LabelFormatError, match=r"f.lab:2: phone 'K' belongs to no word"):
        parse_htk("0 100000 sil\n100000 200000 K\n200000 300000 AE1 cat\n", 100, "u", "f.lab")


def test_hts_errors():
    with pytest.raises(LabelFormatError, match=r"f.lab:1: not a full-context label"):
        parse_hts("0 100000 sil\n", 100, "u", "f.lab")


def test_grid_align_parse_and_errors():
    words = parse_grid_align("0 23750 sil\n23750 29500 bin\n29500 34000 blue\n")
    assert [w.word for w in words] == ["sil", "bin", "blue"] and words[1].start == 0.95
    with pytest.raises(LabelFormatError, match=r"g.align:2: interval starts at 23000"):
        parse_grid_align("0 23750 sil\n23000 29500 bin\n", "g.align")
    with pytest.raises(LabelFormatError, match=r"g.align:1: expected 'start end word'"):
        parse_grid_align("0 23750\n", "g.align")
    with pytest.raises(LabelFormatError, match=r"no alignment lines"):
        parse_grid_align("\n\n", "g.align")


def test_grid_align_round_trip():
    from common.labels.grid import format_grid_align
    text = "0 23750 sil\n23750 29500 bin\n29500 34000 blue\n34000 35500 sp\n35500 41000 f\n"
    assert format_grid_align(parse_grid_align(text)) == text


def test_all_grid_alignments_load(grid_dir):
    files = sorted((grid_dir / "align").glob("*.align"))
    assert len(files) == 800
    for f in files:
        words = read_grid_align(f)
        assert words[0].start == 0 and sum(not w.is_pause for w in words) == 6


# --- the frame grid --------------------------------------------------------------------------------------

def test_to_frames_keeps_every_interval():
    f = to_frames([0, 0.01, 0.012, 0.05, 0.3], 25)
    assert list(f) == [0, 1, 2, 3, 8]
    with pytest.raises(VsynthError, match="cannot each get a frame"):
        to_frames([0, 0.01, 0.02, 0.03], 25, n_frames=2)


def _best_snapping_error(x, first, last):
    """The smallest largest |f_i - x_i| over inner boundaries of any strictly increasing integer f with
    the given ends (dynamic programming over frame values)."""
    n = len(x) - 1
    best = {first: 0.0}
    for i in range(1, n):
        nxt = {}
        for v in range(first + i, last - (n - i) + 1):
            prev = [e for u, e in best.items() if u < v]
            if prev:
                nxt[v] = max(min(prev), abs(v - x[i]))
        best = nxt
    return min(e for v, e in best.items() if v < last)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(0.001, 0.12), min_size=2, max_size=12), st.floats(20, 60))
def test_balanced_snapping_is_the_best_possible(durations, fps):
    """The balanced rule keeps every interval a frame, leaves valid rounded times alone, and no valid
    snapping has a smaller largest boundary error."""
    t = np.concatenate([[0.0], np.cumsum(durations)])
    n = len(durations)
    if np.rint(t[-1] * fps) < n:
        return
    plain, bal = to_frames(t, fps), to_frames(t, fps, balanced=True)
    assert np.all(np.diff(bal) >= 1) and bal[0] == plain[0] and bal[-1] == plain[-1]
    x = t * fps
    err = np.abs(bal - x)[1:-1].max()
    assert err <= np.abs(plain - x)[1:-1].max() + 1e-9
    rounded = np.rint(x)
    if np.all(np.diff(rounded) >= 1):
        assert list(bal) == list(rounded.astype(int))
    assert err <= _best_snapping_error(x, int(bal[0]), int(bal[-1])) + 2e-3


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.001, 0.12), min_size=2, max_size=12), st.floats(20, 60), st.integers(-2, 2))
def test_snapping_keeps_the_end_at_n_frames(durations, fps, extra):
    """With ``n_frames`` the last boundary is exactly it, however short the last intervals are (a final
    pause shorter than a frame used to push the end one frame past the audio)."""
    t = np.concatenate([[0.0], np.cumsum(durations)])
    n_frames = int(np.rint(t[-1] * fps)) + extra
    if n_frames < len(durations):
        return
    for balanced in (False, True):
        f = to_frames(t, fps, n_frames, balanced=balanced)
        assert f[-1] == n_frames and np.all(np.diff(f) >= 1) and f[0] == np.rint(t[0] * fps)
    assert list(to_frames([0, 0.95, 1.0], 10, 9)) == [0, 8, 9]


def test_balanced_snapping_of_a_run_of_short_phones():
    # five 10 ms phones after 200 ms: pushing starts the last one 3.7 frames late, balancing errs 1.7 both ways
    t = [0, 0.2, 0.21, 0.22, 0.23, 0.24, 0.25, 0.6]
    plain, bal = to_frames(t, 100 / 3), to_frames(t, 100 / 3, balanced=True)
    x = np.array(t) * 100 / 3
    assert np.abs(plain - x).max() > 3.6 and np.abs(bal - x).max() < 1.7
    assert list(bal) == [0, 5, 6, 7, 8, 9, 10, 20]


def test_utterance_validation_messages():
    ph = (Interval("sil", 0, 3), Interval("k", 3, 5), Interval("ae", 5, 9, 1), Interval("t", 9, 10))
    with pytest.raises(VsynthError, match="utterance u: phones start at frame 0|are not contiguous"):
        Utterance("u", 25, ph[:1] + ph[2:], (), (), ())
    with pytest.raises(VsynthError, match="syllables cover 0 of 3 parts"):
        Utterance("u", 25, ph, (), (), ())


# --- question files --------------------------------------------------------------------------------------

def test_question_file_parses_back():
    from common.phones import PHONES, QUESTIONS
    qs = parse_questions(question_file())
    assert [q.name for q in qs] == [q.name for q in questions()]
    for pos in ("LL", "L", "C", "R", "RR"):
        assert sum(q.name[len(pos) + 1:] in QUESTIONS for q in qs if q.name.startswith(pos + "-")) == 57
        assert sum(q.name[len(pos) + 1:] in PHONES for q in qs if q.name.startswith(pos + "-")) == 41


@pytest.mark.slow
def test_questions_agree_with_fields(generated_utterances):
    """Every glob question, evaluated on the label string, equals the same test on the parsed fields:
    the layout's delimiters make each pattern hit only its own field."""
    from common.labels.hts import format_label
    from common.labels.hts_questions import CATEGORICAL_QUESTIONS, NUMERIC_QUESTIONS, POSITIONS
    from common.phones import QUESTIONS
    qs = {q.name: q for q in questions()}
    numeric = [(field, [(qs[n], n[len(name):len(name) + 2], int(n[len(name) + 2:])) for n in qs
                        if n.startswith(name + "==") or n.startswith(name + "<=")])
               for name, field, _ in NUMERIC_QUESTIONS]
    assert all(bounds for _, bounds in numeric)
    rng = random.Random(0)
    for utt in rng.sample(generated_utterances, 10):
        for fields in context_fields(utt):
            label = format_label(fields)
            assert parse_label(label) == fields
            for pos, field in POSITIONS:
                for name, members in QUESTIONS.items():
                    assert qs[f"{pos}-{name}"].matches(label) == (fields[field] in members)
            for field, bounds in numeric:
                v = fields[field]
                for q, op, bound in bounds:
                    expect = v != "x" and (int(v) == bound if op == "==" else int(v) <= bound)
                    assert q.matches(label) == expect, (q.name, label)
            for name, field, values in CATEGORICAL_QUESTIONS:
                for v in values:
                    assert qs[f"{name}=={v}"].matches(label) == (fields[field] == v)


def test_question_file_errors():
    with pytest.raises(LabelFormatError, match=r"q.hed:2: expected QS"):
        parse_questions('QS "a" {*-aa+*}\nQS broken\n', "q.hed")
    with pytest.raises(LabelFormatError, match=r"defined twice"):
        parse_questions('QS "a" {*-aa+*}\nQS "a" {*-b+*}\n', "q.hed")


def test_full_context_of_demo_sentence():
    from common.text.frontend import FrontEnd
    utt = FrontEnd()("Steve collects rare and novel coins.")
    labs = full_context_labels(utt)
    f = parse_label(labs[3])  # the /iy/ of "steve"
    assert (f["p1"], f["p2"], f["p3"], f["p4"], f["p5"]) == ("s", "t", "iy", "v", "k")
    assert f["p6"] == "3" and f["p7"] == "2" and f["b1"] == "1" and f["e1"] == "content"
    assert f["j1"] == "8" and f["j2"] == "6" and f["j3"] == "1"
    and_ = parse_label(labs[15])
    assert and_["p3"] == "ah" and and_["e1"] == "cc" and and_["b2"] == "0"


# --- mutated files never crash -------------------------------------------------------------------------

def _mutations():
    return st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from(["del", "ins", "sub"]),
                              st.sampled_from(list('0123456789 .-"\n\tabcxyz<>=[]#QS{}*^+@_/:|&$!;'))),
                    min_size=1, max_size=8)


def _mutate(text, muts):
    chars = list(text)
    for pos, op, ch in muts:
        if not chars:
            break
        i = pos % len(chars)
        if op == "del":
            del chars[i]
        elif op == "ins":
            chars.insert(i, ch)
        else:
            chars[i] = ch
    return "".join(chars)


@pytest.fixture(scope="module")
def sample_files():
    from common.text.frontend import FrontEnd
    utt = FrontEnd(fps=25)("Bin blue at f two, now please.")
    return {"tg": format_textgrid(utt), "htk": format_htk(utt), "hts": format_hts(utt),
            "grid": "0 23750 sil\n23750 29500 bin\n29500 34000 blue\n34000 74500 sil\n",
            "qs": question_file()[:4000]}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["tg", "htk", "hts", "grid", "qs"]), muts=_mutations())
def test_mutated_label_files_give_clear_errors(sample_files, kind, muts):
    text = _mutate(sample_files[kind], muts)
    try:
        if kind == "tg":
            textgrid_to_utterance(parse_textgrid(text, "m.TextGrid"), 25, "m", "m.TextGrid")
        elif kind == "htk":
            parse_htk(text, 25, "m", "m.lab")
        elif kind == "hts":
            parse_hts(text, 25, "m", "m.lab")
        elif kind == "grid":
            parse_grid_align(text, "m.align")
        else:
            parse_questions(text, "m.hed")
    except VsynthError as exc:
        assert str(exc)
