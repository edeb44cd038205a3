"""SDF import, bad input: one clear error from the package's hierarchy naming the element (CLI: exit 2, one line).

Each case edits the five-bar fixture (tests/data/sdf/fivebar.sdf) or its YAML in one place."""

from __future__ import annotations

import shutil

import pytest

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.description import sdf_xml
from parallel_ctc.errors import DescriptionError, MobilityError, RobotNotFoundError, UnknownNameError

from conftest import DATA

SDF = DATA / "sdf"
TEXT = (SDF / "fivebar.sdf").read_text()
YAML = (SDF / "fivebar.yaml").read_text()
TIP = TEXT[TEXT.index('    <joint name="tip"'):TEXT.index("</joint>", TEXT.index('<joint name="tip"')) + 8]
ROD = (SDF / "rod_leg.sdf").read_text()


def _case(tmp_path, text=TEXT, yaml=YAML, name="fivebar"):
    if isinstance(text, bytes):
        (tmp_path / f"{name}.sdf").write_bytes(text)
    else:
        (tmp_path / f"{name}.sdf").write_text(text)
    if yaml is not None:
        (tmp_path / f"{name}.yaml").write_text(yaml.replace("fivebar.sdf", f"{name}.sdf"))
    return tmp_path / f"{name}.sdf"


SDF_CASES = {
    "malformed": (TEXT[:-40], DescriptionError, r"fivebar\.sdf: malformed XML at line \d+"),
    "utf-16": (TEXT.encode("utf-16"), DescriptionError, "is not UTF-8 text"),
    "entity": (TEXT.replace("<sdf", '<!DOCTYPE sdf [<!ENTITY a "b">]>\n<sdf', 1), DescriptionError, "ENTITY"),
    "not sdf": (TEXT.replace("<sdf version", "<robot version").replace("</sdf>", "</robot>"), DescriptionError,
                "root element is <robot>, not <sdf>"),
    "old version": (TEXT.replace('<sdf version="1.6">', '<sdf version="1.4">'), DescriptionError,
                    "SDF 1.4 is not read .before 1.5 joint axes were in the model frame"),
    "no version": (TEXT.replace('<sdf version="1.6">', "<sdf>"), DescriptionError, "<sdf version=''> is not a version"),
    "world": (TEXT.replace('<model name="fivebar_sdf">', '<world name="w"><model name="fivebar_sdf">')
              .replace("</model>", "</model></world>"), DescriptionError, "<world 'w'> is not supported"),
    "include": (TEXT.replace("    <link name=\"base\">", "    <include><uri>model://arm</uri></include>\n"
                             "    <link name=\"base\">"), DescriptionError, "<include 'model://arm'> is not supported"),
    "nested model": (TEXT.replace("    <link name=\"base\">", "    <model name=\"inner\"/>\n    <link name=\"base\">"),
                     DescriptionError, "nested <model 'inner'> is not supported"),
    "static": (TEXT.replace('<model name="fivebar_sdf">', '<model name="fivebar_sdf"><static>true</static>'),
               DescriptionError, "<model 'fivebar_sdf'> is <static>: a static model does not move"),
    "two models": (TEXT.replace("</sdf>", '<model name="other"><link name="x"/></model></sdf>'), DescriptionError,
                   "2 <model> elements"),
    "unknown parent": (TEXT.replace("<parent>proximal_1</parent>", "<parent>proximal_9</parent>"), UnknownNameError,
                       "<joint name='d1'> parent link 'proximal_9' does not exist"),
    "frame as parent": (TEXT.replace("<parent>proximal_1</parent>", "<parent>knee</parent>").replace(
        "    <link name=\"effector\">", '    <frame name="knee" attached_to="proximal_1"/>\n    <link name="effector">'),
        UnknownNameError, "parent link 'knee' is a <frame>, not a link"),
    "unknown child": (TEXT.replace("<child>distal_2</child>", "<child>distal_9</child>"), UnknownNameError,
                      "child link 'distal_9' does not exist"),
    "self joint": (TEXT.replace("<child>distal_2</child>", "<child>distal_1</child>"), DescriptionError,
                   "<joint name='tip'> ties link 'distal_1' to itself"),
    "gearbox": (TEXT.replace('name="tip" type="revolute"', 'name="tip" type="gearbox"'), DescriptionError,
                "<joint name='tip'> has type 'gearbox' .an SDF joint type that parallel_ctc does not support"),
    "unknown type": (TEXT.replace('name="tip" type="revolute"', 'name="tip" type="hinge"'), DescriptionError,
                     "<joint name='tip'> has type 'hinge'; supported types: fixed, prismatic"),
    "prismatic cut": (TEXT.replace(TIP, TIP + '\n    <joint name="slide" type="prismatic"><parent>base</parent>'
                                   "<child>proximal_1</child><axis><xyz>1 0 0</xyz></axis></joint>"), DescriptionError,
                      "<joint name='slide'> .prismatic. closes a cycle between links 'base' and 'proximal_1'"),
    "universal cut": (TEXT.replace('name="tip" type="revolute"', 'name="tip" type="universal"')
                      .replace("<axis><xyz>0 0 1</xyz></axis>\n    </joint>\n  </model>",
                               "<axis><xyz>0 0 1</xyz></axis><axis2><xyz>1 0 0</xyz></axis2>\n    </joint>\n  </model>"),
                      DescriptionError, "<joint name='tip'> .universal. closes a cycle"),
    "no axis": (TEXT.replace("<axis><xyz>0 0 1</xyz></axis>\n    </joint>\n  </model>", "\n    </joint>\n  </model>"),
                DescriptionError, "<joint name='tip'> <axis>: a revolute joint needs <axis><xyz>"),
    "bad pose": (TEXT.replace("<pose>0.09 0 0 0 0 0</pose>", "<pose>0.09 0 nan 0 0 0</pose>"), DescriptionError,
                 "<joint name='tip'> <pose> = '0.09 0 nan 0 0 0' is not 6 finite numbers"),
    "short pose": (TEXT.replace("<pose>0.09 0 0 0 0 0</pose>", "<pose>0.09 0 0</pose>"), DescriptionError,
                   "<joint name='tip'> <pose> = '0.09 0 0' is not 6"),
    "unknown frame": (TEXT.replace("<pose>0.09 0 0 0 0 0</pose>", '<pose relative_to="elbow">0.09 0 0 0 0 0</pose>'),
                      UnknownNameError, "<joint name='tip'> pose relative_to: frame 'elbow' does not exist"),
    "frame attached to nothing": (TEXT.replace("    <link name=\"effector\">",
                                               '    <frame name="f" attached_to="nowhere"/>\n    <link name="effector">'),
                                  UnknownNameError, "<frame name='f'> pose relative_to: frame 'nowhere' does not exist"),
    "negative mass": (TEXT.replace("<mass>0.51</mass>", "<mass>-0.51</mass>"), DescriptionError,
                      "<link name='effector'> <inertial> mass = -0.51 kg is negative"),
    "bad limits": (TEXT.replace("<lower>-3.14</lower><upper>3.14</upper>", "<lower>1</lower><upper>-1</upper>", 1),
                   DescriptionError, "<joint name='q1'> <axis> <limit> lower 1 is above upper -1"),
    "loose link": (TEXT.replace("    <link name=\"effector\">", "    <link name=\"loose\"/>\n    <link name=\"effector\">"),
                   DescriptionError, r"links \['loose'\] are not connected to the base \(link 'base'\)"),
    "duplicate link": (TEXT.replace('<link name="effector">', '<link name="base">'), DescriptionError,
                       "link 'base' is defined twice"),
}


@pytest.mark.parametrize("case", list(SDF_CASES))
def test_bad_sdf(tmp_path, case):
    text, exc, match = SDF_CASES[case]
    with pytest.raises(exc, match=match):
        pc.load_robot(_case(tmp_path, text))


def test_relative_to_cycle_and_size_cap(tmp_path, monkeypatch):
    text = TEXT.replace('<link name="effector">\n      <pose>', '<link name="effector">\n      <pose relative_to="effector_weld">')
    with pytest.raises(DescriptionError, match="a cycle of relative_to"):
        pc.load_robot(_case(tmp_path, text))
    monkeypatch.setattr(sdf_xml, "MAX_BYTES", 1000)
    with pytest.raises(DescriptionError, match=r"fivebar\.sdf: \d+ bytes, more than the 1000"):
        pc.load_robot(_case(tmp_path))


YAML_CASES = {
    "unknown actuated": (YAML.replace("actuated: [q1, q2]", "actuated: [q1, q3]"), UnknownNameError,
                         "the actuated joint 'q3' does not exist; joints:"),
    "unknown rigid": (YAML + "rigid: [d7]\n", UnknownNameError, "the held rigid joint 'd7' does not exist"),
    "unknown link": (YAML + "links: [base, elbow]\n", UnknownNameError, "the link to keep 'elbow' does not exist"),
    "unknown tilting": (YAML + "tilting_hinges: [d9]\n", UnknownNameError, "the tilting_hinges joint 'd9'"),
    "tilting not a rod": (YAML + "tilting_hinges: [d1]\n", DescriptionError,
                          "the child link 'distal_1' of joint 'd1' is not a rod: it has 2 other joints"),
    "unknown frame": (YAML.replace("frame: effector", "frame: tool"), UnknownNameError, "unknown frame 'tool'"),
    "unknown key": (YAML + "closures: []\n", DescriptionError, r"unknown keys \['closures'\]; valid keys"),
    "no sdf key": (YAML.replace("sdf: fivebar.sdf\n", ""), DescriptionError, "has no 'sdf' key"),
    "missing file": (YAML.replace("sdf: fivebar.sdf", "sdf: nowhere.sdf"), DescriptionError,
                     "its 'sdf' key names 'nowhere.sdf', not 'fivebar.sdf'"),
    "bad package": (YAML.replace("sdf: fivebar.sdf", "sdf: {package: example-robot-data}"), DescriptionError,
                    "'sdf' as a mapping needs 'package'"),
}


@pytest.mark.parametrize("case", list(YAML_CASES))
def test_bad_sidecar(tmp_path, case):
    yaml, exc, match = YAML_CASES[case]
    with pytest.raises(exc, match=match):
        pc.load_robot(_case(tmp_path, yaml=yaml))


def test_yaml_naming_a_missing_sdf_and_no_yaml(tmp_path):
    (tmp_path / "robot.yaml").write_text(YAML.replace("sdf: fivebar.sdf", "sdf: gone.sdf"))
    with pytest.raises(RobotNotFoundError, match="sdf file .*gone.sdf' does not exist"):
        pc.load_robot(tmp_path / "robot.yaml")
    with pytest.raises(RobotNotFoundError, match="no YAML beside it .lone.yaml.: SDF cannot say which joints"):
        pc.load_robot(_case(tmp_path, yaml=None, name="lone"))
    with pytest.raises(RobotNotFoundError, match="SDF file .* does not exist"):
        pc.load_robot(tmp_path / "absent.sdf")


def test_a_loop_a_ball_cannot_close_as_declared(tmp_path):
    """A rod with a hinge at one end and a ball at the other, the hinge tilted from the leg's axes
    (Cassie's achilles rod with its springs rigid): the loop cannot move; the error names the loop and
    the cure, and the same leg loads once the hinge tilts."""
    text = ROD.replace('<joint name="crank_ball" type="ball">\n      <parent>crank</parent><child>rod</child>',
                       '<joint name="crank_ball" type="revolute">\n      <parent>crank</parent><child>rod</child>'
                       "\n      <axis><xyz>0.1 1 0</xyz></axis>")
    yaml = (SDF / "rod_leg.yaml").read_text().replace("rod_leg.sdf", "rigid_leg.sdf")
    (tmp_path / "rigid_leg.sdf").write_text(text)
    (tmp_path / "rigid_leg.yaml").write_text(yaml)
    with pytest.raises(MobilityError, match=r"SDF loops closed at \['shin_ball'\].*tilting_hinges"):
        pc.load_robot(tmp_path / "rigid_leg.sdf")
    (tmp_path / "rigid_leg.yaml").write_text(yaml + "tilting_hinges: [crank_ball]\n")
    robot = pc.load_robot(tmp_path / "rigid_leg.sdf")
    assert (robot.n, robot.m, robot.nc) == (2, 3, 5) and not robot.idle_motions


def test_cli_exit_2_one_line(tmp_path, capsys):
    bad = _case(tmp_path, TEXT.replace("<child>distal_2</child>", "<child>distal_9</child>"))
    rc = main(["check", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "child link 'distal_9' does not exist" in err
    good = tmp_path / "good"
    good.mkdir()
    shutil.copy(SDF / "fivebar.sdf", good)
    shutil.copy(SDF / "fivebar.yaml", good)
    assert main(["check", str(good / "fivebar.sdf")]) == 0
