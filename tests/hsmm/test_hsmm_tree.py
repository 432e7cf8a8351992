import numpy as np
import pytest

from common.labels import full_context_labels, parse_label, questions
from common.phones import QUESTIONS
from hsmm.tree import grow


def items(generated_utterances, effect, rng, occ=20.0, sd=0.5):
    labels = [lab for u in generated_utterances[:60] for lab in full_context_labels(u)]
    fields = [parse_label(lab) for lab in labels]
    means = np.array([effect(f) for f in fields], dtype=float)[:, None] * np.ones((1, 2))
    n = len(labels)
    o = np.full(n, occ)
    x = means + rng.normal(0, sd / np.sqrt(occ), size=(n, 2))   # item sample means
    s1 = o[:, None] * x
    s2 = o[:, None] * (x ** 2 + sd ** 2)
    return labels, o, s1, s2


@pytest.mark.slow
def test_tree_splits_on_the_right_questions_first(generated_utterances):
    rng = np.random.default_rng(0)

    def effect(f):
        return 4.0 * (f["p3"] in QUESTIONS["Vowel"]) + 1.5 * (f["p4"] in QUESTIONS["Bilabial"])
    labels, o, s1, s2 = items(generated_utterances, effect, rng)
    tree = grow(labels, o, s1, s2, questions())
    assert tree.split_order[0] == "C-Vowel"
    assert "R-Bilabial" in tree.split_order[1:3]
    # every leaf is pure in the two true contexts
    for leaf in range(tree.n_leaves):
        sel = tree.item_leaf == leaf
        assert len({effect(parse_label(labels[i])) for i in np.flatnonzero(sel)}) == 1
    assert tree.leaf_of(labels[0]) == tree.item_leaf[0]


@pytest.mark.slow
def test_mdl_stops_on_noise(generated_utterances):
    rng = np.random.default_rng(1)
    labels, o, s1, s2 = items(generated_utterances, lambda f: 0.0, rng)
    tree = grow(labels, o, s1, s2, questions())
    assert tree.n_leaves <= 3


@pytest.mark.slow
def test_minimum_occupancy(generated_utterances):
    rng = np.random.default_rng(2)
    labels, o, s1, s2 = items(generated_utterances, lambda f: 3.0 * (f["p3"] == "zh"), rng, occ=2.0)
    tree = grow(labels, o, s1, s2, questions(), min_occupancy=1e9)
    assert tree.n_leaves == 1
