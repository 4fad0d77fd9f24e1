"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest
import zenoh
from hypothesis import HealthCheck, settings

# Property tests assert on what is computed, never on how fast: Hypothesis's default
# 200 ms per-example deadline and its too-slow health check are timing assertions that a
# loaded 2-core machine breaks (a 271 ms example failed one run). A test's own
# @settings still override the other defaults of this profile.
settings.register_profile(
    "zencbf", deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("zencbf")


@pytest.fixture(scope="module")
def peer_session():
    """A Zenoh peer session on its own: no scouting, no listener, connected to nothing.

    For driving a node's handlers in process; closed when the module's tests are done.
    """
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    with zenoh.open(conf) as s:
        yield s
