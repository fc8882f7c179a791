#!/usr/bin/env bash
# Lists the functions of the probe that call into core::panicking (builds it with a defined
# panic handler; needs arm-none-eabi-objdump from binutils-arm-none-eabi).
set -euo pipefail
cd "$(dirname "$0")"
cargo build --release --features find-panics 2>/dev/null
arm-none-eabi-objdump -d -C target/thumbv7em-none-eabihf/release/hinged-quad-no-panic-probe |
  python3 -c '
import re, sys
func = None
found = set()
for line in sys.stdin:
    m = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
    if m:
        func = m.group(1)
    elif func and not func.startswith("core::panicking") and re.search(r"\tb\S*\s+[0-9a-f]+ <core::panicking::", line):
        found.add(func)
print("\n".join(sorted(found)))
'
