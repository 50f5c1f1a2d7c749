"""The campaign's own Dask cluster (manta/campaign/execution.py) listens on loopback only:
scheduler, workers, nannies and the dashboard (a cluster runs whatever code it is sent)."""
from __future__ import annotations

import ipaddress

import psutil

from manta.campaign.execution import _local_cluster, _quiet_close


def test_the_local_cluster_and_its_dashboard_listen_on_loopback_only():
    cluster, client = _local_cluster(1)
    try:
        me = psutil.Process()
        listening = [(p.pid, c.laddr) for p in (me, *me.children(recursive=True))
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        dashboard = int(client.dashboard_link.split(":")[2].split("/")[0])
        assert client.dashboard_link.startswith("http://127.0.0.1:")
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert dashboard in {addr.port for _, addr in listening}, listening
        exposed = [(pid, addr) for pid, addr in listening
                   if not ipaddress.ip_address(addr.ip).is_loopback]
        assert not exposed, f"listening beyond loopback: {exposed}"
    finally:
        _quiet_close(cluster, client)
