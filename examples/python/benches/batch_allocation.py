"""Batch allocation from Python against the same calls in Rust.

    python examples/python/benches/batch_allocation.py [--cli target/release/hinged-quad] [--log FILE]

For each request set of 10^5 requests from the benchmark's generator
(``testing::benchmark_requests``, the sequences ``cargo bench --bench allocation`` times:
``hover``, a slow random walk around the weight, and ``pooled``, a quarter each of hover,
aggressive, saturated and infeasible), the f64 active set in the unfolded configuration:

- Python: ``Allocator.allocate(requests)`` on the whole (10^5, 4) array, best of 7 passes
  (the warm start carried through), per request: the calling thread's CPU time (the
  batch runs on it, the GIL released) and the wall time. The CPU time is the cost: on a
  shared machine a 10^5-request pass is preempted, where the Rust per-call median, a
  median of single calls, is not;
- Rust, the same calls without Python (``Allocator.time_calls``, as ``cargo bench`` times
  them): the per-call median (``Instant`` around each call, timer overhead included) and
  the best whole pass's mean per call.

It prints the ratio of the Python batch's cost per request to the Rust per-call median
and mean, checks that the Python answers are bit-identical to ``hinged-quad allocate``'s
on the same requests (when the command line is given), and exits 1 if the hover ratio to
the median is above 1.5 (issue 26). The machine's load changes every figure: run it on an
idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

import hinged_quad as hq

N = 100_000
LIMIT = 1.5


def request_sets() -> dict:
    problem = hq.Problem("unfolded")
    sets = dict(problem.benchmark_requests(N // 4))
    pooled = np.concatenate([sets[k] for k in ("hover", "aggressive", "saturated", "infeasible")])
    hover = dict(problem.benchmark_requests(N))["hover"]
    return {"hover": np.ascontiguousarray(hover), "pooled": np.ascontiguousarray(pooled)}


def python_batch_ns(requests: np.ndarray, passes: int = 7) -> tuple:
    """(CPU, wall) ns per request of the best pass of each."""
    alloc = hq.Allocator("qp-active-set", "unfolded")
    alloc.allocate(requests)
    cpu = wall = float("inf")
    for _ in range(passes):
        c0, w0 = time.thread_time(), time.perf_counter()
        out = alloc.allocate(requests)
        c1, w1 = time.thread_time(), time.perf_counter()
        cpu, wall = min(cpu, c1 - c0), min(wall, w1 - w0)
        del out
    return cpu / len(requests) * 1e9, wall / len(requests) * 1e9


def rust_ns(requests: np.ndarray, rounds: int = 3) -> tuple:
    medians, means = [], []
    for _ in range(rounds):
        median, _, mean = hq.Allocator("qp-active-set", "unfolded").time_calls(requests, 3)
        medians.append(median)
        means.append(mean)
    return min(medians), min(means)


def cpu_model() -> str:
    """The processor's name (Linux), or the platform's."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown processor"


def bit_identical(cli: str, requests: np.ndarray) -> int:
    lines = "\n".join(json.dumps({"f_sigma": float(v[0]), "tau": [float(x) for x in v[1:]]}) for v in requests) + "\n"
    run = subprocess.run([cli, "allocate", "--method", "qp-active-set", "--configuration", "unfolded"], input=lines, capture_output=True, text=True, check=True)
    rust = np.array([json.loads(x)["thrusts"] for x in run.stdout.splitlines()])
    ours = hq.Allocator("qp-active-set", "unfolded").allocate(requests).thrusts
    if rust.shape != ours.shape:
        return -1
    return int(np.sum(np.any(rust != ours, axis=1)))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", help="the hinged-quad binary, to compare the answers bit for bit")
    ap.add_argument("--log", help="also write the report to this file")
    ap.add_argument("--report-only", action="store_true", help="fail only if an answer differs, not on the timing (CI: timings are measured, not asserted)")
    args = ap.parse_args()
    lines = [
        "# " + " ".join(["python", "examples/python/benches/batch_allocation.py", *sys.argv[1:]]),
        f"# {cpu_model()}, {platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; python {platform.python_version()}, numpy {np.__version__}",
        "# 10^5 requests per set, f64 active set, unfolded; ns per request (Python batch) and per call (Rust)",
        "set      python_cpu_ns  python_wall_ns  rust_median_ns  rust_mean_ns  cpu_ratio_to_median  cpu_ratio_to_mean",
    ]
    ok = timing_ok = True
    for name, requests in request_sets().items():
        py, wall = python_batch_ns(requests)
        median, mean = rust_ns(requests)
        r_med, r_mean = py / median, py / mean
        lines.append(f"{name:<8} {py:13.1f}  {wall:14.1f}  {median:14.1f}  {mean:12.1f}  {r_med:19.2f}  {r_mean:17.2f}")
        if name == "hover" and r_med > LIMIT:
            timing_ok = False
    if args.cli:
        sets = request_sets()
        for name, requests in sets.items():
            differ = bit_identical(args.cli, requests)
            lines.append(f"bit-identical to hinged-quad allocate ({name}, {len(requests)} requests): {'yes' if differ == 0 else f'NO ({differ} differ)'}")
            ok = ok and differ == 0
    lines.append(f"hover CPU ratio to the Rust median <= {LIMIT}: {'yes' if timing_ok else 'NO'}")
    ok = ok and (timing_ok or args.report_only)
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if args.log:
        with open(args.log, "w") as f:
            f.write(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
