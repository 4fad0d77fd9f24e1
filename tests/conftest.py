"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest
import zenoh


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
