"""Run-time support of user functions that the compiler keeps as code (numpy only).

A function whose body is not straight-line (loops, `while`, early `return`,
arrays) is generated as a Python function of numpy values (`compiler/funcgen.py`);
the equations see it through a `KeptFunction`: one call site's arguments as flat
floats, one scalar element of the flattened outputs as the value. Its partial
derivatives, which the Jacobian of the equations needs, come from the function's
`derivative` annotation when it has one (exact: the derivative function is
linear in the seed of the input derivatives, MLS 12.7.1), else from central
differences with step eps^(1/(2+order)) relative (Nocedal & Wright, Numerical
Optimization, 2nd ed., sec. 8.1).

`FunctionError` is what the generated bodies raise for a violated `assert` or
an index out of range; it is a ValueError, so a residual evaluation that meets
it gives NaN and the solver retries with a shorter step, as MLS 8.3.7 asks of
`assert` in functions. The message of the last one is kept (`last_error`) for
the failure message when the solver gives up.
"""

from __future__ import annotations

import math

import numpy as np

CACHE_SIZE = 256  # argument tuples remembered per call site (one per output element and partial)
EPS = float(np.finfo(float).eps)

_LAST_ERROR: list[str] = []


class FunctionError(ValueError):
    """A user function failed: an `assert` in it, an index out of range, a size mismatch."""


def last_error() -> str:
    """The message of the last `FunctionError` (empty when none), cleared by reading it."""
    message = _LAST_ERROR[0] if _LAST_ERROR else ""
    _LAST_ERROR.clear()
    return message


def fail(message: str):
    """Raise a FunctionError and remember its message."""
    _LAST_ERROR[:] = [message]
    raise FunctionError(message)


class KeptFunction:
    """A generated function as the equations call it: `(k, *flat_args) -> output element k`."""

    def __init__(self, name: str, body, input_shapes, input_types, output_shapes,
                 derivative: KeptFunction | None = None, seeded: tuple[bool, ...] = ()):
        self.name = name
        self.body = body
        """The generated Python function: numpy values of the inputs -> tuple of the outputs."""
        self.input_shapes = [tuple(s) for s in input_shapes]
        self.input_types = list(input_types)
        """`Real`, `Integer` or `Boolean` per input: Integer and Boolean inputs are not differentiated."""
        self.output_shapes = [tuple(s) for s in output_shapes]
        self.derivative = derivative
        """The `derivative` annotation's function at this call site, or None (differences)."""
        self.seeded = seeded or tuple(t == "Real" for t in self.input_types)
        """Per input: whether the derivative function takes a seed for it (MLS 12.7.1)."""
        self._slots = _slots(self.input_shapes)
        self._cache: dict = {}

    def __call__(self, k, *args) -> float:
        """Element `k` of the flattened outputs at the flat arguments `args`."""
        return self.outputs(args)[int(k)]

    def outputs(self, args: tuple) -> tuple:
        """All output elements, flattened (cached per argument tuple)."""
        hit = self._cache.get(args)
        if hit is None:
            if len(self._cache) >= CACHE_SIZE:
                self._cache.clear()
            hit = self._cache[args] = self._evaluate(args)
        return hit

    def _evaluate(self, args: tuple) -> tuple:
        values = [_input_value(args[a:b], shape, kind)
                  for (a, b), shape, kind in zip(self._slots, self.input_shapes, self.input_types)]
        try:
            results = self.body(*values)
        except (IndexError, TypeError) as exc:
            fail(f"function `{self.name}` failed: {exc}")
        flat: list[float] = []
        for value, shape in zip(results, self.output_shapes):
            array = np.asarray(value, dtype=float)
            if array.shape != shape:
                fail(f"function `{self.name}` returned an output of size {list(array.shape)}, "
                     f"declared {list(shape)}")
            flat.extend(array.ravel().tolist())
        return tuple(flat)

    def partial(self, k, js, *args) -> float:
        """d^r(output k) / d args[js[0]] ... d args[js[r-1]] (r = len(js))."""
        js = tuple(int(j) for j in js)
        if not self._differentiable(js[0]):
            return 0.0
        if self.derivative is not None:
            seeds = self._seed(js[0])
            if seeds is None:
                return 0.0
            extended = tuple(args) + seeds
            return self.derivative(k, *extended) if len(js) == 1 else self.derivative.partial(k, js[1:], *extended)
        return self._difference(k, js, args)

    def _differentiable(self, j: int) -> bool:
        """Whether flat argument `j` belongs to a Real input."""
        for (a, b), kind in zip(self._slots, self.input_types):
            if a <= j < b:
                return kind == "Real"
        return False

    def _seed(self, j: int) -> tuple | None:
        """The derivative function's seed arguments for d/d args[j]: a unit vector over the seeded inputs."""
        seeds: list[float] = []
        hit = False
        for (a, b), seeded in zip(self._slots, self.seeded):
            if seeded:
                seeds += [1.0 if a + i == j else 0.0 for i in range(b - a)]
                hit = hit or a <= j < b
        return tuple(seeds) if hit else None

    def _difference(self, k, js, args) -> float:
        """Central difference in the last direction of `js` of the lower-order partial."""
        j, lower = js[-1], js[:-1]
        step = EPS ** (1.0 / (2 + len(js))) * max(1.0, abs(args[j]))
        plus, minus = list(args), list(args)
        plus[j] += step
        minus[j] -= step
        if lower:
            high, low = self.partial(k, lower, *plus), self.partial(k, lower, *minus)
        else:
            high, low = self(k, *plus), self(k, *minus)
        return (high - low) / (2.0 * step)


def _slots(shapes) -> list[tuple[int, int]]:
    """(start, stop) of each input among the flat arguments."""
    slots, position = [], 0
    for shape in shapes:
        size = math.prod(shape)
        slots.append((position, position + size))
        position += size
    return slots


def _input_value(chunk: tuple, shape: tuple, kind: str):
    """The numpy value of one input from its flat arguments (Integers rounded, Booleans as bool)."""
    if kind == "Integer":
        values = [int(round(v)) for v in chunk]
    elif kind == "Boolean":
        values = [bool(v) for v in chunk]
    else:
        values = [float(v) for v in chunk]
    if not shape:
        return values[0]
    return np.array(values, dtype={"Integer": np.int64, "Boolean": bool}.get(kind, float)).reshape(shape)


# ---------------------------------------------------------------- helpers of the generated bodies
# Modelica's meaning of the operations numpy or Python spell differently (MLS 3.7, 10).


def m_range(start, step, stop) -> list:
    """The elements of `start:step:stop` (empty when the step points away from stop)."""
    if step == 0:
        fail("a range with step 0")
    count = int(math.floor((stop - start) / step + 1e-10)) + 1
    integral = all(float(v).is_integer() and not isinstance(v, float) for v in (start, step, stop))
    return [start + i * step if integral else float(start + i * step) for i in range(max(count, 0))]


def m_index(value) -> int:
    """A 1-based subscript as a 0-based Python index (checked to be a positive integer: numpy would
    read index 0 as the last element)."""
    index = int(value)
    if index != value or index < 1:
        fail(f"subscript {value} is not a positive integer")
    return index - 1


def m_div(x, y):
    """`div(x, y)`: the quotient truncated towards zero (an Integer for Integers)."""
    if y == 0:
        fail("div(x, 0)")
    if isinstance(x, int) and isinstance(y, int):
        magnitude = abs(x) // abs(y)
        return magnitude if (x >= 0) == (y > 0) else -magnitude
    return float(math.trunc(x / y))


def m_mod(x, y):
    """`mod(x, y) = x - floor(x/y)*y`."""
    return x - math.floor(x / y) * y


def m_rem(x, y):
    """`rem(x, y) = x - div(x, y)*y`."""
    return x - m_div(x, y) * y


def m_sign(x) -> int:
    """`sign(x)`: -1, 0 or 1."""
    return (x > 0) - (x < 0)


def m_pow(x, y):
    """`x ^ y` of scalars; a domain error is a FunctionError (NaN for the equations)."""
    try:
        result = x ** y
    except (ZeroDivisionError, OverflowError):
        fail(f"{x} ^ {y} is undefined")
    if isinstance(result, complex):
        fail(f"{x} ^ {y} is not real")
    return result


def m_mul(a, b):
    """Modelica `*`: matrix products when both operands are arrays, else the scaled product."""
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.ndim and b.ndim:
        try:
            return np.dot(a, b)
        except ValueError:
            fail(f"`*` of arrays of sizes {list(a.shape)} and {list(b.shape)}")
    return a * b


def m_op(ufunc, a, b, op: str):
    """An element-wise operator of two arrays, which must have equal sizes (MLS 10.6)."""
    if np.shape(a) != np.shape(b):
        fail(f"`{op}` of arrays of sizes {list(np.shape(a))} and {list(np.shape(b))}")
    return ufunc(a, b)


def m_array(elements) -> np.ndarray:
    """`{a, b, c}` as a float (or bool) array; the elements must have equal sizes."""
    try:
        return np.array(elements, dtype=float)
    except ValueError:
        fail("the elements of an array constructor have different sizes")


def m_matrix(rows) -> np.ndarray:
    """`[a, b; c, d]`: scalars 1x1, vectors as columns, rows concatenated along columns (MLS 10.4.2)."""
    def block(value):
        array = np.asarray(value, dtype=float)
        return array.reshape(1, 1) if array.ndim == 0 else (array.reshape(-1, 1) if array.ndim == 1 else array)
    try:
        return np.concatenate([np.concatenate([block(v) for v in row], axis=1) for row in rows], axis=0)
    except ValueError:
        fail("the blocks of a matrix constructor have different sizes")


def m_cat(axis: int, *arrays) -> np.ndarray:
    """`cat(k, A, B, ...)`."""
    try:
        return np.concatenate([np.asarray(a, dtype=float) for a in arrays], axis=int(axis) - 1)
    except (ValueError, IndexError):
        fail(f"cat({axis}, ...) of arrays of different sizes")


def m_size(a, dimension=None):
    """`size(a)` (an Integer vector) or `size(a, k)`."""
    shape = np.shape(a)
    if dimension is None:
        return np.array(shape, dtype=np.int64)
    if not 1 <= dimension <= len(shape):
        fail(f"size(a, {dimension}) of an array with {len(shape)} dimension(s)")
    return int(shape[int(dimension) - 1])


def m_to_matrix(a) -> np.ndarray:
    """`matrix(A)`: the first two dimensions of A, the others of size 1 (MLS 10.3.2)."""
    a = np.asarray(a)
    if a.ndim < 2:
        return a.reshape(-1, 1)
    if any(n != 1 for n in a.shape[2:]):
        fail(f"matrix() needs the sizes after the second to be 1, got {list(a.shape)}")
    return a.reshape(a.shape[:2]).copy()


def m_skew(x) -> np.ndarray:
    """`skew(x)`: the matrix with skew(x)*y = cross(x, y)."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def m_reduce(name: str, values):
    """`sum`, `product`, `min`, `max` over an iterator's values (0, 1, inf, -inf when empty)."""
    items = list(values)
    if not items:
        return {"sum": 0, "product": 1, "min": math.inf, "max": -math.inf}[name]
    result = items[0]
    for item in items[1:]:
        if name == "sum":
            result = result + item
        elif name == "product":
            result = result * item
        else:
            result = (np.minimum if name == "min" else np.maximum)(result, item)
    return result


def m_string(value, significant_digits=6, minimum_length=0, left_justified=True, format=None) -> str:
    """`String(x, significantDigits=6, minimumLength=0, leftJustified=true)` and `String(x, format=...)`
    (MLS 3.7.1.2): Reals in %g form, Integers and Booleans as written."""
    if isinstance(value, (bool, np.bool_)):
        text = "true" if value else "false"
    elif format is not None:
        text = ("%" + format) % value
    elif isinstance(value, (int, np.integer)):
        text = str(int(value))
    else:
        text = f"{float(value):.{int(significant_digits)}g}"
    width = int(minimum_length)
    return text.ljust(width) if left_justified else text.rjust(width)
