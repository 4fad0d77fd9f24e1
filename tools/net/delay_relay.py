"""A TCP relay that delays every chunk it forwards, keeping order: network delay and jitter
where the kernel has no ``tc netem``.

``python -m tools.net.delay_relay --listen HOST:PORT --target HOST:PORT --delay S --jitter S``

Each accepted connection is joined to a new connection to ``target``; in each direction a
chunk read at wall time t leaves at ``max(t + delay + U(-jitter, jitter), previous
departure)``, so bytes keep their order (TCP's promise) while their delay varies. Zenoh runs
over it unchanged: only the timing of the link changes. Bind it only to loopback or to
addresses of a network namespace you made.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import random
import signal
import sys
import time


def _host_port(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


class DelayedPipe:
    """One direction of a relayed connection: chunks leave ``delay`` +- ``jitter`` s after
    they came in, never before the chunk read before them."""

    def __init__(self, delay: float, jitter: float, rng: random.Random) -> None:
        self.delay, self.jitter, self.rng = delay, jitter, rng
        self._last = 0.0

    def departure(self, arrival: float) -> float:
        """When a chunk read at ``arrival`` (monotonic s) leaves."""
        d = self.delay + (self.rng.uniform(-self.jitter, self.jitter) if self.jitter else 0.0)
        self._last = max(arrival + max(d, 0.0), self._last)
        return self._last

    async def run(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

        async def send() -> None:
            while True:
                leave, data = await queue.get()
                if not data:
                    break
                wait = leave - time.monotonic()
                if wait > 0:
                    await asyncio.sleep(wait)
                writer.write(data)
                await writer.drain()

        sender = asyncio.create_task(send())
        try:
            while data := await reader.read(65536):
                queue.put_nowait((self.departure(time.monotonic()), data))
        except (ConnectionError, OSError):
            pass
        queue.put_nowait((0.0, b""))
        with contextlib.suppress(ConnectionError, OSError):
            await sender
        writer.close()


async def serve(
    listen: tuple[str, int], target: tuple[str, int], delay: float, jitter: float, seed: int
) -> None:
    """Relay connections on ``listen`` to ``target`` until cancelled."""
    rng = random.Random(seed)

    async def on_client(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection(*target)
        except OSError:
            writer.close()
            return
        await asyncio.gather(
            DelayedPipe(delay, jitter, rng).run(reader, up_writer),
            DelayedPipe(delay, jitter, rng).run(up_reader, writer),
        )

    server = await asyncio.start_server(on_client, *listen)
    print(f"delay relay {listen[0]}:{listen[1]} -> {target[0]}:{target[1]}", flush=True)
    async with server:
        await server.serve_forever()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.net.delay_relay", description=__doc__)
    p.add_argument("--listen", type=_host_port, required=True, help="HOST:PORT to accept on")
    p.add_argument("--target", type=_host_port, required=True, help="HOST:PORT to relay to")
    p.add_argument("--delay", type=float, default=0.0, help="one-way delay, s (default 0)")
    p.add_argument("--jitter", type=float, default=0.0, help="+- uniform jitter, s (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the jitter draws")
    args = p.parse_args(argv)
    if args.delay < 0 or args.jitter < 0:
        print("error: --delay and --jitter must be >= 0 s", file=sys.stderr)
        return 2
    loop = asyncio.new_event_loop()
    task = loop.create_task(serve(args.listen, args.target, args.delay, args.jitter, args.seed))
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, task.cancel)
    with contextlib.suppress(asyncio.CancelledError):
        loop.run_until_complete(task)
    return 0


if __name__ == "__main__":
    sys.exit(main())
