"""The plain ``sumo`` binary running a run folder's configuration in a process of its own.

A run whose controller never acts (the base case) needs nothing of SUMO between its steps, so it
costs SUMO's own time: libsumo steps the same configuration about 15 % slower than the binary
(2C, 7200 s: 17.8-19.1 s of CPU against 15.1-16.4 s), and while the binary runs, the Python side
loads the table libraries it reads the outputs with. Same version, same configuration: the same
outputs, byte for byte in every table (``tests/test_sim_integration.py``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from comc_sim.sim import sumo_files

STEP_LOG = re.compile(r"Step #(\d+(?:\.\d+)?)")
"""How SUMO's step log (on its standard output) names the simulation time reached (s)."""
STOP_TIMEOUT_S = 5.0
"""How long (s) a stopped SUMO may take to exit before it is killed."""
PR_SET_PDEATHSIG = 1
"""Linux prctl option: the signal a process gets when its parent dies."""


class SumoError(RuntimeError):
    """The ``sumo`` binary ended with an error (its message from the run's ``sumo.log``)."""


def _die_with_parent() -> None:
    """In the child, before it runs SUMO: be killed if the Python process dies (kill -9 of a batch worker).

    Else SUMO would go on writing into a run folder that the batch has already given up on.
    """
    libc_name = ctypes.util.find_library("c")
    if libc_name is not None:
        ctypes.CDLL(libc_name).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _children_cpu_s() -> float:
    """User and system CPU time of this process's finished children (s); NaN where POSIX's is missing."""
    try:
        import resource
    except ImportError:
        return math.nan
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


class SumoProcess:
    """``sumo -c CFG`` in a child process; :meth:`follow` waits for it, reporting the time it reached."""

    def __init__(self, binary: str, cfg: Path, progress_steps: int = 0) -> None:
        """Start SUMO on ``cfg``; ``progress_steps`` > 0 has it log its time every so many steps.

        Its console messages go where this process's standard error goes (the runner's quiet
        console, :func:`comc_sim.sim.sumo_log.sumo_console_quiet`); its log holds them all.
        """
        self.cfg = cfg
        self.cpu_s = math.nan
        """SUMO's CPU time (s), once :meth:`follow` has seen it finish."""
        self._children_cpu_s = _children_cpu_s()
        command = [binary, "-c", str(cfg)]
        if progress_steps > 0:  # the step log only: it changes nothing in the simulation
            command += ["--no-step-log", "false", "--step-log.period", str(progress_steps)]
        self._process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE if progress_steps > 0 else subprocess.DEVNULL,
            text=True,  # universal newlines: each "\r"-ended step-log line is a line
            process_group=0 if os.name == "posix" else None,  # Ctrl-C reaches Python, which stops SUMO
            preexec_fn=_die_with_parent if sys.platform == "linux" else None,
        )

    def follow(self, reached: Callable[[float], None]) -> None:
        """Wait for SUMO to finish, calling ``reached(time_s)`` at every step-log line; raise if it failed."""
        stdout = self._process.stdout
        if stdout is not None:
            for line in stdout:
                if found := STEP_LOG.search(line):
                    reached(float(found.group(1)))
            stdout.close()
        status = self._process.wait()
        self.cpu_s = _children_cpu_s() - self._children_cpu_s  # this process starts no other meanwhile
        if status != 0:
            raise SumoError(f"sumo -c {self.cfg} exited with status {status}: {self._error()}")

    def _error(self) -> str:
        """SUMO's last error message in the run's log (or a pointer to the log)."""
        log = self.cfg.parent / sumo_files.LOG
        if log.is_file():
            lines = log.read_text(errors="replace").splitlines()
            errors = [line for line in lines if line.startswith("Error")]
            if errors:
                return errors[-1]
        return f"no error in {log}"

    def stop(self) -> None:
        """Stop SUMO if it still runs (SIGTERM, then SIGKILL after :data:`STOP_TIMEOUT_S`)."""
        if self._process.poll() is None:
            self._process.terminate()
            try:
                self._process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        if self._process.stdout is not None:
            self._process.stdout.close()
