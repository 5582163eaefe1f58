"""Arrow's allocator for SUMO's Parquet outputs and their read-back, chosen before either loads."""

import os

ARROW_MEMORY_POOL = "system"
"""Arrow's allocator for SUMO's Parquet outputs and their read-back (``ARROW_DEFAULT_MEMORY_POOL``).

Arrow's default, mimalloc, keeps the pages of the FCD libsumo buffers over a 7200 s run: the run's
peak memory was 459 MiB with it and 286 MiB with the system allocator (2C, base, seed 3;
``scripts/bench_runner.py``). The results are the same with either.
"""


def prefer_system_allocator() -> None:
    """Let Arrow (libsumo's own and pyarrow) allocate with :data:`ARROW_MEMORY_POOL`, unless the user chose.

    Both read ``ARROW_DEFAULT_MEMORY_POOL`` when they load, so this must run before either is
    imported; the ``comc`` command calls it first (batch workers inherit the setting).
    """
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", ARROW_MEMORY_POOL)
