import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.errors import FrontendError, FrontendWarning
from common.text import numbers
from common.text.normalise import MAJOR_BREAK, MINOR_BREAK, normalise


def words(text):
    return [w.text for p in normalise(text) for w in p.words]


@pytest.mark.parametrize("text,expected", [
    ("42", "forty two"),
    ("1,234,567", "one million two hundred thirty four thousand five hundred sixty seven"),
    ("-7", "minus seven"),
    ("3.14", "three point one four"),
    ("21st", "twenty first"),
    ("2nd", "second"),
    ("103rd", "one hundred third"),
    ("1999", "nineteen ninety nine"),
    ("1905", "nineteen oh five"),
    ("2007", "two thousand seven"),
    ("2019", "twenty nineteen"),
    ("the 1990s", "the nineteen nineties"),
    ("$3.50", "three dollars and fifty cents"),
    ("$1", "one dollar"),
    ("£0.99", "ninety nine pence"),
    ("$0.00", "zero dollars"),
    ("€2,000", "two thousand euros"),
    ("50%", "fifty percent"),
    ("10:05", "ten oh five"),
    ("1990-1995", "nineteen ninety to nineteen ninety five"),
    ("Dr. Who", "doctor who"),
    ("Baker St.", "baker street"),
    ("St. Paul", "saint paul"),
    ("No. 5", "number five"),
    ("well-known", "well known"),
    ("Don't STOP", "don't stop"),
    ("James' book", "james book"),
    ("café naïve", "cafe naive"),
    ("Straße", "strasse"),
    ("ｆｕｌｌ　ｗｉｄｔｈ ５", "full width five"),
    ("tab\there\x00null\u200bzero", "tab here null zero"),
    ("you & me", "you and me"),
    ("007", "zero zero seven"),
    ("12345678901234567890", " ".join(["one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
                                        "zero"] * 2)),
])
def test_normalisation(text, expected):
    assert " ".join(words(text)) == expected


def test_initialisms_are_spelled():
    ws = [w for p in normalise("the U.S.A. today") for w in p.words]
    assert [w.text for w in ws] == ["the", "u", "s", "a", "today"]
    assert [w.spell for w in ws] == [False, True, True, True, False]


def test_phrase_breaks_from_punctuation():
    phrases = normalise("Hello there, my friend; how are you? Fine.")
    assert [[w.text for w in p.words] for p in phrases] == [["hello", "there"], ["my", "friend"],
                                                           ["how", "are", "you"], ["fine"]]
    assert [p.break_after for p in phrases] == [MINOR_BREAK, MINOR_BREAK, MAJOR_BREAK, MAJOR_BREAK]


def test_abbreviation_period_does_not_end_sentence():
    phrases = normalise("Mr. Smith arrived.")
    assert len(phrases) == 1 and [w.text for w in phrases[0].words] == ["mister", "smith", "arrived"]


@pytest.mark.parametrize("text", ["", "   \n\t", "!!! ... ,,,", "😀😀", "日本語"])
def test_nothing_to_say_is_an_error(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FrontendWarning)
        with pytest.raises(FrontendError, match="empty|no speakable words"):
            normalise(text)


def test_non_string_is_an_error():
    with pytest.raises(FrontendError, match="must be a str"):
        normalise(None)


def test_unspeakable_characters_are_dropped_with_a_warning_naming_them():
    with pytest.warns(FrontendWarning, match=r"'😀' at 6"):
        assert words("hello 😀 world") == ["hello", "world"]


def test_long_text_is_handled():
    text = ("The quick brown fox jumps over the lazy dog, again and again. " * 1700)[:100_000]
    phrases = normalise(text)
    assert sum(len(p.words) for p in phrases) > 15_000


def test_number_words():
    assert numbers.cardinal(0) == ["zero"]
    assert numbers.cardinal(100) == ["one", "hundred"]
    assert numbers.ordinal(12) == ["twelfth"]
    assert numbers.ordinal(20) == ["twentieth"]
    assert numbers.year(1900) == ["nineteen", "hundred"]


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
@pytest.mark.slow
def test_arbitrary_unicode_never_crashes(text):
    """Through the whole front end: a timed utterance or a FrontendError, nothing else."""
    from common.text.frontend import FrontEnd

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FrontendWarning)
        try:
            utt = FrontEnd()(text)
        except FrontendError:
            return
    assert utt.words and all(p.n_frames >= 1 for p in utt.phones)
    for w in utt.words:
        assert w.label and all(c.isascii() and (c.isalpha() or c == "'") for c in w.label)
