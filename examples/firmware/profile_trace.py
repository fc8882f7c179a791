#!/usr/bin/env python3
"""Exact instruction profile of the firmware's `--features profile` build from QEMU's trace.

    cargo build --release --features profile
    qemu-system-arm -machine netduinoplus2 -cpu cortex-m4 -nographic -monitor none \\
        -serial none -semihosting-config enable=on,target=native -icount shift=5 \\
        -d in_asm,exec,nochain -D trace.log \\
        -kernel target/thumbv7em-none-eabihf/release/hinged-quad-firmware
    python3 profile_trace.py trace.log [SEGMENT] [CALLS]

`in_asm` logs each translated block with its instructions, `exec` every executed block
(`nochain` so that none is skipped). The program calls `marker(k)` between the profiled
loops; segment k is what ran between the k-th and the (k+1)-th marker call. Prints, per
segment (or only SEGMENT), the instructions executed per symbol, divided by CALLS (default
20, the profile's loop count).
"""
import collections
import re
import sys

blocks = {}
executed = []
current = None
for line in open(sys.argv[1], errors="replace"):
    if line.startswith("IN: "):
        current = [line[4:].strip(), []]
    elif current is not None and line.startswith("0x"):
        current[1].append(int(line.split(":")[0], 16))
    elif line.startswith("Trace"):
        pc = int(re.search(r"\[[0-9a-f]+/([0-9a-f]+)/", line).group(1), 16)
        if current is not None and current[1] and current[1][0] == pc:
            blocks[pc] = current
        current = None
        executed.append(pc)

marker_entry = min((pc for pc, b in blocks.items() if "marker" in b[0]), default=None)
segments = [collections.Counter()]
for pc in executed:
    block = blocks.get(pc)
    if block is None:
        continue
    if pc == marker_entry:
        segments.append(collections.Counter())
    segments[-1][block[0]] += len(block[1])

only = int(sys.argv[2]) if len(sys.argv) > 2 else None
calls = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
for k, counts in enumerate(segments):
    if only is not None and k != only:
        continue
    total = sum(counts.values())
    print(f"segment {k}: {total / calls:.0f} instructions per call")
    for symbol, n in counts.most_common(12):
        print(f"  {n / calls:8.1f}  {symbol[:110]}")
