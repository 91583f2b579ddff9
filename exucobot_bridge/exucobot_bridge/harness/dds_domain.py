"""DDS domains for test and demo sessions that never meet another session's participants.

Participants of stopped nodes linger in discovery until their lease expires (a new run in the
same domain was seen to match them late), and parallel test workers (`make test` runs two) must
not share a domain. `fresh_domain` returns a domain no earlier call of this process returned,
taken from this worker's share of the domains: with `EXUCOBOT_DOMAIN_SLOT=w/n` (set by the
workspace's conftest for each pytest-xdist worker) only domains d with (d − 1) mod n = w.
"""

from __future__ import annotations

import itertools
import os

from exucobot_bridge.errors import ConfigError

# Fast DDS maps domain d to UDP ports from 7400 + 250·d: 232 is the highest that fits in 16 bits
HIGHEST_DOMAIN = 230
SLOT_VARIABLE = "EXUCOBOT_DOMAIN_SLOT"

_calls = itertools.count()


def domain_slot(environ: dict[str, str] | None = None) -> tuple[int, int]:
    """(worker, workers) from `EXUCOBOT_DOMAIN_SLOT` ('w/n'); (0, 1) when unset."""
    text = (os.environ if environ is None else environ).get(SLOT_VARIABLE, "0/1")
    try:
        worker, workers = (int(part) for part in text.split("/"))
    except ValueError:
        raise ConfigError(
            f"{SLOT_VARIABLE}={text!r} must be 'worker/workers', e.g. '0/2'") from None
    if not 0 <= worker < workers <= HIGHEST_DOMAIN:
        raise ConfigError(
            f"{SLOT_VARIABLE}={text!r}: need 0 <= worker < workers <= {HIGHEST_DOMAIN}")
    return worker, workers


def fresh_domain() -> int:
    """A domain in [1, HIGHEST_DOMAIN] of this worker's share, new for each call of a process
    (it starts at a pid-dependent place so that consecutive runs do not reuse domains)."""
    worker, workers = domain_slot()
    share = HIGHEST_DOMAIN // workers
    index = (os.getpid() * 37 + next(_calls) * 11) % share
    return 1 + index * workers + worker
