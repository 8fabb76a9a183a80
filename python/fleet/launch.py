"""What a launched controller is told: its command line and environment, and this epoch's
settings from the frozen scenario file.

The manager starts a controller as ``PROGRAM ... --domain D --epoch E --group NAME --scenario
FILE --scenario-sha256 HEX [--no-handover]``, with the same in ``FLEET_DOMAIN``,
``FLEET_EPOCH``, ``FLEET_GROUP``, ``FLEET_SCENARIO``, ``FLEET_SCENARIO_SHA256`` and
``FLEET_TAKEOVER`` (``handover`` or ``rebuild``). An argument wins over its variable.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import stat
import sys
from dataclasses import dataclass

from .errors import BadInput, Mismatch
from .wire import SCHEMA_VERSION

#: Longest domain name (``MAX_DOMAIN_LEN`` of protocol/src/domain.rs).
MAX_DOMAIN_LEN = 48
_DOMAIN = re.compile(r"^[A-Za-z0-9_-]+$")
#: Largest scenario file read (the Rust side's bound is of the same order).
MAX_SCENARIO_BYTES = 64 << 20


@dataclass(frozen=True)
class Launch:
    """A controller's launch: ``domain``, ``epoch``, ``scenario`` (path or None),
    ``scenario_sha256`` (or None), ``handover`` (False: rebuild at takeover, ``--no-handover``),
    ``sets`` (``--set controller.KEY=VALUE`` lines, for a run by hand), ``group`` (the
    controller group's name, ``--group``; None: the description's only group)."""

    domain: str
    epoch: int
    scenario: str | None
    scenario_sha256: str | None
    handover: bool
    sets: tuple = ()
    group: str | None = None


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # bad arguments are bad input: exit 2 through BadInput
        raise BadInput(f"{self.prog}: {message}")


def check_domain(domain: str) -> None:
    """Refuses a domain name the Rust side would refuse (empty, too long, other characters):
    bad input, exit 2, as for the Rust controllers."""
    if not domain:
        raise BadInput("domain name is empty")
    if len(domain) > MAX_DOMAIN_LEN:
        raise BadInput(f"domain name '{domain}' is longer than {MAX_DOMAIN_LEN} characters")
    if not _DOMAIN.match(domain):
        raise BadInput(
            f"domain name '{domain}' may contain only ASCII letters, digits, '-' and '_'"
        )


def parse_launch(argv: list[str] | None = None, env: dict | None = None, prog: str | None = None
                 ) -> Launch:
    """The launch of this process, from ``argv`` (default ``sys.argv[1:]``) and ``env``
    (default ``os.environ``). Raises :class:`~fleet.errors.BadInput` naming the problem."""
    env = os.environ if env is None else env
    p = _Parser(prog=prog or os.path.basename(sys.argv[0] or "controller"),
                description="A fleet controller (the fleet Python package). Started by "
                            "`fleet run --controller ...`; these arguments are the standard "
                            "ones every launched controller receives.")
    p.add_argument("--domain", default=env.get("FLEET_DOMAIN"),
                   help="iceoryx2 domain of the run (FLEET_DOMAIN)")
    p.add_argument("--epoch", default=env.get("FLEET_EPOCH", "1"),
                   help="epoch this controller publishes under, 1 or more (FLEET_EPOCH)")
    p.add_argument("--group", default=env.get("FLEET_GROUP") or None, metavar="NAME",
                   help="the controller group this controller drives; without it, the fleet "
                        "description's only group (FLEET_GROUP)")
    p.add_argument("--scenario", default=env.get("FLEET_SCENARIO"),
                   help="this epoch's frozen scenario: its [controller] table gives the "
                        "settings (FLEET_SCENARIO)")
    p.add_argument("--scenario-sha256", default=env.get("FLEET_SCENARIO_SHA256"),
                   help="the SHA-256 the scenario file must have (FLEET_SCENARIO_SHA256)")
    p.add_argument("--no-handover", action="store_true",
                   help="at takeover, rebuild from the measured state instead of waiting for "
                        "the predecessor's handover (FLEET_TAKEOVER=rebuild)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one controller setting, e.g. --set controller.parking.k1=0.8 "
                        "(repeatable)")
    a = p.parse_args(argv)
    theirs = env.get("FLEET_SCHEMA_VERSION")
    if theirs is not None and theirs.strip() != str(SCHEMA_VERSION):
        raise Mismatch(
            f"FLEET_SCHEMA_VERSION={theirs}: the manager speaks wire schema version {theirs}, "
            f"this controller (the fleet Python package) {SCHEMA_VERSION}: use the package of "
            "the same release"
        )
    takeover = env.get("FLEET_TAKEOVER", "")
    if takeover not in ("", "handover", "rebuild"):
        raise BadInput(f"FLEET_TAKEOVER={takeover}: expected `handover` or `rebuild`")
    if a.scenario_sha256 is not None and a.scenario is None:
        raise BadInput("--scenario-sha256 needs --scenario FILE")
    for line in a.sets:
        parse_set(line)
    if a.domain is None:
        raise BadInput("no domain: pass --domain D (or set FLEET_DOMAIN)")
    check_domain(a.domain)
    try:
        epoch = int(a.epoch)
    except ValueError:
        raise BadInput(f"--epoch {a.epoch!r}: not a whole number") from None
    if not 1 <= epoch <= 0xFFFFFFFF:
        raise BadInput(f"--epoch {epoch}: must be 1 or more (and fit 32 bits)")
    handover = not (a.no_handover or takeover == "rebuild")
    return Launch(a.domain, epoch, a.scenario, a.scenario_sha256, handover, tuple(a.sets),
                  a.group)


def choose_group(fleet, name: str | None):
    """The :class:`~fleet.description.Group` of ``fleet`` this controller drives: the one
    named ``name``, or the only one; :class:`~fleet.errors.BadInput` naming the groups when
    the name is unknown, or missing and the fleet has several."""
    names = ", ".join(g.name for g in fleet.groups)
    if name is not None:
        group = fleet.group(name)
        if group is None:
            raise BadInput(
                f"--group {name}: the fleet has no such controller group (its groups: {names})"
            )
        return group
    if len(fleet.groups) == 1:
        return fleet.groups[0]
    raise BadInput(
        f"the fleet has {len(fleet.groups)} controller groups ({names}): say which this "
        "controller drives with --group NAME (or FLEET_GROUP)"
    )


def parse_set(line: str) -> tuple[list[str], object]:
    """``controller.KEY.PATH=VALUE`` as (the path below ``controller``, the value parsed as a
    TOML value, or the text itself if it is not one)."""
    key, sep, text = line.partition("=")
    path = key.strip().split(".")
    if not sep or len(path) < 2 or path[0] != "controller" or not all(path):
        raise BadInput(
            f"--set {line}: a controller takes the fleet from the sim; only "
            "controller.KEY=VALUE settings can be set"
        )
    try:
        value = _toml().loads(f"v = {text.strip()}")["v"]
    except ValueError:
        value = text.strip()
    return path[1:], value


def apply_sets(settings: dict, sets) -> dict:
    """``settings`` with every ``--set`` line laid over it."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in settings.items()}
    for line in sets:
        path, value = parse_set(line)
        table = out
        for k in path[:-1]:
            inner = table.get(k)
            table[k] = inner = dict(inner) if isinstance(inner, dict) else {}
            table = inner
        table[path[-1]] = value
    return out


def _toml():
    if sys.version_info >= (3, 11):
        import tomllib
        return tomllib
    import tomli  # the Python < 3.11 dependency of pyproject.toml
    return tomli


def read_settings(path: str, sha256: str | None) -> dict:
    """This epoch's controller settings: the ``[controller]`` table of the frozen scenario at
    ``path`` (with TOML's kebab-case keys, e.g. ``settings["parking"]["k1"]``). With ``sha256``,
    a file whose SHA-256 differs is refused: the run's copy changed after the run started."""
    # As fleet reads every file: never blocking (a FIFO's open returns at once), a regular
    # file only (a FIFO or a device would block the read or stream without end), bounded.
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except OSError as e:
        raise BadInput(f"{path}: cannot read the scenario: {e.strerror or e}") from e
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise BadInput(f"{path}: not a regular file: give the scenario as a file on disk")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as e:
        raise BadInput(f"{path}: cannot read the scenario: {e.strerror or e}") from e
    finally:
        os.close(fd)
    if len(data) > MAX_SCENARIO_BYTES:
        raise BadInput(f"{path}: larger than {MAX_SCENARIO_BYTES} bytes: not a scenario")
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256.strip().lower():
        raise BadInput(
            f"{path}: the run's frozen scenario changed after the run started (its SHA-256 is "
            "not the one fleet gave): refusing to run anything but what was validated"
        )
    try:
        doc = _toml().loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise BadInput(f"{path}: {e}") from e
    table = doc.get("controller", {})
    if not isinstance(table, dict):
        raise BadInput(f"{path}: `controller` is not a table")
    return table
