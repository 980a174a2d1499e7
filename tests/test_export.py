"""Exporting without an engine: bad input, atomic writes, the header, the command line.

Runs without OpenSim or MuJoCo (the files are plain XML); the round trips in
the engines are tests/test_export_osim.py and tests/test_export_mjcf.py.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import pytest

import biarticular
from biarticular import cli
from biarticular.export import export_mjcf, export_model, export_osim


@pytest.fixture(scope="module")
def muscles(arm):
    return biarticular.load_muscles(arm)


@pytest.fixture()
def long_way(tmp_path):
    """The default preset with the elbow flexor wrapped on its extension side."""
    text = biarticular.model.data_file("muscles_default.toml").read_text()
    flexion = '{ segment = 1, joint = "elbow", radius = 0.02, side = "flexion" }'
    path = tmp_path / "long_way.toml"
    path.write_text(text.replace(flexion, flexion.replace("flexion", "extension")))
    return path


def test_both_formats_are_well_formed_xml_with_the_header(arm, muscles, tmp_path):
    for path in (export_osim(arm, muscles, tmp_path / "a.osim"),
                 export_mjcf(arm, muscles, tmp_path / "a.xml")):
        ET.parse(path)
        head = path.read_text()[:600]
        assert f"biarticular {biarticular.__version__}" in head and "preset 'default'" in head
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_export_model_picks_the_format_from_the_suffix(arm, muscles, tmp_path):
    assert export_model(arm, muscles, tmp_path / "m.osim").read_text().count("<OpenSimDocument")
    assert export_model(arm, muscles, tmp_path / "m.xml").read_text().count("<mujoco")
    with pytest.raises(ValueError, match=r"unknown model file suffix '\.txt'"):
        export_model(arm, muscles, tmp_path / "m.txt")
    with pytest.raises(ValueError, match="reserves are OpenSim"):
        export_model(arm, muscles, tmp_path / "r.xml", reserves=1.0)
    with pytest.raises(ValueError, match="reserves must be a positive"):
        export_osim(arm, muscles, tmp_path / "r.osim", reserves=-1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.osim", "m.xml"]


def test_unwritable_paths_leave_nothing_behind(arm, muscles, tmp_path):
    with pytest.raises(biarticular.ModelError, match="does not exist"):
        export_osim(arm, muscles, tmp_path / "missing" / "a.osim")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root writes anywhere: use a path that is a directory
            target = tmp_path / "is_a_dir.xml"
            target.mkdir()
        else:
            target = locked / "a.xml"
        with pytest.raises(biarticular.ModelError, match="cannot write"):
            export_mjcf(arm, muscles, target)
    finally:
        locked.chmod(0o700)
    assert list(locked.iterdir()) == []
    assert not any(p.name.endswith(".tmp") for p in tmp_path.rglob("*"))


def test_an_existing_file_is_replaced_whole_or_not_at_all(arm, muscles, long_way, tmp_path):
    target = tmp_path / "a.osim"
    target.write_text("old")
    with pytest.raises(biarticular.ModelError):
        export_osim(arm, biarticular.load_muscles(arm, long_way), target)
    assert target.read_text() == "old"
    export_osim(arm, muscles, target)
    assert target.read_text().startswith("<?xml")


def test_a_muscle_the_format_cannot_express_is_named(arm, long_way, tmp_path):
    muscles = biarticular.load_muscles(arm, long_way)
    with pytest.raises(biarticular.ModelError, match=r"'elbow_flexor'.*OpenSim WrapCylinder"):
        export_osim(arm, muscles, tmp_path / "a.osim")
    with pytest.raises(biarticular.ModelError, match=r"'elbow_flexor'.*MuJoCo.*half|180"):
        export_mjcf(arm, muscles, tmp_path / "a.xml")
    assert list(tmp_path.glob("a.*")) == []


def test_pennation_mujoco_cannot_express(arm, tmp_path, monkeypatch):
    from biarticular.export import geometry

    muscles = biarticular.load_muscles(arm)
    monkeypatch.setattr(geometry, "_pennation", lambda ms, k: 0.1 if k == 2 else 0.0)
    with pytest.raises(biarticular.ModelError, match=r"'elbow_flexor': pennation 0.1 rad.*MuJoCo"):
        export_mjcf(arm, muscles, tmp_path / "p.xml")
    assert "<pennation_angle_at_optimal>0.1<" in export_osim(
        arm, muscles, tmp_path / "p.osim").read_text()


def test_muscles_of_another_arm_are_refused(arm, muscles, tmp_path):
    other = biarticular.load_arm()
    with pytest.raises(ValueError, match="loaded on the arm"):
        export_osim(other, muscles, tmp_path / "a.osim")


def test_cli_export(tmp_path, capsys, long_way):
    assert cli.main(["export", str(tmp_path / "a.osim"), "--reserves", "3"]) == 0
    assert "reserve_elbow" in (tmp_path / "a.osim").read_text()
    assert cli.main(["export", str(tmp_path / "a.xml"), "--preset", "paper"]) == 0
    assert "wrote" in capsys.readouterr().out
    for argv, message in (
        ([str(tmp_path / "a.stl")], "unknown model file suffix '.stl'"),
        ([str(tmp_path / "no" / "a.osim")], "cannot write"),
        ([str(tmp_path / "b.osim"), "--muscles", str(long_way)], "'elbow_flexor'"),
    ):
        assert cli.main(["export", *argv]) == 1
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.osim", "a.xml", "long_way.toml"]
