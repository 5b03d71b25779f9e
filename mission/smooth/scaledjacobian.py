"""The scaled Jacobian ``J diag(d)`` of scipy's trust-region least squares, its products made by
scipy's own compiled kernels without the wrapper layers in between.

``scipy.optimize.least_squares(method="trf", tr_solver="lsmr")`` wraps the sparse Jacobian ``J``
as ``J diag(d)`` (``scipy.optimize._lsq.common.right_multiplied_operator``) once per iteration,
and LSMR then asks it for ~30 products ``J_h v`` and ``J_h^T u`` per iteration (the substation:
~2 100 in the smooth stage). Each goes through three ``LinearOperator`` layers and the sparse
matrix's dispatch, each transposed product through ``J.T.conj()`` (a copy of ``J``'s values per
iteration), and the wrapper's creation runs one product more to find its dtype: ~20-50 us of
Python per product, 10-30 % of the stage.

:class:`ScaledJacobian` makes the same products with the calls those layers end in, on the same
arrays: ``csr_matvec`` of ``J`` on ``v * d`` into zeros (``J_h v``), ``d`` times ``csc_matvec``
of ``J``'s arrays read as ``J^T`` in compressed columns (``J_h^T u``), ``csr_matvecs`` on ``X *
d[:, None]`` (``J_h X``, one column by the vector kernel, as the sparse dispatch does): the same
floating-point operations in the same order, so the same numbers, byte for byte
(tests/mission/smooth/test_scaledjacobian.py compares every product and whole solves).

:func:`scaled_jacobian_products` puts it in place of scipy's ``right_multiplied_operator`` in
``scipy.optimize._lsq.trf`` for the duration of a ``with`` block (the smooth stage's solves),
and only for a scipy whose files this was read against (:data:`CHECKED_SCIPY`: the version and
each file's SHA-256; the layers above are private and may change) and a float64 CSR Jacobian
with float64 scales; anything else gets scipy's own operator, and another scipy makes the block
do nothing. Another scipy version:
read ``right_multiplied_operator`` (``_lsq/common.py``), ``MatrixLinearOperator`` and
``_AdjointMatrixOperator`` (``sparse/linalg/_interface.py``) and the compressed matrices'
``_matmul_dispatch``, ``_matmul_vector`` and ``_matmul_multivector`` again; add it (with the
files' ``sha256sum``) only if they still end in those kernels with those operands, then run the
tests.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import logging
from collections.abc import Iterator, Mapping
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import scipy
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import LinearOperator

log = logging.getLogger(__name__)

CHECKED_SCIPY: Mapping[str, Mapping[str, str]] = {
    "1.17.1": {
        "scipy.optimize._lsq.common":
            "87f56c7cf40cddfcbe316618d966cf0ef7f366cb013ac665df199a116c5fb0c7",
        "scipy.optimize._lsq.trf":
            "0c7c29d5d3fd6915720e9547f051d47e14ca5a821e7872686aa8cf1d1c4e4893",
        "scipy.sparse.linalg._interface":
            "ee8d1636808bed7e822b2d83c64bd890e5f55ff253026bda4ed3ca7e9fa04300",
        "scipy.sparse._compressed":
            "d8d847ceb10469b91dc2f64e2be7ec3af04e1a099db9fbb91fb32526f860dc0f",
        "scipy.sparse._base":
            "e6d70fd65f0378f198cdf0c83986aa3b477f87da47137037ef6056d42481fd1b",
        "scipy.sparse._csr":
            "8fe545fea4279ddceffdef173b43966baa1f633997666eb71deaab9b6046aa13",
    },
}
"""scipy version -> module -> SHA-256 of its source file: the files whose operator layers were
read (module docstring) and tested; any other scipy keeps its own operator."""


class ScaledJacobian(LinearOperator):
    """``J diag(d)`` for a CSR ``J`` (m, n) float64 and scales ``d`` (n,) float64: the products
    of scipy's ``right_multiplied_operator(J, d)``, the same numbers (module docstring)."""

    def __init__(self, jac: sp.csr_array | sp.csr_matrix, d: NDArray[np.float64]) -> None:
        super().__init__(np.dtype(np.float64), jac.shape)
        self._jac = jac
        self._d = d

    def matvec(self, x: Any) -> Any:
        """``J_h x``; a vector (n,) float64 straight to the kernel (what LinearOperator.matvec
        returns for it, without its shape bookkeeping: LSMR's products), else through it."""
        if type(x) is np.ndarray and x.shape == (self.shape[1],) and x.dtype == np.float64:
            return self._matvec(x)
        return super().matvec(x)

    def rmatvec(self, x: Any) -> Any:
        """``J_h^T x``; a vector (m,) float64 straight to the kernel, else as ``matvec``."""
        if type(x) is np.ndarray and x.shape == (self.shape[0],) and x.dtype == np.float64:
            return self._rmatvec(x)
        return super().rmatvec(x)

    def _matvec(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._product(np.ravel(x) * self._d)

    def _product(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``J v`` (m,): ``csr_matvec`` into zeros, as the sparse matrix's ``_matmul_vector``."""
        jac = self._jac
        m, n = jac.shape
        out = np.zeros(m)
        _kernels().csr_matvec(m, n, jac.indptr, jac.indices, jac.data, v, out)
        return out

    def _rmatvec(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        jac = self._jac
        m, n = jac.shape
        out = np.zeros(n)
        # J^T in compressed columns is J's own arrays with the shape swapped (what J.T is)
        _kernels().csc_matvec(n, m, jac.indptr, jac.indices, jac.data, np.ravel(x), out)
        return self._d * out

    def _matmat(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        v = x * self._d[:, np.newaxis]
        k = v.shape[1]
        if k == 1:   # a column: the sparse dispatch takes the vector kernel
            return self._product(np.ravel(v)).reshape(-1, 1)
        jac = self._jac
        m, n = jac.shape
        out = np.zeros((m, k))
        _kernels().csr_matvecs(m, n, k, jac.indptr, jac.indices, jac.data, v.ravel(),
                               out.ravel())
        return out


def scaled_operator(jac: Any, d: Any) -> LinearOperator:
    """``right_multiplied_operator``'s stand-in: a :class:`ScaledJacobian` for a float64 CSR
    ``jac`` and float64 scales ``d`` (n,), scipy's own operator for anything else."""
    if (isinstance(jac, sp.csr_array | sp.csr_matrix) and jac.dtype == np.float64
            and isinstance(d, np.ndarray) and d.dtype == np.float64
            and d.shape == (jac.shape[1],)):
        return ScaledJacobian(jac, d)
    from scipy.optimize._lsq.common import right_multiplied_operator
    return right_multiplied_operator(jac, d)


@contextlib.contextmanager
def scaled_jacobian_products() -> Iterator[None]:
    """Within the block, ``least_squares(method="trf", tr_solver="lsmr")`` scales its Jacobian
    by :func:`scaled_operator` (a checked scipy only: :data:`CHECKED_SCIPY`; otherwise the block
    changes nothing). What was in place before is put back after it."""
    trf = _trf()
    if trf is None:
        yield
        return
    before = trf.right_multiplied_operator
    trf.right_multiplied_operator = scaled_operator
    try:
        yield
    finally:
        trf.right_multiplied_operator = before


@cache
def _trf() -> Any:
    """scipy's ``_lsq.trf`` module if this scipy is a checked one with the pieces read (its
    ``right_multiplied_operator`` scipy's own, the kernels there); else None."""
    files = CHECKED_SCIPY.get(scipy.__version__)
    if files is None:
        log.debug("scaled Jacobian: scipy %s not checked; its own operator", scipy.__version__)
        return None
    try:
        import scipy.optimize._lsq.common as common
        import scipy.optimize._lsq.trf as trf
        kernels = _kernels()
        if (trf.right_multiplied_operator is not common.right_multiplied_operator
                or not all(hasattr(kernels, k) for k in ("csr_matvec", "csc_matvec",
                                                         "csr_matvecs"))):
            return None
        for name, digest in files.items():
            source = importlib.import_module(name).__file__
            if source is None or hashlib.sha256(Path(source).read_bytes()).hexdigest() != digest:
                log.debug("scaled Jacobian: %s is not the file checked; scipy's operator", name)
                return None
    except (ImportError, AttributeError, OSError):   # pragma: no cover - laid out otherwise
        return None
    return trf


@cache
def _kernels() -> Any:
    """scipy's compiled sparse kernels (``scipy.sparse._sparsetools``)."""
    from scipy.sparse import _sparsetools
    return _sparsetools
