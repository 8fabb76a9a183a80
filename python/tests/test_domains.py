"""A domain's files are its own: the package's prefix ends in a character no domain name may
contain, so releasing one domain never touches another whose name it starts (``q`` and
``q_r``), and the prefix is the one the Rust processes use (``protocol/src/domain.rs``)."""

import os

from fleet import services
from harness import assert_nothing_left, leftover_files


def _global_mgmt(domain: str) -> list[str]:
    return [n for n in os.listdir("/dev/shm")
            if services.owns(domain, n) and n.endswith(".global_mgmt")]


def test_releasing_domain_q_leaves_the_live_domain_q_r_whole():
    q = f"pytest-q-{os.getpid()}"
    q_r = f"{q}_r"
    # A live process of q_r (its node and a service), and a node of q that ends.
    live = services.create_node(q_r, "live")
    live_service = services.state_ready_event(live)
    gone = services.create_node(q, "gone")
    gone_service = services.state_ready_event(gone)
    assert _global_mgmt(q) and _global_mgmt(q_r), os.listdir("/dev/shm")
    before = sorted(leftover_files(q_r))
    del gone_service
    gone = None
    services.release_domain_if_unused(q)
    assert _global_mgmt(q) == [], "q's own segment is released"
    assert sorted(leftover_files(q_r)) == before, "q_r keeps every file"
    # q_r still works: another node opens its service.
    other = services.create_node(q_r, "other")
    opened = services.state_ready_event(other)
    del opened, live_service
    other = live = None
    services.release_domain_if_unused(q_r)
    assert_nothing_left(q)
    assert_nothing_left(q_r)


def test_the_prefix_is_the_rust_one_and_no_domain_owns_anothers_files():
    assert services.domain_prefix("run-42_a") == "fleet_run-42_a."
    assert not services.owns("q", "fleet_q_r.abc.global_mgmt")
    assert services.owns("q_r", "fleet_q_r.abc.global_mgmt")
    assert services.owns("q", "fleet_q.abc.global_mgmt")
