"""What every command shares: the parser, number options, the command registry, output paths.

Command-line interface: ``parallel-ctc COMMAND ...`` (``--help`` on every command).

Exit status (docs/cli.md): 0 success; 1 internal error (a bug: please report it);
2 bad input (arguments, descriptions, trajectory files, unreachable poses, unusable
output paths); 3 ``simulate`` only: the run failed (plant failure, controller stopped)
or did not follow its planned assembly-mode sequence; 130 interrupted (Ctrl-C).
Every failure is one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import json
import math
import re
import sys
from pathlib import Path
from typing import Callable

import numpy as np

from .._files import check_target_file, check_target_folder
from .._json import jsonable
from ..errors import InvalidInputError

COMMANDS: dict[str, tuple[Callable, Callable]] = {}

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_ENGINE_FAILED = 4  # campaign, study: the cluster died or a run was lost on the engine
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports a process killed by it

# argparse's own matcher (``^-\d+$|^-\d*\.\d+$``) misses scientific notation, so
# ``--platform -1e-3 0.15`` was read as an unknown option; this one also takes -1e-3,
# -1.5E+2, -.5e3 and -inf/-nan (the last two then fail the finiteness check by name)
_NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


class _HelpFormatter(argparse.HelpFormatter):
    """Appends ``(default: X)`` to an option's help when it has a meaningful default not already stated."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if d is None or d is False or d is argparse.SUPPRESS or "default" in text or not action.option_strings:
            return text
        shown = " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in d) if isinstance(d, (list, tuple)) else (
            f"{d:g}" if isinstance(d, float) else str(d))
        return f"{text} (default: {shown})".replace("%", "%%") if "%" not in text else text


class CliParser(argparse.ArgumentParser):
    """ArgumentParser that accepts negative numbers in scientific notation refuses abbreviated
    options (an abbreviation is an unknown option, named) and reports a usage
    error as one line on stderr (exit status 2) instead of the usage block."""

    def __init__(self, *args, **kw):
        kw.setdefault("formatter_class", _HelpFormatter)
        kw.setdefault("allow_abbrev", False)  # --plant must not be taken for --plant-friction
        super().__init__(*args, **kw)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # noqa: D401 - argparse API
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def arg_number(name: str, lo: float | None = None, hi: float | None = None, *, lo_open=False, integer=False):
    """An argparse ``type=`` that parses a finite number in [lo, hi] (``(lo`` when ``lo_open``)
    and rejects anything else with a message giving the range (argparse prefixes the option name)."""

    def parse(text: str):
        bounded = text if len(text) <= 40 else text[:40] + "..."
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{bounded!r} is not {'an integer' if integer else 'a number'}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{bounded!r} is not finite")
        if (lo is not None and (v <= lo if lo_open else v < lo)) or (hi is not None and v > hi):
            left = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
            right = "inf)" if hi is None else f"{hi:g}]"
            raise argparse.ArgumentTypeError(f"{bounded} is outside {left}, {right}")
        return v

    parse.__name__ = name  # argparse names the type in some messages
    return parse


#: the finite floats of a pose, a velocity, ...: |value| <= 1e6 (larger values are not a pose in m or rad)
def _coordinate(name):
    return arg_number(name, -1e6, 1e6)


def command(name: str, help: str):
    """Register ``fn(args) -> int`` as a sub-command; ``setup(parser)`` adds its options."""

    def deco(setup):
        def wrap(fn):
            COMMANDS[name] = (setup, fn, help)
            return fn

        return wrap

    return deco


def _fmt(a, prec=6) -> str:
    if a is None:
        return "undefined"
    return np.array2string(np.asarray(a, dtype=float), precision=prec, suppress_small=True, max_line_width=110)


def _print_json(obj) -> None:
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))



# ------------------------------------------------------------------------------ shared options
def add_working_mode_arg(p):
    p.add_argument("--working-mode", nargs="+", type=arg_number("--working-mode", -1, 1, integer=True), default=None, metavar="S",
                   help="working-mode label: one +1/-1 per leg (default: the reference working mode)")


def add_pose_args(p, working_mode=True):
    """The ROBOT argument, --platform X... and (optionally) --working-mode, shared by commands."""
    p.add_argument("robot", help="robot name or path")
    p.add_argument("--platform", nargs="+", type=_coordinate("--platform"), required=True, metavar="X",
                   help="platform coordinates x (m, rad; free-flyer: x y z roll pitch yaw)")
    if working_mode:
        add_working_mode_arg(p)



def add_platform_wrench_arg(p, default="auto", default_text="auto"):
    """--platform-wrench auto|drop|keep: ControllerConfig.platform_wrench (simulate, demo, campaign)."""
    p.add_argument("--platform-wrench", choices=["auto", "drop", "keep"], default=default,
                   help="the simplified models' platform wrench w_p: auto (keep where gravity loads the platform, "
                        "its wrench at rest not zero: gough_stewart, delta, a robot in a vertical plane; drop "
                        "otherwise: the horizontal fivebar and 3rrr), drop (the paper's law (21)/(25), tau' = w_b, "
                        "exact only where the plan makes w_p ~ 0) or keep ((24)/(27) + J^{T+}_g w_p, eq. 13; "
                        f"docs/control.md); default {default_text}")


def add_plant_choice(p):
    """--plant pinocchio|mujoco (demo, simulate, study, campaign)."""
    p.add_argument("--plant", choices=["pinocchio", "mujoco"], default="pinocchio",
                   help="the simulated robot: Pinocchio's rigid constrained dynamics, or MuJoCo (soft closures, its own "
                        "solver and time step; pip install 'parallel_ctc[mujoco]'; docs/mujoco.md)")


def select_plant(args, config):
    """``config`` (a PlantConfig) for the plant ``--plant`` names: a MujocoConfig with the same fields for
    MuJoCo (a one-line MissingDependencyError saying how to install it when mujoco is missing)."""
    if getattr(args, "plant", "pinocchio") != "mujoco":
        return config
    from ..mjcf import require_mujoco
    from ..mujoco_plant import as_mujoco_config

    require_mujoco()
    return as_mujoco_config(config)


# ------------------------------------------------------------------------------ output paths
def check_output_dir(path, flag: str = "--out") -> Path:
    """Check, before any simulation, that ``path`` is or can become a writable folder.

    Raises InvalidInputError naming ``flag`` when it exists and is not a folder, or when
    the nearest existing ancestor is a file or not writable (:func:`parallel_ctc._files.check_target_folder`).
    """
    return check_target_folder(path, flag)


#: the file name a "give a file name" error suggests, per flag
_EXAMPLE_FILE = {"--html": "robot.html", "--png": "workspace.png", "--mjcf": "robot.xml", "--sdf": "robot.sdf",
                 "--native": "robot.pctc", "--log": "run.csv"}


def check_output_file(path, flag: str = "--html") -> Path:
    """Check, before any work, that the file ``path`` can be written (its folder exists or can be created)."""
    p = Path(path)
    shown = str(p) if len(str(p)) <= 120 else str(p)[:120] + "..."
    if p.is_dir() and not p.is_symlink():
        example = _EXAMPLE_FILE.get(flag, "robot.html")
        raise InvalidInputError(f"{flag} '{shown}' is a folder; give a file name, e.g. {shown.rstrip('/')}/{example}")
    check_target_file(p, flag)  # a symbolic link or a FIFO: refused, never written through (or blocked on)
    if p.exists() and not os.access(p, os.W_OK):
        raise InvalidInputError(f"{flag} '{shown}' exists and is not writable")
    check_output_dir(p.parent if str(p.parent) else Path("."), flag=f"{flag} folder")
    return p


def publish(stage: Path, out: Path) -> list[Path]:
    """Move every file of the staging folder ``stage`` into ``out`` (``os.replace``: each file
    is atomically either the old one or the new one); returns the paths written, sorted."""
    written = []
    for f in sorted(stage.iterdir()):
        if f.is_file():
            os.replace(f, out / f.name)
            written.append(out / f.name)
    return written


class staging:
    """``with staging(out) as stage:`` a temporary folder inside ``out`` (same file system),
    removed on exit; write into it, then :func:`publish`."""

    def __init__(self, out: Path):
        self.out = Path(out)

    def __enter__(self) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=".parallel-ctc-", dir=self.out))
        return self.path

    def __exit__(self, *exc):
        shutil.rmtree(self.path, ignore_errors=True)
        return False


