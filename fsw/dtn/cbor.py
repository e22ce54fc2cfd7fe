"""The part of CBOR (RFC 8949) that BPv7 bundles are made of, encoded deterministically and decoded
strictly.

RFC 9171 4.1 asks every field in a bundle to follow CBOR's core deterministic encoding (RFC 8949
4.2.1), except that indefinite-length items are allowed (the bundle itself is an indefinite-length
array). So this module encodes unsigned and negative integers, byte and text strings, booleans and
arrays, always with the shortest head and definite lengths (`encode_indefinite_array` makes the
one indefinite array a bundle needs), and decodes the same items, definite or indefinite arrays,
refusing everything else: a head that is not the shortest form, maps, tags, floats, other simple
values, indefinite strings, invalid UTF-8, items nested deeper than `MAX_DEPTH`, trailing bytes
and truncated input each raise `CBORError` naming the offset. No claimed length is believed before
the bytes are there, so hostile input costs no more than its own size.

A bundle's CRCs are computed over the exact bytes of each block, so the decoder also tells where
each item of an array lies (`decode_array_items`, `is_indefinite_array`).
"""

from __future__ import annotations

from typing import Iterable, Union

Value = Union[int, bool, bytes, str, list["Value"]]

MAX_DEPTH = 16  # a bundle nests four arrays deep (bundle, block, EID, ipn SSP); deeper is an attack

_UINT, _NINT, _BYTES, _TEXT, _ARRAY, _MAP, _TAG, _SIMPLE = range(8)
_FALSE, _TRUE = 20, 21
_INDEFINITE = 31
_BREAK = 0xFF
_INDEFINITE_ARRAY = _ARRAY << 5 | _INDEFINITE
_MAX_ARGUMENT = (1 << 64) - 1
_MAJOR_NAMES = ("unsigned integer", "negative integer", "byte string", "text string", "array", "map", "tag", "simple value")


class CBORError(ValueError):
    """Bytes that are not CBOR of the subset BPv7 uses, or a value it cannot encode."""


# --- encoding --------------------------------------------------------------------------------------

def _head(major: int, argument: int) -> bytes:
    """The shortest head for this major type and argument (RFC 8949 4.2.1)."""
    if argument < 24:
        return bytes((major << 5 | argument,))
    for info, size in ((24, 1), (25, 2), (26, 4), (27, 8)):
        if argument < 1 << (8 * size):
            return bytes((major << 5 | info,)) + argument.to_bytes(size, "big")
    raise CBORError(f"integer {argument} does not fit in 64 bits")


def head_size(argument: int) -> int:
    """Bytes of the head that announces a length or integer `argument`."""
    return len(_head(_UINT, argument))


def _encode_into(value: object, out: list[bytes]) -> None:
    if isinstance(value, bool):
        out.append(bytes((_SIMPLE << 5 | (_TRUE if value else _FALSE),)))
    elif isinstance(value, int):
        out.append(_head(_UINT, value) if value >= 0 else _head(_NINT, -1 - value))
    elif isinstance(value, (bytes, bytearray, memoryview)):
        out.append(_head(_BYTES, len(value)))
        out.append(bytes(value))
    elif isinstance(value, str):
        text = value.encode("utf-8")
        out.append(_head(_TEXT, len(text)))
        out.append(text)
    elif isinstance(value, (list, tuple)):
        out.append(_head(_ARRAY, len(value)))
        for item in value:
            _encode_into(item, out)
    else:
        raise CBORError(f"cannot encode a {type(value).__name__} in the CBOR subset BPv7 uses")


def encode(value: object) -> bytes:
    """Deterministic CBOR of ints, bools, byte strings, text strings and lists/tuples of them."""
    out: list[bytes] = []
    _encode_into(value, out)
    return b"".join(out)


def encode_indefinite_array(encoded_items: Iterable[bytes]) -> bytes:
    """An indefinite-length array of items already encoded (how RFC 9171 4.1 frames a bundle)."""
    return bytes((_INDEFINITE_ARRAY,)) + b"".join(encoded_items) + bytes((_BREAK,))


# --- decoding --------------------------------------------------------------------------------------

class _Decoder:
    """A cursor over the input; every read checks that its bytes are there."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def _take(self, size: int, what: str) -> bytes:
        start, end = self.pos, self.pos + size
        if end > len(self.data):
            raise CBORError(f"truncated: {what} at offset {start} needs {size} bytes, {len(self.data) - start} left")
        self.pos = end
        return self.data[start:end]

    def head(self) -> tuple[int, int, int | None]:
        """Major type, additional information and argument (None for an indefinite length)."""
        at = self.pos
        initial = self._take(1, "an item")[0]
        major, info = initial >> 5, initial & 0x1F
        if info < 24:
            return major, info, info
        if info == _INDEFINITE:
            return major, info, None
        if info > 27:
            raise CBORError(f"reserved additional information {info} at offset {at}")
        size = 1 << (info - 24)
        argument = int.from_bytes(self._take(size, "an item's argument"), "big")
        if major != _SIMPLE and argument < (24 if size == 1 else 1 << (4 * size)):
            raise CBORError(f"{_MAJOR_NAMES[major]} at offset {at}: argument {argument} not in its shortest form")
        return major, info, argument

    def item(self, depth: int) -> Value:
        if depth > MAX_DEPTH:
            raise CBORError(f"items nested deeper than {MAX_DEPTH} at offset {self.pos}")
        at = self.pos
        major, info, argument = self.head()
        if major == _SIMPLE:
            if info == _FALSE:
                return False
            if info == _TRUE:
                return True
            what = "a break outside an indefinite-length array" if info == _INDEFINITE else f"simple value or float (additional information {info})"
            raise CBORError(f"{what} at offset {at}: not used by BPv7")
        if argument is None and major != _ARRAY:
            raise CBORError(f"indefinite-length {_MAJOR_NAMES[major]} at offset {at}: not used by BPv7")
        if major == _UINT:
            return argument
        if major == _NINT:
            return -1 - argument
        if major == _BYTES:
            return self._take(argument, f"a byte string of {argument} bytes")
        if major == _TEXT:
            raw = self._take(argument, f"a text string of {argument} bytes")
            try:
                return raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise CBORError(f"text string at offset {at}: invalid UTF-8 ({exc.reason})") from None
        if major == _ARRAY:
            return [value for value, _, _ in self.array_items(argument, depth)]
        raise CBORError(f"{_MAJOR_NAMES[major]} at offset {at}: not used by BPv7")

    def array_items(self, count: int | None, depth: int) -> list[tuple[Value, int, int]]:
        """The items of an array whose head was just read, each with its start and end offsets."""
        items: list[tuple[Value, int, int]] = []
        if count is None:
            while self.pos < len(self.data) and self.data[self.pos] != _BREAK:
                start = self.pos
                items.append((self.item(depth + 1), start, self.pos))
            self._take(1, "the break ending an indefinite-length array")
            return items
        if count > len(self.data) - self.pos:  # every item takes a byte at least
            raise CBORError(f"truncated: array of {count} items at offset {self.pos} in {len(self.data) - self.pos} bytes")
        for _ in range(count):
            start = self.pos
            items.append((self.item(depth + 1), start, self.pos))
        return items


def decode_item(data: bytes, offset: int = 0) -> tuple[Value, int]:
    """The item at `offset` and the offset just past it."""
    decoder = _Decoder(data)
    decoder.pos = offset
    return decoder.item(0), decoder.pos


def decode(data: bytes) -> Value:
    """Exactly one item: trailing bytes are an error."""
    value, end = decode_item(data)
    if end != len(data):
        raise CBORError(f"{len(data) - end} trailing bytes after the item ending at offset {end}")
    return value


def is_indefinite_array(data: bytes, offset: int = 0) -> bool:
    return offset < len(data) and data[offset] == _INDEFINITE_ARRAY


def decode_array_items(data: bytes, offset: int = 0) -> tuple[list[tuple[Value, int, int]], int]:
    """The items of the array at `offset`, each with the offsets of its first byte and the byte
    after it, and the offset just past the array."""
    decoder = _Decoder(data)
    decoder.pos = offset
    major, _, count = decoder.head()
    if major != _ARRAY:
        raise CBORError(f"{_MAJOR_NAMES[major]} at offset {offset} where an array is expected")
    return decoder.array_items(count, 0), decoder.pos
