"""Decision-tree context clustering with the MDL stopping rule (Shinoda and Watanabe 2000), as HTS does.

Input: per full-context item (a state of one full-context model, or a model's duration), its sufficient
statistics (occupancy ``Γ``, ``Σ γ o``, ``Σ γ o²`` over ``D`` dimensions) and its full-context label; and
the questions (:class:`common.labels.Question`). A node's log likelihood under one diagonal Gaussian is
``L(S) = -Γ(S)/2 (D (1 + log 2π) + Σ_d log σ²_d(S))``. A question splits a node into the items that match
and those that do not; the best split is the one of largest gain ``ΔL = L(yes) + L(no) - L(S)``. Splitting
stops where ``ΔL <= α D log Γ(root)`` (each extra leaf costs ``2 D`` parameters; ``α = 1`` by default) or
where a child would fall below ``min_occupancy``. Nodes are split best-gain first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.errors import VsynthError


def node_loglik(occ: float, s1: np.ndarray, s2: np.ndarray, var_floor: np.ndarray) -> float:
    """``L(S)`` of the module docstring: the log likelihood of a node's frames under one diagonal Gaussian.

    Parameters
    ----------
    occ : float
        Occupancy ``Γ`` of the node.
    s1, s2 : ndarray, shape ``(n_dims,)``
        ``Σ γ o`` and ``Σ γ o²``.
    var_floor : ndarray, shape ``(n_dims,)``
        Least variance of each dimension.

    Returns
    -------
    float
        0 where ``occ <= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> round(node_loglik(10.0, np.zeros(1), np.full(1, 10.0), np.full(1, 1e-3)), 3)   # 10 frames, variance 1
    -14.189
    """
    if occ <= 0:
        return 0.0
    mean = s1 / occ
    var = np.maximum(s2 / occ - mean ** 2, var_floor)
    return float(-0.5 * occ * (len(s1) * (1 + np.log(2 * np.pi)) + np.log(var).sum()))


@dataclass
class Node:
    """A node of a :class:`ContextTree`.

    Parameters
    ----------
    items : int ndarray
        Indices of the training items at the node (empty in a tree read back by :meth:`ContextTree.from_arrays`).
    question : int or None
        Index of the question that splits the node; None at a leaf.
    yes, no : Node or None
        The children for the items that match the question and those that do not.
    leaf : int or None
        The leaf index; None at an inner node.
    gain : float
        The split's log-likelihood gain ``ΔL``.

    Examples
    --------
    >>> import numpy as np
    >>> Node(np.arange(3)).leaf is None
    True
    """

    items: np.ndarray
    question: int | None = None
    yes: "Node | None" = None
    no: "Node | None" = None
    leaf: int | None = None
    gain: float = 0.0


@dataclass
class ContextTree:
    """A fitted tree: ``root``, the question names it asks in order of splitting (``split_order``), and the
    leaf index of every training item (``item_leaf``).

    Parameters
    ----------
    root : Node
    questions : list of Question
        The questions the tree may ask; a node's ``question`` indexes this list.
    split_order : list of str
        Names of the questions asked, in the order the splits were made.
    n_leaves : int
    item_leaf : int ndarray, shape ``(n_items,)``, or None
        Leaf of each training item (None in a tree read back by :meth:`from_arrays`).

    Attributes
    ----------
    root, questions, split_order, n_leaves, item_leaf
        As given.

    Examples
    --------
    >>> import numpy as np
    >>> from common.labels.hts_questions import Question
    >>> qs = [Question("C-aa", ("*-aa+*",)), Question("L-a", ("a-*",))]
    >>> labels, occ = ["a-aa+b", "b-aa+b", "a-iy+b", "b-iy+b"], np.full(4, 20.0)
    >>> mean = np.array([[0.0], [0.2], [5.0], [5.2]])                  # the vowel matters, the left phone not
    >>> tree = grow(labels, occ, occ[:, None] * mean, occ[:, None] * (mean ** 2 + 1), qs)
    >>> tree.split_order, tree.n_leaves, tree.item_leaf.tolist(), tree.leaf_of("x-iy+y")
    (['C-aa'], 2, [0, 0, 1, 1], 1)
    >>> tree.leaves(np.array([[True, False], [False, False]])).tolist()       # answers of two items
    [0, 1]
    >>> ContextTree.from_arrays(tree.to_arrays(), qs).leaf_of("x-aa+y")
    0
    """

    root: Node
    questions: list
    split_order: list = field(default_factory=list)
    n_leaves: int = 0
    item_leaf: np.ndarray | None = None

    def leaf_of(self, label: str) -> int:
        """The leaf a (possibly unseen) full-context label falls into.

        Parameters
        ----------
        label : str
            A label of the layout the questions are written for.

        Returns
        -------
        int
        """
        node = self.root
        while node.leaf is None:
            node = node.yes if self.questions[node.question].matches(label) else node.no
        return node.leaf

    def leaves(self, answers: np.ndarray) -> np.ndarray:
        """Leaves of many items at once from their answers ``(n_questions, n_items)``.

        Parameters
        ----------
        answers : bool ndarray, shape ``(n_questions, n_items)``
            Whether each question holds for each item (:func:`hsmm.context.answers`).

        Returns
        -------
        int ndarray, shape ``(n_items,)``
        """
        out = np.empty(answers.shape[1], dtype=np.int64)
        stack = [(self.root, np.arange(answers.shape[1]))]
        while stack:
            node, idx = stack.pop()
            if node.leaf is not None:
                out[idx] = node.leaf
                continue
            m = answers[node.question, idx]
            stack += [(node.yes, idx[m]), (node.no, idx[~m])]
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The tree as flat arrays (node 0 the root; ``question`` -1 at leaves), for a model file.

        Returns
        -------
        dict
            ``question``, ``yes``, ``no``, ``leaf`` (int arrays ``(n_nodes,)``, -1 where they do not apply) and
            ``gain`` (float array ``(n_nodes,)``).
        """
        nodes, order = [], {}
        stack = [self.root]
        while stack:
            nd = stack.pop()
            order[id(nd)] = len(nodes)
            nodes.append(nd)
            if nd.leaf is None:
                stack += [nd.no, nd.yes]
        q = np.array([-1 if nd.leaf is not None else nd.question for nd in nodes], dtype=np.int64)
        yes = np.array([order[id(nd.yes)] if nd.leaf is None else -1 for nd in nodes], dtype=np.int64)
        no = np.array([order[id(nd.no)] if nd.leaf is None else -1 for nd in nodes], dtype=np.int64)
        leaf = np.array([-1 if nd.leaf is None else nd.leaf for nd in nodes], dtype=np.int64)
        gain = np.array([nd.gain for nd in nodes])
        return {"question": q, "yes": yes, "no": no, "leaf": leaf, "gain": gain}

    @classmethod
    def from_arrays(cls, arrays: dict, questions, split_order=()) -> "ContextTree":
        """The tree :meth:`to_arrays` wrote.

        Parameters
        ----------
        arrays : dict
            ``question``, ``yes``, ``no``, ``leaf`` and optionally ``gain`` (0 without it).
        questions : list of Question
            The questions the arrays index.
        split_order : sequence of str

        Returns
        -------
        ContextTree
            Without training items (``item_leaf`` None, nodes' ``items`` empty).

        Raises
        ------
        VsynthError
            If the arrays are empty or a node is malformed (a leaf with a question, a child or question index out
            of range).
        """
        q, yes, no, leaf = (np.asarray(arrays[k]) for k in ("question", "yes", "no", "leaf"))
        n = len(q)
        bad = [i for i in range(n) if (q[i] < 0) != (leaf[i] >= 0) or (q[i] >= 0 and not (
            0 < yes[i] < n and 0 < no[i] < n and q[i] < len(questions)))]
        if n == 0 or bad:
            raise VsynthError(f"a stored context tree is malformed (node {bad[0] if bad else 0})")
        nodes = [Node(np.zeros(0, dtype=np.int64)) for _ in range(n)]
        for i, nd in enumerate(nodes):
            if q[i] < 0:
                nd.leaf = int(leaf[i])
            else:
                nd.question, nd.yes, nd.no = int(q[i]), nodes[yes[i]], nodes[no[i]]
                nd.gain = float(arrays["gain"][i]) if "gain" in arrays else 0.0
        return cls(nodes[0], list(questions), list(split_order), int((q < 0).sum()))


def _logliks(occ: np.ndarray, s1: np.ndarray, s2: np.ndarray, var_floor: np.ndarray) -> np.ndarray:
    """:func:`node_loglik` of many nodes at once: ``occ (Q,)``, ``s1, s2 (Q, D)``."""
    o = np.maximum(occ, 1e-12)[:, None]
    var = np.maximum(s2 / o - (s1 / o) ** 2, var_floor)
    return -0.5 * occ * (s1.shape[1] * (1 + np.log(2 * np.pi)) + np.log(var).sum(1))


def grow(labels, occ, s1, s2, questions, alpha: float = 1.0, min_occupancy: float = 10.0,
         var_floor: np.ndarray | None = None, answers: np.ndarray | None = None) -> ContextTree:
    """Grow a tree over items ``labels`` with statistics ``occ (n,)``, ``s1, s2 (n, D)``.

    ``answers`` ``(n_questions, n)`` bool, if given, replaces matching the questions against ``labels``
    (:func:`hsmm.context.answers` computes it fast from parsed fields); ``labels`` may then be None.

    Parameters
    ----------
    labels : list of str or None
        Each item's full-context label.
    occ : array_like, shape ``(n_items,)``
    s1, s2 : array_like, shape ``(n_items, n_dims)``
        Each item's ``Σ γ o`` and ``Σ γ o²``.
    questions : list of Question
    alpha : float
        MDL factor: a split must gain more than ``alpha * n_dims * log Γ(root)``.
    min_occupancy : float
        Least occupancy of either child of a split.
    var_floor : ndarray, shape ``(n_dims,)``, or None
        Least variance; None: 1e-3 times the global variance of the items.
    answers : bool array_like, shape ``(n_questions, n_items)``, or None

    Returns
    -------
    ContextTree
        With ``split_order`` and ``item_leaf`` set.

    Raises
    ------
    VsynthError
        If the labels, statistics and answers do not describe the same items.

    Examples
    --------
    >>> import numpy as np
    >>> from common.labels.hts_questions import Question
    >>> qs = [Question("C-aa", ("*-aa+*",)), Question("L-a", ("a-*",))]
    >>> labels, occ = ["a-aa+b", "b-aa+b", "a-iy+b", "b-iy+b"], np.full(4, 20.0)
    >>> mean = np.array([[0.0], [0.2], [5.0], [5.2]])                  # the vowel matters, the left phone not
    >>> tree = grow(labels, occ, occ[:, None] * mean, occ[:, None] * (mean ** 2 + 1), qs)
    >>> tree.split_order, tree.n_leaves, tree.item_leaf.tolist()
    (['C-aa'], 2, [0, 0, 1, 1])
    """
    occ, s1, s2 = np.asarray(occ, float), np.asarray(s1, float), np.asarray(s2, float)
    n, D = s1.shape
    if answers is None:
        if labels is None or len(labels) != n:
            raise VsynthError("labels and statistics must describe the same items")
        answers = np.array([[q.matches(lab) for lab in labels] for q in questions], dtype=bool)  # (Q, n)
    answers = np.asarray(answers, dtype=bool)
    if len(occ) != n or answers.shape != (len(questions), n):
        raise VsynthError(f"statistics of {len(occ)} and {n} items and answers {answers.shape} for "
                          f"{len(questions)} questions do not describe the same items")
    if var_floor is None:
        tot = occ.sum()
        var_floor = 1e-3 * np.maximum(s2.sum(0) / tot - (s1.sum(0) / tot) ** 2, 1e-12)
    threshold = alpha * D * np.log(max(occ.sum(), 2.0))

    def best_split(items):
        o, a, b = occ[items], s1[items], s2[items]
        base = node_loglik(o.sum(), a.sum(0), b.sum(0), var_floor)
        A = answers[:, items].astype(np.float64)                        # (Q, m)
        oy, ay, by = A @ o, A @ a, A @ b                                # (Q,), (Q, D)
        on, an, bn = o.sum() - oy, a.sum(0) - ay, b.sum(0) - by
        ok = (oy >= min_occupancy) & (on >= min_occupancy)
        if not ok.any():
            return None, 0.0
        gains = np.where(ok, _logliks(oy, ay, by, var_floor) + _logliks(on, an, bn, var_floor) - base, -np.inf)
        q = int(np.argmax(gains))
        return q, float(gains[q])

    root = Node(np.arange(n))
    tree = ContextTree(root, list(questions))
    frontier = []
    q, g = best_split(root.items)
    if q is not None:
        frontier.append((g, q, root))
    while frontier:
        frontier.sort(key=lambda x: x[0])
        g, q, node = frontier.pop()
        if g <= threshold:
            continue
        node.question, node.gain = q, g
        mask = answers[q, node.items]
        node.yes, node.no = Node(node.items[mask]), Node(node.items[~mask])
        tree.split_order.append(questions[q].name)
        for child in (node.yes, node.no):
            cq, cg = best_split(child.items)
            if cq is not None:
                frontier.append((cg, cq, child))
    leaves = []
    stack = [root]
    while stack:
        nd = stack.pop()
        if nd.question is None:
            nd.leaf = len(leaves)
            leaves.append(nd)
        else:
            stack += [nd.no, nd.yes]
    tree.n_leaves = len(leaves)
    tree.item_leaf = np.empty(n, dtype=np.int64)
    for lf in leaves:
        tree.item_leaf[lf.items] = lf.leaf
    return tree
