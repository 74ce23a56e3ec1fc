"""A packed float layout, declared once: Python packs by it and the kernel's C++ reads by it.

A :class:`Layout` is an ordered table of fields (:class:`Field`: a name, a size in the run's
dimensions n, m, l and k, and what the values mean, with their unit). From the one declaration:

* :meth:`Layout.pack` writes a run's values into the flat float64 array the kernel takes, and
  :meth:`Layout.unpack` reads such an array back (the two are inverse by construction);
* :func:`generate_header` writes the C++ header (``layout.hpp``) of one struct per layout
  whose members are the fields' spans (offset, count) for given (n, m, l, k); the kernel's
  sources include it and read every value by its field's name, never by a position.

The header is generated at build time into the build folder beside the kernel's sources, and
its text is part of the kernel's cache key (:mod:`rled_control.compiled.build`), so a changed
declaration rebuilds the kernel. The kernel's own ``layout`` function reports the spans its
compiled header computes, which the tests compare with :meth:`Layout.spans`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rled_control.errors import RLEDControlError

__all__ = [
    "SYMBOLS",
    "Dimensions",
    "Field",
    "Layout",
    "LayoutError",
    "generate_header",
]

#: The dimensions a field's size may name: joints n, task axes m, kinematic parameters l,
#: and the knots k of a reference path (a variable-length field: 0 where the run has none).
SYMBOLS = ("n", "m", "l", "k")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_CXX_RESERVED = frozenset({"size", "n", "m", "l", "k", "at", "Span"})


class LayoutError(RLEDControlError, ValueError):
    """A layout declared wrongly, or values that do not fit it; ``field`` names the field."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class Dimensions(NamedTuple):
    """The run's sizes a layout is evaluated at.

    Attributes:
        n: joints.
        m: task axes.
        l: kinematic parameters (θ_J); 0 where the layout does not use it.
        k: knots of the reference path; 0 where the run has none.
    """

    n: int
    m: int
    l: int = 0  # noqa: E741 (the paper's symbol)
    k: int = 0


@dataclass(frozen=True)
class Field:
    """One named block of a packed layout.

    Attributes:
        name: the field's name, also the C++ member that holds its span.
        size: a product of non-negative integers and the symbols of :data:`SYMBOLS`
            (``"1"``, ``"n"``, ``"9*n"``, ``"n*n"``).
        meaning: what the values are, with their unit in brackets where they have one.
    """

    name: str
    size: str
    meaning: str

    def __post_init__(self) -> None:
        if not _NAME.match(self.name) or self.name in _CXX_RESERVED:
            raise LayoutError(
                self.name,
                f"not a usable field name (an identifier, none of {sorted(_CXX_RESERVED)})",
            )
        if "*/" in self.meaning or "\n" in self.meaning:
            raise LayoutError(self.name, "a meaning is one line without '*/' (a C++ comment)")
        self.factors()  # validates

    def factors(self) -> tuple[str, ...]:
        """The size's factors: integer literals and symbols."""
        factors = tuple(part.strip() for part in self.size.split("*"))
        for factor in factors:
            if not (factor.isdigit() or factor in SYMBOLS):
                raise LayoutError(
                    self.name,
                    f"size {self.size!r} is not a product of integers and {list(SYMBOLS)}",
                )
        return factors

    def count(self, dimensions: Dimensions) -> int:
        """The number of floats of the field at ``dimensions``."""
        values = dimensions._asdict()
        count = 1
        for factor in self.factors():
            count *= int(factor) if factor.isdigit() else int(values[factor])
        return count

    def cxx_count(self) -> str:
        """The size as a C++ expression in ``n``, ``m``, ``l`` and ``k``."""
        return " * ".join(self.factors())


@dataclass(frozen=True)
class Layout:
    """An ordered, named float layout: one kernel description array.

    Attributes:
        name: the C++ struct's name (``PlantFloats``).
        what: one line on what the array describes (and which Python function packs it).
        fields: the fields, in the array's order.
    """

    name: str
    what: str
    fields: tuple[Field, ...]

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise LayoutError(self.name, "a layout's name must be a C++ identifier")
        names = [item.name for item in self.fields]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise LayoutError(self.name, f"fields declared twice: {repeated}")

    @property
    def names(self) -> tuple[str, ...]:
        """The field names in order."""
        return tuple(item.name for item in self.fields)

    def spans(self, dimensions: Dimensions) -> dict[str, slice]:
        """Where each field lies in the packed array at ``dimensions``."""
        spans: dict[str, slice] = {}
        at = 0
        for item in self.fields:
            count = item.count(dimensions)
            spans[item.name] = slice(at, at + count)
            at += count
        return spans

    def size(self, dimensions: Dimensions) -> int:
        """The length of the packed array at ``dimensions``."""
        return sum(item.count(dimensions) for item in self.fields)

    def pack(self, values: Mapping[str, Any], dimensions: Dimensions) -> np.ndarray:
        """The float64 array of ``values`` (one entry per field) in the layout's order.

        A value is raveled (row-major); a single number stands for a field of any size
        (a scalar gain times the identity) and is repeated.

        Raises:
            LayoutError: a field without a value, a value without a field, or a value whose
                size is neither the field's nor 1.
        """
        missing = [name for name in self.names if name not in values]
        unknown = sorted(set(values) - set(self.names))
        if missing or unknown:
            raise LayoutError(
                self.name, f"values missing for {missing}, given for unknown fields {unknown}"
            )
        out = np.empty(self.size(dimensions))
        for item, where in zip(self.fields, self.spans(dimensions).values(), strict=True):
            value = np.asarray(values[item.name], dtype=float).ravel()
            count = where.stop - where.start
            if value.size not in (count, 1):
                raise LayoutError(
                    f"{self.name}.{item.name}",
                    f"{value.size} values for a field of {count} ({item.size} at {dimensions})",
                )
            out[where] = value
        return out

    def unpack(self, floats: np.ndarray, dimensions: Dimensions) -> dict[str, np.ndarray]:
        """Each field's values (copies) read from a packed array.

        Raises:
            LayoutError: the array's length is not the layout's at ``dimensions``.
        """
        floats = np.asarray(floats, dtype=float).ravel()
        expected = self.size(dimensions)
        if floats.size != expected:
            raise LayoutError(
                self.name, f"{floats.size} floats, the layout has {expected} at {dimensions}"
            )
        return {name: floats[where].copy() for name, where in self.spans(dimensions).items()}

    def cxx(self) -> str:
        """The C++ struct of this layout's spans (part of :func:`generate_header`)."""
        lines = [f"/* {self.what} */", f"struct {self.name} {{"]
        width = max((len(item.name) for item in self.fields), default=0)
        for item in self.fields:
            lines.append(
                f"  Span {item.name + ';':<{width + 1}}  /* ({item.size}) {item.meaning} */"
            )
        lines += [
            "  std::ptrdiff_t size;  /* the array's length */",
            f"  {self.name}(std::ptrdiff_t n, std::ptrdiff_t m, std::ptrdiff_t l,",
            f"  {' ' * len(self.name)} std::ptrdiff_t k = 0) {{",
            "    (void)n;",
            "    (void)m;",
            "    (void)l;",
            "    (void)k;",
            "    std::ptrdiff_t at = 0;",
        ]
        for item in self.fields:
            count = item.cxx_count()
            lines.append(f"    {item.name} = Span{{at, {count}}};")
            lines.append(f"    at += {count};")
        lines += [
            "    size = at;",
            "  }",
            "  std::vector<std::pair<const char *, Span>> named() const {",
        ]
        lines.append("    return {")
        lines += [f'        {{"{item.name}", {item.name}}},' for item in self.fields]
        lines += ["    };", "  }", "};"]
        return "\n".join(lines)


def generate_header(layouts: Iterable[Layout]) -> str:
    """The C++ header of ``layouts``: one struct each, and ``named_spans`` over them all.

    ``named_spans(name, n, m, l, k, out)`` fills ``out`` with the (field, span) pairs of the
    layout called ``name`` and returns its size, or -1 for an unknown name: the kernel's
    ``layout`` function reports it to Python.
    """
    layouts = tuple(layouts)
    parts = [
        "/* Generated by rled_control.compiled.layout from the layouts declared in",
        " * rled_control.compiled.packing, at build time: do not edit (edit the declaration).",
        " * Each struct holds the span (offset, count) of each field of one packed float array",
        " * for the run's n joints, m task axes, l kinematic parameters and k path knots. */",
        "#pragma once",
        "",
        "#include <cstddef>",
        "#include <cstring>",
        "#include <utility>",
        "#include <vector>",
        "",
        "namespace rled {",
        "namespace layout {",
        "",
        "struct Span {",
        "  std::ptrdiff_t offset;",
        "  std::ptrdiff_t count;",
        "};",
        "",
    ]
    for layout in layouts:
        parts += [layout.cxx(), ""]
    parts += [
        "/* the spans of the layout called `name` into `out`, and its size; -1: no such layout */",
        "inline std::ptrdiff_t named_spans(const char *name, std::ptrdiff_t n, std::ptrdiff_t m,",
        "                                  std::ptrdiff_t l, std::ptrdiff_t k,",
        "                                  std::vector<std::pair<const char *, Span>> &out) {",
    ]
    for layout in layouts:
        parts += [
            f'  if (std::strcmp(name, "{layout.name}") == 0) {{',
            f"    const {layout.name} spans(n, m, l, k);",
            "    out = spans.named();",
            "    return spans.size;",
            "  }",
        ]
    parts += ["  return -1;", "}", "", "}  // namespace layout", "}  // namespace rled", ""]
    return "\n".join(parts)
