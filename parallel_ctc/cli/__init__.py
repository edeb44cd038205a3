"""Command-line interface: ``parallel-ctc COMMAND ...`` (``--help`` on every command).

Exit status (docs/cli.md): 0 success; 1 internal error (a bug: please report it);
2 bad input (arguments, descriptions, trajectory files, unreachable poses, unusable
output paths); 3 ``simulate`` only: the run failed (plant failure, controller stopped)
or did not follow its planned assembly-mode sequence; 4 ``campaign`` and ``study``: the cluster died
(a campaign keeps its finished runs) or a run failed on the engine; 130 interrupted (Ctrl-C); 143 terminated
(SIGTERM, handled as Ctrl-C: staged outputs removed).
Every failure is one line on stderr, never a traceback.

The commands live by what they do: :mod:`.queries` (check, kinematics, modes, dynamics),
:mod:`.runs` (demo, simulate, study), :mod:`.campaign`, :mod:`.viewer` (view), :mod:`.export`; what they
share is in :mod:`.common`. Imports go one way: the CLI calls the package, never the reverse.
"""

from __future__ import annotations

import argparse
import signal
import sys

from ..errors import ClusterLostError, ParallelCtcError
from .common import COMMANDS, EXIT_BAD_INPUT, EXIT_ENGINE_FAILED, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED, CliParser

# ------------------------------------------------------------------------------ main
def build_parser() -> argparse.ArgumentParser:
    # importing the command modules registers their commands (in this order in --help)
    from . import campaign, export, identify, native, queries, replay, runs, viewer, workspace  # noqa: F401

    parser = CliParser(
        prog="parallel-ctc",
        description="Model and control parallel robots through Type-2 singularities. Each command's options: "
                    "parallel-ctc COMMAND --help; the guides: README.md and docs/ in the source repository.",
        epilog="exit status: 0 ok, 1 internal error, 2 bad input, 3 simulate: run failed or plan not followed, "
               "4 campaign, study: cluster died or a run lost, 130 interrupted, 143 terminated (docs/cli.md)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=CliParser)
    sub.required = True
    for name, (setup, fn, help) in COMMANDS.items():
        p = sub.add_parser(name, help=help, description=help)
        setup(p)
        if name not in ("build-native", "native-prefix"):
            native.add_backend_arg(p)  # --backend auto|python|native on every command (docs/native-backend.md)
        p.set_defaults(_fn=fn)
    return parser


def _one_line(exc: BaseException, limit: int = 400) -> str:
    """The exception's message on one line, at most ``limit`` characters."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} chars)"


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process is, so that it unwinds as on Ctrl-C: staging folders and
    partial files removed, a campaign's cluster closed."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    """Run one command; returns the exit status (see the module docstring), usage errors
    included (2). Raises only ``SystemExit(0)`` for ``--help``; prints one line on stderr on failure.
    SIGTERM is handled as Ctrl-C (nothing half-written is left), with exit status 143."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: signals stay as they are
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage error: the one line is printed, return its status (--help still exits)
        if exc.code in (0, None):
            raise
        return int(exc.code) if isinstance(exc.code, int) else EXIT_BAD_INPUT
    except Terminated:
        print("parallel-ctc: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("parallel-ctc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    where = f"parallel-ctc {args.command}"
    import warnings

    pending: list[str] = []  # warnings, shown as one line each when the command ends without an error

    def _keep(message, category, filename, lineno, file=None, line=None):
        text = f"{where}: warning: {_one_line(message, 300)}"
        if text not in pending:
            pending.append(text)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = _keep
            from .native import apply_backend

            apply_backend(args)  # before any robot is loaded
            status = int(args._fn(args) or 0)
        for text in pending:  # a failure prints its one error line only (it names the problem itself)
            print(text, file=sys.stderr)
        return status
    except BrokenPipeError:  # output piped into e.g. head: not an error
        try:
            sys.stderr.close()
        except Exception:  # pragma: no cover
            pass
        return EXIT_OK
    except ClusterLostError as exc:  # not the input's fault: the engine's (campaign handles its own, keeping runs)
        print(f"{where}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_ENGINE_FAILED
    except ParallelCtcError as exc:
        print(f"{where}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated:
        print(f"{where}: terminated (SIGTERM); nothing was left half-written", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"{where}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except UnicodeError as exc:
        print(f"{where}: error: a file is not valid UTF-8 text ({_one_line(exc, 160)})", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # paths: missing, not writable, a directory where a file is expected, disk full
        fn = str(getattr(exc, "filename", None) or "")
        name = f" '{fn if len(fn) <= 120 else fn[:120] + '...'}'" if fn else ""
        print(f"{where}: error: cannot use{name}: {exc.strerror or _one_line(exc, 160)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print(f"{where}: error: out of memory (input too large?)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RecursionError:
        print(f"{where}: error: input nested too deeply", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # numpy LinAlgError, Pinocchio RuntimeError/ValueError, ...: a bug
        print(f"{where}: internal error: {type(exc).__name__}: {_one_line(exc, 200)} (please report it, "
              "with the command line)", file=sys.stderr)
        return EXIT_INTERNAL
