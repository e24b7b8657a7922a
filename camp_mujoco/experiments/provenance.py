"""Provenance lines of result files: the machine a result was measured on (CPU model,
logical cores, Python and the key package versions). The one machine description of the
package and of ``benchmarks/``; every results file under ``benchmarks/results/`` carries
`machine_line` beside the exact command, the load and the seeds. `emit_report` is how a
benchmark script ends: the report printed and, with ``--out``, written atomically."""

from __future__ import annotations

import os
import platform
from pathlib import Path

__all__ = ["cpu_model", "machine_line", "emit_report"]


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


def emit_report(lines: list[str], out=None) -> int:
    """Print the markdown report ``lines`` and, when ``out`` (a path) is given, write it
    there atomically; returns 0, the script's exit code."""
    from camp_mujoco.files.atomic import atomic_write_text

    text = "\n".join(lines) + "\n"
    print(text)
    if out:
        atomic_write_text(Path(out), text)
    return 0
