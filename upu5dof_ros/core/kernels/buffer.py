"""A flat float64 buffer's declaration (kernels.layout declares every buffer with it): its fields in order, each
with a name, a shape and what it holds; the offsets follow from the order, so fields cannot overlap or leave gaps.

`Buffer.field` returns the field's offset, so layout.py binds each offset to a module-level integer on the line
that declares the field (numba reads module-level integers as compile-time constants); `Buffer.end` closes the
buffer and returns its size. `View` is the typed face's read of one field: a declared attribute (a descriptor,
seen by editors and type checkers) that returns a view of the instance's buffer, reshaped to the field's shape.
Nothing here is compiled: the kernels see only the integers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Union, overload

import numpy as np
from numpy.typing import NDArray

Shape = Union[int, tuple[int, ...]]


@dataclass(frozen=True)
class Field:
    """One field of a buffer: name, offset, shape and what it holds (units in the text)."""

    name: str
    offset: int
    shape: tuple[int, ...]
    meaning: str

    @property
    def width(self) -> int:
        return math.prod(self.shape)

    @property
    def stop(self) -> int:
        return self.offset + self.width

    def of(self, buffer: NDArray[np.float64]) -> NDArray[np.float64]:
        """The field in `buffer` (one buffer, or a batch with the buffer on the last axis): a view, reshaped to
        the field's shape (a width-1 field stays a length-1 slice)."""
        part = buffer[..., self.offset:self.stop]
        return part if len(self.shape) == 1 else part.reshape(buffer.shape[:-1] + self.shape)


class Buffer:
    """The declaration of one flat buffer: its prefix (the module-level names are PREFIX_FIELD and PREFIX_SIZE),
    what it is, and its fields in order (`field`), closed by `end`."""

    def __init__(self, prefix: str, meaning: str) -> None:
        self.prefix, self.meaning = prefix, meaning
        self.fields: dict[str, Field] = {}
        self._next = 0
        self._size: Optional[int] = None

    def field(self, name: str, shape: Shape, meaning: str) -> int:
        """Declare the next field (shape: its width, or its array shape) and return its offset."""
        if self._size is not None:
            raise ValueError(f"buffer {self.prefix} is closed: field {name} comes too late")
        if name in self.fields:
            raise ValueError(f"buffer {self.prefix} declares {name} twice")
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if not shape or any(not isinstance(n, int) or n < 1 for n in shape):
            raise ValueError(f"{self.prefix}_{name}: shape must be positive integers, got {shape}")
        f = Field(name, self._next, shape, meaning)
        self.fields[name] = f
        self._next = f.stop
        return f.offset

    def end(self) -> int:
        """Close the buffer; its size (the sum of the fields' widths)."""
        self._size = self._next
        return self._size

    @property
    def size(self) -> int:
        if self._size is None:
            raise ValueError(f"buffer {self.prefix} is not closed (Buffer.end)")
        return self._size

    def __getitem__(self, name: str) -> Field:
        return self.fields[name]

    def constants(self) -> dict[str, int]:
        """The module-level names this declaration stands for: PREFIX_FIELD -> offset, and PREFIX_SIZE."""
        out = {f"{self.prefix}_{f.name}": f.offset for f in self.fields.values()}
        out[f"{self.prefix}_SIZE"] = self.size
        return out

    def describe(self) -> str:
        """One line per field: offset, shape, name, meaning (for docs and error messages)."""
        return "\n".join(f"{f.offset:4d} {str(f.shape):>8} {self.prefix}_{f.name}: {f.meaning}"
                         for f in self.fields.values())


class View:
    """A typed result's attribute that reads one field of its buffer (attribute `source` of the instance,
    "buffer" unless told): a view, not a copy, built on each access. `at` and `shape` read a part of the field
    (e.g. the moment half of a wrench)."""

    def __init__(self, buffer: Buffer, name: str, doc: str, source: str = "buffer", at: int = 0,
                 shape: Optional[tuple[int, ...]] = None) -> None:
        f = buffer[name]
        self.shape = f.shape if shape is None else shape
        self.start = f.offset + at
        self.stop = self.start + math.prod(self.shape)
        if self.stop > f.stop:
            raise ValueError(f"{buffer.prefix}_{name}: a view of {self.shape} at {at} leaves the field")
        self.source, self.__doc__ = source, doc
        self.field, self._flat = f, len(self.shape) == 1

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: Any = None) -> "View": ...

    @overload
    def __get__(self, obj: object, owner: Any = None) -> NDArray[np.float64]: ...

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        part = getattr(obj, self.source)[self.start:self.stop]
        return part if self._flat else part.reshape(self.shape)
