"""TLS with a user-supplied certificate: the generated configs on a ``tls/`` endpoint.

The test makes its own CA and a router certificate signed by it (for 127.0.0.1) with
the ``openssl`` command line, and skips where there is no ``openssl``.
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from tools.secure.config import SecureRun, TlsFiles

pytestmark = pytest.mark.stack  # runs openssl and TLS routers

P = "zencbf"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def openssl(*args: str, cwd: Path) -> None:
    proc = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, f"openssl {' '.join(args)}: {proc.stderr}"


def make_ca(d: Path, name: str) -> None:
    """``<name>.pem`` / ``<name>.key``: a self-signed CA."""
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    openssl("req", "-x509", *ec, "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "2",
            "-subj", f"/CN={name}", cwd=d)  # fmt: skip


def make_tls(d: Path) -> TlsFiles:
    """A CA and a router certificate for 127.0.0.1 signed by it (PEM files in ``d``)."""
    if shutil.which("openssl") is None:
        pytest.skip("no openssl command line to make a test certificate")
    make_ca(d, "ca")
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    openssl("req", *ec, "-keyout", "router.key", "-out", "router.csr", "-subj", "/CN=localhost",
            cwd=d)  # fmt: skip
    (d / "ext.cnf").write_text(
        "subjectAltName=IP:127.0.0.1,DNS:localhost\nbasicConstraints=CA:FALSE\n"
        "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth\n"
    )
    openssl("x509", "-req", "-in", "router.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-out", "router.pem", "-days", "2", "-extfile", "ext.cnf",
            cwd=d)  # fmt: skip
    return TlsFiles(ca=d / "ca.pem", certificate=d / "router.pem", private_key=d / "router.key")


@pytest.fixture
def sec(tmp_path: Path) -> Iterator[SecureRun]:
    certs = tmp_path / "certs"
    certs.mkdir()
    tls = make_tls(certs)
    sec = SecureRun.create(
        ["tb0", "tb1"], tmp_path / "sec", listen=f"tls/127.0.0.1:{free_port()}", tls=tls
    )
    with zenoh.open(zenoh.Config.from_file(str(sec.router_config_path))):
        yield sec


def open_as(sec: SecureRun, role: str, *, ca: Path | None = None) -> zenoh.Session:
    conf = zenoh.Config.from_file(str(sec.client_config_path(role)))
    conf.insert_json5("connect/timeout_ms", "3000")
    if ca is not None:
        conf.insert_json5("transport/link/tls", json.dumps({"root_ca_certificate": str(ca)}))
    return zenoh.open(conf)


def test_client_configs_carry_the_ca_inline(sec: SecureRun) -> None:
    conf = json.loads(sec.client_config_path("agent:tb0").read_text())
    assert conf["connect"]["endpoints"][0].startswith("tls/")
    assert conf["transport"]["link"]["tls"]["root_ca_certificate_base64"]


def test_roles_talk_over_tls_with_the_generated_configs(sec: SecureRun) -> None:
    arrived = threading.Event()
    with open_as(sec, "world") as world, open_as(sec, "agent:tb0") as agent:
        agent.declare_subscriber(f"{P}/tb0/scan", lambda _sample: arrived.set())
        pub = world.declare_publisher(f"{P}/tb0/scan")
        for _ in range(100):
            if pub.matching_status.matching:
                break
            arrived.wait(0.05)
        pub.put(b"scan")
        assert arrived.wait(10.0), "the scan never arrived over TLS"


def test_a_client_trusting_another_ca_cannot_connect(sec: SecureRun, tmp_path: Path) -> None:
    make_ca(tmp_path, "other")
    with pytest.raises(zenoh.ZError):
        open_as(sec, "world", ca=tmp_path / "other.pem")
