"""One choice of BLAS kernels for every job, so that the same config gives the same bytes on
any x86-64 host.

OpenBLAS (numpy's and scipy's) picks its kernels for the CPU it finds unless
``OPENBLAS_CORETYPE`` names them, and kernels for other vector widths round differently in
the last bits (the calibration target's poses in ``scene.json``, the rig's refinement): a
job on a node whose CPU OpenBLAS reads as another type than the machine that ran the rest
wrote other bytes. The workflow names one type for all of its jobs where the CPU can run it.
"""

from __future__ import annotations

import os
import platform

#: The kernels every job uses on x86-64: AVX2 and FMA, which x86-64 CPUs have had since 2013.
KERNELS = "Haswell"
#: CPU flags (``/proc/cpuinfo``) those kernels need.
NEEDED_FLAGS = frozenset({"avx2", "fma"})


def cpu_flags(cpuinfo="/proc/cpuinfo"):
    """The flags of the first CPU in ``cpuinfo`` (a set of str; empty where it cannot be
    read)."""
    try:
        with open(cpuinfo) as fh:
            for line in fh:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def pin_blas_kernels(environ=None, flags=None, machine=None):
    """Name ``KERNELS`` in ``OPENBLAS_CORETYPE`` for the processes started from ``environ``
    (default ``os.environ``), unless it names kernels already or this CPU cannot run them.

    It takes effect in processes that load OpenBLAS after it is set (every rule's script,
    which Snakemake starts as a new Python process), not in the calling one.

    Parameters
    ----------
    environ : dict, optional
    flags : set of str, optional
        The CPU's flags (default: ``cpu_flags()``).
    machine : str, optional
        ``platform.machine()`` by default.

    Returns
    -------
    str or None
        The kernels the jobs will use, None where OpenBLAS chooses.
    """
    environ = os.environ if environ is None else environ
    if environ.get("OPENBLAS_CORETYPE"):
        return environ["OPENBLAS_CORETYPE"]
    machine = platform.machine() if machine is None else machine
    flags = cpu_flags() if flags is None else flags
    if machine.lower() not in ("x86_64", "amd64") or not NEEDED_FLAGS <= set(flags):
        return None
    environ["OPENBLAS_CORETYPE"] = KERNELS
    return KERNELS
