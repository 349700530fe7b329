"""How many processes a command spreads its work over when `--workers` is unset: `rtcn collect`'s episodes and
`rtcn eval`'s source episodes follow the same rule (their numbers do not depend on the count)."""

import os

# Unset --workers: one process per CPU core up to this many (an eval worker holds a policy copy and a simulator
# per target arm, a collection worker a simulator and a dataset writer); more with --workers N.
AUTO_WORKERS = 4


def worker_count(requested: int | None, jobs: int) -> int:
    """`requested`, or one per CPU core this process may run on, at most AUTO_WORKERS; never more than the
    `jobs` (a worker's unit: an episode)."""
    cores = len(os.sched_getaffinity(0))
    return min(requested or min(cores, AUTO_WORKERS), jobs)
