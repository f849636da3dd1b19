#!/usr/bin/env python3
"""Writes the samples of an (uncompressed) MCAP recording as a SKYREC01 file, the recording
format of Skyforge before MCAP (monitor/include/skyforge/monitor/recording.h), so that dds_topic_tools can check
that --replay still reads it. A test helper, written from the two formats' definitions.
  skyrec01_from_mcap.py IN.mcap OUT.bin TYPES_VERSION"""
import struct
import sys

TABLE = []
for i in range(256):
    c = i
    for _ in range(8):
        c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
    TABLE.append(c)


def crc32c(data):
    c = 0xFFFFFFFF
    for b in data:
        c = TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def records(buf):
    at = 0
    while at + 9 <= len(buf):
        op, n = struct.unpack_from("<BQ", buf, at)
        yield op, buf[at + 9:at + 9 + n]
        at += 9 + n


def main(src, dst, version):
    data = open(src, "rb").read()
    assert data[:8] == b"\x89MCAP0\r\n", "not MCAP"
    topics, messages = {}, []

    def walk(buf):
        for op, c in records(buf):
            if op == 0x04:  # channel: id, schema id, topic
                (cid,) = struct.unpack_from("<H", c, 0)
                (n,) = struct.unpack_from("<I", c, 4)
                topics[cid] = c[8:8 + n].decode()
            elif op == 0x05:  # message: channel, sequence, log time, publish time, data
                cid, _, log_time, _ = struct.unpack_from("<HIQQ", c, 0)
                messages.append((log_time, topics[cid], c[22:]))
            elif op == 0x06:  # chunk: times, size, crc, compression, records
                (n,) = struct.unpack_from("<I", c, 28)
                assert n == 0, "compressed chunk"
                (size,) = struct.unpack_from("<Q", c, 32)
                walk(c[40:40 + size])
            elif op == 0x0F:
                return

    walk(data[8:])
    t0 = messages[0][0] if messages else 0
    with open(dst, "wb") as out:
        out.write(b"SKYREC01" + struct.pack("<II", version, 0))
        for t, topic, cdr in messages:
            body = struct.pack("<QH", t - t0, len(topic)) + topic.encode() + cdr
            out.write(struct.pack("<II", len(body), crc32c(body)) + body)
    print(f"{len(messages)} samples of {len(set(topics.values()))} topics")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]))
