"""``HSMMRegressor``: the paper's HMM baseline, trained as HTS trains it, behind the estimators' fit/predict.

``fit(X, y)`` takes the full-context unit sequences of utterances (:class:`hsmm.labels.UnitSequence`, from
the featurizer :class:`hsmm.labels.ContextLabels`, which picks the units and the questions) and their AAM
tracks ``(n_frames, n_dims)``; ``predict(X)`` gives tracks of new utterances at their given unit timing. As
a Pipeline, ``Pipeline([("features", ContextLabels(units="ph")), ("model", HSMMRegressor())])`` maps
utterances to tracks like every other system.

Frame rate. Video phones last 2-3 frames on average (86 ms at 29.97 fps), too few for five states, so the
model works at ``frame_rate`` (200 Hz: HTS's 5 ms shift): tracks are interpolated up (cubic spline through
the frame centres) for training and generated trajectories are sampled back at the video frame centres. At
200 Hz a one-frame phone of 30 fps video has 6-7 frames.

Training (``fit``):

1. observations: static + delta + delta-delta of every AAM coefficient (:func:`hsmm.paramgen.deltas`);
2. monophone models (one five-state left-to-right HSMM per unit; diagonal Gaussians, Gaussian state
   durations), started from an even split of every unit of the given segmentation over its states;
3. ``n_mono_iter`` EM iterations: with ``boundaries="fixed"`` each unit is re-estimated within its given
   boundaries (the segmentation synthesis will impose); ``"embedded"`` re-estimates on whole utterances with
   the unit boundaries free, HTS's HERest (slower; ``max_duration`` bounds a state's length);
4. full-context statistics: occupancy and first and second moments of every state of every unit instance,
   and its expected state durations, from one more E-step (each instance seen once, so this is the full-
   context model HTS re-estimates from the monophones before clustering);
5. a context tree per state position and one for the duration vectors (:func:`hsmm.tree.grow`: the
   question file, MDL with factor ``alpha``, ``min_occupancy``);
6. ``n_tied_iter`` EM iterations of the tied models (the same ``boundaries`` rule).

Synthesis (``predict``): each unit's context falls into a leaf of every tree; within the unit's given number
of frames ``T`` the state durations are ``d_s = mu_s + rho sigma2_s`` with ``rho = (T - sum mu) /
sum sigma2`` (HTS's rule for a given phone duration), rounded so every state keeps at least one frame; the
trajectory is the MLPG solution (:func:`hsmm.paramgen.mlpg`), or with ``gv=True`` the global-variance
solution (:func:`hsmm.paramgen.mlpg_gv`, statistics of the training tracks).

Saved with :mod:`common.persist` (one checked ``.npz``, no pickle).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from common.errors import ModelFileError, VsynthError, VsynthWarning
from common.estimator import SequenceRegressor
from common.labels.hts_questions import Question

from .context import CompiledQuestion, answers, compile_questions, verify_compiled
from .frames import downsample, model_frames, state_durations, upsample
from .model import TiedHSMM
from .paramgen import deltas, mlpg, mlpg_gv
from .tree import ContextTree, grow


@dataclass
class _Training:
    """What the training steps share: per-utterance observations at the model rate (float32), every unit
    instance's context, unit and boundaries (all utterances in a row), the training sequences ``(utterance,
    first instance, end instance)``, the observations' global variance and their number of frames."""

    obs: list
    contexts: list
    inst_unit: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    seqs: list
    global_var: np.ndarray
    n_frames: int

    def slices(self):
        """The observations of each training sequence as float64, made as they are read."""
        return (self.obs[k][self.starts[i0]: self.ends[i1 - 1]].astype(np.float64) for k, i0, i1 in self.seqs)

    def segments(self):
        """Each training sequence's unit edges, relative to its first frame."""
        return [np.append(self.starts[i0:i1], self.ends[i1 - 1]) - self.starts[i0] for _, i0, i1 in self.seqs]


class HSMMRegressor(SequenceRegressor):
    """Five-state explicit-duration HSMM over full-context units with tree-clustered states (see the module
    docstring).

    Parameters
    ----------
    n_states : int
    frame_rate : float
        Model frame rate in Hz.
    boundaries : {"fixed", "embedded"}
    n_mono_iter, n_tied_iter : int
        EM iterations of the monophone and of the tied models.
    alpha : float
        MDL factor (1 is the MDL criterion; larger gives smaller trees).
    min_occupancy : float
        Least occupancy (frames at ``frame_rate``; instances for the duration tree) of a leaf.
    var_floor : float
        Output variance floor as a fraction of the global variance.
    dur_var_floor : float
        Duration variance floor (frames^2).
    max_duration : int or None
        Longest state duration (frames at ``frame_rate``); None: the longest unit of the training data.
    gv : bool
        Global-variance-aware parameter generation.
    gv_weight : float

    Attributes
    ----------
    fps_ : float
    n_dims_ : int
    units_ : list of str
        Unit inventory of the training data (the monophone models).
    trees_ : list of ContextTree
        One per state position.
    duration_tree_ : ContextTree
    log_likelihood_ : dict
        ``{"monophone": [...], "tied": [...]}``: average log likelihood per frame at each EM iteration.
    n_instances_ : int
    fit_seconds_ : float

    Examples
    --------
    >>> from sklearn.pipeline import Pipeline
    >>> from hsmm import ContextLabels, HSMMRegressor
    >>> from common.examples import toy_data
    >>> utts, tracks = toy_data()                 # eight short utterances, a random track for each
    >>> model = Pipeline([("features", ContextLabels()),
    ...                   ("model", HSMMRegressor(n_mono_iter=1, n_tied_iter=1, min_occupancy=5))])
    >>> [p.shape for p in model.fit(utts, tracks).predict(utts[:2])]
    [(50, 5), (48, 5)]
    """

    _fitted_attr = "means_"
    _covers = "labels cover"
    _state_attrs = ("fps", "n_dims", "max_duration", "n_instances", "log_likelihood", "fit_seconds", "means", "vars",
                    "dur_mean", "dur_var", "gv_mean", "gv_var", "state_offsets")

    def __init__(self, n_states: int = 5, frame_rate: float = 200.0, boundaries: str = "fixed",
                 n_mono_iter: int = 3, n_tied_iter: int = 2, alpha: float = 1.0, min_occupancy: float = 10.0,
                 var_floor: float = 0.01, dur_var_floor: float = 0.5, max_duration: int | None = None,
                 gv: bool = False, gv_weight: float = 1.0, verbose: bool = False):
        self.n_states = n_states
        self.frame_rate = frame_rate
        self.boundaries = boundaries
        self.n_mono_iter = n_mono_iter
        self.n_tied_iter = n_tied_iter
        self.alpha = alpha
        self.min_occupancy = min_occupancy
        self.var_floor = var_floor
        self.dur_var_floor = dur_var_floor
        self.max_duration = max_duration
        self.gv = gv
        self.gv_weight = gv_weight
        self.verbose = verbose

    # --- validation -------------------------------------------------------------------------------------------
    def _check_params(self):
        if self.boundaries not in ("fixed", "embedded"):
            raise VsynthError(f"boundaries must be 'fixed' or 'embedded', got {self.boundaries!r}")
        if int(self.n_states) < 1 or float(self.frame_rate) <= 0:
            raise VsynthError("n_states must be at least 1 and frame_rate positive")

    def _check_input(self, seq, name):
        if not hasattr(seq, "contexts"):
            where = f"utterance {name}: " if name else ""
            raise VsynthError(f"{where}the HSMM takes unit sequences from hsmm.ContextLabels, got "
                              f"{type(seq).__name__}: "
                              f"use Pipeline([('features', ContextLabels(units=...)), ('model', HSMMRegressor())])")

    def _n_frames(self, seq):
        return seq.n_frames

    def _units(self, seq):
        """``(labels, model-rate starts, ends)`` of the units of a :class:`~hsmm.labels.UnitSequence`."""
        self._check_input(seq, getattr(seq, "id", ""))
        k = self.frame_rate / seq.fps
        n = model_frames(seq.n_frames, seq.fps, self.frame_rate)
        edges = np.minimum(np.round(np.append(seq.starts, seq.ends[-1]) * k).astype(np.int64), n)
        edges[-1] = n
        return list(seq.labels), edges[:-1], edges[1:]

    def _log(self, msg):
        if self.verbose:
            print(msg, flush=True)

    # --- fit -------------------------------------------------------------------------------------------------
    def fit(self, X, y):
        """Steps 1-6 of the module docstring on unit sequences ``X`` and tracks ``y``.

        Parameters
        ----------
        X : list of UnitSequence
        y : list of arrays ``(n_frames_i, n_dims)``

        Returns
        -------
        self : HSMMRegressor
        """
        t_start = time.perf_counter()
        self._check_params()
        X, y = self._check_sequences(X, y, dtype=np.float64)
        fps = {float(u.fps) for u in X}
        if len(fps) != 1:
            raise VsynthError(f"utterances have different frame rates {sorted(fps)}")
        self.fps_, self.n_dims_ = fps.pop(), y[0].shape[1]
        data = self._training_data(X, y)
        mono, chains = self._train_monophones(data)
        stats = self._instance_statistics(mono, data, chains)
        self._grow_trees(X, data, stats)
        self._train_tied(data, stats)
        self.fit_seconds_ = time.perf_counter() - t_start
        return self

    def _training_data(self, X, y) -> "_Training":
        """Step 1: observations and unit boundaries at the model rate, the training sequences."""
        N, rate = int(self.n_states), float(self.frame_rate)
        obs, spans, contexts, lab = [], [], [], []
        for u, a in zip(X, y):
            obs.append(deltas(upsample(a, self.fps_, rate)).astype(np.float32))
            labels, st, en = self._units(u)
            spans.append((st, en))
            contexts += u.contexts
            lab += labels
        self.units_ = sorted(set(lab))
        unit_id = {p: k for k, p in enumerate(self.units_)}
        self.n_instances_ = len(lab)
        longest = max(int((en - st).max()) for st, en in spans)
        if self.max_duration:
            self.max_duration_ = int(self.max_duration)
        elif self.boundaries == "fixed":
            self.max_duration_ = max(longest - N + 1, 1)
        else:   # free boundaries: long enough for the longest unit spread over its states, with slack
            self.max_duration_ = max(2 * int(np.ceil(longest / N)), 10)
        global_var = np.concatenate(obs).astype(np.float64).var(0)
        self.gv_mean_, self.gv_var_ = self._gv_stats(obs)
        starts = np.concatenate([st for st, _ in spans])       # unit boundaries, all instances in a row
        ends = np.concatenate([en for _, en in spans])
        return _Training(obs=obs, contexts=contexts, inst_unit=np.array([unit_id[p] for p in lab], dtype=np.int64),
                         starts=starts, ends=ends, seqs=self._sequences(obs, spans, N), global_var=global_var,
                         n_frames=sum(len(o) for o in obs))

    def _train_monophones(self, data):
        """Steps 2-3: one model per unit, a flat start within the given boundaries, ``n_mono_iter`` EM."""
        N = int(self.n_states)
        mono = TiedHSMM(len(self.units_) * N, 3 * self.n_dims_, self.max_duration_, self.var_floor,
                        self.dur_var_floor)
        mono.set_floor(data.global_var)
        chains = [self._chain(data.inst_unit[i0:i1] * N, N) for _, i0, i1 in data.seqs]
        mono.flat_start(data.slices(), chains, data.segments())
        self.log_likelihood_ = {"monophone": [], "tied": []}
        for it in range(int(self.n_mono_iter)):
            ll = mono.em_step(data.slices(), chains) / data.n_frames
            self.log_likelihood_["monophone"].append(ll)
            self._log(f"monophone EM {it + 1}: log likelihood per frame {ll:.3f}")
        return mono, chains

    def _instance_statistics(self, mono, data, chains) -> dict:
        """Step 4: occupancy, first and second moments and expected durations of every state of every unit
        instance, from one more E-step of the monophones."""
        N, D3 = int(self.n_states), 3 * self.n_dims_
        n_inst = self.n_instances_
        st = {"occ": np.zeros((n_inst, N)), "s1": np.zeros((n_inst, N, D3)), "s2": np.zeros((n_inst, N, D3)),
              "d1": np.zeros((n_inst, N)), "d2": np.zeros((n_inst, N))}
        dgrid = np.arange(1, self.max_duration_ + 1, dtype=np.float64)
        for (_, i0, i1), o, chain in zip(data.seqs, data.slices(), chains):
            _, gamma, dur = mono.posteriors(o, chain)
            inst = np.repeat(np.arange(i0, i1), N)
            pos = np.tile(np.arange(N), i1 - i0)
            st["occ"][inst, pos] += gamma.sum(0)
            st["s1"][inst, pos] += gamma.T @ o
            st["s2"][inst, pos] += gamma.T @ (o ** 2)
            g = dgrid[: dur.shape[1]]
            mass = np.maximum(dur.sum(1), 1e-12)
            st["d1"][inst, pos] += (dur * g).sum(1) / mass
            st["d2"][inst, pos] += (dur * g ** 2).sum(1) / mass
        return st

    def _grow_trees(self, X, data, stats):
        """Step 5: a context tree per state position and one for the duration vectors."""
        N = int(self.n_states)
        qs = list(X[0].questions)
        self.questions_, self.layout_ = qs, tuple(tuple(f) for f in X[0].layout)
        self._compiled_qs = verify_compiled(compile_questions(qs, self.layout_), data.contexts, self.layout_)
        A = answers(data.contexts, self._compiled_qs, self.layout_)
        floor = self.var_floor * data.global_var + 1e-12
        self.trees_ = []
        for s in range(N):
            t0 = time.perf_counter()
            tree = grow(None, stats["occ"][:, s], stats["s1"][:, s], stats["s2"][:, s], qs, alpha=self.alpha,
                        min_occupancy=self.min_occupancy, var_floor=floor, answers=A)
            self.trees_.append(tree)
            self._log(f"state {s + 2} tree: {tree.n_leaves} leaves ({time.perf_counter() - t0:.1f} s)")
        self.duration_tree_ = grow(None, np.ones(self.n_instances_), stats["d1"], stats["d2"], qs, alpha=self.alpha,
                                   min_occupancy=self.min_occupancy,
                                   var_floor=np.full(N, self.dur_var_floor), answers=A)
        self._log(f"duration tree: {self.duration_tree_.n_leaves} leaves")

    def _train_tied(self, data, stats):
        """Step 6: the tied models, started from the pooled statistics of their leaves, ``n_tied_iter`` EM."""
        N = int(self.n_states)
        offsets = np.cumsum([0] + [t.n_leaves for t in self.trees_])
        self.state_offsets_ = offsets
        n_dur = self.duration_tree_.n_leaves * N
        tied = TiedHSMM(int(offsets[-1]), 3 * self.n_dims_, self.max_duration_, self.var_floor, self.dur_var_floor,
                        n_dur_states=n_dur)
        tied.set_floor(data.global_var)
        acc = tied.accumulator()
        out_id = np.stack([offsets[s] + self.trees_[s].item_leaf for s in range(N)], axis=1)   # (n_inst, N)
        dur_id = self.duration_tree_.item_leaf[:, None] * N + np.arange(N)[None]
        s1, s2 = stats.pop("s1"), stats.pop("s2")
        np.add.at(acc.occ, out_id.ravel(), stats["occ"].ravel())
        np.add.at(acc.sum, out_id.ravel(), s1.reshape(-1, s1.shape[2]))
        np.add.at(acc.sq, out_id.ravel(), s2.reshape(-1, s2.shape[2]))
        del s1, s2
        tied.update(acc)
        d1, d2 = stats["d1"], stats["d2"]
        cnt = np.bincount(dur_id.ravel(), minlength=n_dur).astype(np.float64)
        dm = np.bincount(dur_id.ravel(), weights=d1.ravel(), minlength=n_dur) / np.maximum(cnt, 1)
        dv = np.bincount(dur_id.ravel(), weights=d2.ravel(), minlength=n_dur) / np.maximum(cnt, 1) - dm ** 2
        tied.dur_mean, tied.dur_var = dm, np.maximum(dv, self.dur_var_floor)
        t_chains = [out_id[i0:i1].ravel() for _, i0, i1 in data.seqs]
        d_chains = [dur_id[i0:i1].ravel() for _, i0, i1 in data.seqs]
        for it in range(int(self.n_tied_iter)):
            ll = tied.em_step(data.slices(), t_chains, d_chains) / data.n_frames
            self.log_likelihood_["tied"].append(ll)
            self._log(f"tied EM {it + 1}: log likelihood per frame {ll:.3f}")
        self.means_, self.vars_ = tied.means.astype(np.float64), tied.vars.astype(np.float64)
        self.dur_mean_ = tied.dur_mean.reshape(-1, N)
        self.dur_var_ = tied.dur_var.reshape(-1, N)

    # --- training helpers ----------------------------------------------------------------------------------------
    def _gv_stats(self, obs):
        D = self.n_dims_
        v = np.stack([o[:, :D].astype(np.float64).var(0) for o in obs])
        return v.mean(0), np.maximum(v.var(0), 1e-12)

    def _sequences(self, obs, spans, N):
        """Training sequences ``(utterance, first instance, end instance)``: one per unit (fixed boundaries)
        or one per utterance (embedded). Units too short for ``N`` states are left out with a warning."""
        seqs, short, i = [], 0, 0
        for k, (st, en) in enumerate(spans):
            if self.boundaries == "embedded":
                if len(obs[k]) < N * len(st):
                    short += 1
                else:
                    seqs.append((k, i, i + len(st)))
            else:
                for j in range(len(st)):
                    if en[j] - st[j] < N:
                        short += 1
                    else:
                        seqs.append((k, i + j, i + j + 1))
            i += len(st)
        if short:
            what = "utterances" if self.boundaries == "embedded" else "units"
            warnings.warn(f"{short} {what} have fewer frames at {self.frame_rate:g} Hz than {N} states and were "
                          f"left out of training; raise frame_rate", VsynthWarning)
        if not seqs:
            raise VsynthError("no training unit is long enough for the states; raise frame_rate")
        return seqs

    @staticmethod
    def _chain(first_ids, N):
        return (first_ids[:, None] + np.arange(N)[None]).ravel()

    # --- predict -----------------------------------------------------------------------------------------------
    def predict(self, X):
        """AAM tracks ``(n_frames, n_dims)`` float32 of ``X``'s utterances at their own unit timing.

        Parameters
        ----------
        X : list of UnitSequence

        Returns
        -------
        list of float32 arrays ``(n_frames_i, n_dims)``
        """
        self._check_fitted()
        out = []
        N, rate = int(self.n_states), float(self.frame_rate)
        for utt in X:
            if abs(float(utt.fps) - self.fps_) > 1e-6:
                raise VsynthError(f"utterance {utt.id}: {utt.fps} fps, but the model was trained at {self.fps_} fps")
            _, st, en = self._units(utt)
            A = answers(utt.contexts, self._compiled_qs, self.layout_)
            out_ids = np.stack([self.state_offsets_[s] + self.trees_[s].leaves(A) for s in range(N)], axis=1)
            dur_leaf = self.duration_tree_.leaves(A)
            T = model_frames(utt.n_frames, utt.fps, rate)
            frame_state = np.empty(T, dtype=np.int64)
            for j in range(len(st)):
                L = int(en[j] - st[j])
                if L <= 0:
                    continue
                d = state_durations(self.dur_mean_[dur_leaf[j]], self.dur_var_[dur_leaf[j]], L)
                frame_state[st[j]: en[j]] = np.repeat(out_ids[j], d)
            mu, var = self.means_[frame_state], self.vars_[frame_state]
            if self.gv:
                traj = mlpg_gv(mu, var, self.gv_mean_, self.gv_var_, omega=self.gv_weight)
            else:
                traj = mlpg(mu, var)
            out.append(downsample(traj, utt.n_frames, utt.fps, rate).astype(np.float32))
        return out

    # --- persistence (common.persist) ---------------------------------------------------------------------------
    def _get_state(self) -> dict:
        return {**super()._get_state(), "units": list(self.units_),
                "questions": [[q.name, list(q.patterns)] for q in self.questions_],
                "layout": [list(f) for f in self.layout_],
                "question_tests": [[c.field, sorted(c.values)] for c in self._compiled_qs],
                "split_order": [t.split_order for t in self.trees_] + [self.duration_tree_.split_order],
                "trees": [t.to_arrays() for t in self.trees_ + [self.duration_tree_]]}

    def _set_state(self, st: dict) -> None:
        super()._set_state(st)
        self.fps_, self.n_dims_, self.units_ = float(st["fps"]), int(st["n_dims"]), list(st["units"])
        self.max_duration_, self.n_instances_ = int(st["max_duration"]), int(st["n_instances"])
        self.fit_seconds_ = float(st["fit_seconds"])
        self.questions_ = [Question(n, tuple(p)) for n, p in st["questions"]]
        self.layout_ = tuple(tuple(f) for f in st["layout"])
        self._compiled_qs = [CompiledQuestion(q, f, frozenset(v)) for q, (f, v) in
                             zip(self.questions_, st["question_tests"], strict=True)]
        trees = [ContextTree.from_arrays(t, self.questions_, order) for t, order in zip(st["trees"], st["split_order"])]
        self.trees_, self.duration_tree_ = trees[:-1], trees[-1]
        N = int(self.n_states)
        shape = (int(self.state_offsets_[-1]), 3 * self.n_dims_)
        if (self.means_.shape != shape or self.vars_.shape != shape
                or self.dur_mean_.shape != (self.duration_tree_.n_leaves, N)
                or any(t.n_leaves != int(b - a) for t, a, b in zip(self.trees_, self.state_offsets_[:-1],
                                                                      self.state_offsets_[1:]))):
            raise ModelFileError("the HSMM's trees and parameters disagree; train it again")
