"""Parameter derivatives of symbolic matrices, for generated sensitivities.

A matrix of the derivation is differentiated entry by entry, and each entry
only by the symbols it holds: the derivatives of a sparse, expanded matrix
with respect to dozens of parameters stay cheap (no ``simplify``, no dense
Jacobian of zeros). The derivatives with respect to all symbols are stacked
by rows into one matrix, so that the code generator treats them as one
matrix and the generated code reshapes them to (..., n_symbols, rows, cols).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp


def stacked_derivatives(matrix: sp.MatrixBase, symbols: Sequence[sp.Symbol]) -> sp.Matrix:
    """∂``matrix``/∂s for each s of ``symbols``, stacked by rows.

    Row ``k * matrix.rows + i`` holds ∂``matrix``[i, :]/∂``symbols``[k]; the
    result has ``len(symbols) * matrix.rows`` rows and ``matrix.cols``
    columns. Entries are differentiated only by the symbols they contain."""
    index = {symbol: k for k, symbol in enumerate(symbols)}
    if len(index) != len(symbols):
        raise ValueError("stacked_derivatives: a symbol is given twice")
    rows, cols = matrix.shape
    result = sp.zeros(len(symbols) * rows, cols)
    for i in range(rows):
        for j in range(cols):
            value = matrix[i, j]
            if value == 0:
                continue
            for symbol in value.free_symbols & index.keys():
                result[index[symbol] * rows + i, j] = sp.diff(value, symbol)
    return result
