"""Record values: a record component used as a value, and record constructors (MLS 12.6).

A record is flattened to its scalar fields, so its value while flattening is a `RecordValue`:
the converted value of each field by name, in declaration order (a field is a symengine
expression, an array, or a nested RecordValue). Where a record value meets a scalar place it
is taken apart field by field: an equation `r2 = r1` is one equation per scalar field, and a
binding `R r2 = r1` (or a modifier `x5 = x3`) binds each field of r2 to the same field of
the value (`BoundExpr.fields`, applied by `pick_bound`).
"""

from __future__ import annotations

import numpy as np

from .instantiate import StructuralError, pick_element
from .symbolic import RecordValue

RECORD_KINDS = ("record", "operator record")
"""Restrictions whose instances are record values."""


def field_of(value, name: str, span=None):
    """Field `name` of a record value (of each element, for an array of records)."""
    if isinstance(value, RecordValue):
        if name not in value.fields:
            raise StructuralError("EF102", f"the record `{value.type_name}` has no field `{name}`", span)
        return value.fields[name]
    if isinstance(value, np.ndarray) and value.size and all(isinstance(v, RecordValue) for v in value.flat):
        fields = [field_of(v, name, span) for v in value.flat]
        if isinstance(fields[0], np.ndarray):
            return np.stack(fields).reshape(value.shape + fields[0].shape)
        out = np.empty(value.shape, dtype=object)
        for index, field in zip(np.ndindex(*value.shape), fields):
            out[index] = field
        return out
    raise StructuralError("EF101", f"the binding of a record is no record value (it has no field `{name}`)", span)


def pick_bound(value, bound, span=None):
    """The part of `value` a binding stands for: its fields and element indices in the order they
    were taken (`BoundExpr.fields` says after how many indices each field comes)."""
    consumed = 0
    for at, name in bound.fields:
        value = pick_element(value, bound.index[consumed:at], span, bound.shape[consumed:at])
        value = field_of(value, name, span)
        consumed = at
    return pick_element(value, bound.index[consumed:], span, bound.shape[consumed:])


def scalar_pairs(lhs, rhs, span=None) -> list[tuple[object, object]]:
    """The (left, right) scalar pairs of an equation between two record values (field by field,
    nested records and arrays of records included)."""
    if not isinstance(lhs, RecordValue) or not isinstance(rhs, RecordValue):
        side = "left" if not isinstance(lhs, RecordValue) else "right"
        raise StructuralError("EF008", f"a record equated to something else: the {side} side is no record", span)
    if list(lhs.fields) != list(rhs.fields):
        raise StructuralError("EF008", f"the records `{lhs.type_name}` and `{rhs.type_name}` have different "
                              f"fields ({', '.join(lhs.fields)} against {', '.join(rhs.fields)})", span)
    pairs = []
    for name in (n for n in lhs.fields if n not in lhs.constants):
        left, right = lhs.fields[name], rhs.fields[name]
        if isinstance(left, np.ndarray) or isinstance(right, np.ndarray):
            left, right = np.asarray(left, dtype=object), np.asarray(right, dtype=object)
            if left.shape != right.shape:
                raise StructuralError("EF008", f"field `{name}` has sizes {list(left.shape)} and "
                                      f"{list(right.shape)} on the two sides", span)
            for a, b in zip(left.flat, right.flat):
                pairs += scalar_pairs(a, b, span) if isinstance(a, RecordValue) else [(a, b)]
        elif isinstance(left, RecordValue):
            pairs += scalar_pairs(left, right, span)
        else:
            pairs.append((left, right))
    return pairs
