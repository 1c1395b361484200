"""A Foxglove WebSocket client for ``dualfuel bench``: subscribes to every channel and reads.

What a user's Foxglove does during ``dualfuel run --live``. Run as its own process
(``python -m dualfuel_ros.bench.watch PORT``, as a browser would be) it shares no interpreter
lock with the graph; until SIGINT or SIGTERM it reads, then prints one JSON line
``{"messages": N, "channels": M, "cpu_s": S}`` (message-data frames received, channels
subscribed, its own CPU seconds) and exits 0. :func:`session` is also what the benchmark runs in
a thread of its own process to measure the cost of a client that shares the graph's process.
"""

from __future__ import annotations

import asyncio
import json
import signal
import sys
import time

SUBPROTOCOL = "foxglove.sdk.v1"


async def session(port: int, stop: asyncio.Event, counts: dict, connect_timeout: float = 60.0):
    """Connect to ``ws://127.0.0.1:port``; subscribe to every channel; read until ``stop``.

    ``counts["messages"]`` and ``counts["channels"]`` are updated as it reads. It waits on the
    socket alone (no polling timer, no task per frame), so it wakes only when the server sends,
    as an event-driven viewer does.
    """
    import websockets
    deadline = time.monotonic() + connect_timeout
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                          max_size=None)
            break
        except OSError:
            if time.monotonic() > deadline or stop.is_set():
                return
            await asyncio.sleep(0.1)
    subscribed = set()

    async def close_on_stop():
        await stop.wait()
        await ws.close()

    closer = asyncio.create_task(close_on_stop())
    try:
        async for raw in ws:  # no per-frame timeout: the client wakes only for what it receives
            if isinstance(raw, bytes):
                counts["messages"] = counts.get("messages", 0) + 1
                continue
            doc = json.loads(raw)
            if doc.get("op") == "advertise":
                new = [c for c in doc["channels"] if c["id"] not in subscribed]
                subscribed |= {c["id"] for c in new}
                counts["channels"] = len(subscribed)
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": c["id"], "channelId": c["id"]} for c in new]}))
    except websockets.ConnectionClosed:
        pass
    finally:
        closer.cancel()
        await ws.close()


async def _main(port: int) -> dict:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    counts = {"messages": 0, "channels": 0}
    await session(port, stop, counts)
    await stop.wait()
    return counts


def main(argv=None) -> int:
    """``python -m dualfuel_ros.bench.watch PORT``: read until a signal, print the counts."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not argv[0].isdigit():
        print("usage: python -m dualfuel_ros.bench.watch PORT", file=sys.stderr)
        return 2
    counts = asyncio.run(_main(int(argv[0])))
    counts["cpu_s"] = round(time.process_time(), 3)
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
