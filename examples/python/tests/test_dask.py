"""A campaign's shards as Dask tasks on a LocalCluster (two worker processes), merged into
the unsharded campaign's campaign.json byte for byte."""

from __future__ import annotations

import pytest

distributed = pytest.importorskip("dask.distributed")

import hinged_quad as hq  # noqa: E402
from hinged_quad.dask import run_campaign  # noqa: E402


def test_dask_shards_merge_into_the_unsharded_campaign_byte_for_byte():
    definition = dict(runs=8, seed=7)
    whole = hq.run_campaign(hq.Campaign(**definition))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            merged = run_campaign(client, shards=4, **definition)
            workers = client.run(lambda: 1)
    assert len(workers) == 2
    assert merged.json == whole.json
    assert merged.json.encode() == whole.json.encode()
    assert merged.runs == 8 and merged.shard is None
