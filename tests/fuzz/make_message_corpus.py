#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_message_decode (tests/fuzz/corpus/message_decode/).

Each seed is a sequence of records [u16 little-endian length][message], the input format of the
fuzz target. The messages are built here from the table in docs/protocol.md, independently of
the C++ encoder, for the robots the target sets up (ids 1 and 2, mtu 64, so 30-byte fragments;
each holds its own 100-byte blob as sequence 2). Protocol version 2 (first byte 0xC2): DATA is
broadcast. Run from anywhere; rewrites the files.
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "corpus", "message_decode")
BROADCAST = 0xFFFF
FRAGMENT = 64 - 34
VERSION = 0xC2


def crc32c(data):
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF


def seal(body):
    return body + struct.pack("<I", crc32c(body))


def header(kind, sender, destination):
    return struct.pack("<BBHH", VERSION, kind, sender, destination)


def announce(sender, entries):
    body = header(1, sender, BROADCAST) + struct.pack("<B", len(entries))
    for robot, sequence, timestamp, length in entries:
        body += struct.pack("<HIQI", robot, sequence, timestamp, length)
    return seal(body)


def request(sender, destination, robot, sequence, length, fragment, first, bitmap=b""):
    body = header(2, sender, destination)
    body += struct.pack("<HIIHHB", robot, sequence, length, fragment, first, len(bitmap)) + bitmap
    return seal(body)


def blob(robot, sequence, length):
    return bytes((robot * 31 + sequence * 7 + k) & 0xFF for k in range(length))


def data(sender, destination, robot, sequence, timestamp, payload_of, fragment, index):
    length = len(payload_of)
    count = (length + fragment - 1) // fragment
    payload = payload_of[index * fragment:(index + 1) * fragment]
    body = header(3, sender, destination)
    body += struct.pack("<HIQIHHH", robot, sequence, timestamp, length, fragment, index, count) + payload
    return seal(body)


def records(*messages):
    return b"".join(struct.pack("<H", len(m)) + m for m in messages)


def main():
    os.makedirs(OUT, exist_ok=True)
    b3 = blob(3, 4, 50)
    seeds = {
        "announce_one": records(announce(3, [(3, 4, 5000, 50)])),
        "announce_two": records(announce(4, [(4, 6, 7000, 70), (3, 4, 5000, 50)])),
        "request_all": records(request(3, 1, 1, 2, 100, FRAGMENT, 0)),
        "request_bitmap": records(request(3, 2, 2, 2, 100, FRAGMENT, 1, bytes([0x05]))),
        "data_single": records(data(3, BROADCAST, 3, 4, 5000, b3, FRAGMENT, 1)),
        # A whole exchange: announce, both fragments (broadcast: robots 1 and 2 both complete and
        # store the blob), then robot 1 is asked for it.
        "transfer_complete": records(
            announce(3, [(3, 4, 5000, 50)]),
            data(3, BROADCAST, 3, 4, 5000, b3, FRAGMENT, 0),
            data(3, BROADCAST, 3, 4, 5000, b3, FRAGMENT, 1),
            request(4, 1, 3, 4, 50, FRAGMENT, 0)),
        # An odd sequence: the target's validator rejects it.
        "transfer_rejected": records(
            announce(3, [(3, 5, 6000, 40)]),
            data(3, BROADCAST, 3, 5, 6000, blob(3, 5, 40), FRAGMENT, 0),
            data(3, BROADCAST, 3, 5, 6000, blob(3, 5, 40), FRAGMENT, 1)),
        # No announce: fragments overheard (one addressed to a third robot) start the transfer.
        "data_overheard": records(
            data(3, 9, 3, 4, 5000, b3, FRAGMENT, 1),
            data(5, BROADCAST, 3, 4, 5000, b3, FRAGMENT, 0)),
        # Two robots ask robot 1 for its blob: one merged entry, one bitmap inside the other.
        "request_merged": records(
            request(3, 1, 1, 2, 100, FRAGMENT, 0),
            request(4, 1, 1, 2, 100, FRAGMENT, 1, bytes([0x05])),
            request(5, 1, 1, 2, 100, FRAGMENT, 2)),
        # Robots 1 and 2 fetch robot 3's blob; robot 4 asks robot 3 for it first: they wait.
        "request_overheard": records(
            announce(3, [(3, 6, 8000, 90)]),
            request(4, 3, 3, 6, 90, FRAGMENT, 0),
            data(3, BROADCAST, 3, 6, 8000, blob(3, 6, 90), FRAGMENT, 2)),
    }
    for name, content in seeds.items():
        with open(os.path.join(OUT, name + ".bin"), "wb") as f:
            f.write(content)


if __name__ == "__main__":
    main()
