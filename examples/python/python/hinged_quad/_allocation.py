"""A batch of allocations: numpy columns, one row per request."""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np

from . import _hinged_quad as _native

__all__ = ["Allocation"]


def _mask_to_bool(mask: np.ndarray, width: int) -> np.ndarray:
    bits = np.arange(width, dtype=np.uint32)
    return ((mask.astype(np.uint32)[:, None] >> bits) & 1).astype(bool)


class Allocation:
    """The answers to ``n`` requests, as numpy arrays (row ``k`` answers request ``k``).

    ``thrusts`` (n, 4), N: inside the thrust box. ``raw_thrusts`` (n, 4): the method's own
    output before the final projection onto the box (bound checks read these).
    ``achieved`` (n, 4): ``M u``. ``shortfall`` (n, 4): ``v − M u`` on the commanded axes.
    ``status`` (n,) strings as ``hinged-quad allocate`` prints them (``"exact"``,
    ``"reduced(f_sigma,tau_z)"``, ``"non_finite_request"``), ``status_code`` their codes
    (``hinged_quad.STATUSES``) and ``reduced`` (n, 4) which axes gave way.
    ``termination`` (n,) labels (``hinged_quad.TERMINATIONS``), ``termination_code`` their
    codes. ``iterations`` (n,). ``active`` (n, 12): the constraint rows active at ``u``
    (``hinged_quad.CONSTRAINTS``: ``u1>=lo`` … ``u4<=hi``, ``fold1`` … ``fold4``).
    ``folding_violated`` and ``clipped`` (n, 4) per arm. ``holding_shortfall`` (n,), N m.
    ``margin_relaxed``: the margin was relaxed to 0 when the problem was built.
    """

    __slots__ = ("_c",)

    def __init__(self, columns: Dict[str, Any]) -> None:
        self._c = columns

    def __len__(self) -> int:
        return int(self._c["thrusts"].shape[0])

    def __repr__(self) -> str:
        return f"Allocation(n={len(self)})"

    @property
    def thrusts(self) -> np.ndarray:
        return self._c["thrusts"]

    @property
    def raw_thrusts(self) -> np.ndarray:
        return self._c["raw_thrusts"]

    @property
    def achieved(self) -> np.ndarray:
        return self._c["achieved"]

    @property
    def shortfall(self) -> np.ndarray:
        return self._c["shortfall"]

    @property
    def holding_shortfall(self) -> np.ndarray:
        return self._c["holding_shortfall"]

    @property
    def status_code(self) -> np.ndarray:
        return self._c["status_code"]

    @property
    def reduced(self) -> np.ndarray:
        return _mask_to_bool(self._c["reduced_mask"], 4)

    @property
    def status(self) -> np.ndarray:
        names = np.array(_native.STATUSES, dtype=object)[self.status_code]
        out = names.copy()
        axes = _native.AXES
        for k in np.nonzero(self.status_code == 1)[0]:
            mask = int(self._c["reduced_mask"][k])
            out[k] = "reduced(" + ",".join(a for i, a in enumerate(axes) if mask >> i & 1) + ")"
        return out.astype(str)

    @property
    def termination_code(self) -> np.ndarray:
        return self._c["termination_code"]

    @property
    def termination(self) -> np.ndarray:
        return np.array(_native.TERMINATIONS)[self.termination_code]

    @property
    def iterations(self) -> np.ndarray:
        return self._c["iterations"]

    @property
    def active_mask(self) -> np.ndarray:
        return self._c["active_mask"]

    @property
    def active(self) -> np.ndarray:
        return _mask_to_bool(self._c["active_mask"], 12)

    @property
    def folding_violated(self) -> np.ndarray:
        return _mask_to_bool(self._c["folding_violated_mask"], 4)

    @property
    def clipped(self) -> np.ndarray:
        return _mask_to_bool(self._c["clipped_mask"], 4)

    @property
    def margin_relaxed(self) -> bool:
        return bool(self._c["margin_relaxed"])

    def active_names(self, k: int) -> List[str]:
        """The names of the rows active in answer ``k`` (as ``hinged-quad allocate``)."""
        mask = int(self._c["active_mask"][k])
        return [n for i, n in enumerate(_native.CONSTRAINTS) if mask >> i & 1]

    def columns(self) -> Dict[str, np.ndarray]:
        """A dict of equal-length columns (``pandas.DataFrame(out.columns())`` takes it):
        ``u1`` … ``u4``, ``raw_u1`` …, ``f_sigma`` … ``tau_z`` achieved, ``shortfall_*``,
        ``status``, ``termination``, ``iterations``, ``holding_shortfall``, one boolean
        column per constraint row."""
        cols: Dict[str, np.ndarray] = {}
        for i in range(4):
            cols[f"u{i + 1}"] = self.thrusts[:, i]
        for i in range(4):
            cols[f"raw_u{i + 1}"] = self.raw_thrusts[:, i]
        for i, a in enumerate(_native.AXES):
            cols[a] = self.achieved[:, i]
        for i, a in enumerate(_native.AXES):
            cols[f"shortfall_{a}"] = self.shortfall[:, i]
        cols["status"] = self.status
        cols["termination"] = self.termination
        cols["iterations"] = self.iterations
        cols["holding_shortfall"] = self.holding_shortfall
        active = self.active
        for k, name in enumerate(_native.CONSTRAINTS):
            cols[f"active_{name}"] = active[:, k]
        return cols

