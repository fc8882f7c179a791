"""Fly the library's controller in MuJoCo and in the library's own simulator on the same
references (hover, the tunnel's fold and unfold, the figure eight at ω = 2.25 rad/s) and
print the difference of the centre-of-mass trajectories and the unintended hinge motion.

    python examples/python/examples/mujoco_flight.py [--short]
"""

import sys
import time

import numpy as np

from hinged_quad import mujoco as hm


def main() -> None:
    short = "--short" in sys.argv
    print("scenario           duration  |Δp| max (m)  |Δp| mean (m)  events (mujoco, built-in)  stop penetration max (deg)  wall (s)")
    for scenario in ["hover", "tunnel", "figure-eight:2.25"]:
        duration = 6.0 if short and scenario.startswith("figure") else None
        started = time.perf_counter()
        builtin = hm.fly(scenario, engine="builtin", duration=duration)
        flown = hm.fly(scenario, engine="mujoco", duration=duration)
        wall = time.perf_counter() - started
        d = np.linalg.norm(flown.position - builtin.position, axis=1)
        print(
            f"{scenario:<18} {flown.time[-1]:7.2f} s  {d.max():12.3e}  {d.mean():13.3e}  "
            f"{flown.unintended_events:>6d}, {builtin.unintended_events:<18d}  {flown.penetration_max_deg:26.2e}  {wall:8.1f}"
        )


if __name__ == "__main__":
    main()
