"""A campaign's shards as Dask tasks (``dask.distributed``), merged into the unsharded
campaign's output: ``campaign.json`` byte for byte.

>>> from dask.distributed import Client, LocalCluster            # doctest: +SKIP
>>> from hinged_quad.dask import run_campaign                    # doctest: +SKIP
>>> with LocalCluster(n_workers=2, processes=True) as cluster, Client(cluster) as client:
...     result = run_campaign(client, shards=4, runs=8, seed=3)  # doctest: +SKIP
>>> open("campaign.json", "w").write(result.json)                 # doctest: +SKIP

A task gets the campaign's definition (the keyword arguments of ``hinged_quad.Campaign``:
plain data, so any worker rebuilds the same campaign) and its shard, and returns the
shard's ``campaign.json`` text; the client merges the texts. Draw ``i`` depends only on the
seed and ``i``, so which worker flies which shard changes nothing.

Requires ``dask[distributed]`` (``pip install "./examples/python[test]"``).
"""

from __future__ import annotations

from typing import Any, List, Optional

from . import _hinged_quad as _native

__all__ = ["fly_shard", "run_campaign"]


def fly_shard(definition: dict, index: int, count: int, jobs: int = 1) -> str:
    """Shard ``index`` of ``count`` (1-based) of the campaign ``Campaign(**definition)``:
    its ``campaign.json`` text (the Dask task)."""
    campaign = _native.Campaign(**definition)
    return _native.run_campaign(campaign, (index, count), jobs=jobs).json


def run_campaign(client: Any, shards: int, *, jobs_per_task: int = 1, **definition: Any) -> "_native.CampaignResult":
    """Flies the campaign ``Campaign(**definition)`` (``file``, ``text``, ``runs``,
    ``seed``, ``allocators``, ``scenarios``) as ``shards`` Dask tasks on ``client`` and
    merges their outputs (refusing a missing or duplicate shard)."""
    _native.Campaign(**definition)  # refuse a bad campaign here, not on a worker
    futures: List[Any] = [
        client.submit(fly_shard, definition, k, shards, jobs_per_task, pure=False, key=f"hinged-quad-shard-{k}-of-{shards}")
        for k in range(1, shards + 1)
    ]
    texts: List[Optional[str]] = client.gather(futures)
    return _native.merge_campaigns(list(texts))
