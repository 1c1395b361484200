"""Write CA50_ref_offset through the server's parameters, as Foxglove's Parameters panel does.

Usage: ``python setparam.py PORT VALUE AFTER_CYCLES RUN_LOG``: waits until the run's progress
line in RUN_LOG reaches AFTER_CYCLES, then sends ``setParameters`` and prints the answer.
"""

import asyncio
import json
import re
import sys

import websockets

# The run's progress line, "[run   6.2 s] <case> <controller>: cycle <n>" (ros/run.py through
# ros/progress.py; without the "[run ...]" prefix on a terminal), and nothing else: a plant
# warning such as "[WARN] [...] [plant]: cycle 2: beyond the engine's limits" must not match.
PROGRESS = re.compile(r"^(?:\[run\s+[\d.]+ s\] )?\S+ \S+: cycle (\d+)(?: \(|$)", re.MULTILINE)


async def main(port, value, after_cycles, log):
    """Wait for the cycle, write the value, print the server's parameterValues answer."""
    while True:
        text = open(log).read().replace("\r", "\n")
        cycles = [int(m.group(1)) for m in PROGRESS.finditer(text)]
        if cycles and cycles[-1] >= after_cycles:
            break
        await asyncio.sleep(0.5)
    async with websockets.connect(f"ws://127.0.0.1:{port}",
                                  subprotocols=["foxglove.sdk.v1"]) as ws:
        await ws.send(json.dumps({"op": "setParameters", "id": "w", "parameters": [
            {"name": "CA50_ref_offset", "value": value}]}))
        for _ in range(50):
            doc = json.loads(await ws.recv())
            if doc.get("id") == "w":
                print(doc)
                return


if __name__ == "__main__":
    asyncio.run(main(int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]))
