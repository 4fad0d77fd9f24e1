"""tools.net.delay_relay: chunks leave delay +- jitter after they came, never out of order.

Asserted: the order of the bytes, and lower bounds on the delay (a busy machine only makes a
relay later, never earlier); the measured delays are printed.
"""

from __future__ import annotations

import asyncio
import random
import time

from tools.launch.run import free_port
from tools.net.delay_relay import DelayedPipe, serve


def test_departures_keep_order_and_lie_within_delay_plus_minus_jitter():
    pipe = DelayedPipe(0.05, 0.03, random.Random(1))
    arrivals = [i * 0.001 for i in range(2000)]  # faster than the jitter: reordering would show
    leave = [pipe.departure(t) for t in arrivals]
    assert leave == sorted(leave)
    assert all(d - a >= 0.02 - 1e-12 for a, d in zip(arrivals, leave, strict=True))
    # Order costs at most the jitter: no chunk waits beyond delay + jitter for its turn.
    assert all(d - a <= 0.08 + 1e-12 for a, d in zip(arrivals, leave, strict=True))
    assert max(d - a for a, d in zip(arrivals, leave, strict=True)) > 0.07


def test_a_negative_draw_never_sends_a_chunk_before_it_came():
    pipe = DelayedPipe(0.0, 0.01, random.Random(2))
    assert all(pipe.departure(t) >= t for t in (0.0, 1.0, 2.0, 3.0))


def test_bytes_through_the_relay_arrive_whole_in_order_and_late():
    async def scenario() -> tuple[bytes, list[float]]:
        target_port, relay_port = free_port(), free_port()
        got = bytearray()
        lags: list[float] = []
        sent_at: dict[int, float] = {}

        async def sink(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            while data := await reader.read(65536):
                now = time.monotonic()
                lags.extend(now - sent_at[b] for b in data)
                got.extend(data)
            writer.close()

        server = await asyncio.start_server(sink, "127.0.0.1", target_port)
        relay = asyncio.create_task(
            serve(("127.0.0.1", relay_port), ("127.0.0.1", target_port), 0.05, 0.02, seed=3)
        )
        for _ in range(100):  # until the relay listens
            try:
                _, writer = await asyncio.open_connection("127.0.0.1", relay_port)
                break
            except OSError:
                await asyncio.sleep(0.02)
        for i in range(50):
            sent_at[i] = time.monotonic()
            writer.write(bytes([i]))
            await writer.drain()
            await asyncio.sleep(0.002)
        writer.close()
        deadline = time.monotonic() + 30
        while len(got) < 50 and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        relay.cancel()
        server.close()
        return bytes(got), lags

    got, lags = asyncio.run(scenario())
    assert got == bytes(range(50))
    print(f"one-way delay through the relay: min {min(lags):.4f} s, max {max(lags):.4f} s")
    assert min(lags) >= 0.03 - 1e-3  # 50 ms - 20 ms jitter, less clock granularity
