#!/usr/bin/env python3
"""Writes the seeds of fuzz/layered_chunk_fuzz.cc in fuzz/seeds/layered_chunk/: for each of the
target's seven item lists, one raw chunk (a layer table of 30-byte layers) and one framed input
(the target writes the table), with random (seeded) records and layer bytes. Synthetic, so they
may live in the repository; arithmetic-coded layers look like noise anyway, so random bytes reach
the item decoders as well as real chunks would.

Usage: fuzz/seeds/make_layered_chunk_seeds.py   (rewrites the seeds; they are committed)
"""
import os
import random
import struct

# Item list selector -> (record length, number of layers), as in ItemsFor() of the fuzz target.
ITEM_LISTS = {0: (30, 9), 1: (36, 10), 2: (38, 11), 3: (33, 12), 4: (40, 13), 5: (59, 10),
              6: (68, 13)}


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "layered_chunk")
    os.makedirs(out, exist_ok=True)
    rng = random.Random(16)
    for sel, (record_length, layers) in ITEM_LISTS.items():
        for framed in (0, 1):
            count = rng.choice([1, 2, 50, 700])
            record = bytes(rng.randrange(256) for _ in range(record_length))
            if framed:
                weights = bytes(rng.randrange(1, 256) for _ in range(layers))
                body = record + weights + bytes(rng.randrange(256) for _ in range(300))
            else:
                table = struct.pack("<I", count) + struct.pack("<I", 30) * layers
                body = record + table + bytes(rng.randrange(256) for _ in range(30 * layers))
            # Byte 0: item list (+ 8: item version 4), bytes 1-2: count - 1, byte 3: framing.
            head = bytes([sel | (8 if count > 100 else 0)]) + struct.pack("<H", count - 1)
            name = f"items{sel}_{'framed' if framed else 'raw'}.bin"
            with open(os.path.join(out, name), "wb") as f:
                f.write(head + bytes([framed]) + body)


if __name__ == "__main__":
    main()
