import pytest

from common.errors import FrontendError
from common.text.lexicon import Lexicon
from common.text.normalise import Word


def test_cmudict_with_stress():
    lex = Lexicon()
    p = lex.lookup("coins")
    assert p.source == "cmudict" and p.phones == (("k", None), ("oy", 1), ("n", None), ("z", None))


def test_user_entries_win():
    lex = Lexicon(extra={"coins": "K OY1 N S"})
    assert lex.lookup("coins").phones[-1] == ("s", None)


@pytest.mark.parametrize("word,last", [("zuckerberg's", [("z", None)]), ("hitchcock's", [("s", None)])])
def test_possessive_of_known_word(word, last):
    lex = Lexicon()
    p = lex.lookup(word)
    assert p.source in ("morphology", "cmudict") and list(p.phones[-len(last):]) == last


def test_possessive_after_sibilant_adds_a_syllable():
    lex = Lexicon(extra={"zzbox": "Z IH1 B AA0 K S"})
    assert lex.lookup("zzbox's").phones[-2:] == (("ih", 0), ("z", None))


def test_unknown_capitals_are_spelled():
    p = Lexicon().lookup(Word("xqz", caps=True))
    assert p.source == "spelled" and [ph for ph, _ in p.phones] == ["eh", "k", "s", "k", "y", "uw", "z", "iy"]


def test_rules_can_be_switched_off():
    with pytest.raises(FrontendError, match="not in the lexicon"):
        Lexicon(use_rules=False).lookup("blorkish")


def test_a_word_given_as_a_string_in_capitals_is_spelled_as_the_normaliser_would():
    lex = Lexicon()
    assert lex.lookup("NHS").source == "spelled" and [p for p, _ in lex.lookup("NHS").phones][:2] == ["eh", "n"]
    assert lex.lookup("NATO").source == "cmudict"                   # a known word in capitals is the word
    assert lex.lookup("nhs").source == "rules" and lex.lookup("I").source == "cmudict"
