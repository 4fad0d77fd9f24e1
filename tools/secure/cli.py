"""``zencbf secure-config SCENARIO --out DIR``: credentials, router ACL and client configs.

Writes into DIR (mode 0700, files 0600) ``router.json5`` and ``users.txt`` for the
router host and one client config per role (``world.json5``, ``recorder.json5``,
``viewer.json5``, ``monitor.json5``, ``agent-<robot>.json5``), each to be copied to
the host that runs that process and passed as ``--zenoh-config FILE``. Passwords are
new on every call. See docs/security.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from schemas.keys import DEFAULT_PREFIX
from schemas.wire import add_wire_arguments
from tools.secure.config import SecureRun, TlsFiles


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    parser.add_argument("--out", required=True, metavar="DIR", help="directory to write into")
    parser.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help="router endpoint (repeatable; default tcp/127.0.0.1:7447, tls/... with --tls-*)",
    )
    parser.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="endpoint the clients dial (repeatable; default: the --listen ones)",
    )
    parser.add_argument("--prefix", default=DEFAULT_PREFIX, help="key prefix of the run")
    add_wire_arguments(parser)
    tls = parser.add_argument_group("TLS (a user-supplied certificate, PEM files)")
    tls.add_argument("--tls-ca", metavar="CA.pem", help="CA certificate that signed --tls-cert")
    tls.add_argument("--tls-cert", metavar="CERT.pem", help="the router's certificate")
    tls.add_argument("--tls-key", metavar="KEY.pem", help="the router's private key")


def main(args: argparse.Namespace) -> int:
    from schemas.scenario import ScenarioError, load_scenario

    tls_parts = [args.tls_ca, args.tls_cert, args.tls_key]
    if any(tls_parts) and not all(tls_parts):
        print("error: TLS needs all of --tls-ca, --tls-cert and --tls-key", file=sys.stderr)
        return 2
    tls = TlsFiles(*map(Path, tls_parts)) if all(tls_parts) else None
    default = "tls/127.0.0.1:7447" if tls else "tcp/127.0.0.1:7447"
    try:
        scenario = load_scenario(args.scenario)
        sec = SecureRun.create(
            scenario,
            Path(args.out),
            listen=args.listen or [default],
            connect=args.connect,
            prefix=args.prefix,
            wire=args.wire,
            namespace=args.namespace,
            tls=tls,
        )
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        f"router: zencbf router --zenoh-config {sec.router_config_path}  (needs {sec.users_path})"
    )
    for role in sec.roles:
        print(f"{role:<12} --zenoh-config {sec.client_config_path(role)}")
    return 0


if __name__ == "__main__":
    _parser = argparse.ArgumentParser(prog="zencbf secure-config", description=__doc__)
    add_arguments(_parser)
    sys.exit(main(_parser.parse_args()))
