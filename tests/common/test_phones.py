import json

import pytest

from common.errors import VsynthError
from common.phones import (
    CONSONANTS,
    DEFAULT_VISEME_MAP,
    PHONEMES,
    PHONES,
    QUESTION_NAMES,
    QUESTIONS,
    VOWELS,
    VisemeMap,
    question_vector,
    split_stress,
)


def test_inventory_is_39_arpabet_plus_pauses():
    assert len(PHONEMES) == 39 and len(VOWELS) == 15 and len(CONSONANTS) == 24
    assert PHONES[-2:] == ("sil", "sp")


def test_57_distinct_nonempty_questions_over_known_phones():
    assert len(QUESTIONS) == 57 == len(QUESTION_NAMES)
    sets = list(QUESTIONS.values())
    assert all(s and s <= set(PHONES) for s in sets)
    assert len({frozenset(s) for s in sets}) == 57, "two questions ask the same thing"


@pytest.mark.parametrize("phone,yes,no", [
    ("p", {"Stop", "Bilabial", "Voiceless_Obstruent", "Voiceless_Consonant", "Labial"}, {"Voiced", "Vowel"}),
    ("v", {"Fricative", "Labiodental", "Strident", "Voiced"}, {"Stop", "Sibilant"}),
    ("uw", {"Vowel", "Back_Vowel", "High_Vowel", "Rounded_Vowel", "Long_Vowel"}, {"Consonant"}),
    ("ay", {"Diphthong", "Fronting_Diphthong", "Low_Vowel"}, {"Rounded_Vowel"}),
    ("sil", {"Silence"}, {"Vowel", "Consonant", "Voiced"}),
])
def test_question_answers(phone, yes, no):
    ans = dict(zip(QUESTION_NAMES, question_vector(phone)))
    assert all(ans[q] for q in yes) and not any(ans[q] for q in no)


def test_every_phoneme_is_vowel_xor_consonant():
    for p in PHONEMES:
        v = dict(zip(QUESTION_NAMES, question_vector(p)))
        assert v["Vowel"] != v["Consonant"]


def test_split_stress():
    assert split_stress("AH0") == ("ah", 0)
    assert split_stress("K") == ("k", None)
    with pytest.raises(VsynthError, match="unknown phone 'qq'"):
        split_stress("QQ1")
    with pytest.raises(VsynthError, match="stress digit on consonant"):
        split_stress("K1")


def test_default_viseme_map_has_24_classes_and_key_groups():
    m = DEFAULT_VISEME_MAP
    assert len(m.visemes) == 24
    assert m("p") == m("b") == m("m") != m("f")
    assert m("f") == m("v")
    assert m("sil") == m("sp")


def test_viseme_map_is_replaceable(tmp_path):
    path = tmp_path / "map.json"
    DEFAULT_VISEME_MAP.to_json(path)
    data = json.loads(path.read_text())
    data["p"] = "V_custom"
    path.write_text(json.dumps(data))
    custom = VisemeMap.from_json(path)
    assert custom("p") == "V_custom" and len(custom.visemes) == 25
    del data["p"]
    path.write_text(json.dumps(data))
    with pytest.raises(VsynthError, match=r"missing \['p'\]"):
        VisemeMap.from_json(path)
    path.write_text("{not json")
    with pytest.raises(VsynthError, match="cannot read viseme map"):
        VisemeMap.from_json(path)
