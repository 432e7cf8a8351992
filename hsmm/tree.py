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
    if occ <= 0:
        return 0.0
    mean = s1 / occ
    var = np.maximum(s2 / occ - mean ** 2, var_floor)
    return float(-0.5 * occ * (len(s1) * (1 + np.log(2 * np.pi)) + np.log(var).sum()))


@dataclass
class Node:
    items: np.ndarray
    question: int | None = None
    yes: "Node | None" = None
    no: "Node | None" = None
    leaf: int | None = None
    gain: float = 0.0


@dataclass
class ContextTree:
    """A fitted tree: ``root``, the question names it asks in order of splitting (``split_order``), and the
    leaf index of every training item (``item_leaf``)."""

    root: Node
    questions: list
    split_order: list = field(default_factory=list)
    n_leaves: int = 0
    item_leaf: np.ndarray | None = None

    def leaf_of(self, label: str) -> int:
        """The leaf a (possibly unseen) full-context label falls into."""
        node = self.root
        while node.leaf is None:
            node = node.yes if self.questions[node.question].matches(label) else node.no
        return node.leaf


def grow(labels, occ, s1, s2, questions, alpha: float = 1.0, min_occupancy: float = 10.0,
         var_floor: np.ndarray | None = None) -> ContextTree:
    """Grow a tree over items ``labels`` with statistics ``occ (n,)``, ``s1, s2 (n, D)``."""
    occ, s1, s2 = np.asarray(occ, float), np.asarray(s1, float), np.asarray(s2, float)
    n, D = s1.shape
    if len(labels) != n or len(occ) != n:
        raise VsynthError("labels and statistics must describe the same items")
    if var_floor is None:
        tot = occ.sum()
        var_floor = 1e-3 * np.maximum(s2.sum(0) / tot - (s1.sum(0) / tot) ** 2, 1e-12)
    answers = np.array([[q.matches(lab) for lab in labels] for q in questions], dtype=bool)  # (Q, n)
    threshold = alpha * D * np.log(max(occ.sum(), 2.0))

    def best_split(items):
        o, a, b = occ[items], s1[items], s2[items]
        base = node_loglik(o.sum(), a.sum(0), b.sum(0), var_floor)
        A = answers[:, items]                                           # (Q, m)
        oy, ay, by = A @ o, A @ a, A @ b                                # (Q,), (Q, D)
        on, an, bn = o.sum() - oy, a.sum(0) - ay, b.sum(0) - by
        ok = (oy >= min_occupancy) & (on >= min_occupancy)
        if not ok.any():
            return None, 0.0
        gains = np.full(len(questions), -np.inf)
        for q in np.flatnonzero(ok):
            gains[q] = (node_loglik(oy[q], ay[q], by[q], var_floor) + node_loglik(on[q], an[q], bn[q], var_floor)
                        - base)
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
