from common.text.durations import DurationModel, PhoneContext


def ctx(phone="aa", stress=1, **kw):
    base = dict(phone=phone, stress=stress, syllable_index=0, n_syllables=1, phrase_final=False,
                after_nucleus=False, word_initial=False, prev="t", next="d", next_in_word="d")
    base.update(kw)
    return PhoneContext(**base)


def test_phrase_final_lengthening():
    m = DurationModel()
    assert m(ctx(phrase_final=True)) > 1.5 * m(ctx())


def test_unstressed_vowels_are_shorter():
    m = DurationModel()
    assert m(ctx(stress=0)) < m(ctx(stress=1))


def test_vowel_before_voiceless_stop_is_shorter_than_before_voiced():
    m = DurationModel()
    assert m(ctx(next="t", next_in_word="t", phrase_final=True)) < m(ctx(next="d", next_in_word="d",
                                                                         phrase_final=True))


def test_rate_scales_durations():
    assert abs(DurationModel(rate=2.0)(ctx()) * 2 - DurationModel()(ctx())) < 1e-12


def test_klatt_formula_for_a_plain_consonant():
    # word-initial /s/ between vowels, stressed syllable: PRCNT 100 -> inherent duration 105 ms
    c = ctx(phone="s", stress=1, word_initial=True, prev="aa", next="iy", next_in_word="iy")
    assert abs(DurationModel()(c) - 0.105) < 1e-12
