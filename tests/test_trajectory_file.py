"""Trajectory files (docs/trajectory-format.md): the checks of their waypoints."""

from __future__ import annotations

import math

import pytest

import parallel_ctc as pc
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.trajectory_file import load_trajectory_file


Y_S = math.sqrt(0.09**2 - 0.031**2)  # the five-bar's Type-2 point on the y axis (m)


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


def test_trajectory_file_without_kind_on_the_locus_names_the_default(tmp_path, fivebar):
    from parallel_ctc.trajectory_file import load_trajectory_file

    f = tmp_path / "t.yaml"
    f.write_text(f"waypoints:\n  - {{t: 0.0, x: [0, 0.15]}}\n  - {{t: 0.5, x: [0, {Y_S!r}]}}\n")
    with pytest.raises(InvalidInputError) as e:
        load_trajectory_file(fivebar, f)
    msg = str(e.value)
    assert "waypoint #2 (rest" in msg and "a waypoint without 'kind' is 'rest'" in msg and "t.yaml" in msg
    # a forgotten 'kind: cross' between two rest points: the unplanned crossing names the defaulted waypoint
    f.write_text("waypoints:\n  - {t: 0.0, x: [0, 0.15], kind: rest}\n  - {t: 0.3, x: [0, 0.06]}\n"
                 "  - {t: 0.6, x: [0, 0.02], kind: rest}\n")
    with pytest.raises(InvalidInputError) as e:
        load_trajectory_file(fivebar, f)
    msg = str(e.value)
    assert "crosses the Type-2 locus" in msg and "(waypoint #2 has no 'kind', so it is 'rest')" in msg


@pytest.mark.parametrize("x", ["['0.0', 0.15]", "[false, 0.15]"])
def test_trajectory_coordinates_are_yaml_numbers(tmp_path, fivebar, x):
    """x: ['0.0', 0.15] (a quoted string) and [false, 0.15] (a boolean, numpy's 0.0) are refused
    by name; they were read as numbers."""
    f = tmp_path / "t.yaml"
    f.write_text(f"waypoints:\n  - {{t: 0.0, x: {x}}}\n  - {{t: 0.5, x: [0.0, 0.12]}}\n")
    with pytest.raises(pc.InvalidInputError, match=r"waypoint #1: x: entry #1 is .*not a number"):
        load_trajectory_file(fivebar, f)
