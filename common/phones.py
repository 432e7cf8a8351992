"""Phone inventory: the 39 ARPAbet phonemes, silence and short pause, phone classes, the 57 acoustic-class
questions and the static viseme map.

Phones are written in lower case without stress (``"aa"``, ``"sh"``); lexical stress travels separately, as
the digit CMUdict puts on vowels. ``sil`` is silence at the utterance edges and long pauses, ``sp`` a short
pause at a phrase break.

The questions
-------------
:data:`QUESTIONS` holds the 57 yes/no questions about the current phoneme that make the paper's 57-D
"acoustic class" feature (its Table 1, after the contextual questions of HTS). Each is a named set of phones;
the text after each name below says what it asks.

Major class and manner
    ``Vowel`` (the 15 vowels), ``Consonant`` (the 24 consonants), ``Silence`` (``sil``, ``sp``),
    ``Stop`` (p b t d k g), ``Nasal`` (m n ng), ``Fricative`` (f v th dh s z sh zh hh), ``Affricate`` (ch jh),
    ``Approximant`` (l r w y), ``Liquid`` (l r), ``Glide`` (w y), ``Sibilant`` (s z sh zh ch jh),
    ``Sonorant`` (vowels, nasals, approximants), ``Obstruent`` (stops, fricatives, affricates),
    ``Continuant`` (vowels, fricatives, approximants: the airflow is never stopped).
Voicing
    ``Voiced`` (every vowel and voiced consonant), ``Voiced_Consonant``, ``Voiceless_Consonant``.
Place of articulation (consonants)
    ``Labial`` (p b m f v w), ``Bilabial`` (p b m), ``Labiodental`` (f v), ``Dental`` (th dh),
    ``Alveolar`` (t d s z n l), ``Post_Alveolar`` (sh zh ch jh r), ``Palatal`` (y), ``Velar`` (k g ng),
    ``Labial_Velar`` (w), ``Glottal`` (hh), ``Coronal`` (dental, alveolar and post-alveolar),
    ``Anterior`` (labial, dental and alveolar: made at or in front of the alveolar ridge).
Vowel quality (diphthongs are placed by their onset)
    ``Front_Vowel`` (iy ih eh ae ey), ``Central_Vowel`` (ah er aw ay), ``Back_Vowel`` (aa ao uh uw ow oy),
    ``High_Vowel`` (iy ih uh uw), ``Mid_Vowel`` (eh ah er ey ao ow oy), ``Low_Vowel`` (ae aa aw ay),
    ``Rounded_Vowel`` (ao uh uw ow oy), ``Unrounded_Vowel`` (the other ten), ``Long_Vowel`` (tense
    monophthongs iy aa ao uw er), ``Short_Vowel`` (lax ih eh ae ah uh), ``Diphthong`` (aw ay ey ow oy),
    ``Fronting_Diphthong`` (ay ey oy: end high front), ``Backing_Diphthong`` (aw ow: end high back rounded),
    ``Rhotic`` (er r), ``Reducible_Vowel`` (ah ih er: the vowels CMUdict writes for reduced syllables).
Vowel letter classes of the HTS English question set
    ``I_Vowel`` (iy ih), ``E_Vowel`` (eh ey ae), ``A_Vowel`` (aa ah aw ay), ``O_Vowel`` (ao ow oy),
    ``U_Vowel`` (uh uw).
Obstruent voicing and stridency
    ``Voiced_Obstruent`` (b d g v dh z zh jh: lenis), ``Voiceless_Obstruent`` (p t k f th s sh ch: fortis),
    ``Strident`` (f v s z sh zh ch jh: noisy fricatives and affricates).
Visible articulation (what a viewer of the lips can see; lip closure, lip-to-teeth contact and the
visible tongue of /p b m/, /f v/ and /th dh/ are asked by ``Bilabial``, ``Labiodental`` and ``Dental``)
    ``Lips_Rounded`` (ao uh uw ow oy w), ``Lips_Protruded`` (sh zh ch jh r w), ``Lips_Spread`` (iy ih ey),
    ``Jaw_Open`` (aa ae aw ay ao), ``Front_Consonant`` (p b m f v th dh w: made with the lips or teeth,
    HTS's ``Front_Consonant``).

The static viseme map
---------------------
:data:`DEFAULT_VISEME_MAP` groups the phones into 24 static visemes. The consonant classes follow Fisher
(1968), who found that /p b m/, /f v/, /th dh/, /sh zh ch jh/ and the velars each look alike on the lips,
refined as is common in later viseme work (/t d/, /s z/ and /n l/ apart; /r/, /w/, /y/, /hh/ alone).
Vowels are grouped by lip shape and jaw opening: {iy ih}, {eh ey}, {ae}, {aa ah}, {ao}, {ow}, {uh uw},
{er}, {ay}, {aw}, {oy}. Silence and short pause share the rest viseme ``V_sil``. The map is data: pass your
own :class:`VisemeMap` (for example :meth:`VisemeMap.from_json`) wherever one is accepted.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from .errors import VsynthError

VOWELS = ("aa", "ae", "ah", "ao", "aw", "ay", "eh", "er", "ey", "ih", "iy", "ow", "oy", "uh", "uw")
CONSONANTS = ("b", "ch", "d", "dh", "f", "g", "hh", "jh", "k", "l", "m", "n", "ng", "p", "r", "s", "sh",
              "t", "th", "v", "w", "y", "z", "zh")
PHONEMES = tuple(sorted(VOWELS + CONSONANTS))
"""The 39 ARPAbet phonemes, sorted."""
SILENCE = "sil"
SHORT_PAUSE = "sp"
PAUSES = (SILENCE, SHORT_PAUSE)
PHONES = PHONEMES + PAUSES
"""The 41 phone labels: 39 phonemes, then ``sil`` and ``sp``."""
PHONE_INDEX = MappingProxyType({p: i for i, p in enumerate(PHONES)})

_VOICED_CONSONANTS = frozenset("b d g v dh z zh jh m n ng l r w y".split())


def _s(text: str) -> frozenset[str]:
    return frozenset(text.split())


_STOP = _s("p b t d k g")
_NASAL = _s("m n ng")
_FRIC = _s("f v th dh s z sh zh hh")
_AFFR = _s("ch jh")
_APPROX = _s("l r w y")
_LABIAL = _s("p b m f v w")
_DENTAL = _s("th dh")
_ALVEOLAR = _s("t d s z n l")
_POSTALV = _s("sh zh ch jh r")
_V = frozenset(VOWELS)
_C = frozenset(CONSONANTS)
_ROUNDED_V = _s("ao uh uw ow oy")

QUESTIONS: Mapping[str, frozenset[str]] = MappingProxyType({
    "Vowel": _V,
    "Consonant": _C,
    "Silence": frozenset(PAUSES),
    "Stop": _STOP,
    "Nasal": _NASAL,
    "Fricative": _FRIC,
    "Affricate": _AFFR,
    "Approximant": _APPROX,
    "Liquid": _s("l r"),
    "Glide": _s("w y"),
    "Sibilant": _s("s z sh zh ch jh"),
    "Sonorant": _V | _NASAL | _APPROX,
    "Obstruent": _STOP | _FRIC | _AFFR,
    "Continuant": _V | _FRIC | _APPROX,
    "Voiced": _V | _VOICED_CONSONANTS,
    "Voiced_Consonant": _VOICED_CONSONANTS,
    "Voiceless_Consonant": _C - _VOICED_CONSONANTS,
    "Labial": _LABIAL,
    "Bilabial": _s("p b m"),
    "Labiodental": _s("f v"),
    "Dental": _DENTAL,
    "Alveolar": _ALVEOLAR,
    "Post_Alveolar": _POSTALV,
    "Palatal": _s("y"),
    "Velar": _s("k g ng"),
    "Labial_Velar": _s("w"),
    "Glottal": _s("hh"),
    "Coronal": _DENTAL | _ALVEOLAR | _POSTALV,
    "Anterior": _LABIAL | _DENTAL | _ALVEOLAR,
    "Front_Vowel": _s("iy ih eh ae ey"),
    "Central_Vowel": _s("ah er aw ay"),
    "Back_Vowel": _s("aa ao uh uw ow oy"),
    "High_Vowel": _s("iy ih uh uw"),
    "Mid_Vowel": _s("eh ah er ey ao ow oy"),
    "Low_Vowel": _s("ae aa aw ay"),
    "Rounded_Vowel": _ROUNDED_V,
    "Unrounded_Vowel": _V - _ROUNDED_V,
    "Long_Vowel": _s("iy aa ao uw er"),
    "Short_Vowel": _s("ih eh ae ah uh"),
    "Diphthong": _s("aw ay ey ow oy"),
    "Fronting_Diphthong": _s("ay ey oy"),
    "Backing_Diphthong": _s("aw ow"),
    "Rhotic": _s("er r"),
    "Reducible_Vowel": _s("ah ih er"),
    "I_Vowel": _s("iy ih"),
    "E_Vowel": _s("eh ey ae"),
    "A_Vowel": _s("aa ah aw ay"),
    "O_Vowel": _s("ao ow oy"),
    "U_Vowel": _s("uh uw"),
    "Voiced_Obstruent": _s("b d g v dh z zh jh"),
    "Voiceless_Obstruent": _s("p t k f th s sh ch"),
    "Strident": _s("f v s z sh zh ch jh"),
    "Lips_Rounded": _ROUNDED_V | _s("w"),
    "Lips_Protruded": _s("sh zh ch jh r w"),
    "Lips_Spread": _s("iy ih ey"),
    "Jaw_Open": _s("aa ae aw ay ao"),
    "Front_Consonant": _s("p b m f v th dh w"),
})
"""The 57 acoustic-class questions: name -> set of phones for which the answer is yes."""

QUESTION_NAMES = tuple(QUESTIONS)


def is_vowel(phone: str) -> bool:
    """Whether ``phone`` (lower case, no stress digit) is one of :data:`VOWELS`.

    Parameters
    ----------
    phone : str

    Returns
    -------
    bool

    Examples
    --------
    >>> is_vowel("ay"), is_vowel("AY1"), is_vowel("k")
    (True, False, False)
    """
    return phone in _V


def is_pause(phone: str) -> bool:
    """Whether ``phone`` is one of :data:`PAUSES` (``sil``, ``sp``).

    Parameters
    ----------
    phone : str

    Returns
    -------
    bool

    Examples
    --------
    >>> is_pause("sp"), is_pause("p")
    (True, False)
    """
    return phone in PAUSES


def check_phone(phone: str) -> str:
    """Return ``phone`` if it is one of :data:`PHONES`, else raise :class:`VsynthError`.

    Parameters
    ----------
    phone : str

    Returns
    -------
    str
        ``phone``, unchanged.

    Raises
    ------
    VsynthError
        If ``phone`` is not a lower-case ARPAbet phoneme without stress, ``sil`` or ``sp``.

    Examples
    --------
    >>> check_phone("sh")
    'sh'
    >>> check_phone("SH")
    Traceback (most recent call last):
    ...
    common.errors.VsynthError: unknown phone 'SH': expected one of the 39 ARPAbet phonemes ...
    """
    if phone not in PHONE_INDEX:
        raise VsynthError(f"unknown phone {phone!r}: expected one of the 39 ARPAbet phonemes "
                          f"(lower case, no stress digit) or {SILENCE!r} / {SHORT_PAUSE!r}")
    return phone


def split_stress(symbol: str) -> tuple[str, int | None]:
    """Split a CMUdict symbol such as ``"AH0"`` into ``("ah", 0)``; consonants give ``(phone, None)``.

    Parameters
    ----------
    symbol : str
        Any case; a vowel without a digit gets stress 0.

    Returns
    -------
    (str, int or None)

    Raises
    ------
    VsynthError
        For an unknown phone or a stress digit on a consonant.

    Examples
    --------
    >>> split_stress("AH0"), split_stress("k"), split_stress("iy")
    (('ah', 0), ('k', None), ('iy', 0))
    """
    s = symbol.strip()
    stress = None
    if s and s[-1] in "012":
        stress = int(s[-1])
        s = s[:-1]
    phone = s.lower()
    check_phone(phone)
    if stress is not None and phone not in _V:
        raise VsynthError(f"stress digit on consonant {symbol!r}")
    if phone in _V and stress is None:
        stress = 0
    return phone, stress


def question_vector(phone: str) -> tuple[bool, ...]:
    """Answers to the 57 questions for ``phone``, in :data:`QUESTION_NAMES` order.

    Parameters
    ----------
    phone : str
        One of :data:`PHONES` (checked).

    Returns
    -------
    tuple of bool, (57,)

    Examples
    --------
    >>> v = question_vector("p")
    >>> len(v), [name for name, yes in zip(QUESTION_NAMES, v) if yes][:3]
    (57, ['Consonant', 'Stop', 'Obstruent'])
    """
    check_phone(phone)
    return tuple(phone in members for members in QUESTIONS.values())


@dataclass(frozen=True)
class VisemeMap:
    """A many-to-one map from phones to static visemes.

    Parameters
    ----------
    mapping : Mapping[str, str]
        Phone -> viseme name; must cover exactly the phones of :data:`PHONES`, pauses included.

    Attributes
    ----------
    visemes : tuple of str
        The viseme names, in first-seen order over :data:`PHONES`.

    Raises
    ------
    VsynthError
        If ``mapping`` misses a phone or has a key that is not one.

    Examples
    --------
    >>> m = DEFAULT_VISEME_MAP
    >>> m("b"), m.index("b"), len(m.visemes), m.visemes[0]
    ('V_pbm', 5, 24, 'V_aa')
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     m.to_json(pathlib.Path(d, "map.json"))
    ...     VisemeMap.from_json(pathlib.Path(d, "map.json")) == m
    True
    """

    mapping: Mapping[str, str]

    def __post_init__(self):
        missing = [p for p in PHONES if p not in self.mapping]
        extra = [p for p in self.mapping if p not in PHONE_INDEX]
        if missing or extra:
            raise VsynthError(f"viseme map must cover exactly the phones {PHONES}: "
                              f"missing {missing}, unknown {extra}")
        object.__setattr__(self, "mapping", MappingProxyType(dict(self.mapping)))

    @property
    def visemes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.mapping[p] for p in PHONES))

    def _to_json(self) -> dict:
        return dict(self.mapping)

    @classmethod
    def _from_json(cls, mapping: dict) -> "VisemeMap":
        return cls(mapping)

    def __call__(self, phone: str) -> str:
        """The viseme of ``phone``.

        Parameters
        ----------
        phone : str

        Returns
        -------
        str

        Raises
        ------
        VsynthError
            If ``phone`` is not in the map.
        """
        try:
            return self.mapping[phone]
        except KeyError:
            raise VsynthError(f"phone {phone!r} is not in the viseme map") from None

    def index(self, phone: str) -> int:
        """The position of ``phone``'s viseme in :attr:`visemes`.

        Parameters
        ----------
        phone : str

        Returns
        -------
        int
        """
        return self.visemes.index(self(phone))

    def to_json(self, path: str | Path) -> None:
        """Write the map to ``path`` as a JSON object phone -> viseme (keys sorted).

        Parameters
        ----------
        path : str or Path
        """
        Path(path).write_text(json.dumps(dict(self.mapping), indent=1, sort_keys=True) + "\n")

    @classmethod
    def from_json(cls, path: str | Path) -> "VisemeMap":
        """Read a map written by :meth:`to_json`.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        VisemeMap

        Raises
        ------
        VsynthError
            If the file cannot be read, is not a JSON object, or does not map exactly the phones.
        """
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise VsynthError(f"{path}: cannot read viseme map: {exc}") from None
        if not isinstance(data, dict):
            raise VsynthError(f"{path}: viseme map must be a JSON object phone -> viseme")
        return cls(data)


_VISEME_GROUPS = {
    "V_pbm": "p b m", "V_fv": "f v", "V_thdh": "th dh", "V_td": "t d", "V_sz": "s z",
    "V_shch": "sh zh ch jh", "V_kg": "k g ng", "V_nl": "n l", "V_r": "r", "V_w": "w", "V_y": "y",
    "V_hh": "hh",
    "V_iy": "iy ih", "V_eh": "eh ey", "V_ae": "ae", "V_aa": "aa ah", "V_ao": "ao", "V_ow": "ow",
    "V_uw": "uh uw", "V_er": "er", "V_ay": "ay", "V_aw": "aw", "V_oy": "oy",
    "V_sil": "sil sp",
}
DEFAULT_VISEME_MAP = VisemeMap({p: v for v, ps in _VISEME_GROUPS.items() for p in ps.split()})
"""The default 24-viseme map (see the module docstring)."""
