"""AYAB v6 codec, byte by byte from the protocol description (ayab-firmware com.h / com.cpp)."""
import pytest

from knit_machine import ayab
from knit_machine.ayab import ProtocolError, crc8, decode, encode, frame, slip_encode

ALL = {
    "reqInfo": {},
    "cnfInfo": {"api": 6, "major": 1, "minor": 0, "patch": 3, "suffix": "rc1"},
    "reqInit": {"machine": 1},
    "cnfInit": {"error": 0},
    "reqStart": {"start_needle": 90, "stop_needle": 109, "flags": 0x03},
    "cnfStart": {"error": 0xE1},
    "reqLine": {"line": 255, "error": 0},
    "cnfLine": {"line": 7, "color": 0, "flags": 1, "bitmap": ayab.bitmap([0, 7, 8, 199])},
    "indState": {"error": 0, "state": 3, "hall_left": 0x1234, "hall_right": 0x03FF, "carriage": 2,
                 "position": 128, "direction": 1},
    "reqTest": {"machine": 2},
    "cnfTest": {"error": 0},
    "helpCmd": {}, "sendCmd": {}, "beepCmd": {}, "setSingleCmd": {"solenoid": 15, "value": 1},
    "setAllCmd": {"solenoids": 0xA5C3}, "readEOLsensorsCmd": {}, "readEncodersCmd": {}, "autoReadCmd": {},
    "autoTestCmd": {}, "stopCmd": {}, "quitCmd": {}, "testRes": {"text": "EOL sensors 512 498"},
    "debug": {"text": "hello"},
}


def test_every_message_type_is_covered():
    assert set(ALL) == set(ayab.SPEC)


@pytest.mark.parametrize("name", sorted(ALL))
def test_round_trip_every_message(name):
    payload = encode(name, **ALL[name])
    assert payload[0] == ayab.SPEC[name][0]
    frames = ayab.SlipDecoder().feed(slip_encode(payload))
    assert frames == [payload]
    assert decode(payload) == ayab.Msg(name, ALL[name])


def test_crc8_is_dallas_maxim():
    assert crc8(b"123456789") == 0xA1   # CRC-8/MAXIM check value
    assert crc8(b"") == 0


def test_bytes_of_the_handshake_messages():
    assert encode("reqInfo") == b"\x03"
    assert encode("reqInit", machine=0) == bytes([0x05, 0x00, crc8(b"\x05\x00")])
    assert encode("reqStart", start_needle=0, stop_needle=199, flags=1) == \
        bytes([0x01, 0, 199, 1, crc8(bytes([0x01, 0, 199, 1]))])
    assert encode("reqLine", line=3, error=0) == b"\x82\x03\x00"
    ind = encode("indState", **ALL["indState"])
    assert ind == bytes([0x84, 0, 3, 0x12, 0x34, 0x03, 0xFF, 2, 128, 1])   # 16-bit hall values big-endian
    info = encode("cnfInfo", **ALL["cnfInfo"])
    assert len(info) == 22 and info[:5] == bytes([0xC3, 6, 1, 0, 3]) and info[5:9] == b"rc1\0"
    line = encode("cnfLine", **ALL["cnfLine"])
    assert len(line) == 4 + 25 + 1 and line[:4] == bytes([0x42, 7, 0, 1])
    assert line[4] == 0b10000001 and line[5] == 0b00000001 and line[4 + 24] == 0b10000000   # needle k: bit k % 8
    assert line[-1] == crc8(line[:-1])
    kh270 = encode("cnfLine", line=0, color=0, flags=0, bitmap=bytes(14))
    assert len(kh270) == 19 and decode(kh270)["bitmap"] == bytes(14)


def test_slip_escapes_end_and_esc_bytes_and_reassembles_split_input():
    payload = bytes([0x84, 0xC0, 0xDB, 0x00])
    wire = slip_encode(payload)
    assert wire == bytes([0xC0, 0x84, 0xDB, 0xDC, 0xDB, 0xDD, 0x00, 0xC0])
    dec = ayab.SlipDecoder()
    got = []
    for b in wire + frame("reqLine", line=1, error=0):
        got += dec.feed(bytes([b]))   # one byte at a time
    assert got == [payload, b"\x82\x01\x00"]
    with pytest.raises(ProtocolError, match="after ESC"):
        ayab.SlipDecoder().feed(bytes([0xC0, 0x01, 0xDB, 0x41, 0xC0]))


def test_bad_crc_is_rejected_naming_the_message():
    p = bytearray(encode("reqStart", start_needle=1, stop_needle=20, flags=1))
    p[-1] ^= 0xFF
    with pytest.raises(ProtocolError, match=r"reqStart \(0x01\): CRC 0x[0-9A-F]{2} does not match") as e:
        decode(bytes(p))
    assert e.value.code == "checksum"
    line = bytearray(encode("cnfLine", **ALL["cnfLine"]))
    line[10] ^= 0x01   # a flipped bitmap bit
    with pytest.raises(ProtocolError, match="cnfLine.*CRC"):
        decode(bytes(line))


@pytest.mark.parametrize("payload, match", [
    (b"\x82\x01", r"reqLine \(0x82\): 2 bytes, expected 3"),
    (b"\x84" + bytes(8), r"indState \(0x84\): 9 bytes, expected 10"),
    (b"\x42\x00\x00\x00" + bytes(10), r"cnfLine: 14 bytes, expected 19 or 30"),
    (b"\xC3\x06", r"cnfInfo \(0xC3\): 2 bytes, expected 22"),
    (b"", "empty message"),
])
def test_bad_length_is_rejected(payload, match):
    with pytest.raises(ProtocolError, match=match) as e:
        decode(payload)
    assert e.value.code == "bad_length"


def test_unknown_id_is_rejected():
    with pytest.raises(ProtocolError, match=r"unknown message id 0x77 \(3 bytes\)") as e:
        decode(b"\x77\x01\x02")
    assert e.value.code == "unknown_id"
    with pytest.raises(ProtocolError, match="unknown AYAB message"):
        encode("reqWarpDrive")


def test_encode_checks_fields():
    with pytest.raises(ProtocolError, match=r"reqStart.stop_needle must be an integer 0..255"):
        encode("reqStart", start_needle=0, stop_needle=300, flags=0)
    with pytest.raises(ProtocolError, match="missing"):
        encode("reqInit")
    with pytest.raises(ProtocolError, match="25 bytes"):
        encode("cnfLine", line=0, color=0, flags=0, bitmap=bytes(3))
    with pytest.raises(ProtocolError, match="outside the bitmap"):
        ayab.bitmap([200])
    assert ayab.selected(ayab.bitmap([3, 50, 199])) == [3, 50, 199]
