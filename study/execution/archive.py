"""The Pareto archive of a run: the feasible non-dominated designs of every evaluation so far, kept incrementally.

The front of all feasible evaluations is the front of the last front and the new ones (domination is
transitive), so each step merges only its own feasible evaluations into the archive; the first of equal designs
stays, as in the run's record. The archive holds arrays; its rows become a frame only when asked
(:meth:`ParetoArchive.arrays`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ParetoArchive"]


class ParetoArchive:
    """Feasible non-dominated evaluations, in evaluation order.

    Parameters
    ----------
    n_var : int; design variables
    n_out : int; outputs per evaluation
    signs : sequence of float, shape (n_obj,); +1 to minimise an objective, -1 to maximise it
    """

    def __init__(self, n_var: int, n_out: int, signs) -> None:
        self.signs = np.asarray(signs, dtype=float)
        self.generation = np.empty(0, dtype=np.int64)
        self.x = np.empty((0, n_var))
        self.values = np.empty((0, n_out))
        self.f = np.empty((0, len(self.signs)))
        self._keys: list[bytes] = []

    def __len__(self) -> int:
        return len(self.x)

    def update(
        self, generation: int, xs: np.ndarray, values: np.ndarray, objectives: np.ndarray, feasible: np.ndarray
    ) -> None:
        """Merge one step's evaluations.

        Parameters
        ----------
        generation : int; the step's number
        xs : numpy.ndarray, shape (n, n_var); its designs
        values : numpy.ndarray, shape (n, n_out); their outputs
        objectives : numpy.ndarray, shape (n, n_obj); their objectives, as the campaign states them
        feasible : numpy.ndarray of bool, shape (n,)
        """
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        if not len(self.signs) or not feasible.any():
            return
        rows = np.flatnonzero(feasible)
        x = np.ascontiguousarray(np.reshape(xs, (len(xs), -1))[rows], dtype="<f8")
        keys, fresh, known = [], [], set(self._keys)
        for i, row in enumerate(x):  # the first of equal designs, as in the whole run's record
            key = row.tobytes()
            if key not in known:
                known.add(key)
                keys.append(key)
                fresh.append(i)
        if not fresh:
            return
        fresh = np.array(fresh)
        new_f = np.asarray(objectives, dtype=float)[rows[fresh]] * self.signs
        f = np.vstack([self.f, new_f])
        keep = np.sort(NonDominatedSorting().do(f, only_non_dominated_front=True))
        m = len(self.f)
        old, added = keep[keep < m], keep[keep >= m] - m
        if not len(added) and len(old) == m:
            return
        new_rows = rows[fresh[added]]
        self.generation = np.concatenate([self.generation[old], np.full(len(added), generation)])
        self.x = np.vstack([self.x[old], x[fresh[added]]])
        self.values = np.vstack([self.values[old], np.reshape(values, (len(xs), -1))[new_rows]])
        self.f = f[keep]
        self._keys = [self._keys[i] for i in old] + [keys[j] for j in added]

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The archive's generations (m,), designs (m, n_var) and outputs (m, n_out)."""
        return self.generation, self.x, self.values
