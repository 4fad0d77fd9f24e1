"""A real, impaired network: router and world in one namespace, the agents in another
(tools.net.netlab), real-time swap4.

* delay and jitter through tools.net.delay_relay, with packet loss from nftables;
* a partition of the agents' namespace longer than Zenoh's lease (sessions expire and come
  back);
* two routers, one per namespace and linked, each agent on its local router.

Each run must end with every robot at its goal and no contact. Latencies and times are
printed, never asserted. Skips, saying why, where namespaces cannot be made.
"""

from __future__ import annotations

import json

import pytest

from tools.net import netlab

pytestmark = pytest.mark.stack


@pytest.fixture(scope="module")
def lab():
    why = netlab.unavailable()
    if why is not None:
        pytest.skip(why)
    with netlab.lab() as the:
        yield the


def _check(s: dict) -> None:
    lat = s["scan_to_command"]
    print(
        f"{netlab.Condition(**s['condition']).label()}: reached "
        f"{[r['reached'] for r in s['robots']]}, all at {s['all_reached_at']} s sim, "
        f"contacts {s['contacts']}, scan-to-command p50 {lat['p50_ms']} ms p99 {lat['p99_ms']} ms"
    )
    assert [r["reached"] for r in s["robots"]] == [True] * 4, json.dumps(s["events"])[-2000:]
    assert s["contacts"] == 0


def test_swap4_reaches_through_30ms_delay_10ms_jitter_and_2_percent_loss(lab, tmp_path):
    cond = netlab.Condition(delay_s=0.03, jitter_s=0.01, loss_pct=2)
    s = netlab.run_swap4(lab, cond, tmp_path)
    _check(s)
    assert s["scan_to_command"]["p50_ms"] >= 2 * 30 - 2 * 10  # the relay held every chunk


def test_swap4_reaches_after_a_partition_shorter_than_the_zenoh_lease(lab, tmp_path):
    cond = netlab.Condition(partition_at_s=2.0, partition_s=netlab.ZENOH_LEASE_S - 4.0)
    s = netlab.run_swap4(lab, cond, tmp_path)
    _check(s)


def test_a_partition_longer_than_the_zenoh_lease_is_survived_safely(lab, tmp_path):
    """Sessions expire (every agent is lost and rejoins), every robot reaches, none touches.

    Zenoh 1.10.2 fails this: the router panics in its routing tables
    (``remote_subscribers_of``) while it closes an expired session whose client is already
    back, then delivers samples on the wrong subscriptions and stops delivering some poses
    (2 of 4 robots reached in each of 3 runs). pyproject.toml keeps Zenoh below 1.10.
    """
    cut = netlab.ZENOH_LEASE_S + 2.0
    cond = netlab.Condition(partition_at_s=2.0, partition_s=cut)
    s = netlab.run_swap4(lab, cond, tmp_path, duration=40.0)  # reached by 25 s when it works
    router_log = (tmp_path / "router.log").read_text()
    assert "panicked" not in router_log, router_log[-3000:]
    assert s["partition_wall_s"] >= cut
    lost = [e["robot"] for e in s["events"] if e["kind"] == "agent_lost"]
    assert sorted(set(lost)) == ["tb0", "tb1", "tb2", "tb3"], s["events"]  # past the lease
    assert all(r["restarts"] >= 1 for r in s["robots"])
    _check(s)


def test_two_linked_routers_one_per_host_each_agent_on_its_local_one(lab, tmp_path):
    cond = netlab.Condition(two_routers=True)
    s = netlab.run_swap4(lab, cond, tmp_path, realtime=False)
    _check(s)
    # The agents' namespace has only its own router on loopback: the world's data reached
    # them, and their commands the world, across the routers' link.
    assert s["agents_connect"] == f"tcp/127.0.0.1:{netlab.ROUTER_PORT}"
    assert "listening" in (tmp_path / "router-b.log").read_text()
