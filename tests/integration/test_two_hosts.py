"""Two hosts on one machine (benchmarks/link_cut.py): a rover host (its router, the
world, the rover's devices) and a brain host (its router, the tutor, both wheels'
learners) in two network namespaces this test makes, linked by a veth pair; the link
cut for 10 s and restored.

The bus is open (ALEX_INSECURE=1, the private open bus every benchmark system runs on):
the routers' link then needs no login of its own. Every router listens on its
namespace's loopback or veth address only. The namespaces, and anything left running
in them, are removed when the test ends, passed or failed.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator

import pytest

from benchmarks import link_cut

pytestmark = pytest.mark.integration
OURS = {"127.0.0.1", link_cut.ROVER_ADDR, link_cut.BRAIN_ADDR}


@pytest.fixture
def hosts() -> Iterator[link_cut.Hosts]:
    reason = link_cut.why_not()
    if reason:
        pytest.skip(f"two hosts on one machine need network namespaces: {reason}")
    made = link_cut.Hosts()
    try:
        yield made.make()
    finally:
        made.close()


def test_a_cut_link_makes_the_effectors_safe_and_the_system_comes_back(hosts, tmp_path):
    result = link_cut.run(hosts, cut_s=10.0, work=tmp_path)
    table = link_cut.row(result)
    print(link_cut.HEADER)
    print(table)
    services = [f"rover/{s}" for s in ("router", *link_cut.ROVER)]
    services += [f"brain/{s}" for s in (*link_cut.BRAIN, "alex up")]
    assert sorted(result.watched) == sorted(services), result.watched
    # nothing crashed, the watchdogs made the wheels safe within 2 s and the world held
    # them too, no learner's command reached the world, back within 5 s of the restore
    assert result.failures() == [], table
    for host, found in result.listening.items():
        addresses = {a.rsplit(":", 1)[0] for a in found}
        assert addresses and addresses <= OURS, f"{host} listens on {found}"
    assert f"{link_cut.ROVER_ADDR}:{link_cut.PORT}" in result.listening["rover"]
    hosts.close()
    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert hosts.rover not in left and hosts.brain not in left
