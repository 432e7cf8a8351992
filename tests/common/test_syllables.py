import pytest

from common.syllables import syllabify


def split(phones):
    ps = phones.split()
    return [" ".join(ps[a:b]) for a, b in syllabify(ps)]


@pytest.mark.parametrize("phones,expected", [
    ("eh k s t r ah", ["eh k", "s t r ah"]),           # extra: /str/ is a legal onset
    ("k ah n t r iy", ["k ah n", "t r iy"]),           # country
    ("s ih ng er", ["s ih ng", "er"]),                 # singer: /ng/ is never an onset
    ("n aa v ah l", ["n aa", "v ah l"]),               # novel
    ("ae t l ae n t ih k", ["ae t", "l ae n", "t ih k"]),  # atlantic: /tl/ is not an onset
    ("hh m m", ["hh m m"]),                            # no vowel: one syllable
    ("iy", ["iy"]),
])
def test_maximal_onset(phones, expected):
    assert split(phones) == expected


def test_empty():
    assert syllabify([]) == []
