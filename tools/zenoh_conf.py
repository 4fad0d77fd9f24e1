"""Old home of :mod:`schemas.session`, kept only as a re-export.

``tools/run.py`` and ``tools/suite.py`` still import this name (inside functions); they
are being changed in other work and move to ``schemas.session`` with it. Everything else
imports :mod:`schemas.session`. Delete this module once nothing imports it
(``grep -rn tools.zenoh_conf``).
"""

from __future__ import annotations

from schemas.session import (  # noqa: F401 - re-exported
    DEFAULT_ENDPOINT,
    DEFAULT_PREFIX,
    add_zenoh_arguments,
    config_from_args,
    make_config,
)
