"""Array built-ins and size-checked array arithmetic on numpy object arrays (MLS chapter 10).

Values are what `symbolic.to_symbolic` builds: symengine scalars and numpy
object arrays of them. Every operation checks the sizes Modelica requires
and raises `ArraySizeError` (turned into a located EF106 by the converter)
instead of letting numpy broadcast or fail with its own message.
"""

from __future__ import annotations

import numpy as np
import symengine as se


class ArraySizeError(Exception):
    """Operands whose sizes the operation does not accept; the message names them."""


def shape_text(value) -> str:
    """`Real[3, 2]`-style size of a value for messages (`scalar` for scalars)."""
    if not isinstance(value, np.ndarray):
        return "a scalar"
    return "an array of size [" + ", ".join(str(n) for n in value.shape) + "]"


def objects(values, shape=None) -> np.ndarray:
    """An object array holding `values` (a flat list), of `shape` (default: 1-D)."""
    out = np.empty(len(values), dtype=object)
    for i, v in enumerate(values):
        out[i] = v
    return out.reshape(shape) if shape is not None else out


def check_same_shape(op: str, left, right, scalar_ok: bool) -> None:
    """Element-wise `op` needs equal sizes; a scalar operand is accepted where `scalar_ok`."""
    left_array, right_array = isinstance(left, np.ndarray), isinstance(right, np.ndarray)
    if left_array and right_array:
        if left.shape != right.shape:
            raise ArraySizeError(f"`{op}` needs operands of equal size, got {shape_text(left)} and "
                                 f"{shape_text(right)}")
    elif (left_array or right_array) and not scalar_ok:
        raise ArraySizeError(f"`{op}` of {shape_text(left)} and {shape_text(right)}: use `.{op}` to apply "
                             "a scalar to every element")


def multiply(left, right):
    """Modelica `*`: scalar products, vector dot, matrix-vector, vector-matrix and matrix-matrix."""
    if not (isinstance(left, np.ndarray) and isinstance(right, np.ndarray)):
        return left * right
    if left.ndim > 2 or right.ndim > 2 or (left.ndim == 1 and right.ndim == 1 and left.shape != right.shape) \
            or left.shape[-1] != right.shape[0]:
        raise ArraySizeError(f"`*` cannot multiply {shape_text(left)} by {shape_text(right)} "
                             "(inner sizes must agree)")
    if left.ndim == 1 and right.ndim == 1:
        return sum((a * b for a, b in zip(left, right)), se.Integer(0))
    return np.dot(left, right)


def divide_check(left, right) -> None:
    """`/` divides by a scalar only (MLS 10.6.5)."""
    if isinstance(right, np.ndarray):
        raise ArraySizeError(f"`/` by {shape_text(right)}: use `./` for element-wise division")


def stack(elements: list):
    """`{a, b, c}`: a new first dimension over elements of equal size."""
    if not any(isinstance(e, np.ndarray) for e in elements):
        return objects(elements)
    shapes = {np.shape(e) for e in elements}
    if len(shapes) > 1:
        raise ArraySizeError("the elements of an array constructor must have equal sizes, got "
                             + ", ".join(shape_text(e) for e in elements))
    return np.stack([np.asarray(e, dtype=object) for e in elements])


def as_2d(value):
    """A matrix-constructor operand as a matrix: scalars 1x1, vectors as columns (MLS 10.4.2)."""
    if isinstance(value, np.ndarray):
        return value.reshape(-1, 1) if value.ndim == 1 else value
    return objects([value], (1, 1))


def matrix_rows(rows: list[list]) -> np.ndarray:
    """`[a, b; c, d]`: each row concatenated along columns, then the rows along rows."""
    built = []
    for row in rows:
        blocks = [as_2d(v) for v in row]
        if len({b.shape[0] for b in blocks}) > 1:
            raise ArraySizeError("the entries of a matrix row must have equal numbers of rows, got "
                                 + ", ".join(shape_text(b) for b in blocks))
        built.append(np.concatenate(blocks, axis=1))
    if len({r.shape[1] for r in built}) > 1:
        raise ArraySizeError("the rows of a matrix must have equal numbers of columns, got "
                             + ", ".join(str(r.shape[1]) for r in built))
    return np.concatenate(built, axis=0)


def cat(axis: int, arrays: list) -> np.ndarray:
    """`cat(k, A, B, ...)`: concatenation along dimension k (1-based); other sizes must agree."""
    if not arrays:
        raise ArraySizeError("`cat` needs at least one array")
    values = [a if isinstance(a, np.ndarray) else objects([a]) for a in arrays]
    ndim = values[0].ndim
    if not 1 <= axis <= ndim or any(v.ndim != ndim for v in values):
        raise ArraySizeError(f"`cat({axis}, ...)` needs arrays of equal number of dimensions, at least {axis}")
    others = {v.shape[:axis - 1] + v.shape[axis:] for v in values}
    if len(others) > 1:
        raise ArraySizeError(f"`cat({axis}, ...)`: sizes outside dimension {axis} differ: "
                             + ", ".join(shape_text(v) for v in values))
    return np.concatenate(values, axis=axis - 1)


def diagonal(v) -> np.ndarray:
    """`diagonal(v)`: the square matrix with v on its diagonal."""
    vector = _vector_arg("diagonal", v)
    n = len(vector)
    out = objects([se.Integer(0)] * (n * n), (n, n))
    for i in range(n):
        out[i, i] = vector[i]
    return out


def outer_product(u, v) -> np.ndarray:
    """`outerProduct(u, v)`: the matrix u[i]*v[j]."""
    a, b = _vector_arg("outerProduct", u), _vector_arg("outerProduct", v)
    return objects([x * y for x in a for y in b], (len(a), len(b)))


def skew(x) -> np.ndarray:
    """`skew(x)`: the matrix with skew(x)*y = cross(x, y)."""
    v = _vector_arg("skew", x, 3)
    zero = se.Integer(0)
    return objects([zero, -v[2], v[1], v[2], zero, -v[0], -v[1], v[0], zero], (3, 3))


def cross(x, y) -> np.ndarray:
    """`cross(x, y)` of two 3-vectors."""
    a, b = _vector_arg("cross", x, 3), _vector_arg("cross", y, 3)
    return objects([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def symmetric(a) -> np.ndarray:
    """`symmetric(A)`: the upper triangle of A mirrored below the diagonal."""
    if not isinstance(a, np.ndarray) or a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ArraySizeError(f"`symmetric` needs a square matrix, got {shape_text(a)}")
    out = a.copy()
    for i in range(a.shape[0]):
        for j in range(i):
            out[i, j] = a[j, i]
    return out


def transpose(a) -> np.ndarray:
    """`transpose(A)`: the first two dimensions swapped."""
    if not isinstance(a, np.ndarray) or a.ndim < 2:
        raise ArraySizeError(f"`transpose` needs a matrix, got {shape_text(a)}")
    return np.swapaxes(a, 0, 1).copy()


def scalar(a):
    """`scalar(A)`: the only element of an array whose every size is 1 (MLS 10.3.2)."""
    if not isinstance(a, np.ndarray):
        return a
    if a.size != 1:
        raise ArraySizeError(f"`scalar` needs an array whose every size is 1, got {shape_text(a)}")
    return a.flat[0]


def vector(a) -> np.ndarray:
    """`vector(A)`: the elements of an array with at most one size above 1 as a vector (MLS 10.3.2)."""
    if not isinstance(a, np.ndarray):
        return objects([a])
    if sum(n > 1 for n in a.shape) > 1:
        raise ArraySizeError(f"`vector` needs an array with at most one size above 1, got {shape_text(a)}")
    return objects(list(a.flat))


def matrix(a) -> np.ndarray:
    """`matrix(A)`: the first two dimensions of A, whose other sizes must be 1 (MLS 10.3.2);
    a scalar is a 1x1 matrix, a vector a column."""
    if not isinstance(a, np.ndarray):
        return objects([a], (1, 1))
    if a.ndim == 1:
        return a.reshape(a.shape[0], 1)
    if any(n != 1 for n in a.shape[2:]):
        raise ArraySizeError(f"`matrix` needs the sizes after the second to be 1, got {shape_text(a)}")
    return a.reshape(a.shape[:2])


def _vector_arg(name: str, value, size: int | None = None):
    if not isinstance(value, np.ndarray) or value.ndim != 1 or (size is not None and len(value) != size):
        wanted = f"a vector of size {size}" if size is not None else "a vector"
        raise ArraySizeError(f"`{name}` needs {wanted}, got {shape_text(value)}")
    return value


def reduce_elements(name: str, elements: list):
    """`sum/product/min/max(e for i in r)`: the elements combined element-wise (MLS 10.3.4.1);
    for an empty range 0, 1, +inf and -inf."""
    if not elements:
        return {"sum": se.Integer(0), "product": se.Integer(1), "min": se.oo, "max": -se.oo}[name]
    combine = {"sum": lambda a, b: a + b, "product": lambda a, b: a * b,
               "min": lambda a, b: se.Min(a, b), "max": lambda a, b: se.Max(a, b)}[name]
    result = elements[0]
    for element in elements[1:]:
        if np.shape(element) != np.shape(result):
            raise ArraySizeError(f"`{name}(... for ...)` over elements of different sizes")
        if isinstance(result, np.ndarray):
            result = objects([combine(a, b) for a, b in zip(result.flat, element.flat)], result.shape)
        else:
            result = combine(result, element)
    return result
