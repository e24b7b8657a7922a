"""`run_guarded`: run a parsed ``camp`` command; user errors become one line on stderr and
exit status 2 (the contract of every ``camp`` subcommand and of the standalone scripts in
``benchmarks/`` that reuse a subcommand's parser)."""

from __future__ import annotations

import sys

__all__ = ["run_guarded"]


def _error(exc: BaseException) -> None:
    text = " ".join(str(exc).split())  # one line, whatever the message
    print(f"camp: error: {text}", file=sys.stderr)


def run_guarded(args) -> int:
    """Run ``args.func(args)``; user errors become one line on stderr and status 2."""
    from camp_mujoco.scenario import ScenarioError

    try:
        return args.func(args)
    except (ScenarioError, FileNotFoundError, NotADirectoryError, IsADirectoryError) as exc:
        _error(exc)
        return 2
    except ValueError as exc:
        # ConfigError, CheckpointError, SweepError, RadioMapError and the other input errors
        # of the library are ValueErrors with a message naming the file and field.
        if type(exc).__module__.startswith("camp_mujoco"):
            _error(exc)
            return 2
        raise
    except OSError as exc:  # e.g. a disk that filled up or a path made unwritable meanwhile
        _error(exc)
        return 2
    except KeyboardInterrupt:
        print("camp: interrupted (finished runs are kept; re-run the command to resume)",
              file=sys.stderr)
        return 130
