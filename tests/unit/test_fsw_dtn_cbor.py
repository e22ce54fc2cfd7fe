"""The CBOR subset of BPv7 bundles: RFC 8949's examples (appendix A) for the types it keeps, the
deterministic encoding (shortest heads, definite lengths), and strict decoding: truncation,
non-shortest heads, the types BPv7 does not use, invalid UTF-8, depth and trailing bytes."""

import pytest

from fsw.dtn import cbor
from fsw.dtn.cbor import CBORError

# RFC 8949 appendix A, the items of the subset
EXAMPLES = [
    (0, "00"), (1, "01"), (10, "0a"), (23, "17"), (24, "1818"), (25, "1819"), (100, "1864"), (1000, "1903e8"),
    (1000000, "1a000f4240"), (1000000000000, "1b000000e8d4a51000"), (18446744073709551615, "1bffffffffffffffff"),
    (-1, "20"), (-10, "29"), (-100, "3863"), (-1000, "3903e7"), (-18446744073709551616, "3bffffffffffffffff"),
    (False, "f4"), (True, "f5"),
    (b"", "40"), (bytes.fromhex("01020304"), "4401020304"),
    ("", "60"), ("a", "6161"), ("IETF", "6449455446"), ("\"\\", "62225c"), ("\u00fc", "62c3bc"), ("\u6c34", "63e6b0b4"),
    ([], "80"), ([1, 2, 3], "83010203"), ([1, [2, 3], [4, 5]], "8301820203820405"),
    (list(range(1, 26)), "98190102030405060708090a0b0c0d0e0f101112131415161718181819"),
]


@pytest.mark.parametrize("value, wire", EXAMPLES)
def test_the_rfc_examples_encode_deterministically_and_decode_back(value, wire):
    assert cbor.encode(value).hex() == wire
    decoded = cbor.decode(bytes.fromhex(wire))
    assert decoded == value and type(decoded) is type(value)


@pytest.mark.parametrize("wire, value", [
    ("9fff", []), ("9f018202039f0405ffff", [1, [2, 3], [4, 5]]), ("9f01820203820405ff", [1, [2, 3], [4, 5]]),
    ("83018202039f0405ff", [1, [2, 3], [4, 5]]), ("83019f0203ff820405", [1, [2, 3], [4, 5]]),
])
def test_indefinite_length_arrays_decode(wire, value):
    assert cbor.decode(bytes.fromhex(wire)) == value


def test_tuples_encode_as_arrays_and_the_indefinite_array_frames_encoded_items():
    assert cbor.encode((1, (2, 3))) == cbor.encode([1, [2, 3]])
    framed = cbor.encode_indefinite_array([cbor.encode(1), cbor.encode([2, 3])])
    assert framed.hex() == "9f01820203ff"
    assert cbor.is_indefinite_array(framed) and not cbor.is_indefinite_array(cbor.encode([1]))
    assert not cbor.is_indefinite_array(b"")


@pytest.mark.parametrize("argument, size", [(0, 1), (23, 1), (24, 2), (255, 2), (256, 3), (65535, 3), (65536, 5), (2**32 - 1, 5), (2**32, 9), (2**64 - 1, 9)])
def test_head_size_is_the_shortest_head(argument, size):
    assert cbor.head_size(argument) == size == len(cbor.encode(argument))


def test_array_items_tell_where_each_item_lies():
    data = bytes.fromhex("00") + bytes.fromhex("9f01820203ff")  # after one byte: [1, [2, 3]]
    items, end = cbor.decode_array_items(data, 1)
    assert items == [(1, 2, 3), ([2, 3], 3, 6)] and end == 7
    items, end = cbor.decode_array_items(cbor.encode([b"ab", "c"]))
    assert items == [(b"ab", 1, 4), ("c", 4, 6)] and end == 6
    with pytest.raises(CBORError, match="where an array is expected"):
        cbor.decode_array_items(cbor.encode(5))


def test_decode_item_stops_at_the_items_end():
    assert cbor.decode_item(bytes.fromhex("0102"), 1) == (2, 2)
    assert cbor.decode_item(bytes.fromhex("820102ff")) == ([1, 2], 3)


@pytest.mark.parametrize("wire", [
    "1817", "190017", "1900ff", "1a0000ffff", "1b00000000ffffffff",  # integers
    "3817", "39000a",  # negative integers
    "5801ff", "780161", "9800", "99000101",  # lengths
])
def test_a_head_that_is_not_the_shortest_is_refused(wire):
    with pytest.raises(CBORError, match="shortest form"):
        cbor.decode(bytes.fromhex(wire))


@pytest.mark.parametrize("wire, what", [
    ("a0", "map"), ("a10102", "map"), ("c11a514b67b0", "tag"), ("d818410a", "tag"),
    ("f6", "simple value"), ("f7", "simple value"), ("f0", "simple value"), ("f820", "simple value"),
    ("f97e00", "float"), ("fa47c35000", "float"), ("fb3ff199999999999a", "float"),
    ("5f4101ff", "indefinite-length byte string"), ("7f6161ff", "indefinite-length text string"),
    ("ff", "break outside"), ("1c", "reserved"), ("3d", "reserved"), ("5e", "reserved"), ("9c", "reserved"),
])
def test_what_bpv7_does_not_use_is_refused(wire, what):
    with pytest.raises(CBORError, match=what):
        cbor.decode(bytes.fromhex(wire))


@pytest.mark.parametrize("value", [
    18446744073709551615, -18446744073709551616, b"\x00" * 300, "\u00fc" * 40, [1, [2, [b"x", "y"]], True, False],
    list(range(30)),
])
def test_every_truncation_of_an_item_is_refused(value):
    wire = cbor.encode(value)
    for cut in range(len(wire)):
        with pytest.raises(CBORError, match="truncated"):
            cbor.decode(wire[:cut])


def test_lengths_are_not_believed_before_the_bytes_are_there():
    for wire in ("5bffffffffffffffff", "7b7fffffffffffffff", "9bffffffffffffffff", "9a00010000"):
        with pytest.raises(CBORError, match="truncated"):
            cbor.decode(bytes.fromhex(wire))


def test_trailing_bytes_invalid_utf8_and_deep_nesting_are_refused():
    with pytest.raises(CBORError, match="1 trailing bytes"):
        cbor.decode(bytes.fromhex("0102"))
    with pytest.raises(CBORError, match="invalid UTF-8"):
        cbor.decode(bytes.fromhex("62c328"))
    assert cbor.decode(b"\x81" * cbor.MAX_DEPTH + b"\x01") == cbor.decode(cbor.encode(nest(1, cbor.MAX_DEPTH)))
    with pytest.raises(CBORError, match="nested deeper"):
        cbor.decode(b"\x81" * (cbor.MAX_DEPTH + 1) + b"\x01")
    with pytest.raises(CBORError, match="nested deeper"):
        cbor.decode(b"\x9f" * 10000)


def nest(value, depth):
    for _ in range(depth):
        value = [value]
    return value


@pytest.mark.parametrize("value, what", [(2**64, "64 bits"), (-(2**64) - 1, "64 bits"), (1.5, "float"), ({}, "dict"), (None, "NoneType")])
def test_values_outside_the_subset_cannot_be_encoded(value, what):
    with pytest.raises(CBORError, match=what):
        cbor.encode(value)
