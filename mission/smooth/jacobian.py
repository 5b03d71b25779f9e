"""The smooth path's Jacobian as a fixed sparsity pattern (:class:`JacobianPattern`): every
possibly non-zero entry in CSR order, built once per problem (``mission.smooth.residuals``), then
filled from the residual evaluation's factors at each Jacobian the least squares ask for.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class JacobianPattern:
    """Every possibly non-zero entry of the Jacobian, in CSR order (rows, then columns).

    Entry ``j`` is ``coef[j] * factors[source[j]]``: a basis value times its row's factor for the
    axis of its column, or ``1.0`` times a ``tau`` value of its own (a product with 1.0 is exact).
    Each factor belongs to one row (``factor_row``), so a row whose factors are all zero (an
    inactive hinge: most obstacle, bounds and parameter-speed rows) is skipped unread. The first
    ``dense_rows`` rows (the smoothness terms: never all zero) are read without that test; their
    factors are the first ``dense_factors``.

    Attributes
    ----------
    coef : (E,) the basis values (1.0 in the ``tau`` column).
    source : (E,) index of each entry's factor (int32 below 2**31 factors).
    indices : (E,) int32 column of each entry.
    indptr : (R + 1,) where each row's entries start.
    factor_row : (F,) the row of each factor (R for a factor without entries: the basis of a
        sample at a fixed end control point).
    shape : (R, n_unknowns).
    dense_rows, dense_factors : see above (0: every row is tested).
    """

    coef: NDArray[np.float64]
    source: NDArray[np.integer]
    indices: NDArray[np.int32]
    indptr: NDArray[np.int64]
    factor_row: NDArray[np.int64]
    shape: tuple[int, int]
    dense_rows: int = 0
    dense_factors: int = 0

    @classmethod
    def build(cls, groups: list[list[tuple[NDArray, NDArray, NDArray, NDArray]]], n_factors: int,
              shape: tuple[int, int], *, dense_rows: int = 0) -> JacobianPattern:
        """The pattern of entries ``(rows, cols, coef, source)`` given in groups of rows (each
        group's rows after the previous group's; in any order inside a group; no two entries at
        one place). Sorting group by group bounds the scratch memory by the largest group.

        ``dense_rows``: the first rows, read without testing their factors; their factors must
        be the first ones (a ValueError otherwise).
        """
        src_dtype = np.int32 if n_factors < np.iinfo(np.int32).max else np.int64
        factor_row = np.full(n_factors, shape[0], dtype=np.int64)  # R: a factor without entries
        counts = np.zeros(shape[0], dtype=np.int64)
        coef: list[NDArray] = []
        source: list[NDArray] = []
        indices: list[NDArray] = []
        n_cols = np.int64(shape[1])
        for group in groups:
            rows = np.concatenate([g[0] for g in group]).astype(np.int64, copy=False)
            cols = np.concatenate([g[1] for g in group]).astype(np.int64, copy=False)
            src = np.concatenate([g[3] for g in group])
            # one key per entry (no two share a place): the sorted order is unique, and a
            # stable sort finds it in the few sorted runs the blocks come in (the axes, the
            # tau column) twice as fast as the default one
            order = np.argsort(rows * n_cols + cols, kind="stable")
            coef.append(np.concatenate([g[2] for g in group]).astype(float, copy=False)[order])
            source.append(src.astype(src_dtype, copy=False)[order])
            indices.append(cols.astype(np.int32)[order])
            factor_row[src] = rows
            counts += np.bincount(rows, minlength=shape[0])
        indptr = np.concatenate([[0], np.cumsum(counts)])
        dense = np.flatnonzero(factor_row < dense_rows)
        dense_factors = int(dense[-1]) + 1 if len(dense) else 0
        if np.any((factor_row[:dense_factors] >= dense_rows)
                  & (factor_row[:dense_factors] < shape[0])):
            raise ValueError(f"dense_rows = {dense_rows}: their factors are not the first ones")
        return cls(np.concatenate(coef), np.concatenate(source), np.concatenate(indices),
                   indptr, factor_row, shape, int(dense_rows), dense_factors)

    @cached_property
    def _dense(self) -> tuple[NDArray[np.intp], NDArray[np.int32], NDArray[np.int32]]:
        """The dense rows' entries: their factor indices (as ``intp``: ``take`` needs no
        conversion), columns and row starts (int32)."""
        e = int(self.indptr[self.dense_rows])
        return (self.source[:e].astype(np.intp), self.indices[:e].astype(np.int32),
                self.indptr[:self.dense_rows + 1].astype(np.int32))

    def matrix(self, factors: NDArray[np.float64]) -> sp.csr_array:
        """The CSR matrix at the factors (F,), without its zero entries (inactive rows)."""
        n_rows = self.shape[0]
        n_dense = self.dense_rows
        src_dense, cols_dense, indptr_dense = self._dense
        e_dense = len(src_dense)
        f_dense = self.dense_factors
        live = np.zeros(n_rows + 1, dtype=bool)  # the last: the factors without entries
        live[self.factor_row[f_dense:][factors[f_dense:] != 0.0]] = True
        live_rows = np.flatnonzero(live[:n_rows])  # every one >= n_dense
        start = self.indptr[live_rows]
        count = self.indptr[live_rows + 1] - start
        first = np.cumsum(count) - count  # where each live row's entries start in ``idx``
        idx = np.arange(int(count.sum()), dtype=np.int64) + np.repeat(start - first, count)
        values = np.empty(e_dense + len(idx))
        np.multiply(self.coef[:e_dense], factors.take(src_dense), out=values[:e_dense])
        np.multiply(self.coef.take(idx), factors.take(self.source.take(idx)),
                    out=values[e_dense:])
        cols = np.concatenate([cols_dense, self.indices.take(idx)])
        zeros = np.flatnonzero(values == 0.0)  # a few: a tau value of 0, an inactive axis
        head = indptr_dense
        if len(zeros):  # each row loses the zeros inside it
            head = head - np.searchsorted(zeros, head).astype(np.int32)
            lo = e_dense + first
            count = count - (np.searchsorted(zeros, lo + count) - np.searchsorted(zeros, lo))
            values = np.delete(values, zeros)
            cols = np.delete(cols, zeros)
        # the rows after the dense ones: the row starts step up after each live row only
        steps = np.empty(len(count) + 1, dtype=np.int64)
        steps[0] = head[-1]
        np.cumsum(count, out=steps[1:])
        steps[1:] += head[-1]
        runs = np.diff(np.concatenate([[n_dense + 1], live_rows + 1, [n_rows + 1]]))
        indptr = np.concatenate([head, np.repeat(steps.astype(np.int32), runs)])
        out = sp.csr_array((values, cols, indptr), shape=self.shape)
        out.has_sorted_indices = True
        return out
