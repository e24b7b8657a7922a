"""Provenance lines of result files: the machine a result was measured on (CPU model,
logical cores, Python and the key package versions). The one machine description of the
package and of ``benchmarks/``; every results file under ``benchmarks/results/`` carries
`machine_line` beside the exact command, the load and the seeds."""

from __future__ import annotations

import os
import platform

__all__ = ["cpu_model", "machine_line"]


def cpu_model() -> str:
    """The CPU model name from ``/proc/cpuinfo`` (else `platform.processor`, else
    ``"unknown CPU"``)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_line() -> str:
    """One line: CPU model, logical cores, Python and key package versions, e.g.
    ``"Intel(R) Xeon(R) Processor, 2 logical cores, Python 3.11.7, numpy 2.4.6, mujoco
    4.1.0, gymnasium 1.4.0"``."""
    import gymnasium
    import mujoco
    import numpy

    return (f"{cpu_model()}, {os.cpu_count()} logical cores, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, mujoco {mujoco.__version__}, "
            f"gymnasium {gymnasium.__version__}")
