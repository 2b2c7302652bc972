"""Fuzz test of the streaming decoder (issue 6): more than 10^6 random and mutated bytes -
truncations, bit flips, insertions, deletions, garbage between valid frames - fed in random
chunks. No exception may escape, no corrupted frame may be accepted, and every valid frame sent
between the garbage must come out, in order.

Why "no corrupted frame accepted" is a sound expectation here: a mutated frame must pass
CRC-16/CCITT-FALSE (which catches every 1-3 bit error and every burst up to 16 bits), carry
version 1, a known type and exactly that type's length. The seeded RNG makes the run
reproducible; the decoder's verdict counters show every class of damage was exercised.
"""
import random
import time

from iajr_hw_bridge import protocol as p

from test_protocol_codec import random_message


def mutate(rng, wire):
    """A damaged copy of one transmitted frame (b'\\x00' + COBS + b'\\x00'); never equal to it
    (two flips of the same bit, or a burst that rewrites the same bytes, would be no damage)."""
    while True:
        damaged = _mutate_once(rng, wire)
        if damaged != wire:
            return damaged


def _mutate_once(rng, wire):
    body = bytearray(wire[1:-1])
    kind = rng.randrange(5)
    if kind == 0:                                    # 1-3 distinct bit flips
        bits = rng.sample(range(len(body) * 8), rng.randint(1, 3))
        for b in bits:
            body[b // 8] ^= 1 << (b % 8)
    elif kind == 1:                                  # truncation (the rest never arrives)
        del body[rng.randrange(len(body)):]
    elif kind == 2:                                  # bytes inserted
        for _ in range(rng.randint(1, 4)):
            body.insert(rng.randrange(len(body) + 1), rng.randrange(256))
    elif kind == 3:                                  # bytes lost
        for _ in range(rng.randint(1, min(4, len(body)))):
            del body[rng.randrange(len(body))]
    else:                                            # a burst of random bytes
        i = rng.randrange(len(body))
        for j in range(i, min(len(body), i + rng.randint(2, 8))):
            body[j] = rng.randrange(256)
    end = b"\x00" if kind != 1 else b""
    return b"\x00" + bytes(body) + end


def test_fuzz_million_bytes():
    rng = random.Random(20240606)
    enc = p.FrameEncoder()
    sent_valid = []
    parts = []
    total = 0
    n_mutated = 0
    while total < 1_100_000:
        r = rng.random()
        if r < 0.35:                                 # a valid frame
            msg = random_message(rng)
            frame_seq = enc.seq
            chunk = enc.encode(msg)
            sent_valid.append((frame_seq, msg))
        elif r < 0.75:                               # a damaged frame
            chunk = mutate(rng, p.FrameEncoder(rng.randrange(65536)).encode(random_message(rng)))
            n_mutated += 1
        elif r < 0.95:                               # line noise, zeros included
            chunk = rng.randbytes(rng.randrange(1, 120))
        else:                                        # a long burst without delimiters
            chunk = bytes(rng.randrange(1, 256) for _ in range(rng.randrange(70, 400)))
        parts.append(chunk)
        total += len(chunk)
    stream = b"".join(parts)
    assert len(stream) >= 10 ** 6

    dec = p.FrameDecoder()
    got = []
    t0 = time.perf_counter()
    i = 0
    while i < len(stream):
        n = rng.randrange(1, 300)
        got += dec.feed(stream[i:i + n])             # must never raise
        i += n
    elapsed = time.perf_counter() - t0

    assert [(f.seq, f.message) for f in got] == sent_valid
    s = dec.stats
    assert s.frames_good == len(sent_valid) > 5000
    assert n_mutated > 10000
    for verdict in (p.Verdict.BAD_CRC, p.Verdict.COBS_ERROR, p.Verdict.TOO_LONG):
        assert s.count(verdict) > 1000, (verdict, s)
    assert s.count(p.Verdict.TOO_SHORT) > 20
    assert s.seq_drops == 0  # every valid frame arrived
    assert s.bytes_in == len(stream)
    assert elapsed < 30, f"decoder took {elapsed:.1f} s"


def test_pure_random_bytes_yield_nothing():
    rng = random.Random(7)
    dec = p.FrameDecoder()
    data = rng.randbytes(300_000)
    got = []
    for i in range(0, len(data), 997):
        got += dec.feed(data[i:i + 997])
    assert got == []
    assert dec.stats.frames_bad > 500
