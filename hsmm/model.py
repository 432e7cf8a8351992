"""A tied-state explicit-duration HSMM: diagonal Gaussian outputs, Gaussian state durations, EM training.

Each training sequence comes with its chain of state ids (for vsynth, five states per unit, the ids those of
the unit's model or, after tree clustering, of the tied leaves); states with the same id share parameters.
Durations may be tied apart from outputs (HTS clusters them with a tree of their own): a second chain of
duration ids, over ``n_dur_states`` duration densities, defaults to the output chain.
E-step: :func:`hsmm.inference.forward_backward` per sequence; M-step: occupancy-weighted means and
variances (variance floored at ``var_floor`` times the global variance) and duration means and variances from
the posterior duration counts (HTS's Gaussian duration model; the duration variance is floored at
``dur_var_floor`` frames^2). Duration probabilities are the Gaussian evaluated at ``1 .. max_duration``
and renormalised.
"""

from __future__ import annotations

import numpy as np

from common.errors import VsynthError

from .inference import forward_backward, viterbi


class TiedHSMM:
    """Parameters of ``n_states`` tied states and their EM updates.

    Parameters
    ----------
    n_states : int
    n_dims : int
    max_duration : int
    var_floor : float
        Output variance floor, as a fraction of the global variance of the training data.
    dur_var_floor : float
        Duration variance floor (frames^2).
    n_dur_states : int, optional
        Number of duration densities (default ``n_states``).

    Attributes
    ----------
    means, vars : ndarray, shape ``(n_states, n_dims)``
        Output means and variances (zeros and ones until trained).
    dur_mean, dur_var : ndarray, shape ``(n_dur_states,)``
        Duration means and variances in frames (3 and 1 until trained).
    floor : ndarray, shape ``(n_dims,)``
        The output variance floor (:meth:`set_floor`; 1e-6 until set).

    Examples
    --------
    >>> import numpy as np
    >>> obs = np.r_[np.zeros(4), np.full(6, 3.0)][:, None] + np.random.default_rng(0).normal(0, 0.1, (10, 1))
    >>> m, chain = TiedHSMM(2, 1, max_duration=10), np.array([0, 1])      # two states, one dimension
    >>> m.init_uniform([obs], [chain])
    >>> lls = [m.em_step([obs], [chain]) for _ in range(3)]
    >>> bool(lls[0] < lls[1] < lls[2]), np.round(m.means.ravel(), 1).tolist(), m.segment(obs, chain).tolist()
    (True, [0.0, 3.0], [3, 9])
    """

    def __init__(self, n_states: int, n_dims: int, max_duration: int = 40, var_floor: float = 0.01,
                 dur_var_floor: float = 0.5, n_dur_states: int | None = None):
        self.n_states = n_states
        self.n_dur_states = n_states if n_dur_states is None else n_dur_states
        self.n_dims = n_dims
        self.max_duration = max_duration
        self.var_floor = var_floor
        self.dur_var_floor = dur_var_floor
        self.means = np.zeros((n_states, n_dims))
        self.vars = np.ones((n_states, n_dims))
        self.dur_mean = np.full(self.n_dur_states, 3.0)
        self.dur_var = np.full(self.n_dur_states, 1.0)
        self.floor = np.full(n_dims, 1e-6)

    # --- densities --------------------------------------------------------------------------------------
    def log_output(self, obs: np.ndarray, chain: np.ndarray) -> np.ndarray:
        """``(T, N)`` log densities of frames under the chain's states.

        Parameters
        ----------
        obs : ndarray, shape ``(n_frames, n_dims)``
        chain : int ndarray, shape ``(n_chain,)``
            State ids.

        Returns
        -------
        ndarray, shape ``(n_frames, n_chain)``
        """
        m, v = self.means[chain], self.vars[chain]                      # (N, D)
        diff = obs[:, None, :] - m[None]
        return -0.5 * ((diff ** 2 / v[None]).sum(-1) + np.log(2 * np.pi * v).sum(-1)[None])

    def log_duration(self, chain: np.ndarray) -> np.ndarray:
        """Log probabilities of durations ``1 .. max_duration`` of the chain's duration densities: the Gaussian
        at each duration, renormalised over them.

        Parameters
        ----------
        chain : int ndarray, shape ``(n_chain,)``
            Duration ids.

        Returns
        -------
        ndarray, shape ``(n_chain, max_duration)``
        """
        d = np.arange(1, self.max_duration + 1)[None, :]
        mu, var = self.dur_mean[chain][:, None], self.dur_var[chain][:, None]
        lp = -0.5 * (d - mu) ** 2 / var
        return lp - np.logaddexp.reduce(lp, axis=1, keepdims=True)

    # --- initialisation ------------------------------------------------------------------------------------
    def set_floor(self, global_var: np.ndarray) -> None:
        """Set :attr:`floor` to ``var_floor * global_var`` (plus 1e-12).

        Parameters
        ----------
        global_var : array_like, shape ``(n_dims,)``
        """
        self.floor = self.var_floor * np.asarray(global_var, dtype=np.float64) + 1e-12

    def init_uniform(self, sequences, chains, dur_chains=None) -> None:
        """A flat start (:meth:`flat_start`, one segment per sequence) with the variance floor set from the
        variance of all the sequences' frames.

        Parameters
        ----------
        sequences : iterable of arrays ``(T, n_dims)``
        chains : list of int arrays
            The state ids of each sequence.
        dur_chains : list of int arrays, optional
            Duration ids (default: the chains).
        """
        sequences = list(sequences)
        self.set_floor(np.concatenate(sequences).var(0))
        self.flat_start(sequences, chains, dur_chains=dur_chains)

    def flat_start(self, sequences, chains, segments=None, dur_chains=None) -> None:
        """Statistics from an even split of every segment of every sequence over its states, then the M-step.

        Parameters
        ----------
        sequences : iterable of arrays ``(T, n_dims)``
        chains : list of int arrays
            The state ids of each sequence; with ``S`` segments, ``len(chain) / S`` states per segment.
        segments : list of int arrays, optional
            Each sequence's segment edges (frame offsets, 0 first, its length last: the given unit
            boundaries, HTS's initialisation from labelled segments); by default the whole sequence is one.
        dur_chains : list of int arrays, optional
            Duration ids (default: the chains).

        Raises
        ------
        VsynthError
            If a sequence has fewer frames than states.
        """
        acc = self.accumulator()
        for j, (obs, chain) in enumerate(zip(sequences, chains)):
            T, n = len(obs), len(chain)
            if n > T:
                raise VsynthError(f"a sequence of {T} frames cannot hold {n} states")
            edges_u = np.array([0, T]) if segments is None else np.asarray(segments[j])
            N = n // (len(edges_u) - 1)
            gamma = np.zeros((T, n))
            dur = np.zeros((n, self.max_duration))
            for u in range(len(edges_u) - 1):
                edges = np.linspace(edges_u[u], edges_u[u + 1], N + 1).round().astype(int)
                for s in range(N):
                    gamma[edges[s]:edges[s + 1], u * N + s] = 1.0
                    dur[u * N + s, min(max(edges[s + 1] - edges[s], 1), self.max_duration) - 1] = 1.0
            acc.add(obs, chain, gamma, dur, None if dur_chains is None else dur_chains[j])
        self.update(acc)

    # --- EM -------------------------------------------------------------------------------------------------
    def accumulator(self) -> "_Acc":
        """Empty sufficient statistics for :meth:`update`.

        Returns
        -------
        _Acc
            ``occ`` ``(n_states,)``, ``sum`` and ``sq`` ``(n_states, n_dims)``, ``dur``
            ``(n_dur_states, max_duration)``, all zeros; ``add(obs, chain, gamma, dur, dur_chain)`` adds a sequence.
        """
        return _Acc(self.n_states, self.n_dims, self.max_duration, self.n_dur_states)

    def posteriors(self, obs, chain, dur_chain=None):
        """``(loglik, gamma (T, N), dur (N, d))`` of one sequence (``d <= max_duration``: durations a sequence
        this short cannot hold are left out).

        Parameters
        ----------
        obs : ndarray, shape ``(T, n_dims)``
        chain : int ndarray, shape ``(N,)``
            State ids.
        dur_chain : int ndarray, shape ``(N,)``, optional
            Duration ids (default: ``chain``).

        Returns
        -------
        loglik : float
        gamma : ndarray, shape ``(T, N)``
            Frame occupancies.
        dur : ndarray, shape ``(N, d)``
            Posterior duration probabilities, ``d = min(max_duration, max(T - N + 1, 1))``.
        """
        logP = self.log_duration(chain if dur_chain is None else dur_chain)
        return forward_backward(self.log_output(obs, chain), logP[:, : max(len(obs) - len(chain) + 1, 1)])

    def em_step(self, sequences, chains, dur_chains=None) -> float:
        """One EM iteration over ``sequences`` (any iterable of arrays, read once: e.g. slices made on the
        fly); returns the total log likelihood before the update.

        Parameters
        ----------
        sequences : iterable of arrays ``(T, n_dims)``
        chains : list of int arrays
            State ids of each sequence.
        dur_chains : list of int arrays, optional
            Duration ids (default: the chains).

        Returns
        -------
        float
        """
        acc = self.accumulator()
        total = 0.0
        for obs, chain, dchain in zip(sequences, chains, dur_chains if dur_chains is not None else chains):
            ll, gamma, dur = self.posteriors(obs, chain, dchain)
            acc.add(obs, chain, gamma, dur, dchain)
            total += ll
        self.update(acc)
        return total

    def update(self, acc) -> None:
        """The M-step from accumulated statistics: means, variances (floored at :attr:`floor`) and duration
        means and variances (floored at ``dur_var_floor``); states that saw no data keep their parameters.

        Parameters
        ----------
        acc : _Acc
            From :meth:`accumulator`, with sequences added.
        """
        occ = acc.occ[:, None]
        seen = acc.occ > 1e-8
        mean = np.where(seen[:, None], acc.sum / np.maximum(occ, 1e-12), self.means)
        var = np.where(seen[:, None], acc.sq / np.maximum(occ, 1e-12) - mean ** 2, self.vars)
        self.means, self.vars = mean, np.maximum(var, self.floor)
        dn = acc.dur.sum(1)
        d = np.arange(1, self.max_duration + 1)
        dm = np.where(dn > 1e-8, (acc.dur * d).sum(1) / np.maximum(dn, 1e-12), self.dur_mean)
        dv = np.where(dn > 1e-8, (acc.dur * d ** 2).sum(1) / np.maximum(dn, 1e-12) - dm ** 2, self.dur_var)
        self.dur_mean, self.dur_var = dm, np.maximum(dv, self.dur_var_floor)

    def segment(self, obs, chain, dur_chain=None) -> np.ndarray:
        """Viterbi end frame of each chain state.

        Parameters
        ----------
        obs : ndarray, shape ``(T, n_dims)``
        chain : int ndarray, shape ``(N,)``
        dur_chain : int ndarray, shape ``(N,)``, optional
            Duration ids (default: ``chain``).

        Returns
        -------
        int ndarray, shape ``(N,)``
            The last frame of each state.
        """
        return viterbi(self.log_output(obs, chain), self.log_duration(chain if dur_chain is None else dur_chain))[1]


class _Acc:
    """Sufficient statistics: occupancy, first and second moments per state, duration counts."""

    def __init__(self, S, D, Dmax, S_dur=None):
        self.occ = np.zeros(S)
        self.sum = np.zeros((S, D))
        self.sq = np.zeros((S, D))
        self.dur = np.zeros((S if S_dur is None else S_dur, Dmax))

    def add(self, obs, chain, gamma, dur, dur_chain=None):
        np.add.at(self.occ, chain, gamma.sum(0))
        np.add.at(self.sum, chain, gamma.T @ obs)
        np.add.at(self.sq, chain, gamma.T @ (obs ** 2))
        Dmax = self.dur.shape[1]
        if dur.shape[1] < Dmax:
            dur = np.pad(dur, ((0, 0), (0, Dmax - dur.shape[1])))
        np.add.at(self.dur, chain if dur_chain is None else dur_chain, dur[:, :Dmax])
