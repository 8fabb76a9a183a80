"""The package's errors, each with the exit code the Rust processes use for its kind."""


class FleetError(Exception):
    """A failed run (exit code 1): the message names what failed."""

    exit_code = 1


class BadInput(FleetError):
    """Bad input (exit code 2): an argument, a scenario file or a description that cannot be
    used; the message names which and why."""

    exit_code = 2


class Mismatch(FleetError):
    """The other side speaks another wire schema or layout (exit code 1); the message names
    both sides' schema version or layout fingerprint."""
