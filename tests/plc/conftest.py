"""A twin behind an ADS server on a loopback address of its own (AdsLib always dials TCP port 48898, so each
server gets a free 127.x.y.z instead of a free port), stopped after the test."""

from __future__ import annotations

import random

import pytest


@pytest.fixture
def twin_server():
    pytest.importorskip("pyads")  # a guard only: the dev extra installs pyads, and CI runs these tests
    from dualmotor_cli.plc import load_map
    from dualmotor_cli.plc.twin import Twin

    started = []

    def start(plc_map=None, **kw):
        plc_map = plc_map or load_map("thesis-rack")
        for _ in range(50):
            ip = f"127.{random.randint(100, 250)}.{random.randint(0, 255)}.{random.randint(1, 254)}"
            twin = Twin(plc_map, ip=ip, **kw)
            try:
                twin.start()
            except OSError:
                continue
            started.append(twin)
            return twin
        raise RuntimeError("no free loopback address for an ADS server")

    yield start
    for twin in started:
        twin.stop()
